//! Bindings of the core `filter` module: `Config`, `Localizer`, `Estimate`, `kld_sample_bound`.
//!
//! Conversion and delegation only. Parameter files are read in Python (`sievemcl/config.py`,
//! PyYAML) and handed over as key/value pairs; parsing, merging and validation are the core's
//! `Config::merged`.

use std::ffi::CString;
use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyAttributeError, PyUserWarning};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sievemcl::filter::{
    canonical_key, kld_sample_bound as core_kld_sample_bound, BuildProgress, Config, ConfigReport,
    Estimate, Mcl,
};

use crate::convert::{float_array, from_value, kwargs_pairs, value_pairs};
use crate::errors::{arg_err, IntoPyResult};
use crate::map::PyOccupancyGrid;
use crate::sensor::PyLaserScan;

/// The validated filter configuration (nav2_amcl parameter names; ROS 1 names accepted).
#[pyclass(name = "Config", module = "sievemcl._core", frozen)]
pub struct PyConfig {
    pub inner: Config,
    unknown: Vec<String>,
    ignored: Vec<String>,
    warnings: Vec<String>,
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
        let at = source.as_deref().map(|s| format!(" in {s}")).unwrap_or_default();
        let (inner, report): (Config, ConfigReport) = base
            .merged(values, strict)
            .map_err(|e| match e {
                sievemcl::Error::Config { key, reason, value } => {
                    sievemcl::Error::Config { key, reason: format!("{reason}{at}"), value }
                }
                other => other,
            })
            .py()?;
        if !report.unknown_keys.is_empty() {
            warn(
                py,
                &format!(
                    "sievemcl.Config: unknown parameter(s){at}, ignored: {}",
                    report.unknown_keys.join(", ")
                ),
            )?;
        }
        for w in &report.warnings {
            warn(py, &format!("sievemcl.Config{at}: {w}"))?;
        }
        Ok(PyConfig {
            inner,
            unknown: report.unknown_keys,
            ignored: report.ignored_keys,
            warnings: report.warnings,
            source,
        })
    }

    pub fn of(inner: Config) -> Self {
        let warnings = inner.warnings();
        PyConfig { inner, unknown: vec![], ignored: vec![], warnings, source: None }
    }
}

fn warn(py: Python<'_>, msg: &str) -> PyResult<()> {
    let msg = CString::new(msg).unwrap_or_default();
    PyErr::warn(py, &py.get_type::<PyUserWarning>(), &msg, 2)
}

#[pymethods]
impl PyConfig {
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
        let d = PyDict::new(py);
        for (k, v) in self.inner.entries() {
            d.set_item(k, from_value(py, &v)?)?;
        }
        Ok(d)
    }

    /// Keys that were given but are not parameters (in input order).
    #[getter]
    fn unknown_keys(&self) -> Vec<String> {
        self.unknown.clone()
    }

    /// ROS plumbing keys (frames, topics, initial pose, …) that were given and ignored.
    #[getter]
    fn ignored_keys(&self) -> Vec<String> {
        self.ignored.clone()
    }

    /// Values that sievemcl uses differently from amcl, one line each (also warned).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// The file this config was read from, if any.
    #[getter]
    fn source(&self) -> Option<String> {
        self.source.clone()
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
        match self.inner.get(name) {
            Some(v) => from_value(py, &v),
            None => {
                Err(PyAttributeError::new_err(format!("'Config' object has no attribute '{name}'")))
            }
        }
    }

    fn __dir__(&self) -> Vec<String> {
        let mut v: Vec<String> =
            self.inner.entries().into_iter().map(|(k, _)| k.to_string()).collect();
        v.extend(
            [
                "unknown_keys",
                "ignored_keys",
                "warnings",
                "source",
                "to_dict",
                "replace",
                "from_yaml",
                "from_pairs",
                "describe",
                "markdown",
            ]
            .map(String::from),
        );
        v
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        // Equal when every parameter in effect is equal (an unset z weight equals its default).
        other
            .cast::<PyConfig>()
            .map(|o| o.get().inner.entries() == self.inner.entries())
            .unwrap_or(false)
    }

    fn __repr__(&self) -> String {
        let d = Config::default();
        let changed: Vec<String> = self
            .inner
            .entries()
            .into_iter()
            .filter(|(k, v)| d.get(k).as_ref() != Some(v))
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        format!("Config({})", changed.join(", "))
    }
}

/// The result of `Localizer.update`: the pose estimate and what the update did.
#[pyclass(name = "Estimate", module = "sievemcl._core", frozen)]
pub struct PyEstimate {
    inner: Estimate,
}

