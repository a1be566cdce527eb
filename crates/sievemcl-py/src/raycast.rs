//! Bindings of the core `raycast` module: `RayCaster`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use numpy::PyArray2;
use pyo3::prelude::*;
use sievemcl::geometry::PoseSlice;
use sievemcl::raycast::{
    cast_batch, Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCastParams, RayCaster,
};

use crate::convert::{finite_vector, poses_soa};
use crate::errors::IntoPyResult;
use crate::gil::detach;
use crate::map::PyOccupancyGrid;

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

#[pymethods]
impl PyRayCaster {
    /// `grid`: a `sievemcl.OccupancyGrid`. `method`: a method name (`"exact"`, `"bresenham"`,
    /// `"raymarch"`, `"lut"`, …; None: the configuration's default `raycast_method`).
    /// `max_range` [m] > 0: the range returned when nothing is hit.
    /// `unknown_is_obstacle`, `off_map_is_obstacle`: which cells stop a ray (amcl: both).
    /// `theta_bins` (≥ 1) and `memory_budget_mb` (> 0, MiB; defaults: the configuration's
    /// `raycast_theta_bins` and `raycast_memory_budget`) configure the tables, which
    /// is refused with a `ConfigError` when it would exceed the budget.
    #[new]
    #[pyo3(signature = (grid, method = None, *, max_range, unknown_is_obstacle = true, off_map_is_obstacle = true, theta_bins = None, memory_budget_mb = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        grid: PyRef<'_, PyOccupancyGrid>,
        method: Option<&str>,
        max_range: f64,
        unknown_is_obstacle: bool,
        off_map_is_obstacle: bool,
        theta_bins: Option<usize>,
        memory_budget_mb: Option<f64>,
    ) -> PyResult<Self> {
        let method: RayCastMethod = match method {
            Some(m) => m.parse().py()?,
            None => RayCastParams::default().raycast_method,
        };
        let d = RayCastParams::default();
        let theta_bins = theta_bins.unwrap_or(d.raycast_theta_bins);
        let memory_budget_mb = memory_budget_mb.unwrap_or(d.raycast_memory_budget);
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
        let caster = detach(py, || Caster::build(&grid, &config)).py()?;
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
        let (x, y, yaw) = poses_soa(poses, "poses", false)?;
        let angles = finite_vector(angles, "angles")?;
        let angles = angles.as_slice();
        let (n, m) = (x.len(), angles.len());
        let mut out = vec![0f32; n * m];
        let caster = &*self.caster;
        let count = detach(py, || {
            cast_batch(caster, PoseSlice { x: &x, y: &y, yaw: &yaw }, angles, &mut out)
        })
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

    /// The method built (what `"auto"` picked, or the method asked for).
    #[getter]
    fn method(&self) -> &'static str {
        self.caster.method().name()
    }

    /// The method asked for (`"auto"` or the same as `method`).
    #[getter]
    fn requested(&self) -> &'static str {
        self.config.method.name()
    }

    /// What was built and why, one line (method, heading bins, memory, build time, reason).
    #[getter]
    fn choice(&self) -> String {
        self.caster.choice().to_string()
    }

    /// Bytes the caster holds (its tables and obstacle mask).
    #[getter]
    fn table_bytes(&self) -> u64 {
        self.caster.memory_bytes()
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

    /// Heading bins of the table over 2π (as built: `"auto"` may use more than configured;
    /// the configured value for methods without a table).
    #[getter]
    fn theta_bins(&self) -> usize {
        match self.caster.choice().theta_bins {
            0 => self.config.theta_bins,
            n => n,
        }
    }

    fn __repr__(&self) -> String {
        let c = &self.config;
        format!(
            "RayCaster(method={:?}, max_range={}, unknown_is_obstacle={}, off_map_is_obstacle={}, \
             theta_bins={})",
            self.caster.method().name(),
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
