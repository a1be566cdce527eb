//! Bindings of the core `filter` module: `Config`, `Localizer`, `Estimate`, `kld_sample_bound`.
//!
//! Conversion and delegation only. Parameter files are read in Python (`sievemcl/config.py`,
//! PyYAML) and handed over as key/value pairs; validation is the core's `Config::from_pairs`.

use std::ffi::CString;

use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyAttributeError, PyUserWarning};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use sievemcl::filter::{
    canonical_key, kld_sample_bound as core_kld_sample_bound, Config, ConfigValue, Estimate, Mcl,
};
use sievemcl::Pose2;

use crate::errors::{ConfigError, IntoPyResult};
use crate::map::PyOccupancyGrid;
use crate::sensor::PyLaserScan;

/// Converts a Python value of a known key to a core value (`None` for unsupported types).
fn to_value(v: &Bound<'_, PyAny>) -> Option<ConfigValue> {
    if v.is_instance_of::<PyBool>() {
        return v.extract::<bool>().ok().map(ConfigValue::Bool);
    }
    if v.is_instance_of::<PyInt>() {
        return v.extract::<i64>().ok().map(ConfigValue::Int);
    }
    if v.is_instance_of::<PyFloat>() {
        return v.extract::<f64>().ok().map(ConfigValue::Float);
    }
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>().ok().map(ConfigValue::Str);
    }
    // numpy scalars and other numbers.
    if let Ok(i) = v.extract::<i64>() {
        return Some(ConfigValue::Int(i));
    }
    v.extract::<f64>().ok().map(ConfigValue::Float)
}

