//! Conversions between Python values and core types; every failure is an `ArgumentError`
//! (through `errors::to_py`) naming the argument.

use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyFloat, PyInt, PyString};
use sievemcl::config::ConfigValue;
use sievemcl::Pose2;

use crate::errors::arg_err;

/// `obj` as a C-contiguous float64 numpy array. What is not numbers at all is a `TypeError`,
/// as in any Python API: `None` (which numpy would turn into NaN, and the error into one about
/// finiteness), text, or an array of such ([`check_numbers`]); numbers of the wrong shape or
/// value are an `ArgumentError`.
pub fn float_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let raw = numbers(obj, name, |e| arg_err(name, format!("expected real numbers: {e}")))?;
    let kind: String = raw.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f" | "O") {
        let dtype = raw.getattr("dtype")?.str()?.to_string();
        return Err(type_error(name, format!("an array of {dtype}")));
    }
    obj.py()
        .import("numpy")?
        .call_method1("ascontiguousarray", (raw, "float64"))
        .map_err(|e| arg_err(name, format!("expected real numbers: {e}")))
}

fn type_error(name: &str, what: String) -> PyErr {
    PyTypeError::new_err(format!("{name}: expected real numbers, got {what}"))
}

fn type_name(o: &Bound<'_, PyAny>) -> String {
    o.get_type().name().map(|n| n.to_string()).unwrap_or_default()
}

/// `numpy.asarray(obj)` (a failure goes through `fail`), after [`check_numbers`].
pub fn numbers<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    fail: impl FnOnce(PyErr) -> PyErr,
) -> PyResult<Bound<'py, PyAny>> {
    if obj.is_none() || obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(name, type_name(obj)));
    }
    let arr = obj.py().import("numpy")?.call_method1("asarray", (obj,)).map_err(fail)?;
    check_numbers(&arr, name)?;
    Ok(arr)
}

/// A `TypeError` naming `name` when the array `arr` holds what is no number at all: text, or
/// Python objects that are `None`, text or not convertible to a float (numbers as objects, an
/// int past 64 bits say, pass). Numbers of a wrong shape or value are the caller's to refuse.
pub fn check_numbers(arr: &Bound<'_, PyAny>, name: &str) -> PyResult<()> {
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    match kind.as_str() {
        "U" | "S" => Err(type_error(name, "an array of text".to_string())),
        "O" => {
            for item in arr.getattr("flat")?.try_iter()? {
                let item = item?;
                let text = item.is_instance_of::<PyString>() || item.is_instance_of::<PyBytes>();
                if item.is_none() || text || item.extract::<f64>().is_err() {
                    return Err(type_error(name, format!("an array holding {}", type_name(&item))));
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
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

/// A Python value as a configuration value (`None` for unsupported types).
pub fn to_value(v: &Bound<'_, PyAny>) -> Option<ConfigValue> {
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
            None if v.is_none() => Err(crate::errors::to_py(sievemcl::Error::config(
                k.as_str(),
                format!("no value given (None, YAML null or `{k}:` with nothing after it){at}"),
            ))),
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
