//! The one place where core errors become Python exceptions.
//!
//! The exception classes are defined in Python (`sievemcl/errors.py`) so that they can inherit
//! from both `SievemclError` and `ValueError`; they are imported here. Each carries the fields
//! of its core variant as attributes: `.key` and `.value` (configuration), `.field` (maps,
//! scans, worlds, arguments), `.object` (worlds), `.needed_bytes` / `.budget_bytes` (tables
//! over the memory budget; also a `ConfigError` on `key`).

use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;
use sievemcl::Error;

pyo3::import_exception!(sievemcl.errors, SievemclError);
pyo3::import_exception!(sievemcl.errors, MapError);
pyo3::import_exception!(sievemcl.errors, ConfigError);
pyo3::import_exception!(sievemcl.errors, ScanError);
pyo3::import_exception!(sievemcl.errors, WorldError);
pyo3::import_exception!(sievemcl.errors, ArgumentError);

/// Converts a core error into the matching Python exception, with its attributes.
pub fn to_py(err: Error) -> PyErr {
    let msg = err.to_string();
    Python::attach(|py| {
        let (e, attrs): (PyErr, Vec<(&str, Py<PyAny>)>) = match err {
            Error::Map { field, .. } => (MapError::new_err(msg), vec![("field", any(py, field))]),
            Error::Config { key, value, .. } => {
                (ConfigError::new_err(msg), vec![("key", any(py, key)), ("value", any(py, value))])
            }
            Error::Scan { field, .. } => (ScanError::new_err(msg), vec![("field", any(py, field))]),
            Error::World { object, field, .. } => (
                WorldError::new_err(msg),
                vec![("field", any(py, field)), ("object", any(py, object))],
            ),
            Error::TableTooLarge { needed_bytes, budget_bytes, .. } => (
                ConfigError::new_err(msg),
                vec![
                    ("key", any(py, "raycast_method")),
                    ("value", py.None()),
                    ("needed_bytes", any(py, needed_bytes)),
                    ("budget_bytes", any(py, budget_bytes)),
                ],
            ),
            Error::InvalidArgument { name, .. } => {
                (ArgumentError::new_err(msg), vec![("field", any(py, name))])
            }
            // `Error` is non-exhaustive for downstream crates only; keep a safe default anyway.
            #[allow(unreachable_patterns)]
            _ => (SievemclError::new_err(msg), vec![]),
        };
        let v = e.value(py);
        for (k, a) in attrs {
            // Setting an attribute on a fresh exception instance cannot fail.
            let _ = v.setattr(k, a);
        }
        e
    })
}

/// `v` as a Python value (a string, an int, `None` for `None`).
fn any<'py>(py: Python<'py>, v: impl IntoPyObjectExt<'py>) -> Py<PyAny> {
    v.into_py_any(py).unwrap_or_else(|_| py.None())
}

/// An [`Error::InvalidArgument`] for argument `name` as a Python `ArgumentError`.
pub fn arg_err(name: &str, reason: impl Into<String>) -> PyErr {
    to_py(Error::arg(name, reason))
}

/// `Result` extension: `.py()` converts the error.
pub trait IntoPyResult<T> {
    /// Converts a core result into a Python result.
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for sievemcl::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
