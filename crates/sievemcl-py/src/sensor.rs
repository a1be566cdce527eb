//! Bindings of the core `sensor` module: `LaserScan`, models, beam selection, EM learning and
//! the peak analysis. Conversion and delegation only.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1};
use pyo3::exceptions::{PyAttributeError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sievemcl::analysis::{learn_beam_model, peak_ratio, CasterSpec, EmOptions, StandaloneModel};
use sievemcl::config::{ConfigValue, Section};
use sievemcl::raycast::Caster;
use sievemcl::sensor::{
    BeamSelection, BeamStatus, LaserScan, PoseSlice, SelectionParams, Selector,
};
use sievemcl::{Error, Pose2};

use crate::convert::{from_value, pose_arg, poses_soa, value_pairs};
use crate::errors::{arg_err, IntoPyResult};
use crate::gil::detach;
use crate::map::PyOccupancyGrid;
use crate::raycast::PyRayCaster;

/// A planar laser scan as `sensor_msgs/LaserScan`, plus the laser's mounting pose in base_link.
#[pyclass(name = "LaserScan", module = "sievemcl._core", frozen)]
pub struct PyLaserScan {
    pub inner: LaserScan,
}

#[pymethods]
impl PyLaserScan {
    /// `ranges`: (M,) float [m]; angles [rad]; `base_from_laser`: (x, y, yaw) of the laser in
    /// base_link.
    #[new]
    #[pyo3(signature = (ranges, angle_min, angle_increment, range_min, range_max, base_from_laser = None))]
    fn new(
        ranges: &Bound<'_, PyAny>,
        angle_min: f64,
        angle_increment: f64,
        range_min: f64,
        range_max: f64,
        base_from_laser: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        // Any real 1-D array-like goes through numpy's float32 conversion; what is no numbers
        // at all (None, text) is a TypeError, as in any Python API; other bad values are a
        // ScanError naming the field.
        let arr = crate::convert::numbers(ranges, "ranges", |e| {
            crate::errors::to_py(Error::scan("ranges", e.to_string()))
        })?;
        let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
        let arr = if kind == "O" { arr.call_method1("astype", ("float64",))? } else { arr };
        let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
        if !matches!(kind.as_str(), "f" | "i" | "u") {
            return Err(crate::errors::to_py(Error::scan(
                "ranges",
                format!("expected real numbers, got dtype kind '{kind}'"),
            )));
        }
        let ndim: usize = arr.getattr("ndim")?.extract()?;
        if ndim != 1 {
            return Err(crate::errors::to_py(Error::scan(
                "ranges",
                format!("expected a 1-D array, got {ndim} dimensions"),
            )));
        }
        let arr = arr.call_method1("astype", ("float32",))?;
        let ranges: PyReadonlyArray1<'_, f32> = arr.extract()?;
        let ranges: Vec<f32> = ranges.as_array().iter().copied().collect();
        let blf = match base_from_laser.filter(|b| !b.is_none()) {
            // A scan field: a ScanError, as every other bad field of a scan.
            Some(b) => pose_arg(b, "base_from_laser")
                .map_err(|e| crate::errors::to_py(Error::scan("base_from_laser", e.to_string())))?,
            None => Pose2::IDENTITY,
        };
        let inner =
            LaserScan::new(ranges, angle_min, angle_increment, range_min, range_max, blf).py()?;
        Ok(PyLaserScan { inner })
    }

    /// Measured ranges [m], (M,) float32 (a copy).
    #[getter]
    fn ranges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, self.inner.ranges())
    }
    /// Angle of beam 0 in the laser frame [rad].
    #[getter]
    fn angle_min(&self) -> f64 {
        self.inner.angle_min()
    }
    /// Angle step [rad].
    #[getter]
    fn angle_increment(&self) -> f64 {
        self.inner.angle_increment()
    }
    /// Shortest valid reading [m].
    #[getter]
    fn range_min(&self) -> f64 {
        self.inner.range_min()
    }
    /// Max-range reading [m].
    #[getter]
    fn range_max(&self) -> f64 {
        self.inner.range_max()
    }
    /// The laser's pose (x, y, yaw) in base_link.
    #[getter]
    fn base_from_laser(&self) -> (f64, f64, f64) {
        let p = self.inner.base_from_laser();
        (p.x, p.y, p.yaw)
    }
    /// Beam angles in the laser frame [rad], (M,) float64.
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let a: Vec<f64> = (0..self.inner.len()).map(|k| self.inner.beam_angle(k)).collect();
        PyArray1::from_vec(py, a)
    }
    /// Per-beam flags, (M,) bool: a finite reading in [range_min, range_max).
    #[getter]
    fn valid<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let v: Vec<bool> = self.inner.status().iter().map(|s| *s == BeamStatus::Valid).collect();
        PyArray1::from_vec(py, v)
    }
    /// Per-beam flags, (M,) bool: a max-range reading (>= range_max or +inf).
    #[getter]
    fn max_range<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let v: Vec<bool> = self.inner.status().iter().map(|s| *s == BeamStatus::MaxRange).collect();
        PyArray1::from_vec(py, v)
    }
    fn __len__(&self) -> usize {
        self.inner.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "LaserScan(beams={}, angle_min={}, angle_increment={}, range_min={}, range_max={})",
            self.inner.len(),
            self.inner.angle_min(),
            self.inner.angle_increment(),
            self.inner.range_min(),
            self.inner.range_max()
        )
    }
}

