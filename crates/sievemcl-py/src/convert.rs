//! Conversions between Python values and core types; every failure is an `ArgumentError`
//! (through `errors::to_py`) naming the argument.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyAttributeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sievemcl::config::{ConfigValue, KeyInfo};
use sievemcl::sim::Doc;
use sievemcl::{Error, Pose2};

use crate::errors::{arg_err, to_py};

/// `obj` as a C-contiguous float64 numpy array of any shape; bad numbers are an
/// `ArgumentError` naming `name` ([`numeric_array`]).
pub fn float_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    numeric_array(obj, name, None, ("bfiu", "real numbers"), "float64", |why| arg_err(name, why))
}

fn type_error(name: &str, what: String) -> PyErr {
    PyTypeError::new_err(format!("{name}: expected real numbers, got {what}"))
}

fn type_name(o: &Bound<'_, PyAny>) -> String {
    o.get_type().name().map(|n| n.to_string()).unwrap_or_default()
}

/// The dtype kind of the numpy array `arr` (`"f"`, `"i"`, `"O"`, …).
fn kind(arr: &Bound<'_, PyAny>) -> PyResult<String> {
    arr.getattr("dtype")?.getattr("kind")?.extract()
}

/// `obj` (the argument `name`) as a C-contiguous numpy array of `dtype`, of `dims` dimensions
/// (named `shape` in errors; any number with `None`) whose values are of a dtype kind among
/// `kinds` (`"fiu"`; named `values`). What is no number at all is a `TypeError`, as in any Python
/// API: `None` (which numpy would turn into NaN, and the error into one about finiteness),
/// text, or an array of such; numbers held as Python objects are read as float64; numbers of
/// the wrong shape or kind are the error `fail` makes from its reason.
pub fn numeric_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    dims: Option<(usize, &str)>,
    (kinds, values): (&str, &str),
    dtype: &str,
    fail: impl Fn(String) -> PyErr,
) -> PyResult<Bound<'py, PyAny>> {
    if obj.is_none() || obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(name, type_name(obj)));
    }
    let numpy = obj.py().import("numpy")?;
    let arr = numpy
        .call_method1("asarray", (obj,))
        .map_err(|e| fail(format!("expected {values}: {e}")))?;
    let arr = match kind(&arr)?.as_str() {
        "U" | "S" => return Err(type_error(name, "an array of text".to_string())),
        "O" => {
            for item in arr.getattr("flat")?.try_iter()? {
                let item = item?;
                let text = item.is_instance_of::<PyString>() || item.is_instance_of::<PyBytes>();
                if item.is_none() || text || item.extract::<f64>().is_err() {
                    return Err(type_error(name, format!("an array holding {}", type_name(&item))));
                }
            }
            arr.call_method1("astype", ("float64",))?
        }
        _ => arr,
    };
    let nd = ndim(&arr)?;
    if let Some((_, shape)) = dims.filter(|(d, _)| *d != nd) {
        return Err(fail(format!("expected {shape}, got {nd} dimensions")));
    }
    if !kinds.contains(kind(&arr)?.as_str()) {
        let dt = arr.getattr("dtype")?.str()?.to_string();
        return Err(fail(format!("expected {values}, got dtype {dt}")));
    }
    numpy.call_method1("ascontiguousarray", (arr, dtype))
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
    let arr =
        if one_ok && ndim(&arr)? == 1 { arr.call_method1("reshape", ((1, -1),))? } else { arr };
    let a = rows_of(&arr, 3, |got| {
        arg_err(name, format!("must be an (N, 3) array [x m, y m, yaw rad], got {got}"))
    })?;
    let v = a.as_array();
    if let Some(i) = v.rows().into_iter().position(|r| r.iter().any(|x| !x.is_finite())) {
        return Err(arg_err(name, format!("row {i} is not finite: {:?}", v.row(i).to_vec())));
    }
    let col = |c: usize| v.column(c).iter().copied().collect::<Vec<f64>>();
    Ok((col(0), col(1), col(2)))
}

/// `arr`, a float64 array, as an (N, `cols`) one; `fail` makes the error from what it is
/// instead (`"3 dimensions"`, `"shape [4, 2]"`).
pub fn rows_of<'py>(
    arr: &Bound<'py, PyAny>,
    cols: usize,
    fail: impl Fn(String) -> PyErr,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let nd = ndim(arr)?;
    if nd != 2 {
        return Err(fail(format!("{nd} dimensions")));
    }
    let a: PyReadonlyArray2<'py, f64> = arr.extract()?;
    if a.shape()[1] != cols {
        return Err(fail(format!("shape {:?}", a.shape())));
    }
    Ok(a)
}

/// `(M,)` finite numbers.
pub fn finite_vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let v = float_vector(obj, name)?;
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(arg_err(name, format!("element {k} is not finite: {}", v[k])));
    }
    Ok(v)
}

