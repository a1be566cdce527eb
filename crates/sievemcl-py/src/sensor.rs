//! Bindings of the core `sensor` module: `LaserScan`, models, beam selection, EM learning and
//! the peak analysis. Conversion and delegation only.

use std::sync::Arc;

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use sievemcl::analysis::{learn_beam_model, CasterSpec, EmOptions, Evaluation, StandaloneModel};
use sievemcl::config::Section;
use sievemcl::sensor::{
    BeamSelection, BeamStatus, LaserScan, PoseSlice, SelectionParams, Selector,
};
use sievemcl::{Error, Pose2};

use crate::convert::{
    array, finite_vector, float_vector, from_value, kwargs_pairs, numeric_array, param_attr,
    pose_arg, pose_tuple, poses_soa, value_pairs, values_dict,
};
use crate::errors::{arg_err, IntoPyResult};
use crate::gil::detach;
use crate::map::PyOccupancyGrid;
use crate::raycast::PyRayCaster;

/// A planar laser scan as `sensor_msgs/LaserScan`, plus the laser's mounting pose in base_link.
#[pyclass(name = "LaserScan", module = "sievemcl._core", frozen)]
pub struct PyLaserScan {
    pub inner: LaserScan,
}

/// Per beam of `scan`, whether its status is `status`, (M,) bool.
fn status_mask<'py>(
    py: Python<'py>,
    scan: &LaserScan,
    status: BeamStatus,
) -> Bound<'py, PyArray1<bool>> {
    PyArray1::from_vec(py, scan.status().iter().map(|s| *s == status).collect())
}

