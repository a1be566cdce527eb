//! Bindings of the core `sim` module: `SimWorld`, `SimPath`, `SimLog` and `simulate`.
//!
//! Worlds arrive as plain geometry: a list of dicts, one per object (the YAML parsing and its
//! file-level error messages live in Python, `sievemcl/sim/worldfile.py`).

use std::sync::Arc;

use numpy::ndarray::{Array2, Array3};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sievemcl::config::NamedEnum;
use sievemcl::sim::{
    map_from_log as core_map_from_log, simulate as core_simulate, Kidnap, LaserConfig,
    MappingConfig, Motion, MotionMode, Object, OdometryNoise, Path, PathMode, Shape, SimConfig,
    SimLog, World,
};
use sievemcl::{Error, Pose2};

use crate::errors::{to_py, IntoPyResult};
use crate::gil::detach;
use crate::map::PyOccupancyGrid;
use crate::sensor::PyLaserScan;

fn world_err(object: Option<usize>, field: &str, reason: impl Into<String>) -> PyErr {
    to_py(Error::World { object, field: field.to_string(), reason: reason.into() })
}

/// Reads `d[key]` as `T`, or `default` if absent (`None` default: the key is required).
fn get<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    i: usize,
    key: &str,
    default: Option<T>,
) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v.extract::<T>().map_err(|e| {
            let e: PyErr = e.into();
            world_err(Some(i), key, format!("{}", e))
        }),
        _ => default.ok_or_else(|| world_err(Some(i), key, "is required")),
    }
}

use pyo3::conversion::FromPyObjectOwned;

/// `[x, y]` from any 2-sequence of numbers (lists from YAML included).
fn pair(i: usize, key: &str, v: Vec<f64>) -> PyResult<(f64, f64)> {
    match v.as_slice() {
        [x, y] => Ok((*x, *y)),
        _ => Err(world_err(Some(i), key, format!("expected [x, y], got {} numbers", v.len()))),
    }
}

fn get_point(d: &Bound<'_, PyDict>, i: usize, key: &str) -> PyResult<(f64, f64)> {
    pair(i, key, get::<Vec<f64>>(d, i, key, None)?)
}

fn get_points(d: &Bound<'_, PyDict>, i: usize, key: &str) -> PyResult<Vec<(f64, f64)>> {
    get::<Vec<Vec<f64>>>(d, i, key, None)?.into_iter().map(|p| pair(i, key, p)).collect()
}

/// A name of a core enumeration, or an error listing the names (`what` for the message).
fn named<T: NamedEnum>(s: &str, err: impl FnOnce(String) -> PyErr) -> PyResult<T> {
    T::from_name(s).ok_or_else(|| {
        let names: Vec<String> = T::names().iter().map(|n| format!("'{n}'")).collect();
        err(format!("expected one of {}, got {s:?}", names.join(", ")))
    })
}

fn parse_mode(i: usize, s: &str) -> PyResult<MotionMode> {
    named(s, |m| world_err(Some(i), "motion.mode", m))
}

fn parse_object(i: usize, item: &Bound<'_, PyAny>) -> PyResult<Object> {
    let d = item.cast::<PyDict>().map_err(|_| world_err(Some(i), "object", "must be a mapping"))?;
    let kind: String = get(d, i, "type", None)?;
    let shape = match kind.as_str() {
        "rectangle" => Shape::Rectangle {
            center: get_point(d, i, "center")?,
            size: get_point(d, i, "size")?,
            yaw: get(d, i, "yaw", Some(0.0))?,
        },
        "circle" => {
            Shape::Circle { center: get_point(d, i, "center")?, radius: get(d, i, "radius", None)? }
        }
        "polygon" => Shape::Polygon { points: get_points(d, i, "points")? },
        "wall" => Shape::Wall {
            points: get_points(d, i, "points")?,
            thickness: get(d, i, "thickness", None)?,
        },
        other => {
            return Err(world_err(
                Some(i),
                "type",
                format!("expected 'rectangle', 'circle', 'polygon' or 'wall', got {other:?}"),
            ))
        }
    };
    let modeled: bool = get(d, i, "modeled", Some(true))?;
    let motion = match d.get_item("motion")? {
        Some(m) if !m.is_none() => {
            let md = m
                .cast::<PyDict>()
                .map_err(|_| world_err(Some(i), "motion", "must be a mapping"))?;
            let sub = |k: &str| format!("motion.{k}");
            let waypoints = get_points(md, i, "waypoints").map_err(|_| {
                world_err(Some(i), &sub("waypoints"), "a list of [x, y] points is required")
            })?;
            let speed: f64 = get(md, i, "speed", None)
                .map_err(|_| world_err(Some(i), &sub("speed"), "a number is required"))?;
            let mode: String = get(md, i, "mode", Some("back-and-forth".to_string()))?;
            let start_offset: f64 = get(md, i, "start_offset", Some(0.0))?;
            Some(Motion { waypoints, speed, mode: parse_mode(i, &mode)?, start_offset })
        }
        _ => None,
    };
    Ok(Object { shape, modeled, motion })
}

