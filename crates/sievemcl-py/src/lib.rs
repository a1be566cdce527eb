//! Python bindings of sievemcl, built by maturin into `sievemcl._core`.
//!
//! Conversion and delegation only: every algorithm lives in the `sievemcl` core crate. Each
//! submodule registers the classes and functions of one core module; errors are mapped to the
//! Python exception hierarchy of `sievemcl.errors` in one place ([`errors`]).

mod convert;
mod errors;
mod filter;
mod gil;
mod map;
mod raycast;
mod sensor;
mod sim;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    map::register(m)?;
    raycast::register(m)?;
    sensor::register(m)?;
    filter::register(m)?;
    sim::register(m)?;
    gil::register(m)?;
    Ok(())
}