pymethods_with_getters! {
    #[pymethods]
    PyLaserScan |s, py| {
        /// Measured ranges [m], (M,) float32 (a copy).
        ranges: Bound<'py, PyArray1<f32>> = PyArray1::from_slice(py, s.inner.ranges());
        /// Angle of beam 0 in the laser frame [rad].
        angle_min: f64 = s.inner.angle_min();
        /// Angle step [rad].
        angle_increment: f64 = s.inner.angle_increment();
        /// Shortest valid reading [m].
        range_min: f64 = s.inner.range_min();
        /// Max-range reading [m].
        range_max: f64 = s.inner.range_max();
        /// The laser's pose (x, y, yaw) in base_link.
        base_from_laser: (f64, f64, f64) = pose_tuple(&s.inner.base_from_laser());
        /// Beam angles in the laser frame [rad], (M,) float64.
        angles: Bound<'py, PyArray1<f64>> =
            PyArray1::from_vec(py, (0..s.inner.len()).map(|k| s.inner.beam_angle(k)).collect());
        /// Per-beam flags, (M,) bool: a finite reading in [range_min, range_max).
        valid: Bound<'py, PyArray1<bool>> = status_mask(py, &s.inner, BeamStatus::Valid);
        /// Per-beam flags, (M,) bool: a max-range reading (>= range_max or +inf).
        max_range: Bound<'py, PyArray1<bool>> = status_mask(py, &s.inner, BeamStatus::MaxRange);
    }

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
        // Any real 1-D array-like goes through numpy's float32 conversion; anything else is a
        // ScanError naming the field.
        let fail = |why: String| crate::errors::to_py(Error::scan("ranges", why));
        let arr =
            numeric_array(ranges, "ranges", Some((1, "a 1-D array")), ("fiu", "real numbers"), "float32", fail)?;
        let ranges: Vec<f32> = arr.extract::<PyReadonlyArray1<'_, f32>>()?.as_slice()?.to_vec();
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

    fn __len__(&self) -> usize {
        self.inner.len()
    }
    fn __repr__(&self) -> String {
        self.inner.to_string()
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
        return Ok(rc.get().config.into());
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
    let Some(select) = select.filter(|s| !s.is_none()) else {
        return model.selector("all", d, max_beams, gamma).py();
    };
    if let Ok(name) = select.extract::<String>() {
        return model.selector(&name, d, max_beams, gamma).map_err(|e| e.with_key("select")).py();
    }
    let idx: Vec<i64> = select
        .extract()
        .map_err(|_| arg_err("select", "must be a selector name or a sequence of beam indices"))?;
    Selector::indices(&idx).py()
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

pymethods_with_getters! {
    #[pymethods]
    PyObservationModel |s, py| {
        /// The registry name of the model (`laser_model_type`).
        model: &'static str = s.inner.entry().name;
    }

    /// `ObservationModel(model, **params)`: the registered model `model` (`"beam"`,
    /// `"likelihood_field"`, `"likelihood_field_prob"`) with `params` over its defaults.
    #[new]
    #[pyo3(signature = (model, **params))]
    fn new(model: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let pairs = value_pairs(kwargs_pairs(params)?, None, |_| true)?;
        Ok(PyObservationModel { inner: Arc::new(StandaloneModel::new(model, pairs).py()?) })
    }

    /// Every parameter with its value in effect (the model's keys, `combine`, `temper`).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        values_dict(py, self.inner.entries())
    }

    /// The default parameters of a registered model (keys as `params()`).
    #[staticmethod]
    fn defaults<'py>(py: Python<'py>, model: &str) -> PyResult<Bound<'py, PyDict>> {
        values_dict(py, StandaloneModel::new::<_, &str>(model, []).py()?.entries())
    }

    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        let model = self.inner.entry().name;
        let missing = || format!("'{model}' model has no parameter or attribute '{name}'");
        param_attr(py, self.inner.get(name), missing)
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
    /// `"stride_ceil"`, `"sieve"` (`d` [m], default the configuration's `sieve_distance`),
    /// `"stride_sieve"`, `"sieve_cap"`, `"distance_filter"` (Fox et al. 1999 over `weights`
    /// (N,) — uniform if None — with threshold `gamma`, default `distance_filter_gamma`'s, and
    /// σ = the model's `sigma_hit`), or a sequence of beam indices.
    /// Max-range readings are evaluated where the model does (the beam model) and the selector
    /// keeps them. `converged` is the filter's state the model weighs for: it gates beam
    /// skipping as in amcl, and the likelihood field's surface band
    /// (`likelihood_field_surface_band: auto`: end points inside obstacles cost nothing until
    /// the filter converges).
    #[pyo3(signature = (*args, **kwargs))]
    fn log_likelihood<'py>(
        slf: &Bound<'py, Self>,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        slf.call_method("log_likelihood_with_rays", args, kwargs)?.get_item(0)
    }

    /// As `log_likelihood` (whose arguments it takes), also returning the ray casts made (int;
    /// the distance filter's included).
    #[pyo3(signature = (grid, poses, scan, select = None, d = SelectionParams::default().sieve_distance, max_beams = None, weights = None, gamma = SelectionParams::default().distance_filter_gamma, raycaster = None, converged = true))]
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
        let (x, y, yaw) = poses_soa(poses, "poses", true)?;
        let sel = selector(&self.inner, select, d, max_beams, gamma)?;
        let w = weights.filter(|w| !w.is_none()).map(|w| float_vector(w, "weights"));
        let w = w.transpose()?.unwrap_or_default();
        let spec = caster_spec(raycaster)?;
        let (grid, scan, poses) = (&grid.inner, &scan.inner, PoseSlice { x: &x, y: &y, yaw: &yaw });
        let at = Evaluation { grid, scan, poses, selector: &sel, spec, converged };
        let (out, rays) = detach(py, || self.inner.log_likelihoods(at, &w)).py()?;
        Ok((PyArray1::from_vec(py, out), rays))
    }

    /// The beams (int64, ascending) the model integrates for the particles `poses` out of the
    /// selection `select` (as in `log_likelihood`): for `likelihood_field_prob` with
    /// `do_beamskip`, what beam skipping keeps when `converged`; otherwise every evaluated beam
    /// of the selection.
    #[pyo3(signature = (grid, poses, scan, select = None, d = SelectionParams::default().sieve_distance, max_beams = None, converged = true, raycaster = None))]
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
        let (x, y, yaw) = poses_soa(poses, "poses", true)?;
        let gamma = SelectionParams::default().distance_filter_gamma;
        let sel = selector(&self.inner, select, d, max_beams, gamma)?;
        let spec = caster_spec(raycaster)?;
        let (grid, scan, poses) = (&grid.inner, &scan.inner, PoseSlice { x: &x, y: &y, yaw: &yaw });
        let at = Evaluation { grid, scan, poses, selector: &sel, spec, converged };
        let kept = detach(py, || self.inner.integrated_beams(at)).py()?;
        Ok(PyArray1::from_vec(py, kept.into_iter().map(|k| k as i64).collect()))
    }

    /// `Class(key=value, …)`, each value as Python writes it.
    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let args =
            slf.get().inner.entries().into_iter().map(|(k, v)| {
                Ok(format!("{k}={}", from_value(slf.py(), &v)?.bind(slf.py()).repr()?))
            });
        let args = args.collect::<PyResult<Vec<_>>>()?.join(", ");
        Ok(format!("{}({args})", slf.get_type().name()?))
    }
}