fn object_to_dict<'py>(py: Python<'py>, o: &Object) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match &o.shape {
        Shape::Rectangle { center, size, yaw } => {
            d.set_item("type", "rectangle")?;
            d.set_item("center", [center.0, center.1])?;
            d.set_item("size", [size.0, size.1])?;
            d.set_item("yaw", *yaw)?;
        }
        Shape::Circle { center, radius } => {
            d.set_item("type", "circle")?;
            d.set_item("center", [center.0, center.1])?;
            d.set_item("radius", *radius)?;
        }
        Shape::Polygon { points } => {
            d.set_item("type", "polygon")?;
            d.set_item("points", points.iter().map(|p| [p.0, p.1]).collect::<Vec<_>>())?;
        }
        Shape::Wall { points, thickness } => {
            d.set_item("type", "wall")?;
            d.set_item("points", points.iter().map(|p| [p.0, p.1]).collect::<Vec<_>>())?;
            d.set_item("thickness", *thickness)?;
        }
    }
    d.set_item("modeled", o.modeled)?;
    if let Some(m) = &o.motion {
        let md = PyDict::new(py);
        md.set_item("waypoints", m.waypoints.iter().map(|p| [p.0, p.1]).collect::<Vec<_>>())?;
        md.set_item("speed", m.speed)?;
        md.set_item("mode", m.mode.name())?;
        md.set_item("start_offset", m.start_offset)?;
        d.set_item("motion", md)?;
    } else {
        d.set_item("motion", py.None())?;
    }
    Ok(d)
}

/// An (N, 2) float64 array of points [m] from any array-like; `what` names it in errors.
fn points_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<(f64, f64)>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
        to_py(Error::arg(what, format!("expected an (N, 2) array of numbers: {e}")))
    })?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(to_py(Error::arg(what, format!("expected shape (N, 2), got {shape:?}"))));
    }
    let a: numpy::PyReadonlyArray2<'_, f64> = arr.extract()?;
    Ok(a.as_array().rows().into_iter().map(|r| (r[0], r[1])).collect())
}

fn pose_tuple(p: &Pose2) -> (f64, f64, f64) {
    (p.x, p.y, p.yaw)
}

fn poses_array<'py>(py: Python<'py>, poses: &[Pose2]) -> Bound<'py, PyArray2<f64>> {
    let mut a = Array2::<f64>::zeros((poses.len(), 3));
    for (mut row, p) in a.rows_mut().into_iter().zip(poses) {
        row[0] = p.x;
        row[1] = p.y;
        row[2] = p.yaw;
    }
    PyArray2::from_owned_array(py, a)
}

/// A simulated world: vector geometry (walls, polygons, rectangles, circles) with `modeled`
/// flags and motions, optionally on top of an occupancy grid's occupied cells as exact squares.
#[pyclass(name = "SimWorld", module = "sievemcl._core", frozen)]
pub struct PySimWorld {
    pub inner: Arc<World>,
}