fn cov_array<'py>(py: Python<'py>, c: &[[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    let v: Vec<Vec<f64>> = c.iter().map(|r| r.to_vec()).collect();
    // A 3×3 nested Vec is always rectangular.
    PyArray2::from_vec2(py, &v).unwrap_or_else(|_| PyArray2::zeros(py, [3, 3], false))
}

#[pymethods]
impl PyEstimate {
    /// Mean (x [m], y [m], yaw [rad]) of the highest-weight cluster, in the map frame.
    #[getter]
    fn pose(&self) -> (f64, f64, f64) {
        let p = self.inner.pose;
        (p.x, p.y, p.yaw)
    }
    /// (3, 3) float64 covariance of that cluster (x, y [m]; yaw [rad], circular).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        cov_array(py, &self.inner.covariance)
    }
    /// Weighted mean (x, y, yaw) of all particles (circular mean for yaw).
    #[getter]
    fn mean(&self) -> (f64, f64, f64) {
        let p = self.inner.mean;
        (p.x, p.y, p.yaw)
    }
    /// False when the update was gated by update_min_d / update_min_a.
    #[getter]
    fn updated(&self) -> bool {
        self.inner.updated
    }
    /// Whether the particles were resampled.
    #[getter]
    fn resampled(&self) -> bool {
        self.inner.resampled
    }
    /// Whether every likelihood underflowed and the weights fell back to uniform.
    #[getter]
    fn uniform_fallback(&self) -> bool {
        self.inner.uniform_fallback
    }
    /// Number of particles after the update.
    #[getter]
    fn n_particles(&self) -> usize {
        self.inner.n_particles
    }
    /// Whether the filter has converged.
    #[getter]
    fn converged(&self) -> bool {
        self.inner.converged
    }
    /// Effective sample size after weighting, before resampling.
    #[getter]
    fn ess(&self) -> f64 {
        self.inner.ess
    }
    /// Ray casts made in this update.
    #[getter]
    fn rays_cast(&self) -> u64 {
        self.inner.rays_cast
    }
    /// Beams the observation model evaluated.
    #[getter]
    fn beams_used(&self) -> usize {
        self.inner.beams_used
    }
    /// Random particles injected by recovery.
    #[getter]
    fn injected(&self) -> usize {
        self.inner.injected
    }
    /// Number of particle clusters.
    #[getter]
    fn n_clusters(&self) -> usize {
        self.inner.n_clusters
    }
    /// Share of the weight in the best cluster.
    #[getter]
    fn cluster_weight(&self) -> f64 {
        self.inner.cluster_weight
    }
    /// Histogram bins counted by KLD-sampling (0 without KLD resampling).
    #[getter]
    fn kld_bins(&self) -> usize {
        self.inner.kld_bins
    }
    /// Fit of the scan at `pose`: the share of its valid end points within 0.2 m (at least one
    /// map cell) of the map's surfaces, in [0, 1]; NaN when the scan has no valid reading.
    #[getter]
    fn fit(&self) -> f64 {
        self.inner.fit
    }
    fn __repr__(&self) -> String {
        let e = &self.inner;
        format!(
            "Estimate(pose=({:.4}, {:.4}, {:.4}), updated={}, n_particles={}, converged={}, \
             rays_cast={})",
            e.pose.x, e.pose.y, e.pose.yaw, e.updated, e.n_particles, e.converged, e.rays_cast
        )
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

fn cov3(cov: &Bound<'_, PyAny>) -> PyResult<[[f64; 3]; 3]> {
    let arr = float_array(cov, "cov")?;
    let a: numpy::PyReadonlyArray2<'_, f64> =
        arr.extract().map_err(|_| arg_err("cov", "expected a (3, 3) array of numbers"))?;
    let v = a.as_array();
    if v.shape() != [3, 3] {
        return Err(arg_err("cov", format!("expected shape (3, 3), got {:?}", v.shape())));
    }
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = v[[i, j]];
        }
    }
    Ok(c)
}