/// Beam indices (int64, ascending) chosen by a particle-independent selector: `"all"`,
/// `"stride"` (amcl's `max_beams` rule), `"stride_ceil"` (amcl likelihood_field_prob's),
/// `"sieve"` (paper eq. 13, distance `d` [m]), `"stride_sieve"`, `"sieve_cap"`. Only valid
/// beams unless `keep_max_range` (then max-range readings pass where the selector keeps them).
/// `d` and `max_beams` default to the configuration's (`sieve_distance`, `max_beams`).
#[pyfunction]
#[pyo3(signature = (scan, method = "sieve", d = SelectionParams::default().sieve_distance, max_beams = None, keep_max_range = false))]
pub fn select_beams<'py>(
    py: Python<'py>,
    scan: PyRef<'_, PyLaserScan>,
    method: &str,
    d: f64,
    max_beams: Option<usize>,
    keep_max_range: bool,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let max_beams = max_beams.unwrap_or(SelectionParams::default().max_beams);
    let s = BeamSelection::from_name(method, d, max_beams).py()?;
    let idx = s.select_keeping(&scan.inner, keep_max_range);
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
    Ok(PoseSlice { x: &x, y: &y, yaw: &yaw }.to_poses())
}

/// Learns the beam model's parameters from `scans` taken at the known base poses `poses`
/// ((S, 3) float64, map frame) by EM (Probabilistic Robotics table 6.2, with the η
/// normalisers and an exact truncated-exponential M-step for `lambda_short`); expected ranges
/// from `raycaster` (default: the core's default method). Returns the parameters as a dict
/// (`sievemcl.learn_beam_model` makes a `BeamModel` of them).
#[pyfunction]
#[pyo3(signature = (grid, scans, poses, raycaster = None, max_iterations = None, tolerance = None))]
pub fn learn_beam_params<'py>(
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
    let spec = caster_spec(raycaster)?;
    let (g, options) = (&grid.inner, EmOptions::with_limits(max_iterations, tolerance));
    let learn = || learn_beam_model(&spec.caster_for(g, &scans)?, &scans, &poses, &options);
    values_dict(py, detach(py, learn).py()?.params.values())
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
pub fn peak_ratio<'py>(
    py: Python<'py>,
    grid: PyRef<'_, PyOccupancyGrid>,
    scans: &Bound<'py, PyAny>,
    poses: &Bound<'py, PyAny>,
    d: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    min_separation: f64,
    raycaster: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let ds = match d.filter(|v| !v.is_none()) {
        None => vec![0.0],
        Some(v) => v.extract::<f64>().map(|x| vec![x]).or_else(|_| finite_vector(v, "d"))?,
    };
    let (scans, poses) = (scans_of(scans)?, pose_list(poses)?);
    let m = match model.filter(|m| !m.is_none()) {
        None => Arc::new(StandaloneModel::new::<_, &str>("beam", []).py()?),
        Some(m) => Arc::clone(
            &m.cast::<PyObservationModel>()
                .map_err(|_| arg_err("model", "must be a sievemcl observation model"))?
                .get()
                .inner,
        ),
    };
    let spec = caster_spec(raycaster)?;
    let g = &grid.inner;
    let all = detach(py, || m.peak_ratios(g, &scans, &poses, &ds, min_separation, &spec)).py()?;
    let (dn, sn, pn) = (ds.len(), scans.len(), poses.len());
    let out = PyDict::new(py);
    out.set_item("d", PyArray1::from_vec(py, ds))?;
    out.set_item("log_likelihood", array(py, all.log_likelihoods, &[dn, sn, pn])?)?;
    let first = all.first.iter().map(|&i| i as i64).collect();
    out.set_item("first", array(py, first, &[dn, sn])?)?;
    let second = all.second.iter().map(|s| s.map_or(-1, |i| i as i64)).collect();
    out.set_item("second", array(py, second, &[dn, sn])?)?;
    out.set_item("log_ratio", array(py, all.log_peak_ratio, &[dn, sn])?)?;
    Ok(out)
}

/// `(kernel, instruction set)` of the per-beam kernels on this CPU (runtime dispatch).
#[pyfunction]
pub fn kernel_isas() -> Vec<(&'static str, &'static str)> {
    sievemcl::sensor::kernel_isas().to_vec()
}
