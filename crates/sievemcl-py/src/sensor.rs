//! Bindings of the core `sensor` module: `LaserScan`, models, beam selection, EM learning and
//! the peak analysis. Conversion and delegation only.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sievemcl::raycast::{Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCaster};
use sievemcl::sensor::{
    learn_beam_model, peak_ratio, BeamModel, BeamModelParams, BeamSelection, BeamStatus, Combine,
    EmOptions, LaserScan, LikelihoodField, LikelihoodFieldParams, LikelihoodFieldProb,
    LikelihoodFieldProbParams, Normaliser, ObservationModel, PoseSlice,
};
use sievemcl::{OccupancyGrid, Pose2};

use crate::errors::{IntoPyResult, ScanError};
use crate::map::PyOccupancyGrid;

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
    #[pyo3(signature = (ranges, angle_min, angle_increment, range_min, range_max, base_from_laser = (0.0, 0.0, 0.0)))]
    fn new(
        ranges: &Bound<'_, PyAny>,
        angle_min: f64,
        angle_increment: f64,
        range_min: f64,
        range_max: f64,
        base_from_laser: (f64, f64, f64),
    ) -> PyResult<Self> {
        // Any real 1-D array-like goes through numpy's float32 conversion; anything else is a
        // ScanError naming the field.
        let np = ranges.py().import("numpy")?;
        let arr = np
            .call_method1("asarray", (ranges,))
            .map_err(|e| ScanError::new_err(format!("invalid scan field `ranges`: {e}")))?;
        let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
        if !matches!(kind.as_str(), "f" | "i" | "u") {
            return Err(ScanError::new_err(format!(
                "invalid scan field `ranges`: expected real numbers, got dtype kind '{kind}'"
            )));
        }
        let ndim: usize = arr.getattr("ndim")?.extract()?;
        if ndim != 1 {
            return Err(ScanError::new_err(format!(
                "invalid scan field `ranges`: expected a 1-D array, got {ndim} dimensions"
            )));
        }
        let arr = arr.call_method1("astype", ("float32",))?;
        let ranges: PyReadonlyArray1<'_, f32> = arr.extract()?;
        let ranges: Vec<f32> = ranges.as_array().iter().copied().collect();
        let (x, y, yaw) = base_from_laser;
        let inner = LaserScan::new(
            ranges,
            angle_min,
            angle_increment,
            range_min,
            range_max,
            Pose2::new(x, y, yaw),
        )
        .py()?;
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

/// Reads `(N, 3)` poses `[x m, y m, yaw rad]` (any real dtype; one `(3,)` pose also accepted)
/// as structure-of-arrays; errors name the argument.
fn poses_soa(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| PyValueError::new_err(format!("`{name}`: expected real numbers: {e}")))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    let arr = if ndim == 1 { arr.call_method1("reshape", ((1, -1),))? } else { arr };
    let a: PyReadonlyArray2<'_, f64> = arr.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "`{name}` must be an (N, 3) array [x m, y m, yaw rad], got {ndim} dimensions"
        ))
    })?;
    let v = a.as_array();
    if v.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "`{name}` must be an (N, 3) array [x m, y m, yaw rad], got shape {:?}",
            v.shape()
        )));
    }
    if let Some(i) = v.rows().into_iter().position(|r| r.iter().any(|x| !x.is_finite())) {
        return Err(PyValueError::new_err(format!("`{name}` row {i} is not finite")));
    }
    let col = |c: usize| v.column(c).iter().copied().collect::<Vec<f64>>();
    Ok((col(0), col(1), col(2)))
}

fn one_pose(pose: (f64, f64, f64)) -> PyResult<Pose2> {
    let p = Pose2::new(pose.0, pose.1, pose.2);
    if !p.is_finite() {
        return Err(PyValueError::new_err(format!("`pose` must be finite, got {pose:?}")));
    }
    Ok(p)
}

fn combine_rule(combine: &str, temper: f64) -> PyResult<Combine> {
    let c = match Combine::from_name(combine).py()? {
        Combine::Product { .. } => Combine::Product { temper },
        other => other,
    };
    c.validate().py()?;
    Ok(c)
}

fn combine_name(c: Combine) -> &'static str {
    match c {
        Combine::Product { .. } => "product",
        Combine::AmclCubicSum => "amcl",
    }
}

fn combine_temper(c: Combine) -> f64 {
    match c {
        Combine::Product { temper } => temper,
        Combine::AmclCubicSum => 1.0,
    }
}

/// What to build a ray caster from: a method name, or the settings of a `sievemcl.RayCaster`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CasterSpec {
    method: RayCastMethod,
    policy: ObstaclePolicy,
    theta_bins: usize,
}

