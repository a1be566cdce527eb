//! Bindings of the core `filter` module: `Config`, `Localizer`, `Estimate`, `kld_sample_bound`.
//!
//! Conversion and delegation only. Parameter files are read in Python (`sievemcl/config.py`,
//! PyYAML) and handed over as key/value pairs; parsing, merging and validation are the core's
//! `Config::merged`.

use std::ffi::CString;
use std::sync::{Arc, Mutex, MutexGuard};

use numpy::PyArray1;
use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict};
use sievemcl::filter::{
    canonical_key, kld_sample_bound as core_kld_sample_bound, BuildProgress, Config, ConfigReport,
    Estimate, Mcl, PoseStats,
};

use crate::convert::{
    array, float_array, from_value, kwargs_pairs, param_attr, pose_tuple, poses_array, value_pairs,
    values_dict,
};
use crate::errors::{arg_err, IntoPyResult};
use crate::gil::detach;
use crate::map::PyOccupancyGrid;
use crate::sensor::PyLaserScan;

/// The validated filter configuration (nav2_amcl parameter names; ROS 1 names accepted).
#[pyclass(name = "Config", module = "sievemcl._core", frozen)]
pub struct PyConfig {
    pub inner: Config,
    report: ConfigReport,
    source: Option<String>,
}

impl PyConfig {
    /// `pairs` over `base` (strict: an unknown key is an error naming the nearest one).
    fn build(
        py: Python<'_>,
        pairs: Vec<(String, Bound<'_, PyAny>)>,
        source: Option<String>,
        base: &Config,
        strict: bool,
    ) -> PyResult<Self> {
        let values = value_pairs(pairs, source.as_deref(), |k| canonical_key(k).is_some())?;
        let (inner, report): (Config, ConfigReport) =
            base.merged(values, strict).map_err(|e| e.in_source(source.as_deref())).py()?;
        for message in report.messages(source.as_deref()) {
            warn(py, &message)?;
        }
        Ok(PyConfig { inner, report, source })
    }

    pub fn of(inner: Config) -> Self {
        let report = ConfigReport { warnings: inner.warnings(), ..ConfigReport::default() };
        PyConfig { inner, report, source: None }
    }
}

fn warn(py: Python<'_>, msg: &str) -> PyResult<()> {
    let msg = CString::new(msg).unwrap_or_default();
    PyErr::warn(py, &py.get_type::<PyUserWarning>(), &msg, 2)
}

pymethods_with_getters! {
    #[pymethods]
    PyConfig |s, py| {
        /// Keys that were given but are not parameters (in input order).
        unknown_keys: Vec<String> = s.report.unknown_keys.clone();
        /// ROS plumbing keys (frames, topics, initial pose, …) that were given and ignored.
        ignored_keys: Vec<String> = s.report.ignored_keys.clone();
        /// Values that sievemcl uses differently from amcl, one line each (also warned).
        warnings: Vec<String> = s.report.warnings.clone();
        /// The file this config was read from, if any.
        source: Option<String> = s.source.clone();
    }

    /// `Config(**fields)`: keyword names are nav2_amcl's parameter names (ROS 1 spellings such
    /// as `laser_z_hit`, `odom_alpha1`, `kld_err` are accepted too). A misspelt name is a
    /// `ConfigError` naming the nearest valid key; invalid values raise `ConfigError`.
    #[new]
    #[pyo3(signature = (**fields))]
    fn new(py: Python<'_>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        PyConfig::build(py, kwargs_pairs(fields)?, None, &Config::default(), true)
    }

    /// Builds a config from `(key, value)` pairs read from `source` (a file name, used in
    /// messages): unknown keys are reported with a warning and in `.unknown_keys` (parameter
    /// files carry other nodes' keys). Used by `Config.from_yaml`.
    #[staticmethod]
    #[pyo3(signature = (pairs, source = None))]
    fn from_pairs(
        py: Python<'_>,
        pairs: Vec<(String, Bound<'_, PyAny>)>,
        source: Option<String>,
    ) -> PyResult<Self> {
        PyConfig::build(py, pairs, source, &Config::default(), false)
    }

    /// A copy with some fields changed (strict about names, as the constructor).
    #[pyo3(signature = (**fields))]
    fn replace(&self, py: Python<'_>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        PyConfig::build(py, kwargs_pairs(fields)?, self.source.clone(), &self.inner, true)
    }

    /// Every parameter (canonical nav2 names) with the value in effect.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        values_dict(py, self.inner.entries())
    }

    /// The table of every key: name, aliases, ROS 1 name, unit, default, valid values, doc,
    /// group, as a list of dicts (what `docs/config.md` is generated from).
    #[staticmethod]
    fn describe<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        Config::schema()
            .keys()
            .into_iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("name", r.key.name)?;
                d.set_item("aliases", r.key.aliases.to_vec())?;
                d.set_item("unit", r.key.unit)?;
                d.set_item("default", from_value(py, &r.default)?)?;
                d.set_item("valid", r.key.valid_text())?;
                d.set_item("doc", r.doc.clone())?;
                d.set_item("group", r.key.group.title())?;
                Ok(d)
            })
            .collect()
    }

    /// The parameter tables of `docs/config.md` (Markdown), generated from the key table.
    #[staticmethod]
    fn markdown() -> String {
        Config::markdown()
    }

    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        param_attr(py, self.inner.get(name), || {
            format!("'Config' object has no attribute '{name}'")
        })
    }

    /// The class's names and every parameter.
    fn __dir__(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let mut names: Vec<String> = slf.get_type().dir()?.extract()?;
        names.extend(slf.get().inner.entries().into_iter().map(|(k, _)| k.to_string()));
        Ok(names)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        // Equal when every parameter in effect is equal (an unset z weight equals its default).
        other
            .cast::<PyConfig>()
            .map(|o| o.get().inner.entries() == self.inner.entries())
            .unwrap_or(false)
    }

    fn __repr__(&self) -> String {
        self.inner.to_string()
    }
}

