//! Bindings of the core `raycast` module: `RayCaster`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use pyo3::prelude::*;
use sievemcl::geometry::PoseSlice;
use sievemcl::raycast::{
    cast_batch, Caster, ObstaclePolicy, RayCastConfig, RayCastParams, RayCaster,
};

use crate::convert::{array, finite_vector, poses_soa};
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

pymethods_with_getters! {
    #[pymethods]
    PyRayCaster |s, py| {
        /// Cumulative number of rays cast by `cast` (for `"lut"`: table queries), the paper's
        /// computation metric.
        rays_cast: u64 = s.rays_cast.load(Ordering::Relaxed);
        /// The method built (what `"auto"` picked, or the method asked for).
        method: &'static str = s.caster.method().name();
        /// The method asked for (`"auto"` or the same as `method`).
        requested: &'static str = s.config.method.name();
        /// What was built and why, one line (method, heading bins, memory, build time, reason).
        choice: String = s.caster.choice().to_string();
        /// Bytes the caster holds (its tables and obstacle mask).
        table_bytes: u64 = s.caster.memory_bytes();
        /// The range returned when nothing is hit [m].
        max_range: f64 = s.caster.max_range();
        /// Whether unknown cells stop a ray.
        unknown_is_obstacle: bool = s.config.policy.unknown_is_obstacle;
        /// Whether leaving the grid counts as a hit at its boundary.
        off_map_is_obstacle: bool = s.config.policy.off_map_is_obstacle;
        /// Heading bins of the table over 2π (as built: `"auto"` may use more than configured;
        /// the configured value for methods without a table).
        theta_bins: usize = match s.caster.choice().theta_bins {
            0 => s.config.theta_bins,
            n => n,
        };
    }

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
        let budget = memory_budget_mb;
        let params = RayCastParams::with(method, theta_bins, budget, "memory_budget_mb").py()?;
        let policy = ObstaclePolicy { unknown_is_obstacle, off_map_is_obstacle };
        let config = RayCastConfig { policy, ..params.config(max_range) };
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
    ) -> PyResult<Bound<'py, PyAny>> {
        let (x, y, yaw) = poses_soa(poses, "poses", false)?;
        let angles = finite_vector(angles, "angles")?;
        let (n, m, caster) = (x.len(), angles.len(), &*self.caster);
        let mut out = vec![0f32; n * m];
        let p = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let count = detach(py, || cast_batch(caster, p, &angles, &mut out)).py()?;
        self.rays_cast.fetch_add(count, Ordering::Relaxed);
        array(py, out, &[n, m])
    }

    fn __repr__(&self) -> String {
        let (c, method) = (&self.config, self.caster.method().name());
        let (unknown, off_map) = (c.policy.unknown_is_obstacle, c.policy.off_map_is_obstacle);
        format!(
            "RayCaster(method={method:?}, max_range={}, unknown_is_obstacle={unknown}, \
             off_map_is_obstacle={off_map}, theta_bins={})",
            c.max_range, c.theta_bins
        )
    }
}