impl CasterSpec {
    /// `None` → exact; a str → that method with amcl's policy; a `RayCaster` object → its
    /// method, obstacle policy and heading bins (the caster is rebuilt here to cast to the
    /// scan's `range_max`; its own `rays_cast` counter does not see these casts).
    fn from_py(raycaster: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let mut spec = CasterSpec {
            method: RayCastMethod::Exact,
            policy: ObstaclePolicy::default(),
            theta_bins: RayCastConfig::DEFAULT_THETA_BINS,
        };
        let Some(obj) = raycaster else { return Ok(spec) };
        if let Ok(name) = obj.extract::<String>() {
            spec.method = name.parse().py()?;
            return Ok(spec);
        }
        let attr = |name: &str| {
            obj.getattr(name).map_err(|_| {
                PyTypeError::new_err(
                    "`raycaster` must be None, a method name or a sievemcl.RayCaster",
                )
            })
        };
        let method: String = attr("method")?.extract()?;
        spec.method = method.parse().py()?;
        spec.policy = ObstaclePolicy {
            unknown_is_obstacle: attr("unknown_is_obstacle")?.extract()?,
            off_map_is_obstacle: attr("off_map_is_obstacle")?.extract()?,
        };
        spec.theta_bins = attr("theta_bins")?.extract()?;
        Ok(spec)
    }
}

/// A ray caster built for one grid, spec and range, kept between calls.
struct CasterCache {
    grid: Arc<OccupancyGrid>,
    spec: CasterSpec,
    max_range: f64,
    caster: Arc<dyn RayCaster>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The caster `raycaster` describes (default: exact) on `grid`, casting to `max_range` [m].
fn caster_for(
    cache: &Mutex<Option<CasterCache>>,
    grid: &Arc<OccupancyGrid>,
    raycaster: Option<&Bound<'_, PyAny>>,
    max_range: f64,
) -> PyResult<Arc<dyn RayCaster>> {
    let spec = CasterSpec::from_py(raycaster)?;
    let mut guard = lock(cache);
    if let Some(c) = guard.as_ref() {
        if Arc::ptr_eq(&c.grid, grid) && c.spec == spec && c.max_range == max_range {
            return Ok(Arc::clone(&c.caster));
        }
    }
    let config = RayCastConfig {
        theta_bins: spec.theta_bins,
        ..RayCastConfig::new(spec.method, max_range, spec.policy)
    };
    let caster: Arc<dyn RayCaster> = Arc::new(Caster::build(grid, &config).py()?);
    *guard =
        Some(CasterCache { grid: Arc::clone(grid), spec, max_range, caster: Arc::clone(&caster) });
    Ok(caster)
}

/// The beams that `select` names (`"all"`, `"stride"`, `"stride_ceil"`, `"sieve"`,
/// `"stride_sieve"`, `"sieve_cap"`) or lists (int indices).
fn selected_beams(
    scan: &LaserScan,
    select: &Bound<'_, PyAny>,
    d: f64,
    max_beams: usize,
    keep_max_range: bool,
) -> PyResult<Vec<usize>> {
    if let Ok(name) = select.extract::<String>() {
        let s = BeamSelection::from_name(&name, d, max_beams).py()?;
        return Ok(if keep_max_range { s.select_with_max_range(scan) } else { s.select(scan) });
    }
    let idx: Vec<i64> = select.extract().map_err(|_| {
        PyTypeError::new_err("`select` must be a selector name or a sequence of beam indices")
    })?;
    idx.iter()
        .map(|&k| {
            if k >= 0 && (k as usize) < scan.len() {
                Ok(k as usize)
            } else {
                Err(PyValueError::new_err(format!(
                    "`select`: beam index {k} out of range 0..{}",
                    scan.len()
                )))
            }
        })
        .collect()
}

/// Options of `log_likelihood` shared by both model classes.
struct Eval<'a, 'py> {
    scan: &'a LaserScan,
    poses: &'a Bound<'py, PyAny>,
    select: &'a Bound<'py, PyAny>,
    d: f64,
    max_beams: usize,
    weights: Option<PyReadonlyArray1<'py, f64>>,
    gamma: f64,
    sigma: f64,
    keep_max_range: bool,
}

/// Runs `model` over the poses with the selected beams (the distance filter first when
/// `select == "distance_filter"`); returns the log weights and the ray casts made.
fn evaluate(
    py: Python<'_>,
    model: &dyn ObservationModel,
    e: Eval<'_, '_>,
    filter_caster: impl FnOnce() -> PyResult<Arc<dyn RayCaster>>,
) -> PyResult<(Vec<f64>, u64)> {
    let (x, y, yaw) = poses_soa(e.poses, "poses")?;
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    let n = x.len();
    let is_filter = e.select.extract::<String>().is_ok_and(|s| s == "distance_filter");
    let mut rays = 0;
    let beams = if is_filter {
        let w: Vec<f64> = match &e.weights {
            Some(w) => w.as_array().iter().copied().collect(),
            None => vec![1.0; n],
        };
        let filter = sievemcl::sensor::DistanceFilter::new(
            sievemcl::sensor::DistanceFilterParams { gamma: e.gamma, sigma: e.sigma },
            filter_caster()?,
        )
        .py()?;
        let candidates = if e.keep_max_range {
            BeamSelection::All.select_with_max_range(e.scan)
        } else {
            BeamSelection::All.select(e.scan)
        };
        let (kept, r) = py.detach(|| filter.select(e.scan, &candidates, poses, &w)).py()?;
        rays += r;
        kept
    } else {
        selected_beams(e.scan, e.select, e.d, e.max_beams, e.keep_max_range)?
    };
    let mut out = vec![0.0; n];
    rays += py.detach(|| model.log_likelihoods(e.scan, &beams, poses, &mut out));
    Ok((out, rays))
}

/// The beam model (Probabilistic Robotics table 6.1; NOTES §2) with the η normalisers.
#[pyclass(name = "BeamModel", module = "sievemcl._core", frozen)]
pub struct PyBeamModel {
    pub params: BeamModelParams,
    pub combine: Combine,
    exact_normaliser: bool,
    cache: Mutex<Option<CasterCache>>,
}

impl PyBeamModel {
    fn from_params(params: BeamModelParams, combine: Combine, exact_normaliser: bool) -> Self {
        PyBeamModel { params, combine, exact_normaliser, cache: Mutex::new(None) }
    }