#[pymethods]
impl PySimWorld {
    /// `objects`: list of dicts, one per object: `type` ('rectangle' with `center`, `size`,
    /// `yaw`; 'circle' with `center`, `radius`; 'polygon' with `points`; 'wall' with `points`,
    /// `thickness`), `modeled` (bool, default True), `motion` (None or a dict with `waypoints`,
    /// `speed` [m/s], `mode` 'back-and-forth' | 'loop', `start_offset` [m]); lengths in metres.
    #[new]
    #[pyo3(signature = (name, objects, base_map = None, interior_point = None, home = None))]
    fn new(
        name: String,
        objects: &Bound<'_, PyList>,
        base_map: Option<PyRef<'_, PyOccupancyGrid>>,
        interior_point: Option<(f64, f64)>,
        home: Option<(f64, f64, f64)>,
    ) -> PyResult<Self> {
        let objs = objects
            .iter()
            .enumerate()
            .map(|(i, o)| parse_object(i, &o))
            .collect::<PyResult<Vec<_>>>()?;
        let mut w = match base_map {
            Some(g) => World::from_grid(name, g.inner.clone(), objs),
            None => World::new(name, objs),
        }
        .py()?;
        if let Some(p) = interior_point {
            w = w.with_interior_point(p).py()?;
        }
        if let Some((x, y, yaw)) = home {
            w = w.with_home(Pose2::new(x, y, yaw)).py()?;
        }
        Ok(PySimWorld { inner: Arc::new(w) })
    }

    /// A built-in world: 'paper-empty', 'paper-static' or 'paper-moving'.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Ok(PySimWorld { inner: Arc::new(World::builtin(name).py()?) })
    }

    /// Names of the built-in worlds.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        World::BUILTIN.to_vec()
    }

    /// The world's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// The objects as dicts (the form the constructor takes).
    fn objects<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for o in self.inner.objects() {
            l.append(object_to_dict(py, o)?)?;
        }
        Ok(l)
    }

    /// Free point (x, y) [m] whose 4-connected free region stays free in the raster.
    #[getter]
    fn interior_point(&self) -> Option<(f64, f64)> {
        self.inner.interior_point()
    }

    /// Pose (x, y, yaw) of the `static` path.
    #[getter]
    fn home(&self) -> Option<(f64, f64, f64)> {
        self.inner.home().map(|p| pose_tuple(&p))
    }

    /// The base occupancy grid (for a world built from one).
    #[getter]
    fn base_map(&self) -> Option<PyOccupancyGrid> {
        self.inner.base_grid().map(|g| PyOccupancyGrid { inner: g.clone() })
    }

    /// The modeled geometry rasterised at `resolution` [m]: cell centre inside ⇒ occupied.
    fn rasterize(&self, py: Python<'_>, resolution: f64) -> PyResult<PyOccupancyGrid> {
        let w = self.inner.clone();
        let g = detach(py, move || w.rasterize(resolution)).py()?;
        Ok(PyOccupancyGrid { inner: Arc::new(g) })
    }

    /// Exact ranges [m] from map-frame points along headings at time `t` [s]: `x`, `y`, `theta`
    /// (N,) float64; NaN where nothing is hit within `max_range`. An origin inside an object
    /// raises WorldError naming it.
    #[pyo3(signature = (x, y, theta, max_range, t = 0.0))]
    fn cast<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'_, f64>,
        y: PyReadonlyArray1<'_, f64>,
        theta: PyReadonlyArray1<'_, f64>,
        max_range: f64,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, y, th) = (x.as_slice()?, y.as_slice()?, theta.as_slice()?);
        if x.len() != y.len() || x.len() != th.len() {
            return Err(to_py(Error::arg("x, y, theta", "must have the same length")));
        }
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(to_py(Error::arg(
                "max_range",
                format!("must be finite and > 0, got {max_range}"),
            )));
        }
        let at = self.inner.at(t);
        let mut out = Vec::with_capacity(x.len());
        for k in 0..x.len() {
            out.push(at.ray(x[k], y[k], th[k], max_range).py()?.unwrap_or(f64::NAN));
        }
        Ok(PyArray1::from_vec(py, out))
    }

    /// Reference points of every object at time `t` [s], (N, 2) float64.
    #[pyo3(signature = (t = 0.0))]
    fn object_positions<'py>(&self, py: Python<'py>, t: f64) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.at(t).object_positions();
        let mut a = Array2::<f64>::zeros((p.len(), 2));
        for (k, q) in p.iter().enumerate() {
            a[[k, 0]] = q.0;
            a[[k, 1]] = q.1;
        }
        PyArray2::from_owned_array(py, a)
    }

    fn __repr__(&self) -> String {
        format!(
            "SimWorld(name={:?}, objects={}, base_map={})",
            self.inner.name(),
            self.inner.objects().len(),
            self.inner.base_grid().is_some()
        )
    }
}

