//! Bindings of the core `raycast` module: `RayCaster`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sievemcl::raycast::{
    cast_batch, Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCaster,
};
use sievemcl::sensor::PoseSlice;

use crate::errors::IntoPyResult;
use crate::map::PyOccupancyGrid;

// The Python default of `theta_bins` is written out for the signature (stubtest reads it).
const _: () = assert!(RayCastConfig::DEFAULT_THETA_BINS == 360);

/// A ray caster bound to one occupancy grid (see `sievemcl.raycast` in the Rust docs for the
/// methods and the range semantics).
#[pyclass(name = "RayCaster", module = "sievemcl._core", frozen)]
pub struct PyRayCaster {
    /// The built caster, shareable: other bindings can reuse it (and its table) directly.
    pub caster: Arc<Caster>,
    /// The configuration it was built from.
    pub config: RayCastConfig,
    rays_cast: AtomicU64,
}

/// Converts `obj` to a C-contiguous float64 array, naming the argument on failure.
fn float_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| PyValueError::new_err(format!("`{name}`: expected real numbers: {e}")))
}

fn ndim(arr: &Bound<'_, PyAny>) -> PyResult<usize> {
    arr.getattr("ndim")?.extract()
}

#[pymethods]
impl PyRayCaster {
    /// `grid`: a `sievemcl.OccupancyGrid`. `method`: `"exact"`, `"bresenham"`, `"raymarch"`
    /// or `"lut"`. `max_range` [m] > 0: the range returned when nothing is hit.
    /// `unknown_is_obstacle`, `off_map_is_obstacle`: which cells stop a ray (amcl: both).
    /// `theta_bins` (≥ 1) and `memory_budget_mb` (> 0, MiB) configure the `"lut"` table, which
    /// is refused with a `ConfigError` when it would exceed the budget.
    #[new]
    #[pyo3(signature = (grid, method = "bresenham", *, max_range, unknown_is_obstacle = true, off_map_is_obstacle = true, theta_bins = 360, memory_budget_mb = 512.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        grid: PyRef<'_, PyOccupancyGrid>,
        method: &str,
        max_range: f64,
        unknown_is_obstacle: bool,
        off_map_is_obstacle: bool,
        theta_bins: usize,
        memory_budget_mb: f64,
    ) -> PyResult<Self> {
        let method: RayCastMethod = method.parse().py()?;
        if !(memory_budget_mb.is_finite() && memory_budget_mb > 0.0) {
            let reason = format!("must be finite and > 0, got {memory_budget_mb}");
            return Err(sievemcl::Error::config("memory_budget_mb", reason)).py();
        }
        let config = RayCastConfig {
            method,
            max_range,
            policy: ObstaclePolicy { unknown_is_obstacle, off_map_is_obstacle },
            theta_bins,
            memory_budget_bytes: (memory_budget_mb * (1u64 << 20) as f64).min(u64::MAX as f64)
                as u64,
        };
        let grid = grid.inner.clone();
        let caster = py.detach(|| Caster::build(&grid, &config)).py()?;
        Ok(PyRayCaster { caster: Arc::new(caster), config, rays_cast: AtomicU64::new(0) })
    }

    /// Ranges [m] for every pose and beam: `poses` (N, 3) float64 `[x m, y m, yaw rad]` in the
    /// map frame, `angles` (M,) float64 [rad] relative to each pose's heading; returns (N, M)
    /// float32, row-major, `max_range` where nothing is hit. Runs in parallel without the GIL.
    fn cast<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
        angles: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let p = float_array(poses, "poses")?;
        let pd = ndim(&p)?;
        if pd != 2 {
            return Err(PyValueError::new_err(format!(
                "`poses` must be an (N, 3) array [x m, y m, yaw rad], got {pd} dimensions"
            )));
        }
        let p: PyReadonlyArray2<'_, f64> = p.extract()?;
        if p.shape()[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "`poses` must be an (N, 3) array [x m, y m, yaw rad], got shape {:?}",
                p.shape()
            )));
        }
        let a = float_array(angles, "angles")?;
        let ad = ndim(&a)?;
        if ad != 1 {
            return Err(PyValueError::new_err(format!(
                "`angles` must be an (M,) array [rad], got {ad} dimensions"
            )));
        }
        let a: PyReadonlyArray1<'_, f64> = a.extract()?;
        let v = p.as_array();
        if let Some(i) = v.rows().into_iter().position(|r| r.iter().any(|x| !x.is_finite())) {
            return Err(PyValueError::new_err(format!(
                "`poses` row {i} is not finite: {:?}",
                v.row(i).to_vec()
            )));
        }
        let angles = a.as_slice()?;
        if let Some(k) = angles.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "`angles` element {k} is not finite: {}",
                angles[k]
            )));
        }
        let col = |c: usize| v.column(c).iter().copied().collect::<Vec<f64>>();
        let (x, y, yaw) = (col(0), col(1), col(2));
        let (n, m) = (x.len(), angles.len());
        let mut out = vec![0f32; n * m];
        let caster = &*self.caster;
        let count = py
            .detach(|| cast_batch(caster, PoseSlice { x: &x, y: &y, yaw: &yaw }, angles, &mut out))
            .py()?;
        self.rays_cast.fetch_add(count, Ordering::Relaxed);
        let arr = numpy::ndarray::Array2::from_shape_vec((n, m), out)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, arr))
    }

    /// Cumulative number of rays cast by `cast` (for `"lut"`: table queries), the paper's
    /// computation metric.
    #[getter]
    fn rays_cast(&self) -> u64 {
        self.rays_cast.load(Ordering::Relaxed)
    }

    /// The method name.
    #[getter]
    fn method(&self) -> &'static str {
        self.config.method.name()
    }

    /// The range returned when nothing is hit [m].
    #[getter]
    fn max_range(&self) -> f64 {
        self.caster.max_range()
    }

    /// Whether unknown cells stop a ray.
    #[getter]
    fn unknown_is_obstacle(&self) -> bool {
        self.config.policy.unknown_is_obstacle
    }

    /// Whether leaving the grid counts as a hit at its boundary.
    #[getter]
    fn off_map_is_obstacle(&self) -> bool {
        self.config.policy.off_map_is_obstacle
    }

    /// Heading bins of the `"lut"` table over 2π (configured value; unused by other methods).
    #[getter]
    fn theta_bins(&self) -> usize {
        self.config.theta_bins
    }

    fn __repr__(&self) -> String {
        let c = &self.config;
        format!(
            "RayCaster(method={:?}, max_range={}, unknown_is_obstacle={}, off_map_is_obstacle={}, \
             theta_bins={})",
            c.method.name(),
            c.max_range,
            c.policy.unknown_is_obstacle,
            c.policy.off_map_is_obstacle,
            c.theta_bins
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRayCaster>()?;
    Ok(())
}
