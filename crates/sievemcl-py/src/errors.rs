//! The one place where core errors become Python exceptions.
//!
//! The exception classes are defined in Python (`sievemcl/errors.py`) so that they can inherit
//! from both `SievemclError` and `ValueError`; they are imported here.

use pyo3::prelude::*;
use sievemcl::Error;

pyo3::import_exception!(sievemcl.errors, SievemclError);
pyo3::import_exception!(sievemcl.errors, MapError);
pyo3::import_exception!(sievemcl.errors, ConfigError);
pyo3::import_exception!(sievemcl.errors, ScanError);
pyo3::import_exception!(sievemcl.errors, WorldError);

/// Converts a core error into the matching Python exception.
pub fn to_py(err: Error) -> PyErr {
    let msg = err.to_string();
    match err {
        Error::Map { .. } => MapError::new_err(msg),
        Error::Config { .. } | Error::TableTooLarge { .. } => ConfigError::new_err(msg),
        Error::Scan { .. } => ScanError::new_err(msg),
        Error::World { .. } => WorldError::new_err(msg),
        Error::InvalidArgument { .. } => pyo3::exceptions::PyValueError::new_err(msg),
        // `Error` is non-exhaustive for downstream crates only; keep a safe default anyway.
        #[allow(unreachable_patterns)]
        _ => SievemclError::new_err(msg),
    }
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