/// What to cast rays with: `None` → `exact` (the core's `STANDALONE_RAYCAST`); a method name; or a
/// `sievemcl.RayCaster`, whose method, obstacle policy, heading bins and budget are used (the
/// caster is rebuilt for the scan's `range_max`; its own `rays_cast` counter does not see these
/// casts).
fn caster_spec(raycaster: Option<&Bound<'_, PyAny>>) -> PyResult<CasterSpec> {
    let Some(obj) = raycaster.filter(|o| !o.is_none()) else { return Ok(CasterSpec::default()) };
    if let Ok(name) = obj.extract::<String>() {
        return Ok(CasterSpec::of(name.parse().map_err(|e: Error| e.with_key("raycaster")).py()?));
    }
    if let Ok(rc) = obj.cast::<PyRayCaster>() {
        let c = rc.get().config;
        return Ok(CasterSpec {
            method: c.method,
            policy: c.policy,
            theta_bins: c.theta_bins,
            memory_budget_bytes: c.memory_budget_bytes,
        });
    }
    Err(arg_err("raycaster", "must be None, a method name or a sievemcl.RayCaster"))
}

/// The selector `select` names (None: `"all"`) or the beam indices it lists.
fn selector(
    model: &StandaloneModel,
    select: Option<&Bound<'_, PyAny>>,
    d: f64,
    max_beams: Option<usize>,
    gamma: f64,
) -> PyResult<Selector> {
    let max_beams = max_beams.unwrap_or(SelectionParams::default().max_beams);
    let Some(select) = select.filter(|s| !s.is_none()) else {
        return model.selector("all", d, max_beams, gamma).py();
    };
    if let Ok(name) = select.extract::<String>() {
        return model.selector(&name, d, max_beams, gamma).map_err(|e| e.with_key("select")).py();
    }
    let idx: Vec<i64> = select
        .extract()
        .map_err(|_| arg_err("select", "must be a selector name or a sequence of beam indices"))?;
    let idx = idx
        .into_iter()
        .map(|k| usize::try_from(k).map_err(|_| arg_err("select", format!("beam index {k} < 0"))))
        .collect::<PyResult<Vec<usize>>>()?;
    Ok(Selector::Indices(idx))
}