fn to_py(py: Python<'_>, v: &ConfigValue) -> PyResult<Py<PyAny>> {
    Ok(match v {
        ConfigValue::Bool(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        ConfigValue::Int(i) => i.into_pyobject(py)?.into_any().unbind(),
        ConfigValue::Float(x) => x.into_pyobject(py)?.into_any().unbind(),
        ConfigValue::Str(s) => s.into_pyobject(py)?.into_any().unbind(),
    })
}

/// The validated filter configuration (nav2_amcl parameter names; ROS 1 names accepted).
#[pyclass(name = "Config", module = "sievemcl._core", frozen)]
pub struct PyConfig {
    pub inner: Config,
    unknown: Vec<String>,
    ignored: Vec<String>,
    source: Option<String>,
}

impl PyConfig {
    fn build(
        py: Python<'_>,
        pairs: Vec<(String, Bound<'_, PyAny>)>,
        source: Option<String>,
        base: Option<&Config>,
    ) -> PyResult<Self> {
        let at = source.as_deref().map(|s| format!(" in {s}")).unwrap_or_default();
        let mut values = Vec::with_capacity(pairs.len());
        for (k, v) in &pairs {
            let value = if canonical_key(k).is_some() {
                to_value(v).ok_or_else(|| {
                    let tn = v.get_type().name().map(|n| n.to_string()).unwrap_or_default();
                    ConfigError::new_err(format!(
                        "invalid configuration `{k}`{at}: unsupported value of type {tn}"
                    ))
                })?
            } else {
                // Unknown keys are reported, not parsed.
                ConfigValue::Bool(false)
            };
            values.push((k.clone(), value));
        }
        let result = match base {
            None => Config::from_pairs(values),
            Some(b) => {
                // Overrides on top of an existing config: its entries first, then the new ones.
                let mut all: Vec<(String, ConfigValue)> =
                    b.entries().into_iter().map(|(k, v)| (k.to_string(), v)).collect();
                let keys: Vec<&'static str> =
                    values.iter().filter_map(|(k, _)| canonical_key(k)).collect();
                all.retain(|(k, _)| !keys.contains(&k.as_str()));
                // z weights left at their model-dependent default stay unset.
                all.retain(|(k, _)| {
                    let unset = match k.as_str() {
                        "z_hit" => b.z_hit.is_none(),
                        "z_short" => b.z_short.is_none(),
                        "z_max" => b.z_max.is_none(),
                        "z_rand" => b.z_rand.is_none(),
                        _ => false,
                    };
                    !unset
                });
                all.extend(values);
                Config::from_pairs(all)
            }
        };
        let (inner, report) = result.map_err(|e| ConfigError::new_err(format!("{e}{at}")))?;
        if !report.unknown_keys.is_empty() {
            let msg = format!(
                "sievemcl.Config: unknown parameter(s){at}, ignored: {}",
                report.unknown_keys.join(", ")
            );
            let msg = CString::new(msg).unwrap_or_default();
            PyErr::warn(py, &py.get_type::<PyUserWarning>(), &msg, 2)?;
        }
        Ok(PyConfig { inner, unknown: report.unknown_keys, ignored: report.ignored_keys, source })
    }
}

fn kwargs_pairs<'py>(
    fields: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let mut pairs = Vec::new();
    if let Some(d) = fields {
        for (k, v) in d.iter() {
            pairs.push((k.extract::<String>()?, v));
        }
    }
    Ok(pairs)
}

#[pymethods]
impl PyConfig {
    /// `Config(**fields)`: keyword names are nav2_amcl's parameter names (ROS 1 spellings such
    /// as `laser_z_hit`, `odom_alpha1`, `kld_err` are accepted too). Unknown names are reported
    /// with a warning and in `.unknown_keys`; invalid values raise `ConfigError`.
    #[new]
    #[pyo3(signature = (**fields))]
    fn new(py: Python<'_>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        PyConfig::build(py, kwargs_pairs(fields)?, None, None)
    }

    /// Builds a config from `(key, value)` pairs read from `source` (a file name, used in
    /// messages). Used by `Config.from_yaml`.
    #[staticmethod]
    #[pyo3(signature = (pairs, source = None))]
    fn from_pairs(
        py: Python<'_>,
        pairs: Vec<(String, Bound<'_, PyAny>)>,
        source: Option<String>,
    ) -> PyResult<Self> {
        PyConfig::build(py, pairs, source, None)
    }

    /// Reads a ROS 1 amcl parameter file (flat or under a node name) or a nav2 parameter file
    /// (`amcl: ros__parameters: …`). Errors name the file and the key.
    #[staticmethod]
    fn from_yaml(py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let module = py.import("sievemcl.config")?;
        let (pairs, source): (Vec<(String, Bound<'_, PyAny>)>, String) =
            module.call_method1("read_parameter_file", (path,))?.extract()?;
        PyConfig::build(py, pairs, Some(source), None)
    }

    /// A copy with some fields changed.
    #[pyo3(signature = (**fields))]
    fn replace(&self, py: Python<'_>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        PyConfig::build(py, kwargs_pairs(fields)?, self.source.clone(), Some(&self.inner))
    }

    /// Every parameter (canonical nav2 names) with the value in effect.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.inner.entries() {
            d.set_item(k, to_py(py, &v)?)?;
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

    /// The file this config was read from, if any.
    #[getter]
    fn source(&self) -> Option<String> {
        self.source.clone()
    }

    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        match self.inner.get(name) {
            Some(v) => to_py(py, &v),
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
                "source",
                "to_dict",
                "replace",
                "from_yaml",
                "from_pairs",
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
#[pyclass(name = "Localizer", module = "sievemcl._core")]
pub struct PyLocalizer {
    inner: Mcl,
}

fn pose3(name: &str, p: (f64, f64, f64)) -> PyResult<Pose2> {
    let pose = Pose2::new(p.0, p.1, p.2);
    if !pose.is_finite() {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "invalid argument `{name}`: must be finite, got {p:?}"
        )));
    }
    Ok(pose)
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
        Ok(PyLocalizer { inner })
    }

    /// Tracks from `pose` = (x [m], y [m], yaw [rad]) in the map frame with a (3, 3)
    /// covariance `cov` (symmetric positive semi-definite).
    fn init_pose(
        &mut self,
        py: Python<'_>,
        pose: (f64, f64, f64),
        cov: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let np = py.import("numpy")?;
        let arr = np.call_method1("asarray", (cov, "float64"))?;
        let a: PyReadonlyArray2<'_, f64> = arr.extract().map_err(|_| {
            pyo3::exceptions::PyValueError::new_err(
                "invalid argument `cov`: expected a (3, 3) array of numbers",
            )
        })?;
        let v = a.as_array();
        if v.shape() != [3, 3] {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "invalid argument `cov`: expected shape (3, 3), got {:?}",
                v.shape()
            )));
        }
        let mut c = [[0.0; 3]; 3];
        for (i, row) in c.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = v[[i, j]];
            }
        }
        let p = pose3("pose", pose)?;
        let m = &mut self.inner;
        py.detach(|| m.init_pose(p, c)).py()
    }

    /// Global localization: particles uniform over the free cells, yaw uniform.
    fn init_global(&mut self, py: Python<'_>) -> PyResult<()> {
        let m = &mut self.inner;
        py.detach(|| m.init_global()).py()
    }

    /// Makes the next update run whatever the motion.
    fn force_update(&mut self) {
        self.inner.force_update();
    }

    /// One filter step: `odom_pose` = the robot pose (x, y, yaw) in the odometry frame,
    /// `scan` a `LaserScan` taken there. Releases the GIL while it runs.
    fn update(
        &mut self,
        py: Python<'_>,
        odom_pose: (f64, f64, f64),
        scan: PyRef<'_, PyLaserScan>,
    ) -> PyResult<PyEstimate> {
        let odom = pose3("odom_pose", odom_pose)?;
        let s = &scan.inner;
        let m = &mut self.inner;
        let inner = py.detach(|| m.update(odom, s)).py()?;
        Ok(PyEstimate { inner })
    }

    /// The current estimate.
    #[getter]
    fn estimate(&self) -> PyEstimate {
        PyEstimate { inner: self.inner.estimate() }
    }

    /// Particle poses, (N, 3) float64 [x m, y m, yaw rad] in the map frame (a copy).
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        let n = p.len();
        let mut flat = Vec::with_capacity(3 * n);
        for i in 0..n {
            flat.extend_from_slice(&[p.x()[i], p.y()[i], p.yaw()[i]]);
        }
        let arr = numpy::ndarray::Array2::from_shape_vec((n, 3), flat)
            .unwrap_or_else(|_| numpy::ndarray::Array2::zeros((0, 3)));
        PyArray2::from_owned_array(py, arr)
    }

    /// Normalised particle weights, (N,) float64 (a copy).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.particles().weights())
    }

    /// Ray casts made since construction.
    #[getter]
    fn rays_cast(&self) -> u64 {
        self.inner.rays_cast()
    }

    /// Number of particles.
    #[getter]
    fn n_particles(&self) -> usize {
        self.inner.particles().len()
    }

    /// The configuration in use.
    #[getter]
    fn config(&self) -> PyConfig {
        PyConfig {
            inner: self.inner.config().clone(),
            unknown: vec![],
            ignored: vec![],
            source: None,
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Localizer(n_particles={}, rays_cast={})",
            self.inner.particles().len(),
            self.inner.rays_cast()
        )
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