/// A path for the simulated robot: a polyline (once, loop or back-and-forth) or a fixed pose.
#[pyclass(name = "SimPath", module = "sievemcl._core", frozen)]
pub struct PySimPath {
    pub inner: Path,
}

#[pymethods]
impl PySimPath {
    /// A built-in path for `world`: 'figure8', 'c-shape' (the paper's room) or 'static'.
    #[staticmethod]
    fn builtin(name: &str, world: &PySimWorld) -> PyResult<Self> {
        Ok(PySimPath { inner: Path::builtin(name, &world.inner).py()? })
    }

    /// Names of the built-in paths.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        Path::BUILTIN.to_vec()
    }

    /// A polyline through `points`, (N, 2) [m]; `mode` 'once', 'loop' or 'back-and-forth'.
    #[staticmethod]
    #[pyo3(signature = (points, mode = "once"))]
    fn waypoints(points: &Bound<'_, PyAny>, mode: &str) -> PyResult<Self> {
        let points = points_arg(points, "points")?;
        let mode: PathMode = named(mode, |m| to_py(Error::config("path.mode", m)))?;
        Ok(PySimPath { inner: Path::waypoints(points, mode).py()? })
    }

    /// Standing still at `pose` (x, y, yaw).
    #[staticmethod]
    fn stationary(pose: (f64, f64, f64)) -> PyResult<Self> {
        Ok(PySimPath { inner: Path::stationary(Pose2::new(pose.0, pose.1, pose.2)).py()? })
    }

    /// The polyline, (N, 2) float64 [m] (a loop repeats its first point; empty when stationary).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.points();
        let mut a = Array2::<f64>::zeros((p.len(), 2));
        for (k, q) in p.iter().enumerate() {
            a[[k, 0]] = q.0;
            a[[k, 1]] = q.1;
        }
        PyArray2::from_owned_array(py, a)
    }

    /// 'once', 'loop', 'back-and-forth', or 'static'.
    #[getter]
    fn mode(&self) -> &'static str {
        match self.inner.mode() {
            None => "static",
            Some(m) => m.name(),
        }
    }

    /// Start pose (x, y, yaw).
    #[getter]
    fn start_pose(&self) -> (f64, f64, f64) {
        pose_tuple(&self.inner.start_pose())
    }

    /// Polyline length [m].
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length()
    }

    /// Distances [m] from points `xy` (N, 2) to the path, (N,) float64.
    fn distance_to<'py>(
        &self,
        py: Python<'py>,
        xy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let xy = points_arg(xy, "xy")?;
        Ok(PyArray1::from_vec(py, xy.iter().map(|p| self.inner.distance_to(p.0, p.1)).collect()))
    }

    fn __repr__(&self) -> String {
        format!("SimPath(mode={:?}, length={:.3})", self.mode(), self.inner.length())
    }
}

/// The in-memory record of one simulation run.
#[pyclass(name = "SimLog", module = "sievemcl._core", frozen)]
pub struct PySimLog {
    pub inner: Arc<SimLog>,
}