    fn model(
        &self,
        grid: &Arc<OccupancyGrid>,
        raycaster: Option<&Bound<'_, PyAny>>,
        max_range: f64,
    ) -> PyResult<BeamModel> {
        let caster = caster_for(&self.cache, grid, raycaster, max_range)?;
        let m = BeamModel::new(self.params, caster, self.combine).py()?;
        Ok(if self.exact_normaliser { m.with_normaliser(Normaliser::Exact) } else { m })
    }

    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        py: Python<'_>,
        grid: &PyOccupancyGrid,
        poses: &Bound<'_, PyAny>,
        scan: &PyLaserScan,
        select: &Bound<'_, PyAny>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'_, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, u64)> {
        let range = scan.inner.range_max();
        let model = self.model(&grid.inner, raycaster, range)?;
        let e = Eval {
            scan: &scan.inner,
            poses,
            select,
            d,
            max_beams,
            weights,
            gamma,
            sigma: self.params.sigma_hit,
            keep_max_range: true,
        };
        evaluate(py, &model, e, || Ok(Arc::clone(model.caster())))
    }
}

#[pymethods]
impl PyBeamModel {
    /// Mixture weights `z_hit, z_short, z_max, z_rand` (each in [0, 1], sum 1), `sigma_hit` [m]
    /// (> 0), `lambda_short` [1/m] (> 0); `combine`: `"product"` (temper · Σ ln p) or `"amcl"`
    /// (ln(1 + Σ p³)); `exact_normaliser`: evaluate η_hit with erfc per beam·particle instead of
    /// the per-scan table (relative error < 2e-4).
    #[new]
    #[pyo3(signature = (z_hit = 0.8, z_short = 0.1, z_max = 0.05, z_rand = 0.05, sigma_hit = 0.2, lambda_short = 0.1, combine = "product", temper = 1.0, exact_normaliser = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        z_hit: f64,
        z_short: f64,
        z_max: f64,
        z_rand: f64,
        sigma_hit: f64,
        lambda_short: f64,
        combine: &str,
        temper: f64,
        exact_normaliser: bool,
    ) -> PyResult<Self> {
        let params = BeamModelParams { z_hit, z_short, z_max, z_rand, sigma_hit, lambda_short };
        params.validate().py()?;
        Ok(Self::from_params(params, combine_rule(combine, temper)?, exact_normaliser))
    }

    /// Weight of the hit component [-].
    #[getter]
    fn z_hit(&self) -> f64 {
        self.params.z_hit
    }
    /// Weight of the short component [-].
    #[getter]
    fn z_short(&self) -> f64 {
        self.params.z_short
    }
    /// Weight of the max-range component [-].
    #[getter]
    fn z_max(&self) -> f64 {
        self.params.z_max
    }
    /// Weight of the random component [-].
    #[getter]
    fn z_rand(&self) -> f64 {
        self.params.z_rand
    }
    /// Std-dev of the hit Gaussian [m].
    #[getter]
    fn sigma_hit(&self) -> f64 {
        self.params.sigma_hit
    }
    /// Rate of the short exponential [1/m].
    #[getter]
    fn lambda_short(&self) -> f64 {
        self.params.lambda_short
    }
    /// The combination rule, `"product"` or `"amcl"`.
    #[getter]
    fn combine(&self) -> &'static str {
        combine_name(self.combine)
    }
    /// The tempering exponent of the product rule (1 for `"amcl"`).
    #[getter]
    fn temper(&self) -> f64 {
        combine_temper(self.combine)
    }

    /// The parameters as a dict (keyword arguments of the constructor).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let p = &self.params;
        for (k, v) in [
            ("z_hit", p.z_hit),
            ("z_short", p.z_short),
            ("z_max", p.z_max),
            ("z_rand", p.z_rand),
            ("sigma_hit", p.sigma_hit),
            ("lambda_short", p.lambda_short),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// p(z_k | x, m) for every beam, (M,) float64; NaN for invalid beams. `pose`: the base
    /// pose (x m, y m, yaw rad) in the map frame; the laser is at `pose ⊕ scan.base_from_laser`;
    /// expected ranges from `raycaster` (None: exact; a method name "exact", "bresenham",
    /// "raymarch", "lut"; or a `sievemcl.RayCaster`, whose method and obstacle policy are used)
    /// cast to `scan.range_max`; normalisers exact.
    #[pyo3(signature = (grid, pose, scan, raycaster = None))]
    fn beam_likelihoods<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        pose: (f64, f64, f64),
        scan: PyRef<'_, PyLaserScan>,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pose = one_pose(pose)?;
        let model = self.model(&grid.inner, raycaster, scan.inner.range_max())?;
        let scan = &scan.inner;
        let (ps, _) = py.detach(|| model.beam_likelihoods(scan, pose));
        Ok(PyArray1::from_vec(py, ps))
    }

    /// Log weights of the scan at each pose, (N,) float64 (see `Combine` in the Rust docs:
    /// `temper · Σ ln p_k` or `ln(1 + Σ p_k³)`). `poses`: (N, 3) float64 [x m, y m, yaw rad]
    /// base poses in the map frame. `select`: `"all"`, `"stride"` (`max_beams`),
    /// `"stride_ceil"`, `"sieve"` (`d` [m]), `"stride_sieve"`, `"sieve_cap"`,
    /// `"distance_filter"` (Fox et al. 1999 over `weights` (N,) — uniform if None — with
    /// threshold `gamma` and σ = `sigma_hit`), or a sequence of beam indices. Max-range
    /// readings are evaluated where the selector keeps them (not by the sieve).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = 30, weights = None, gamma = 0.99, raycaster = None))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'py, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self
            .log_likelihood_with_rays(
                py, grid, poses, scan, select, d, max_beams, weights, gamma, raycaster,
            )?
            .0)
    }

    /// As `log_likelihood`, also returning the ray casts made (int; the distance filter's
    /// included).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = 30, weights = None, gamma = 0.99, raycaster = None))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood_with_rays<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'py, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, u64)> {
        let all = pyo3::types::PyString::new(py, "all").into_any();
        let select = select.unwrap_or(&all);
        let (out, rays) =
            self.run(py, &grid, poses, &scan, select, d, max_beams, weights, gamma, raycaster)?;
        Ok((PyArray1::from_vec(py, out), rays))
    }

    fn __repr__(&self) -> String {
        let p = &self.params;
        format!(
            "BeamModel(z_hit={}, z_short={}, z_max={}, z_rand={}, sigma_hit={}, lambda_short={}, combine={:?}, temper={})",
            p.z_hit,
            p.z_short,
            p.z_max,
            p.z_rand,
            p.sigma_hit,
            p.lambda_short,
            combine_name(self.combine),
            combine_temper(self.combine)
        )
    }
}