fn weights_of(weights: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Vec<f64>> {
    match weights.filter(|w| !w.is_none()) {
        None => Ok(Vec::new()),
        Some(w) => {
            let v = crate::convert::float_array(w, "weights")?;
            let a: PyReadonlyArray1<'_, f64> =
                v.extract().map_err(|_| arg_err("weights", "must be a 1-D array"))?;
            let v = a.as_slice()?.to_vec();
            if v.len() != n {
                return Err(arg_err("weights", format!("expected {n} weights, got {}", v.len())));
            }
            Ok(v)
        }
    }
}

/// An observation model of the registry with its parameters, evaluated outside the filter.
///
/// The base class of `sievemcl.BeamModel`, `sievemcl.LikelihoodFieldModel` and
/// `sievemcl.LikelihoodFieldProbModel` (one line each in `sievemcl/models.py`): the model name
/// is the first argument, the parameters are keywords (the model's configuration keys, any
/// spelling, and `combine`, `temper`).
#[pyclass(name = "ObservationModel", module = "sievemcl._core", subclass, frozen)]
pub struct PyObservationModel {
    pub inner: Arc<StandaloneModel>,
}

impl PyObservationModel {
    fn poses(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        poses_soa(obj, "poses", true)
    }
}

#[pymethods]
impl PyObservationModel {
    /// `ObservationModel(model, **params)`: the registered model `model` (`"beam"`,
    /// `"likelihood_field"`, `"likelihood_field_prob"`) with `params` over its defaults.
    #[new]
    #[pyo3(signature = (model, **params))]
    fn new(model: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut pairs = Vec::new();
        if let Some(d) = params {
            for (k, v) in d.iter() {
                pairs.push((k.extract::<String>()?, v));
            }
        }
        let pairs = value_pairs(pairs, None, |_| true)?;
        Ok(PyObservationModel { inner: Arc::new(StandaloneModel::new(model, pairs).py()?) })
    }

    /// The registry name of the model (`laser_model_type`).
    #[getter]
    fn model(&self) -> &'static str {
        self.inner.entry().name
    }

    /// Every parameter with its value in effect (the model's keys, `combine`, `temper`).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.inner.entries() {
            d.set_item(k, from_value(py, &v)?)?;
        }
        Ok(d)
    }

    /// The default parameters of a registered model (keys as `params()`).
    #[staticmethod]
    fn defaults<'py>(py: Python<'py>, model: &str) -> PyResult<Bound<'py, PyDict>> {
        let m = StandaloneModel::new::<_, &str>(model, []).py()?;
        let d = PyDict::new(py);
        for (k, v) in m.entries() {
            d.set_item(k, from_value(py, &v)?)?;
        }
        Ok(d)
    }

    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        match self.inner.get(name) {
            Some(v) => from_value(py, &v),
            None => Err(PyAttributeError::new_err(format!(
                "'{}' model has no parameter or attribute '{name}'",
                self.inner.entry().name
            ))),
        }
    }

    /// p(z_k | x, m) for every beam, (M,) float64; NaN for beams the model skips (invalid ones;
    /// the likelihood fields also skip max-range readings). `pose`: the base pose (x m, y m,
    /// yaw rad) in the map frame; the laser is at `pose ⊕ scan.base_from_laser`. `raycaster` (for
    /// models that cast): None (`exact`, the reference), a method name (`"auto"` for the
    /// filter's fast choice) or a `sievemcl.RayCaster`.
    /// Exact normalisers.
    #[pyo3(signature = (grid, pose, scan, raycaster = None))]
    fn beam_likelihoods<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        pose: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        raycaster: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pose = pose_arg(pose, "pose")?;
        let spec = caster_spec(raycaster)?;
        let (m, g, s) = (&self.inner, &grid.inner, &scan.inner);
        let (ps, _) = detach(py, || m.beam_likelihoods(g, s, pose, &spec)).py()?;
        Ok(PyArray1::from_vec(py, ps))
    }

    /// Log weights of the scan at each pose, (N,) float64 (`temper · Σ ln p_k` or
    /// `ln(1 + Σ p_k³)`). `poses`: (N, 3) float64 [x m, y m, yaw rad] base poses in the map
    /// frame. `select`: `"all"` (None), `"stride"` (`max_beams`, default the configuration's),
    /// `"stride_ceil"`, `"sieve"` (`d` [m]), `"stride_sieve"`, `"sieve_cap"`,
    /// `"distance_filter"` (Fox et al. 1999 over `weights` (N,) — uniform if None — with
    /// threshold `gamma` and σ = the model's `sigma_hit`), or a sequence of beam indices.
    /// Max-range readings are evaluated where the model does (the beam model) and the selector
    /// keeps them. `converged` is the filter's state the model weighs for: it gates beam
    /// skipping as in amcl, and the likelihood field's surface band
    /// (`likelihood_field_surface_band: auto`: end points inside obstacles cost nothing until
    /// the filter converges).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = None, weights = None, gamma = 0.99, raycaster = None, converged = true))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: Option<usize>,
        weights: Option<&Bound<'py, PyAny>>,
        gamma: f64,
        raycaster: Option<&Bound<'py, PyAny>>,
        converged: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self
            .log_likelihood_with_rays(
                py, grid, poses, scan, select, d, max_beams, weights, gamma, raycaster, converged,
            )?
            .0)
    }

    /// As `log_likelihood`, also returning the ray casts made (int; the distance filter's
    /// included).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = None, weights = None, gamma = 0.99, raycaster = None, converged = true))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood_with_rays<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: Option<usize>,
        weights: Option<&Bound<'py, PyAny>>,
        gamma: f64,
        raycaster: Option<&Bound<'py, PyAny>>,
        converged: bool,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, u64)> {
        let (x, y, yaw) = Self::poses(poses)?;
        let sel = selector(&self.inner, select, d, max_beams, gamma)?;
        let w = weights_of(weights, x.len())?;
        let spec = caster_spec(raycaster)?;
        let (m, g, s) = (&self.inner, &grid.inner, &scan.inner);
        let p = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let (out, rays) =
            detach(py, || m.log_likelihoods(g, s, p, &sel, &w, &spec, converged)).py()?;
        Ok((PyArray1::from_vec(py, out), rays))
    }

    /// The beams (int64, ascending) the model integrates for the particles `poses` out of the
    /// selection `select` (as in `log_likelihood`): for `likelihood_field_prob` with
    /// `do_beamskip`, what beam skipping keeps when `converged`; otherwise every evaluated beam
    /// of the selection.
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = None, converged = true, raycaster = None))]
    #[allow(clippy::too_many_arguments)]
    fn integrated_beams<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: Option<usize>,
        converged: bool,
        raycaster: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let (x, y, yaw) = Self::poses(poses)?;
        let sel = selector(&self.inner, select, d, max_beams, 0.99)?;
        let spec = caster_spec(raycaster)?;
        let (m, g, s) = (&self.inner, &grid.inner, &scan.inner);
        let p = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let kept = detach(py, || m.integrated_beams(g, s, p, &sel, &spec, converged)).py()?;
        Ok(PyArray1::from_vec(py, kept.into_iter().map(|k| k as i64).collect()))
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let name = slf.get_type().name()?.to_string();
        let args: Vec<String> = slf
            .get()
            .inner
            .entries()
            .into_iter()
            .map(|(k, v)| match v {
                ConfigValue::Bool(b) => format!("{k}={}", if b { "True" } else { "False" }),
                ConfigValue::Str(s) => format!("{k}={s:?}"),
                ConfigValue::Float(x) => format!("{k}={x:?}"),
                other => format!("{k}={other}"),
            })
            .collect();
        Ok(format!("{name}({})", args.join(", ")))
    }
}