/// `(M,)` numbers.
pub fn float_vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr = float_array(obj, name)?;
    let nd = ndim(&arr)?;
    if nd != 1 {
        return Err(arg_err(name, format!("must be a 1-D array, got {nd} dimensions")));
    }
    Ok(arr.extract::<PyReadonlyArray1<'_, f64>>()?.as_slice()?.to_vec())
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

/// Poses as an (N, 3) float64 array [x m, y m, yaw rad].
pub fn poses_array<'py>(py: Python<'py>, poses: &[Pose2]) -> PyResult<Bound<'py, PyAny>> {
    array(py, poses.iter().flat_map(|p| [p.x, p.y, p.yaw]).collect(), &[poses.len(), 3])
}

/// A pose as the tuple `(x, y, yaw)`.
pub fn pose_tuple(p: &Pose2) -> (f64, f64, f64) {
    (p.x, p.y, p.yaw)
}

/// The keyword arguments of a call as `(name, value)` pairs.
pub fn kwargs_pairs<'py>(
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    kwargs.map_or(Ok(Vec::new()), |d| d.iter().map(|(k, v)| Ok((k.extract()?, v))).collect())
}

/// `(key, value)` pairs as a dict.
pub fn values_dict<'py, K: AsRef<str>>(
    py: Python<'py>,
    values: impl IntoIterator<Item = (K, ConfigValue)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in values {
        d.set_item(k.as_ref(), from_value(py, &v)?)?;
    }
    Ok(d)
}

/// The defaults of a section's keys as a dict `{name: default}` (the keyword arguments of the
/// call the section configures).
pub fn defaults_dict<'py>(py: Python<'py>, rows: &[KeyInfo]) -> PyResult<Bound<'py, PyDict>> {
    values_dict(py, rows.iter().map(|r| (r.key.name, r.default.clone())))
}

/// A Python value as a document (YAML's kinds; tuples are lists, other values their `repr`).
pub fn doc_of(v: &Bound<'_, PyAny>) -> PyResult<Doc> {
    let other = || Ok(Doc::Other(v.repr()?.to_string()));
    Ok(if v.is_none() {
        Doc::Null
    } else if v.is_instance_of::<PyBool>() {
        Doc::Bool(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        return v.extract().map(Doc::Int).or_else(|_| other());
    } else if v.is_instance_of::<PyFloat>() {
        Doc::Float(v.extract()?)
    } else if v.is_instance_of::<PyString>() {
        Doc::Str(v.extract()?)
    } else if let Ok(d) = v.cast::<PyDict>() {
        let mut items = Vec::new();
        for (k, x) in d.iter() {
            let Ok(k) = k.extract::<String>() else { return other() };
            items.push((k, doc_of(&x)?));
        }
        Doc::Map(items)
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        Doc::List(v.try_iter()?.map(|x| doc_of(&x?)).collect::<PyResult<_>>()?)
    } else {
        return other();
    })
}

/// A Python value as a configuration value (`None` for unsupported types; a list or tuple of
/// numbers is [`ConfigValue::Floats`]).
pub fn to_value(v: &Bound<'_, PyAny>) -> Option<ConfigValue> {
    Some(match doc_of(v).ok()? {
        Doc::Bool(b) => ConfigValue::Bool(b),
        Doc::Int(i) => ConfigValue::Int(i),
        Doc::Float(x) => ConfigValue::Float(x),
        Doc::Str(s) => ConfigValue::Str(s),
        Doc::List(_) => ConfigValue::Floats(v.extract().ok()?),
        // Past i64 (a seed up to 2^64 − 1, or a count far out of range): its decimal text,
        // which the core reads as an integer and checks against the key's range.
        Doc::Other(s) if v.is_instance_of::<PyInt>() => ConfigValue::Str(s),
        // numpy scalars and other numbers.
        _ if v.get_type().name().is_ok_and(|n| n.to_string().contains("bool")) => {
            ConfigValue::Bool(v.extract().ok()?)
        }
        _ => v
            .extract()
            .map(ConfigValue::Int)
            .or_else(|_| v.extract().map(ConfigValue::Float))
            .ok()?,
    })
}

/// A parameter's `value` as an attribute's; an `AttributeError` saying `missing` without one.
pub fn param_attr(
    py: Python<'_>,
    value: Option<ConfigValue>,
    missing: impl FnOnce() -> String,
) -> PyResult<Py<PyAny>> {
    from_value(py, &value.ok_or_else(|| PyAttributeError::new_err(missing()))?)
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
    pairs
        .into_iter()
        .map(|(k, v)| match to_value(&v) {
            _ if !known(&k) => Ok((k, ConfigValue::Bool(false))),
            Some(c) => Ok((k, c)),
            None if v.is_none() => Err(to_py(Error::no_value(&k).in_source(source))),
            None => Err(to_py(Error::unsupported_value(&k, &type_name(&v)).in_source(source))),
        })
        .collect()
}