/// The likelihood field (Probabilistic Robotics table 6.3; amcl `likelihood_field`).
#[pyclass(name = "LikelihoodFieldModel", module = "sievemcl._core", frozen)]
pub struct PyLikelihoodFieldModel {
    params: LikelihoodFieldParams,
    combine: Combine,
    field: Mutex<Option<(Arc<OccupancyGrid>, Arc<LikelihoodField>)>>,
    cache: Mutex<Option<CasterCache>>,
}

impl PyLikelihoodFieldModel {
    fn model(&self, grid: &Arc<OccupancyGrid>) -> PyResult<Arc<LikelihoodField>> {
        let mut guard = lock(&self.field);
        if let Some((g, m)) = guard.as_ref() {
            if Arc::ptr_eq(g, grid) {
                return Ok(Arc::clone(m));
            }
        }
        let m = Arc::new(LikelihoodField::new(grid, self.params, self.combine).py()?);
        *guard = Some((Arc::clone(grid), Arc::clone(&m)));
        Ok(m)
    }

    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        py: Python<'_>,
        grid: &PyOccupancyGrid,
        poses: &Bound<'_, PyAny>,
        scan: &PyLaserScan,
        select: &Bound<'_, PyAny>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'_, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, u64)> {
        let model = self.model(&grid.inner)?;
        let e = Eval {
            scan: &scan.inner,
            poses,
            select,
            d,
            max_beams,
            weights,
            gamma,
            sigma: self.params.sigma_hit,
            keep_max_range: false,
        };
        evaluate(py, model.as_ref(), e, || {
            caster_for(&self.cache, &grid.inner, raycaster, scan.inner.range_max())
        })
    }
}