#[pymethods]
impl PySimLog {
    /// Scan times [s], (T,) float64.
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.times)
    }
    /// Ground truth map_from_base at each scan, (T, 3) float64 [x m, y m, yaw rad], map frame.
    #[getter]
    fn true_poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        poses_array(py, &self.inner.true_poses)
    }
    /// Odometry odom_from_base at each scan, (T, 3) float64, odom frame (identity at t = 0).
    #[getter]
    fn odom_poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        poses_array(py, &self.inner.odom_poses)
    }
    /// Ranges [m], (T, M) float32.
    #[getter]
    fn ranges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let a =
            Array2::from_shape_vec((self.inner.len(), self.inner.beams), self.inner.ranges.clone())
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, a))
    }
    /// Odometry sample times [s], (K,) float64 (a superset of `times`).
    #[getter]
    fn odom_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.odom_times)
    }
    /// odom_from_base at every odometry sample, (K, 3) float64.
    #[getter]
    fn odom_stream<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        poses_array(py, &self.inner.odom_stream)
    }
    /// Ground truth map_from_base at every odometry sample, (K, 3) float64.
    #[getter]
    fn true_stream<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        poses_array(py, &self.inner.true_stream)
    }
    /// Reference point of every world object at each scan, (T, N, 2) float64 [m], map frame.
    #[getter]
    fn object_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (t, n) = (self.inner.len(), self.inner.objects);
        let flat: Vec<f64> = self.inner.object_positions.iter().flat_map(|p| [p.0, p.1]).collect();
        let a = Array3::from_shape_vec((t, n, 2), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(PyArray3::from_owned_array(py, a))
    }
    /// The localizer's map (the modeled geometry rasterised).
    #[getter]
    fn map(&self) -> PyOccupancyGrid {
        PyOccupancyGrid { inner: Arc::new(self.inner.map.clone()) }
    }
    /// Angle of beam 0 in the laser frame [rad].
    #[getter]
    fn angle_min(&self) -> f64 {
        self.inner.laser.angle_min()
    }
    /// Angle step [rad].
    #[getter]
    fn angle_increment(&self) -> f64 {
        self.inner.laser.angle_increment()
    }
    /// Shortest valid reading [m].
    #[getter]
    fn range_min(&self) -> f64 {
        self.inner.laser.range_min
    }
    /// Max-range reading [m].
    #[getter]
    fn range_max(&self) -> f64 {
        self.inner.laser.range_max
    }
    /// The laser's pose (x, y, yaw) in base_link.
    #[getter]
    fn base_from_laser(&self) -> (f64, f64, f64) {
        pose_tuple(&self.inner.laser.base_from_laser)
    }
    /// Scan `i` as a LaserScan.
    fn scan(&self, i: isize) -> PyResult<PyLaserScan> {
        let n = self.inner.len() as isize;
        let k = if i < 0 { i + n } else { i };
        if k < 0 || k >= n {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "scan {i} out of range for a log of {n} scans"
            )));
        }
        Ok(PyLaserScan { inner: self.inner.scan(k as usize).py()? })
    }
    fn __len__(&self) -> usize {
        self.inner.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "SimLog(scans={}, beams={}, objects={})",
            self.inner.len(),
            self.inner.beams,
            self.inner.objects
        )
    }
}

/// The simulator's configuration as keyword arguments: `SimConfig::default()` for the keys
/// not given (see `sievemcl.sim.simulate` for units).
#[derive(Default)]
struct SimKwargs {
    speed: Option<f64>,
    max_angular_speed: Option<f64>,
    lookahead: Option<f64>,
    control_rate: Option<f64>,
    odom_rate: Option<f64>,
    scan_rate: Option<f64>,
    odom_alphas: Option<(f64, f64, f64, f64)>,
    robot_radius: Option<f64>,
    map_resolution: Option<f64>,
    laser_fov: Option<f64>,
    laser_beams: Option<usize>,
    laser_range_min: Option<f64>,
    laser_range_max: Option<f64>,
    base_from_laser: Option<(f64, f64, f64)>,
    laser_sigma: Option<f64>,
    laser_p_dropout: Option<f64>,
    laser_p_short: Option<f64>,
    laser_lambda_short: Option<f64>,
    kidnap_time: Option<f64>,
    kidnap_pose: Option<(f64, f64, f64)>,
}

/// The keyword names of `simulate`.
const SIM_KEYS: &[&str] = &[
    "speed",
    "max_angular_speed",
    "lookahead",
    "control_rate",
    "odom_rate",
    "scan_rate",
    "odom_alphas",
    "robot_radius",
    "map_resolution",
    "laser_fov",
    "laser_beams",
    "laser_range_min",
    "laser_range_max",
    "base_from_laser",
    "laser_sigma",
    "laser_p_dropout",
    "laser_p_short",
    "laser_lambda_short",
    "kidnap_time",
    "kidnap_pose",
];

/// `d[key]` as `T` if given; a value of the wrong type is a `ConfigError` naming the key.
fn opt<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v.extract::<T>().map(Some).map_err(|e| {
            let e: PyErr = e.into();
            to_py(Error::config(key, e.to_string()))
        }),
        _ => Ok(None),
    }
}