/// Beam indices (int64, ascending) chosen by a particle-independent selector: `"all"`,
/// `"stride"` (amcl's `max_beams` rule), `"stride_ceil"` (amcl likelihood_field_prob's),
/// `"sieve"` (paper eq. 13, distance `d` [m]), `"stride_sieve"`, `"sieve_cap"`. Only valid
/// beams unless `keep_max_range` (then max-range readings pass where the selector keeps them).
/// `max_beams` defaults to the configuration's.
#[pyfunction]
#[pyo3(signature = (scan, method = "sieve", d = 0.7, max_beams = None, keep_max_range = false))]
fn select_beams<'py>(
    py: Python<'py>,
    scan: PyRef<'_, PyLaserScan>,
    method: &str,
    d: f64,
    max_beams: Option<usize>,
    keep_max_range: bool,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let max_beams = max_beams.unwrap_or(SelectionParams::default().max_beams);
    let s = BeamSelection::from_name(method, d, max_beams).py()?;
    let idx =
        if keep_max_range { s.select_with_max_range(&scan.inner) } else { s.select(&scan.inner) };
    Ok(PyArray1::from_vec(py, idx.into_iter().map(|k| k as i64).collect()))
}

fn scans_of(scans: &Bound<'_, PyAny>) -> PyResult<Vec<LaserScan>> {
    let list: Vec<PyRef<'_, PyLaserScan>> =
        scans.extract().map_err(|_| arg_err("scans", "must be a sequence of LaserScan"))?;
    if list.is_empty() {
        return Err(arg_err("scans", "must not be empty"));
    }
    Ok(list.iter().map(|s| s.inner.clone()).collect())
}