#[pymethods]
impl PyLikelihoodFieldModel {
    /// `z_hit`, `z_rand` in [0, 1] (sum > 0), `sigma_hit` [m] > 0, `max_dist` [m] > 0 (ROS
    /// `laser_likelihood_max_dist`: the distance transform is truncated there; off-map end
    /// points count as this far); `unknown_is_obstacle` (amcl: False); `normalize_gaussian`
    /// (Thrun: True, amcl: False); `combine`, `temper` as for `BeamModel`.
    #[new]
    #[pyo3(signature = (z_hit = 0.5, z_rand = 0.5, sigma_hit = 0.2, max_dist = 2.0, combine = "product", temper = 1.0, unknown_is_obstacle = false, normalize_gaussian = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        z_hit: f64,
        z_rand: f64,
        sigma_hit: f64,
        max_dist: f64,
        combine: &str,
        temper: f64,
        unknown_is_obstacle: bool,
        normalize_gaussian: bool,
    ) -> PyResult<Self> {
        let params = LikelihoodFieldParams {
            z_hit,
            z_rand,
            sigma_hit,
            max_dist,
            unknown_is_obstacle,
            normalize_gaussian,
        };
        params.validate().py()?;
        Ok(PyLikelihoodFieldModel {
            params,
            combine: combine_rule(combine, temper)?,
            field: Mutex::new(None),
            cache: Mutex::new(None),
        })
    }

    /// Weight of the hit Gaussian [-].
    #[getter]
    fn z_hit(&self) -> f64 {
        self.params.z_hit
    }
    /// Weight of the random component [-].
    #[getter]
    fn z_rand(&self) -> f64 {
        self.params.z_rand
    }
    /// Std-dev of the hit Gaussian [m].
    #[getter]
    fn sigma_hit(&self) -> f64 {
        self.params.sigma_hit
    }
    /// Truncation of the distance transform [m] (ROS `laser_likelihood_max_dist`).
    #[getter]
    fn max_dist(&self) -> f64 {
        self.params.max_dist
    }
    /// The combination rule, `"product"` or `"amcl"`.
    #[getter]
    fn combine(&self) -> &'static str {
        combine_name(self.combine)
    }
    /// The tempering exponent of the product rule (1 for `"amcl"`).
    #[getter]
    fn temper(&self) -> f64 {
        combine_temper(self.combine)
    }

    /// p(z_k | x, m) for every beam, (M,) float64; NaN for max-range and invalid beams (this
    /// model skips them). `pose`: base pose (x m, y m, yaw rad) in the map frame.
    /// `raycaster` is accepted for symmetry with `BeamModel` and unused (no ray casting).
    #[pyo3(signature = (grid, pose, scan, raycaster = None))]
    fn beam_likelihoods<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        pose: (f64, f64, f64),
        scan: PyRef<'_, PyLaserScan>,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let _ = raycaster;
        let pose = one_pose(pose)?;
        let model = self.model(&grid.inner)?;
        let scan = &scan.inner;
        let ps = py.detach(|| model.beam_likelihoods(scan, pose));
        Ok(PyArray1::from_vec(py, ps))
    }

    /// Log weights of the scan at each pose, (N,) float64; arguments as
    /// `BeamModel.log_likelihood` (`raycaster` is used by `select="distance_filter"` only).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = 30, weights = None, gamma = 0.99, raycaster = None))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'py, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self
            .log_likelihood_with_rays(
                py, grid, poses, scan, select, d, max_beams, weights, gamma, raycaster,
            )?
            .0)
    }

    /// As `log_likelihood`, also returning the ray casts made (0 unless the distance filter
    /// ran).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = 30, weights = None, gamma = 0.99, raycaster = None))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood_with_rays<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'py, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, u64)> {
        let all = pyo3::types::PyString::new(py, "all").into_any();
        let select = select.unwrap_or(&all);
        let (out, rays) =
            self.run(py, &grid, poses, &scan, select, d, max_beams, weights, gamma, raycaster)?;
        Ok((PyArray1::from_vec(py, out), rays))
    }

    fn __repr__(&self) -> String {
        let p = &self.params;
        format!(
            "LikelihoodFieldModel(z_hit={}, z_rand={}, sigma_hit={}, max_dist={}, combine={:?}, temper={})",
            p.z_hit,
            p.z_rand,
            p.sigma_hit,
            p.max_dist,
            combine_name(self.combine),
            combine_temper(self.combine)
        )
    }
}

/// `LikelihoodFieldProb` with amcl's convergence flag fixed, as an `ObservationModel`.
struct Gated<'a> {
    model: &'a LikelihoodFieldProb,
    converged: bool,
}

impl ObservationModel for Gated<'_> {
    fn log_likelihoods(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        out: &mut [f64],
    ) -> u64 {
        self.model.log_likelihoods_converged(scan, beams, poses, self.converged, out)
    }
}