impl SimKwargs {
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        Ok(SimKwargs {
            speed: opt(d, "speed")?,
            max_angular_speed: opt(d, "max_angular_speed")?,
            lookahead: opt(d, "lookahead")?,
            control_rate: opt(d, "control_rate")?,
            odom_rate: opt(d, "odom_rate")?,
            scan_rate: opt(d, "scan_rate")?,
            odom_alphas: opt(d, "odom_alphas")?,
            robot_radius: opt(d, "robot_radius")?,
            map_resolution: opt(d, "map_resolution")?,
            laser_fov: opt(d, "laser_fov")?,
            laser_beams: opt(d, "laser_beams")?,
            laser_range_min: opt(d, "laser_range_min")?,
            laser_range_max: opt(d, "laser_range_max")?,
            base_from_laser: opt(d, "base_from_laser")?,
            laser_sigma: opt(d, "laser_sigma")?,
            laser_p_dropout: opt(d, "laser_p_dropout")?,
            laser_p_short: opt(d, "laser_p_short")?,
            laser_lambda_short: opt(d, "laser_lambda_short")?,
            kidnap_time: opt(d, "kidnap_time")?,
            kidnap_pose: opt(d, "kidnap_pose")?,
        })
    }

    fn config(self) -> PyResult<SimConfig> {
        let d = SimConfig::default();
        let (dl, dof) = (d.laser, d.odometry);
        let blf = self.base_from_laser.map(|b| Pose2::new(b.0, b.1, b.2));
        let alphas = self.odom_alphas.map(|a| OdometryNoise {
            alpha1: a.0,
            alpha2: a.1,
            alpha3: a.2,
            alpha4: a.3,
        });
        Ok(SimConfig {
            speed: self.speed.unwrap_or(d.speed),
            max_angular_speed: self.max_angular_speed.unwrap_or(d.max_angular_speed),
            lookahead: self.lookahead.unwrap_or(d.lookahead),
            control_rate: self.control_rate.unwrap_or(d.control_rate),
            odom_rate: self.odom_rate.unwrap_or(d.odom_rate),
            scan_rate: self.scan_rate.unwrap_or(d.scan_rate),
            odometry: alphas.unwrap_or(dof),
            laser: LaserConfig {
                fov: self.laser_fov.unwrap_or(dl.fov),
                beams: self.laser_beams.unwrap_or(dl.beams),
                range_min: self.laser_range_min.unwrap_or(dl.range_min),
                range_max: self.laser_range_max.unwrap_or(dl.range_max),
                base_from_laser: blf.unwrap_or(dl.base_from_laser),
                sigma: self.laser_sigma.unwrap_or(dl.sigma),
                p_dropout: self.laser_p_dropout.unwrap_or(dl.p_dropout),
                p_short: self.laser_p_short.unwrap_or(dl.p_short),
                lambda_short: self.laser_lambda_short.unwrap_or(dl.lambda_short),
            },
            robot_radius: self.robot_radius.unwrap_or(d.robot_radius),
            map_resolution: self.map_resolution.unwrap_or(d.map_resolution),
            kidnap: match (self.kidnap_time, self.kidnap_pose) {
                (None, None) => d.kidnap,
                (Some(time), Some(p)) => Some(Kidnap { time, pose: Pose2::new(p.0, p.1, p.2) }),
                _ => {
                    return Err(to_py(Error::config(
                        "kidnap_pose",
                        "kidnap_time and kidnap_pose go together",
                    )))
                }
            },
        })
    }
}