/// One distinct hypothesis of the particle set (a mode of the belief).
#[pyclass(name = "Hypothesis", module = "sievemcl._core", frozen)]
pub struct PyHypothesis {
    inner: PoseStats,
}

pymethods_with_getters! {
    #[pymethods]
    PyHypothesis |s, py| {
        /// Weighted mean (x [m], y [m], yaw [rad]) of its particles, in the map frame.
        pose: (f64, f64, f64) = pose_tuple(&s.inner.mean);
        /// (3, 3) float64 covariance of its particles (x, y [m]; yaw [rad], circular).
        covariance: PyResult<Bound<'py, PyAny>> = array(py, s.inner.covariance.concat(), &[3, 3]);
        /// Its share of the weight, in [0, 1].
        weight: f64 = s.inner.weight;
        /// Its number of particles.
        n_particles: usize = s.inner.count;
    }

    fn __repr__(&self) -> String {
        let (p, w) = (self.inner.mean, self.inner.weight);
        format!("Hypothesis(pose=({:.4}, {:.4}, {:.4}), weight={w:.4})", p.x, p.y, p.yaw)
    }
}

/// The result of `Localizer.update`: the pose estimate and what the update did.
#[pyclass(name = "Estimate", module = "sievemcl._core", frozen)]
pub struct PyEstimate {
    inner: Estimate,
}