/// ROS amcl's `likelihood_field_prob`: the likelihood field as a product (Σ ln p) with amcl's
/// beam skipping.
#[pyclass(name = "LikelihoodFieldProbModel", module = "sievemcl._core", frozen)]
pub struct PyLikelihoodFieldProbModel {
    params: LikelihoodFieldProbParams,
    field: Mutex<Option<(Arc<OccupancyGrid>, Arc<LikelihoodFieldProb>)>>,
    cache: Mutex<Option<CasterCache>>,
}

impl PyLikelihoodFieldProbModel {
    fn model(&self, grid: &Arc<OccupancyGrid>) -> PyResult<Arc<LikelihoodFieldProb>> {
        let mut guard = lock(&self.field);
        if let Some((g, m)) = guard.as_ref() {
            if Arc::ptr_eq(g, grid) {
                return Ok(Arc::clone(m));
            }
        }
        let m = Arc::new(LikelihoodFieldProb::new(grid, self.params, Combine::PRODUCT).py()?);
        *guard = Some((Arc::clone(grid), Arc::clone(&m)));
        Ok(m)
    }
}

#[pymethods]
impl PyLikelihoodFieldProbModel {
    /// The likelihood field's parameters as for `LikelihoodFieldModel` (amcl's rule is the
    /// product, so there is no `combine`), and amcl's beam skipping: `do_beamskip` (off by
    /// default, as amcl), `beam_skip_distance` [m] > 0, `beam_skip_threshold` and
    /// `beam_skip_error_threshold` in [0, 1] (ROS keys and defaults).
    #[new]
    #[pyo3(signature = (z_hit = 0.5, z_rand = 0.5, sigma_hit = 0.2, max_dist = 2.0, do_beamskip = false, beam_skip_distance = 0.5, beam_skip_threshold = 0.3, beam_skip_error_threshold = 0.9, unknown_is_obstacle = false, normalize_gaussian = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        z_hit: f64,
        z_rand: f64,
        sigma_hit: f64,
        max_dist: f64,
        do_beamskip: bool,
        beam_skip_distance: f64,
        beam_skip_threshold: f64,
        beam_skip_error_threshold: f64,
        unknown_is_obstacle: bool,
        normalize_gaussian: bool,
    ) -> PyResult<Self> {
        let params = LikelihoodFieldProbParams {
            field: LikelihoodFieldParams {
                z_hit,
                z_rand,
                sigma_hit,
                max_dist,
                unknown_is_obstacle,
                normalize_gaussian,
            },
            do_beamskip,
            beam_skip_distance,
            beam_skip_threshold,
            beam_skip_error_threshold,
        };
        params.validate().py()?;
        Ok(PyLikelihoodFieldProbModel { params, field: Mutex::new(None), cache: Mutex::new(None) })
    }

    /// Weight of the hit Gaussian [-].
    #[getter]
    fn z_hit(&self) -> f64 {
        self.params.field.z_hit
    }
    /// Weight of the random component [-].
    #[getter]
    fn z_rand(&self) -> f64 {
        self.params.field.z_rand
    }
    /// Std-dev of the hit Gaussian [m].
    #[getter]
    fn sigma_hit(&self) -> f64 {
        self.params.field.sigma_hit
    }
    /// Truncation of the distance transform [m] (ROS `laser_likelihood_max_dist`).
    #[getter]
    fn max_dist(&self) -> f64 {
        self.params.field.max_dist
    }
    /// Whether beam skipping is on (ROS `do_beamskip`).
    #[getter]
    fn do_beamskip(&self) -> bool {
        self.params.do_beamskip
    }
    /// End points closer than this to an obstacle agree with the map [m].
    #[getter]
    fn beam_skip_distance(&self) -> f64 {
        self.params.beam_skip_distance
    }
    /// Fraction of agreeing particles above which a beam is integrated [-].
    #[getter]
    fn beam_skip_threshold(&self) -> f64 {
        self.params.beam_skip_threshold
    }
    /// Fraction of skipped beams from which every beam is integrated again [-].
    #[getter]
    fn beam_skip_error_threshold(&self) -> f64 {
        self.params.beam_skip_error_threshold
    }

    /// p(z_k | x, m) for every beam, (M,) float64; NaN for max-range and invalid beams.
    /// `pose`: base pose (x m, y m, yaw rad) in the map frame. `raycaster` is unused.
    #[pyo3(signature = (grid, pose, scan, raycaster = None))]
    fn beam_likelihoods<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        pose: (f64, f64, f64),
        scan: PyRef<'_, PyLaserScan>,
        raycaster: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let _ = raycaster;
        let pose = one_pose(pose)?;
        let model = self.model(&grid.inner)?;
        let scan = &scan.inner;
        let ps = py.detach(|| model.beam_likelihoods(scan, pose));
        Ok(PyArray1::from_vec(py, ps))
    }

    /// The beams (int64, ascending) that beam skipping integrates for the particles `poses`
    /// out of the selection `select` (as in `log_likelihood`): every valid selected beam when
    /// `do_beamskip` is off or `converged` is False (amcl skips beams only once the filter
    /// has converged).
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = 30, converged = true))]
    #[allow(clippy::too_many_arguments)]
    fn integrated_beams<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: usize,
        converged: bool,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let model = self.model(&grid.inner)?;
        let all = pyo3::types::PyString::new(py, "all").into_any();
        let beams = selected_beams(&scan.inner, select.unwrap_or(&all), d, max_beams, false)?;
        let (x, y, yaw) = poses_soa(poses, "poses")?;
        let slice = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let scan = &scan.inner;
        let kept = py.detach(|| model.integrated_beams(scan, &beams, slice, converged));
        Ok(PyArray1::from_vec(py, kept.into_iter().map(|k| k as i64).collect()))
    }

    /// Log weights of the scan at each pose, (N,) float64; `select`, `d`, `max_beams`,
    /// `weights`, `gamma`, `raycaster` as `BeamModel.log_likelihood`; beam skipping (when on)
    /// runs over these particles if `converged`.
    #[pyo3(signature = (grid, poses, scan, select = None, d = 0.7, max_beams = 30, weights = None, gamma = 0.99, raycaster = None, converged = true))]
    #[allow(clippy::too_many_arguments)]
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        grid: PyRef<'_, PyOccupancyGrid>,
        poses: &Bound<'py, PyAny>,
        scan: PyRef<'_, PyLaserScan>,
        select: Option<&Bound<'py, PyAny>>,
        d: f64,
        max_beams: usize,
        weights: Option<PyReadonlyArray1<'py, f64>>,
        gamma: f64,
        raycaster: Option<&Bound<'_, PyAny>>,
        converged: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let model = self.model(&grid.inner)?;
        let all = pyo3::types::PyString::new(py, "all").into_any();
        let e = Eval {
            scan: &scan.inner,
            poses,
            select: select.unwrap_or(&all),
            d,
            max_beams,
            weights,
            gamma,
            sigma: self.params.field.sigma_hit,
            keep_max_range: false,
        };
        let gated = Gated { model: model.as_ref(), converged };
        let (out, _) = evaluate(py, &gated, e, || {
            caster_for(&self.cache, &grid.inner, raycaster, scan.inner.range_max())
        })?;
        Ok(PyArray1::from_vec(py, out))
    }

    fn __repr__(&self) -> String {
        let p = &self.params;
        let f = &p.field;
        format!(
            "LikelihoodFieldProbModel(z_hit={}, z_rand={}, sigma_hit={}, max_dist={}, do_beamskip={}, beam_skip_distance={}, beam_skip_threshold={}, beam_skip_error_threshold={})",
            f.z_hit,
            f.z_rand,
            f.sigma_hit,
            f.max_dist,
            if p.do_beamskip { "True" } else { "False" },
            p.beam_skip_distance,
            p.beam_skip_threshold,
            p.beam_skip_error_threshold
        )
    }
}

