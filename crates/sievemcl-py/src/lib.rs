//! Python bindings of sievemcl, built by maturin into `sievemcl._core`.
//!
//! Conversion and delegation only: every algorithm lives in the `sievemcl` core crate. Each
//! submodule registers the classes and functions of one core module; errors are mapped to the
//! Python exception hierarchy of `sievemcl.errors` in one place ([`errors`]).

/// A `#[pymethods]` block of `$class` whose read-only properties take a line each, `/// doc`
/// and `name: Type = expression` (the expression reads the object as `$s`, the interpreter as
/// `$py`, a `Python<'py>`), followed by the class's other methods as in any `#[pymethods]`
/// block: pyo3 wants a method of five lines for each property, and one block per class. The
/// caller writes the `#[pymethods]` attribute, so that the names pyo3 generates for `*args` and
/// `**kwargs` arguments share the hygiene of the methods that use them. rustfmt does not format
/// inside a macro's braces: format those methods as it would.
macro_rules! pymethods_with_getters {
    (
        $pound:tt $pymethods:tt
        $class:ident |$s:ident, $py:ident| {
            $( $(#[doc = $doc:literal])* $name:ident: $ty:ty = $e:expr; )*
        }
        $($methods:tt)*
    ) => {
        $pound $pymethods
        impl $class {
            $(
                $(#[doc = $doc])*
                #[getter]
                #[allow(unused_variables)]
                fn $name<'py>(&self, $py: pyo3::Python<'py>) -> $ty {
                    let $s = self;
                    $e
                }
            )*
            $($methods)*
        }
    };
}

mod convert;
mod errors;
mod filter;
mod gil;
mod map;
mod raycast;
mod sensor;
mod sim;

use pyo3::prelude::*;

/// The extension module: each binding module's classes and functions.
#[pymodule]
mod _core {
    #[pymodule_export]
    use crate::filter::{kld_sample_bound, PyConfig, PyEstimate, PyHypothesis, PyLocalizer};
    #[pymodule_export]
    use crate::map::PyOccupancyGrid;
    #[pymodule_export]
    use crate::raycast::PyRayCaster;
    #[pymodule_export]
    use crate::sensor::{
        kernel_isas, learn_beam_params, peak_ratio, select_beams, PyLaserScan, PyObservationModel,
    };
    #[pymodule_export]
    use crate::sim::{
        map_from_log, mapping_config_defaults, parse_world, sim_config_defaults, simulate,
        PySimLog, PySimPath, PySimWorld,
    };

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        crate::gil::register(m)?;
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