pymethods_with_getters! {
    #[pymethods]
    PyEstimate |s, py| {
        /// Mean (x [m], y [m], yaw [rad]) of the highest-weight cluster, in the map frame; while
        /// that cluster spreads over more than 1 m, the particles' densest place.
        pose: (f64, f64, f64) = pose_tuple(&s.inner.pose);
        /// (3, 3) float64 covariance of that cluster (x, y [m]; yaw [rad], circular).
        covariance: PyResult<Bound<'py, PyAny>> = array(py, s.inner.covariance.concat(), &[3, 3]);
        /// Weighted mean (x, y, yaw) of all particles (circular mean for yaw).
        mean: (f64, f64, f64) = pose_tuple(&s.inner.mean);
        /// False when the update was gated by update_min_d / update_min_a.
        updated: bool = s.inner.updated;
        /// Whether the particles were resampled.
        resampled: bool = s.inner.resampled;
        /// Whether every likelihood underflowed and the weights fell back to uniform.
        uniform_fallback: bool = s.inner.uniform_fallback;
        /// Number of particles after the update.
        n_particles: usize = s.inner.n_particles;
        /// Whether the filter has converged.
        converged: bool = s.inner.converged;
        /// Effective sample size after weighting, before resampling.
        ess: f64 = s.inner.ess;
        /// Ray casts made in this update.
        rays_cast: u64 = s.inner.rays_cast;
        /// Beams the observation model evaluated.
        beams_used: usize = s.inner.beams_used;
        /// Random particles injected by recovery.
        injected: usize = s.inner.injected;
        /// Number of particle clusters.
        n_clusters: usize = s.inner.n_clusters;
        /// Share of the weight in the best cluster.
        cluster_weight: f64 = s.inner.cluster_weight;
        /// The distinct hypotheses (modes more than 1 m apart), heaviest first, at most four.
        hypotheses: Vec<PyHypothesis> =
            s.inner.hypotheses.as_slice().iter().map(|&inner| PyHypothesis { inner }).collect();
        /// Histogram bins counted by KLD-sampling (0 without KLD resampling).
        kld_bins: usize = s.inner.kld_bins;
        /// Fit of the scan at `pose`: the share of its valid end points within 0.2 m (at least
        /// one map cell) of the map's surfaces, in [0, 1]; NaN when the scan has no valid reading.
        fit: f64 = s.inner.fit;
    }

    fn __repr__(&self) -> String {
        self.inner.to_string()
    }
}

/// Monte Carlo localization on one map (amcl's update cycle, sievemcl's models).
///
/// Safe to share between threads: calls are serialised (the filter is behind a lock, taken
/// without the GIL so that a long update never blocks other Python threads).
#[pyclass(name = "Localizer", module = "sievemcl._core", frozen)]
pub struct PyLocalizer {
    inner: Mutex<Mcl>,
    /// Shared with the filter: readable while another thread builds a table under the lock.
    progress: Arc<BuildProgress>,
}

impl PyLocalizer {
    fn lock(&self) -> MutexGuard<'_, Mcl> {
        // A panic inside the core cannot leave the filter half-updated in a way later calls
        // would misread: every update overwrites the state it reads.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A (3, 3) matrix of numbers.
fn cov3(cov: &Bound<'_, PyAny>) -> PyResult<[[f64; 3]; 3]> {
    let arr = float_array(cov, "cov")?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape != [3, 3] {
        return Err(arg_err("cov", format!("expected shape (3, 3), got {shape:?}")));
    }
    arr.call_method0("tolist")?.extract()
}

pymethods_with_getters! {
    #[pymethods]
    PyLocalizer |s, py| {
        /// `(done, total)` of the current or last ray-casting table build (units: table rows or
        /// orientations); `(0, 0)` before any.
        build_progress: (u64, u64) = s.progress.get();
        /// The ray caster in use and why, one line (`pcddt (826 θ bins, 190.2 MiB, built in
        /// 0.84 s): auto: …`); None until one is built (models without ray casting never build
        /// one).
        raycaster: Option<String> = detach(py, || s.lock().caster_choice().map(|c| c.to_string()));
        /// The current estimate.
        estimate: PyEstimate = PyEstimate { inner: detach(py, || s.lock().estimate()) };
        /// Ray casts made since construction.
        rays_cast: u64 = detach(py, || s.lock().rays_cast());
        /// Number of particles.
        n_particles: usize = detach(py, || s.lock().particles().len());
        /// The threads updates run on now: `threads`, or the side `threads: 0` measured faster.
        threads_in_use: usize = detach(py, || s.lock().threads_in_use());
        /// The configuration in use.
        config: PyConfig = PyConfig::of(detach(py, || s.lock().config().clone()));
        /// The ray caster's choice as a dict: `method`, `requested`, `theta_bins`,
        /// `table_bytes`, `build_seconds`, `reason`; None until one is built.
        raycaster_choice: PyResult<Option<Bound<'py, PyDict>>> = {
            let choice = detach(py, || s.lock().caster_choice().cloned());
            choice.map(|c| values_dict(py, c.entries())).transpose()
        };
        /// What the filter has learnt from the scans, `{name: value}`: with the default
        /// likelihood field (`likelihood_field_surface_band: auto`), once the filter has
        /// converged, `likelihood_field_surface_band_m`, the depth [m] behind an obstacle's face
        /// that the map's surfaces were measured at; once turns have measured it
        /// (`odom_centre_std` > 0), `odom_centre_x_m` and `odom_centre_y_m`, `base_link`'s
        /// position [m] in the frame of the point the odometry reports. Empty before that.
        learnt: PyResult<Bound<'py, PyDict>> =
            detach(py, || s.lock().learnt()).into_py_dict(py);
        /// Particle poses, (N, 3) float64 [x m, y m, yaw rad] in the map frame (a copy).
        particles: PyResult<Bound<'py, PyAny>> =
            poses_array(py, &detach(py, || s.lock().particles().poses().to_poses()));
        /// Normalised particle weights, (N,) float64 (a copy).
        weights: Bound<'py, PyArray1<f64>> =
            PyArray1::from_vec(py, detach(py, || s.lock().particles().weights().to_vec()));
    }