/// Beam indices (int64, ascending) chosen by a particle-independent selector: `"all"`,
/// `"stride"` (amcl's `max_beams` rule), `"stride_ceil"` (amcl likelihood_field_prob's),
/// `"sieve"` (paper eq. 13, distance `d` [m]), `"stride_sieve"`, `"sieve_cap"`. Only valid
/// beams unless `keep_max_range` (then max-range readings pass where the selector keeps them).
#[pyfunction]
#[pyo3(signature = (scan, method = "sieve", d = 0.7, max_beams = 30, keep_max_range = false))]
fn select_beams<'py>(
    py: Python<'py>,
    scan: PyRef<'_, PyLaserScan>,
    method: &str,
    d: f64,
    max_beams: usize,
    keep_max_range: bool,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let s = BeamSelection::from_name(method, d, max_beams).py()?;
    let idx =
        if keep_max_range { s.select_with_max_range(&scan.inner) } else { s.select(&scan.inner) };
    Ok(PyArray1::from_vec(py, idx.into_iter().map(|k| k as i64).collect()))
}

fn scans_of(scans: &Bound<'_, PyAny>) -> PyResult<Vec<LaserScan>> {
    let list: Vec<PyRef<'_, PyLaserScan>> = scans
        .extract()
        .map_err(|_| PyTypeError::new_err("`scans` must be a sequence of LaserScan"))?;
    Ok(list.iter().map(|s| s.inner.clone()).collect())
}

fn pose_list(poses: &Bound<'_, PyAny>) -> PyResult<Vec<Pose2>> {
    let (x, y, yaw) = poses_soa(poses, "poses")?;
    Ok((0..x.len()).map(|i| Pose2::new(x[i], y[i], yaw[i])).collect())
}