/// The simulator's default configuration as the keyword arguments of `simulate`.
#[pyfunction]
fn sim_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let c = SimConfig::default();
    let (l, o) = (c.laser, c.odometry);
    let d = PyDict::new(py);
    d.set_item("speed", c.speed)?;
    d.set_item("max_angular_speed", c.max_angular_speed)?;
    d.set_item("lookahead", c.lookahead)?;
    d.set_item("control_rate", c.control_rate)?;
    d.set_item("odom_rate", c.odom_rate)?;
    d.set_item("scan_rate", c.scan_rate)?;
    d.set_item("odom_alphas", (o.alpha1, o.alpha2, o.alpha3, o.alpha4))?;
    d.set_item("robot_radius", c.robot_radius)?;
    d.set_item("map_resolution", c.map_resolution)?;
    d.set_item("laser_fov", l.fov)?;
    d.set_item("laser_beams", l.beams)?;
    d.set_item("laser_range_min", l.range_min)?;
    d.set_item("laser_range_max", l.range_max)?;
    let b = l.base_from_laser;
    d.set_item("base_from_laser", (b.x, b.y, b.yaw))?;
    d.set_item("laser_sigma", l.sigma)?;
    d.set_item("laser_p_dropout", l.p_dropout)?;
    d.set_item("laser_p_short", l.p_short)?;
    d.set_item("laser_lambda_short", l.lambda_short)?;
    let (kt, kp) = match c.kidnap {
        Some(k) => (Some(k.time), Some((k.pose.x, k.pose.y, k.pose.yaw))),
        None => (None, None),
    };
    d.set_item("kidnap_time", kt)?;
    d.set_item("kidnap_pose", kp)?;
    Ok(d)
}

/// Runs the simulator for `duration` [s] with `seed`; every keyword is a `SimConfig` field
/// (see `sievemcl.sim.simulate` for units; defaults: `sim_config_defaults()`).
#[pyfunction]
#[pyo3(signature = (world, path, duration, seed = 0, **config))]
fn simulate(
    py: Python<'_>,
    world: &PySimWorld,
    path: &PySimPath,
    duration: f64,
    seed: u64,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<PySimLog> {
    let kw: SimKwargs = match config {
        None => SimKwargs::default(),
        Some(d) => {
            for k in d.keys() {
                let k: String = k.extract()?;
                if !SIM_KEYS.contains(&k.as_str()) {
                    return Err(to_py(Error::config(
                        k.as_str(),
                        format!("unknown key; expected one of {}", SIM_KEYS.join(", ")),
                    )));
                }
            }
            SimKwargs::from_dict(d)?
        }
    };
    let cfg = kw.config()?;
    let w = world.inner.clone();
    let p = path.inner.clone();
    let log = detach(py, move || core_simulate(&w, &p, &cfg, duration, seed)).py()?;
    Ok(PySimLog { inner: Arc::new(log) })
}

/// The default `MappingConfig` as the keyword arguments of `map_from_log`.
#[pyfunction]
fn mapping_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let c = MappingConfig::default();
    let d = PyDict::new(py);
    d.set_item("translation_error", c.translation_error)?;
    d.set_item("rotation_error", c.rotation_error)?;
    d.set_item("correlation_length", c.correlation_length)?;
    d.set_item("jitter_translation", c.jitter_translation)?;
    d.set_item("jitter_rotation", c.jitter_rotation)?;
    d.set_item("occupied_threshold", c.occupied_threshold)?;
    d.set_item("max_range_free", c.max_range_free)?;
    Ok(d)
}

/// An occupancy grid built from the log's scans registered at perturbed poses, as a SLAM
/// system would build it (`sievemcl::sim::map_from_log`; angles [rad], lengths [m]).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (log, seed, translation_error, rotation_error, correlation_length, jitter_translation, jitter_rotation, occupied_threshold, max_range_free))]
fn map_from_log(
    py: Python<'_>,
    log: &PySimLog,
    seed: u64,
    translation_error: f64,
    rotation_error: f64,
    correlation_length: f64,
    jitter_translation: f64,
    jitter_rotation: f64,
    occupied_threshold: f64,
    max_range_free: f64,
) -> PyResult<PyOccupancyGrid> {
    let cfg = MappingConfig {
        translation_error,
        rotation_error,
        correlation_length,
        jitter_translation,
        jitter_rotation,
        occupied_threshold,
        max_range_free,
    };
    let log = log.inner.clone();
    let grid = detach(py, move || core_map_from_log(&log, &cfg, seed)).py()?;
    Ok(PyOccupancyGrid { inner: Arc::new(grid) })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(map_from_log, m)?)?;
    m.add_class::<PySimWorld>()?;
    m.add_class::<PySimPath>()?;
    m.add_class::<PySimLog>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim_config_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_config_defaults, m)?)?;
    Ok(())
}