    /// `Localizer(grid, config=None)`: a filter on `grid` (an `OccupancyGrid`); the particles
    /// start uniform over the free cells.
    #[new]
    #[pyo3(signature = (grid, config = None))]
    fn new(
        py: Python<'_>,
        grid: PyRef<'_, PyOccupancyGrid>,
        config: Option<PyRef<'_, PyConfig>>,
    ) -> PyResult<Self> {
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let g = grid.inner.clone();
        let inner = detach(py, || Mcl::new(g, cfg)).py()?;
        let progress = inner.build_progress();
        Ok(PyLocalizer { inner: Mutex::new(inner), progress })
    }

    /// Tracks from `pose` = (x [m], y [m], yaw [rad]) in the map frame with a (3, 3)
    /// covariance `cov` (symmetric positive semi-definite).
    fn init_pose(
        &self,
        py: Python<'_>,
        pose: &Bound<'_, PyAny>,
        cov: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let c = cov3(cov)?;
        let p = crate::convert::pose_arg(pose, "pose")?;
        detach(py, || self.lock().init_pose(p, c)).py()
    }

    /// Global localization: particles uniform over the free cells, yaw uniform.
    fn init_global(&self, py: Python<'_>) -> PyResult<()> {
        detach(py, || self.lock().init_global()).py()
    }

    /// Builds what updates need for scans of range `range_max` [m] — the ray caster of the
    /// beam model or the distance filter — now instead of at the first update (releases the
    /// GIL; `build_progress` can be read from another thread meanwhile).
    fn prepare(&self, py: Python<'_>, range_max: f64) -> PyResult<()> {
        detach(py, || self.lock().prepare(range_max)).py()
    }

    /// Makes the next update run whatever the motion.
    fn force_update(&self, py: Python<'_>) {
        detach(py, || self.lock().force_update());
    }

    /// One filter step: `odom_pose` = the robot pose (x, y, yaw) in the odometry frame,
    /// `scan` a `LaserScan` taken there. Releases the GIL while it runs.
    fn update(
        &self,
        py: Python<'_>,
        odom_pose: &Bound<'_, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
    ) -> PyResult<PyEstimate> {
        let odom = crate::convert::pose_arg(odom_pose, "odom_pose")?;
        let s = &scan.inner;
        Ok(PyEstimate { inner: detach(py, || self.lock().update(odom, s)).py()? })
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("Localizer(n_particles={}, rays_cast={})", self.n_particles(py), self.rays_cast(py))
    }
}

/// Fox's KLD-sampling bound: the particles needed for `bins` occupied histogram bins, KL
/// error `err` in (0, 1) and upper standard-normal quantile `z` > 0 (ceiling).
#[pyfunction]
pub fn kld_sample_bound(bins: usize, err: f64, z: f64) -> PyResult<usize> {
    core_kld_sample_bound(bins, err, z).py()
}
