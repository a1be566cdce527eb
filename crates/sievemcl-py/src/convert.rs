//! Conversions between Python values and core types; every failure is an `ArgumentError`
//! (through `errors::to_py`) naming the argument.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sievemcl::config::{ConfigValue, KeyInfo};
use sievemcl::Pose2;

use crate::errors::arg_err;

/// `obj` as a C-contiguous float64 numpy array.
pub fn float_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| arg_err(name, format!("expected real numbers: {e}")))
}

fn ndim(arr: &Bound<'_, PyAny>) -> PyResult<usize> {
    arr.getattr("ndim")?.extract()
}

/// `(N, 3)` poses `[x m, y m, yaw rad]` (one `(3,)` pose also accepted when `one_ok`), finite,
/// as structure-of-arrays.
pub fn poses_soa(
    obj: &Bound<'_, PyAny>,
    name: &str,
    one_ok: bool,
) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let arr = float_array(obj, name)?;
    let nd = ndim(&arr)?;
    let arr = if nd == 1 && one_ok { arr.call_method1("reshape", ((1, -1),))? } else { arr };
    let shape_err = |got: String| {
        arg_err(name, format!("must be an (N, 3) array [x m, y m, yaw rad], got {got}"))
    };
    if ndim(&arr)? != 2 {
        return Err(shape_err(format!("{nd} dimensions")));
    }
    let a: PyReadonlyArray2<'_, f64> = arr.extract()?;
    if a.shape()[1] != 3 {
        return Err(shape_err(format!("shape {:?}", a.shape())));
    }
    let v = a.as_array();
    if let Some(i) = v.rows().into_iter().position(|r| r.iter().any(|x| !x.is_finite())) {
        return Err(arg_err(name, format!("row {i} is not finite: {:?}", v.row(i).to_vec())));
    }
    let col = |c: usize| v.column(c).iter().copied().collect::<Vec<f64>>();
    Ok((col(0), col(1), col(2)))
}

/// `(M,)` finite numbers.
pub fn finite_vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr = float_array(obj, name)?;
    let nd = ndim(&arr)?;
    if nd != 1 {
        return Err(arg_err(name, format!("must be a 1-D array, got {nd} dimensions")));
    }
    let a: PyReadonlyArray1<'_, f64> = arr.extract()?;
    let v = a.as_slice()?.to_vec();
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(arg_err(name, format!("element {k} is not finite: {}", v[k])));
    }
    Ok(v)
}

/// A pose from any 3-sequence of numbers, naming the argument on failure.
pub fn pose_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Pose2> {
    let v = finite_vector(obj, name)?;
    match v.as_slice() {
        [x, y, yaw] => Ok(Pose2::new(*x, *y, *yaw)),
        _ => Err(arg_err(name, format!("expected (x, y, yaw), got {} numbers", v.len()))),
    }
}

/// `data` (row-major) as a numpy array of `shape` (whose size is `data`'s length).
pub fn array<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data).reshape(shape)?.into_any())
}

/// A pose as the tuple `(x, y, yaw)`.
pub fn pose_tuple(p: &Pose2) -> (f64, f64, f64) {
    (p.x, p.y, p.yaw)
}

/// The keyword arguments of a call as `(name, value)` pairs.
pub fn kwargs_pairs<'py>(
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let mut pairs = Vec::new();
    if let Some(d) = kwargs {
        for (k, v) in d.iter() {
            pairs.push((k.extract::<String>()?, v));
        }
    }
    Ok(pairs)
}

/// The defaults of a section's keys as a dict `{name: default}` (the keyword arguments of the
/// call the section configures).
pub fn defaults_dict<'py>(py: Python<'py>, rows: &[KeyInfo]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for r in rows {
        d.set_item(r.key.name, from_value(py, &r.default)?)?;
    }
    Ok(d)
}

/// A Python value as a configuration value (`None` for unsupported types; a list or tuple of
/// numbers is [`ConfigValue::Floats`]).
pub fn to_value(v: &Bound<'_, PyAny>) -> Option<ConfigValue> {
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        return v.extract::<Vec<f64>>().ok().map(ConfigValue::Floats);
    }
    if v.is_instance_of::<PyBool>() {
        return v.extract::<bool>().ok().map(ConfigValue::Bool);
    }
    if v.is_instance_of::<PyInt>() {
        // Past i64 (a seed up to 2^64 − 1, or a count far out of range): its decimal text,
        // which the core reads as an integer and checks against the key's range.
        return match v.extract::<i64>() {
            Ok(i) => Some(ConfigValue::Int(i)),
            Err(_) => v.str().ok().map(|s| ConfigValue::Str(s.to_string())),
        };
    }
    if v.is_instance_of::<PyFloat>() {
        return v.extract::<f64>().ok().map(ConfigValue::Float);
    }
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>().ok().map(ConfigValue::Str);
    }
    // numpy scalars and other numbers.
    if let Ok(b) = v.extract::<bool>() {
        if v.get_type().name().is_ok_and(|n| n.to_string().contains("bool")) {
            return Some(ConfigValue::Bool(b));
        }
    }
    if let Ok(i) = v.extract::<i64>() {
        return Some(ConfigValue::Int(i));
    }
    v.extract::<f64>().ok().map(ConfigValue::Float)
}

/// A configuration value as a Python value.
pub fn from_value(py: Python<'_>, v: &ConfigValue) -> PyResult<Py<PyAny>> {
    Ok(match v {
        ConfigValue::Bool(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        ConfigValue::Int(i) => i.into_pyobject(py)?.into_any().unbind(),
        ConfigValue::Float(x) => x.into_pyobject(py)?.into_any().unbind(),
        ConfigValue::Str(s) => s.into_pyobject(py)?.into_any().unbind(),
        ConfigValue::Floats(v) => PyTuple::new(py, v)?.into_any().unbind(),
        ConfigValue::Null => py.None(),
    })
}

/// `(key, value)` pairs with values converted; a value of an unsupported type is a
/// `ConfigError` naming the key (and `source`, a file, when given). Keys for which `known` is
/// false are passed on unconverted (as `false`), to be reported as unknown.
pub fn value_pairs(
    pairs: Vec<(String, Bound<'_, PyAny>)>,
    source: Option<&str>,
    known: impl Fn(&str) -> bool,
) -> PyResult<Vec<(String, ConfigValue)>> {
    let at = source.map(|s| format!(" in {s}")).unwrap_or_default();
    pairs
        .into_iter()
        .map(|(k, v)| match to_value(&v) {
            _ if !known(&k) => Ok((k, ConfigValue::Bool(false))),
            Some(c) => Ok((k, c)),
            None => {
                let tn = v.get_type().name().map(|n| n.to_string()).unwrap_or_default();
                Err(crate::errors::to_py(sievemcl::Error::config(
                    k.as_str(),
                    format!("unsupported value of type {tn}{at}"),
                )))
            }
        })
        .collect()
}