fn pose_list(poses: &Bound<'_, PyAny>) -> PyResult<Vec<Pose2>> {
    let (x, y, yaw) = poses_soa(poses, "poses", true)?;
    Ok((0..x.len()).map(|i| Pose2::new(x[i], y[i], yaw[i])).collect())
}

/// Learns the beam model's parameters from `scans` taken at the known base poses `poses`
/// ((S, 3) float64, map frame) by EM (Probabilistic Robotics table 6.2, with the η
/// normalisers and an exact truncated-exponential M-step for `lambda_short`); expected ranges
/// from `raycaster` (default: the core's default method). Returns the parameters as a dict
/// (`sievemcl.learn_beam_model` makes a `BeamModel` of them).
#[pyfunction]
#[pyo3(signature = (grid, scans, poses, raycaster = None, max_iterations = None, tolerance = None))]
fn learn_beam_params<'py>(
    py: Python<'py>,
    grid: PyRef<'_, PyOccupancyGrid>,
    scans: &Bound<'py, PyAny>,
    poses: &Bound<'py, PyAny>,
    raycaster: Option<&Bound<'py, PyAny>>,
    max_iterations: Option<usize>,
    tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let scans = scans_of(scans)?;
    let poses = pose_list(poses)?;
    let range = scans.iter().map(|s| s.range_max()).fold(0.0, f64::max);
    let spec = caster_spec(raycaster)?;
    let d = EmOptions::default();
    let options = EmOptions {
        max_iterations: max_iterations.unwrap_or(d.max_iterations),
        tolerance: tolerance.unwrap_or(d.tolerance),
        ..d
    };
    let g = grid.inner.clone();
    let r = detach(py, || {
        let caster = Caster::build(&g, &spec.config(range))?;
        learn_beam_model(&caster, &scans, &poses, &options)
    })
    .py()?;
    let out = PyDict::new(py);
    for (k, v) in r.params.values() {
        out.set_item(k, from_value(py, &v)?)?;
    }
    Ok(out)
}