#[pymethods]
impl PyLocalizer {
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
        let inner = py.detach(|| Mcl::new(g, cfg)).py()?;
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
        py.detach(|| self.lock().init_pose(p, c)).py()
    }

    /// Global localization: particles uniform over the free cells, yaw uniform.
    fn init_global(&self, py: Python<'_>) -> PyResult<()> {
        py.detach(|| self.lock().init_global()).py()
    }

    /// Builds what updates need for scans of range `range_max` [m] — the ray caster of the
    /// beam model or the distance filter — now instead of at the first update (releases the
    /// GIL; `build_progress` can be read from another thread meanwhile).
    fn prepare(&self, py: Python<'_>, range_max: f64) -> PyResult<()> {
        py.detach(|| self.lock().prepare(range_max)).py()
    }

    /// `(done, total)` of the current or last ray-casting table build (units: table rows or
    /// orientations); `(0, 0)` before any.
    #[getter]
    fn build_progress(&self) -> (u64, u64) {
        self.progress.get()
    }

    /// The ray caster in use and why, one line (`pcddt (826 θ bins, 190.2 MiB, built in
    /// 0.84 s): auto: …`); None until one is built (models without ray casting never build
    /// one).
    #[getter]
    fn raycaster(&self, py: Python<'_>) -> Option<String> {
        py.detach(|| self.lock().caster_choice().map(|c| c.to_string()))
    }

    /// The ray caster's choice as a dict: `method`, `requested`, `theta_bins`, `table_bytes`,
    /// `build_seconds`, `reason`; None until one is built.
    #[getter]
    fn raycaster_choice<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(c) = py.detach(|| self.lock().caster_choice().cloned()) else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("method", c.method.name())?;
        d.set_item("requested", c.requested.name())?;
        d.set_item("theta_bins", c.theta_bins)?;
        d.set_item("table_bytes", c.table_bytes)?;
        d.set_item("build_seconds", c.build_seconds)?;
        d.set_item("reason", c.reason)?;
        Ok(Some(d))
    }

    /// What the observation model has learnt from the scans, `{name: value}`: with the default
    /// likelihood field (`likelihood_field_surface_band: auto`), once the filter has
    /// converged, `likelihood_field_surface_band_m`, the depth [m] behind an obstacle's face
    /// that the map's surfaces were measured at. Empty before that and for other models.
    #[getter]
    fn learnt<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let learnt = py.detach(|| self.lock().model_learnt());
        let d = PyDict::new(py);
        for (k, v) in learnt {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Makes the next update run whatever the motion.
    fn force_update(&self, py: Python<'_>) {
        py.detach(|| self.lock().force_update());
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
        let inner = py.detach(|| self.lock().update(odom, s)).py()?;
        Ok(PyEstimate { inner })
    }

    /// The current estimate.
    #[getter]
    fn estimate(&self, py: Python<'_>) -> PyEstimate {
        PyEstimate { inner: py.detach(|| self.lock().estimate()) }
    }

    /// Particle poses, (N, 3) float64 [x m, y m, yaw rad] in the map frame (a copy).
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat = py.detach(|| {
            let m = self.lock();
            let p = m.particles();
            let mut flat = Vec::with_capacity(3 * p.len());
            for i in 0..p.len() {
                flat.extend_from_slice(&[p.x()[i], p.y()[i], p.yaw()[i]]);
            }
            flat
        });
        let n = flat.len() / 3;
        let arr = numpy::ndarray::Array2::from_shape_vec((n, 3), flat)
            .unwrap_or_else(|_| numpy::ndarray::Array2::zeros((0, 3)));
        PyArray2::from_owned_array(py, arr)
    }

    /// Normalised particle weights, (N,) float64 (a copy).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let w = py.detach(|| self.lock().particles().weights().to_vec());
        PyArray1::from_vec(py, w)
    }

    /// Ray casts made since construction.
    #[getter]
    fn rays_cast(&self, py: Python<'_>) -> u64 {
        py.detach(|| self.lock().rays_cast())
    }

    /// Number of particles.
    #[getter]
    fn n_particles(&self, py: Python<'_>) -> usize {
        py.detach(|| self.lock().particles().len())
    }

    /// The configuration in use.
    #[getter]
    fn config(&self, py: Python<'_>) -> PyConfig {
        PyConfig::of(py.detach(|| self.lock().config().clone()))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let (n, r) = py.detach(|| {
            let m = self.lock();
            (m.particles().len(), m.rays_cast())
        });
        format!("Localizer(n_particles={n}, rays_cast={r})")
    }
}

/// Fox's KLD-sampling bound: the particles needed for `bins` occupied histogram bins, KL
/// error `err` in (0, 1) and upper standard-normal quantile `z` > 0 (ceiling).
#[pyfunction]
fn kld_sample_bound(bins: usize, err: f64, z: f64) -> PyResult<usize> {
    core_kld_sample_bound(bins, err, z).py()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_class::<PyEstimate>()?;
    m.add_class::<PyLocalizer>()?;
    m.add_function(wrap_pyfunction!(kld_sample_bound, m)?)?;
    Ok(())
}