/// Learns the beam model's parameters from `scans` taken at the known base poses `poses`
/// ((S, 3) float64, map frame) by EM (Probabilistic Robotics table 6.2, with the η
/// normalisers and an exact truncated-exponential M-step for `lambda_short`); expected ranges
/// from `raycaster` (default "exact"). Returns a `BeamModel` with `combine="product"`.
#[pyfunction]
#[pyo3(signature = (grid, scans, poses, raycaster = None, max_iterations = 500, tolerance = 1e-7))]
fn learn_beam_model_py(
    py: Python<'_>,
    grid: PyRef<'_, PyOccupancyGrid>,
    scans: &Bound<'_, PyAny>,
    poses: &Bound<'_, PyAny>,
    raycaster: Option<&Bound<'_, PyAny>>,
    max_iterations: usize,
    tolerance: f64,
) -> PyResult<PyBeamModel> {
    let scans = scans_of(scans)?;
    let poses = pose_list(poses)?;
    let range = scans.iter().map(|s| s.range_max()).fold(0.0, f64::max);
    let cache = Mutex::new(None);
    if scans.is_empty() {
        return Err(PyValueError::new_err("`scans` must not be empty"));
    }
    let caster = caster_for(&cache, &grid.inner, raycaster, range)?;
    let options = EmOptions { max_iterations, tolerance, ..EmOptions::default() };
    let r = py.detach(|| learn_beam_model(caster.as_ref(), &scans, &poses, &options)).py()?;
    Ok(PyBeamModel::from_params(r.params, Combine::PRODUCT, false))
}

/// The paper's Fig. 3 analysis: the log-likelihood of every scan at every candidate pose and
/// the log of the ratio of its first to its second peak, for each sieve distance in `d`.
///
/// Returns a dict: `d` (D,) float64; `log_likelihood` (D, S, P) float64; `first` (D, S) int64
/// (argmax pose); `second` (D, S) int64 (best pose farther than `min_separation` [m] from the
/// first, −1 if none); `log_ratio` (D, S) float64, `ℓ[first] − ℓ[second]` (NaN if none).
/// `model`: a `BeamModel` (default: default parameters) or `LikelihoodFieldModel`.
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
    raycaster: Option<&Bound<'_, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let ds: Vec<f64> = match d {
        None => vec![0.0],
        Some(v) => match v.extract::<f64>() {
            Ok(x) => vec![x],
            Err(_) => v.extract().map_err(|_| {
                PyTypeError::new_err("`d` must be a float or a sequence of floats [m]")
            })?,
        },
    };
    let scans = scans_of(scans)?;
    let poses = pose_list(poses)?;
    if scans.is_empty() {
        return Err(PyValueError::new_err("`scans` must not be empty"));
    }
    let range = scans.iter().map(|s| s.range_max()).fold(0.0, f64::max);
    let default_model;
    let obs: Box<dyn ObservationModel> = match model {
        None => {
            default_model =
                PyBeamModel::from_params(BeamModelParams::default(), Combine::PRODUCT, false);
            Box::new(default_model.model(&grid.inner, raycaster, range)?)
        }
        Some(m) => {
            if let Ok(b) = m.cast::<PyBeamModel>() {
                Box::new(b.get().model(&grid.inner, raycaster, range)?)
            } else if let Ok(l) = m.cast::<PyLikelihoodFieldModel>() {
                Box::new(l.get().model(&grid.inner)?)
            } else if let Ok(l) = m.cast::<PyLikelihoodFieldProbModel>() {
                Box::new(l.get().model(&grid.inner)?)
            } else {
                return Err(PyTypeError::new_err(
                    "`model` must be a BeamModel, LikelihoodFieldModel or LikelihoodFieldProbModel",
                ));
            }
        }
    };
    let (s_n, p_n) = (scans.len(), poses.len());
    let mut ll = Vec::with_capacity(ds.len() * s_n * p_n);
    let (mut first, mut second, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for &dv in &ds {
        let sel = BeamSelection::sieve(dv).py()?;
        let a =
            py.detach(|| peak_ratio(obs.as_ref(), &scans, &poses, &sel, min_separation)).py()?;
        ll.extend_from_slice(&a.log_likelihoods);
        first.extend(a.first.iter().map(|&i| i as i64));
        second.extend(a.second.iter().map(|s| s.map_or(-1, |i| i as i64)));
        ratio.extend_from_slice(&a.log_peak_ratio);
    }
    let shape_err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLaserScan>()?;
    m.add_class::<PyBeamModel>()?;
    m.add_class::<PyLikelihoodFieldModel>()?;
    m.add_class::<PyLikelihoodFieldProbModel>()?;
    m.add_function(wrap_pyfunction!(select_beams, m)?)?;
    let f = wrap_pyfunction!(learn_beam_model_py, m)?;
    m.add("learn_beam_model", f)?;
    let f = wrap_pyfunction!(peak_ratio_py, m)?;
    m.add("peak_ratio", f)?;
    Ok(())
}