/// The paper's Fig. 3 analysis: the log-likelihood of every scan at every candidate pose and
/// the log of the ratio of its first to its second peak, for each sieve distance in `d`.
///
/// Returns a dict: `d` (D,) float64; `log_likelihood` (D, S, P) float64; `first` (D, S) int64
/// (argmax pose); `second` (D, S) int64 (best pose farther than `min_separation` [m] from the
/// first, −1 if none); `log_ratio` (D, S) float64, `ℓ[first] − ℓ[second]` (NaN if none).
/// `model`: any `sievemcl` observation model (default: the beam model with default parameters).
#[pyfunction]
#[pyo3(signature = (grid, scans, poses, d = None, model = None, min_separation = 0.0, raycaster = None))]
#[allow(clippy::too_many_arguments)]
fn peak_ratio_py<'py>(
    py: Python<'py>,
    grid: PyRef<'_, PyOccupancyGrid>,
    scans: &Bound<'py, PyAny>,
    poses: &Bound<'py, PyAny>,
    d: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    min_separation: f64,
    raycaster: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let ds: Vec<f64> = match d.filter(|v| !v.is_none()) {
        None => vec![0.0],
        Some(v) => match v.extract::<f64>() {
            Ok(x) => vec![x],
            Err(_) => v
                .extract()
                .map_err(|_| arg_err("d", "must be a float or a sequence of floats [m]"))?,
        },
    };
    let scans = scans_of(scans)?;
    let poses = pose_list(poses)?;
    let range = scans.iter().map(|s| s.range_max()).fold(0.0, f64::max);
    let default_model;
    let m: &StandaloneModel = match model.filter(|m| !m.is_none()) {
        None => {
            default_model = StandaloneModel::new::<_, &str>("beam", []).py()?;
            &default_model
        }
        Some(m) => {
            let pm = m
                .cast::<PyObservationModel>()
                .map_err(|_| arg_err("model", "must be a sievemcl observation model"))?;
            &Arc::clone(&pm.get().inner)
        }
    };
    let spec = caster_spec(raycaster)?;
    let (obs, _) = m.model_for(&grid.inner, &spec, range, false).py()?;
    let (s_n, p_n) = (scans.len(), poses.len());
    let mut ll = Vec::with_capacity(ds.len() * s_n * p_n);
    let (mut first, mut second, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for &dv in &ds {
        let sel = BeamSelection::sieve(dv).py()?;
        let a =
            detach(py, || peak_ratio(obs.as_ref(), &scans, &poses, &sel, min_separation)).py()?;
        ll.extend_from_slice(&a.log_likelihoods);
        first.extend(a.first.iter().map(|&i| i as i64));
        second.extend(a.second.iter().map(|s| s.map_or(-1, |i| i as i64)));
        ratio.extend_from_slice(&a.log_peak_ratio);
    }
    let shape_err = |e: numpy::ndarray::ShapeError| PyRuntimeError::new_err(e.to_string());
    let out = PyDict::new(py);
    out.set_item("d", PyArray1::from_vec(py, ds.clone()))?;
    let arr =
        numpy::ndarray::Array3::from_shape_vec((ds.len(), s_n, p_n), ll).map_err(shape_err)?;
    out.set_item("log_likelihood", PyArray3::from_owned_array(py, arr))?;
    let f = numpy::ndarray::Array2::from_shape_vec((ds.len(), s_n), first).map_err(shape_err)?;
    out.set_item("first", PyArray2::from_owned_array(py, f))?;
    let s = numpy::ndarray::Array2::from_shape_vec((ds.len(), s_n), second).map_err(shape_err)?;
    out.set_item("second", PyArray2::from_owned_array(py, s))?;
    let r = numpy::ndarray::Array2::from_shape_vec((ds.len(), s_n), ratio).map_err(shape_err)?;
    out.set_item("log_ratio", PyArray2::from_owned_array(py, r))?;
    Ok(out)
}

/// The names of the registered observation models.
#[pyfunction]
fn observation_models() -> Vec<&'static str> {
    sievemcl::sensor::registry::MODELS.iter().map(|m| m.name).collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLaserScan>()?;
    m.add_class::<PyObservationModel>()?;
    m.add_function(wrap_pyfunction!(select_beams, m)?)?;
    m.add_function(wrap_pyfunction!(learn_beam_params, m)?)?;
    m.add_function(wrap_pyfunction!(observation_models, m)?)?;
    let f = wrap_pyfunction!(peak_ratio_py, m)?;
    m.add("peak_ratio", f)?;
    Ok(())
}
