//! Bindings of the core `sim` module: `SimWorld`, `SimPath`, `SimLog`, `simulate`,
//! `map_from_log` and `parse_world`.
//!
//! Worlds arrive as plain Python values (what a world file's YAML reader gives, in
//! `sievemcl/sim/worldfile.py`), checked by the core (`sim::WorldSpec`, `Object::from_doc`);
//! the settings of a run or a map are keyword arguments, checked by the core's key tables
//! (`SimConfig`, `MappingConfig`).

use std::sync::Arc;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sievemcl::config::{section_from_pairs, NamedEnum, Section};
use sievemcl::sim::{
    map_from_log as core_map_from_log, simulate as core_simulate, Doc, MappingConfig, Object, Path,
    PathMode, SimConfig, SimLog, World, WorldSpec,
};
use sievemcl::{Error, Pose2};

use crate::convert::{array, defaults_dict, kwargs_pairs, pose_tuple, value_pairs};
use crate::errors::{to_py, IntoPyResult};
use crate::map::PyOccupancyGrid;
use crate::sensor::PyLaserScan;

/// A Python value as a document (YAML's kinds; tuples are lists, other values their `repr`).
fn doc_of(v: &Bound<'_, PyAny>) -> PyResult<Doc> {
    let other = || Ok(Doc::Other(v.repr()?.to_string()));
    Ok(if v.is_none() {
        Doc::Null
    } else if v.is_instance_of::<PyBool>() {
        Doc::Bool(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        return v.extract().map(Doc::Int).or_else(|_| other());
    } else if v.is_instance_of::<PyFloat>() {
        Doc::Float(v.extract()?)
    } else if v.is_instance_of::<PyString>() {
        Doc::Str(v.extract()?)
    } else if let Ok(d) = v.cast::<PyDict>() {
        let mut items = Vec::new();
        for (k, x) in d.iter() {
            let Ok(k) = k.extract::<String>() else { return other() };
            items.push((k, doc_of(&x)?));
        }
        Doc::Map(items)
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        Doc::List(v.try_iter()?.map(|x| doc_of(&x?)).collect::<PyResult<_>>()?)
    } else {
        return other();
    })
}

/// A document as Python values (lists and dicts).
fn py_of(py: Python<'_>, d: &Doc) -> PyResult<Py<PyAny>> {
    Ok(match d {
        Doc::Null => py.None(),
        Doc::Bool(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        Doc::Int(i) => i.into_pyobject(py)?.into_any().unbind(),
        Doc::Float(x) => x.into_pyobject(py)?.into_any().unbind(),
        Doc::Str(s) | Doc::Other(s) => s.into_pyobject(py)?.into_any().unbind(),
        Doc::List(v) => {
            PyList::new(py, v.iter().map(|x| py_of(py, x)).collect::<PyResult<Vec<_>>>()?)?
                .into_any()
                .unbind()
        }
        Doc::Map(m) => {
            let out = PyDict::new(py);
            for (k, v) in m {
                out.set_item(k, py_of(py, v)?)?;
            }
            out.into_any().unbind()
        }
    })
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

/// Poses as an (N, 3) float64 array [x m, y m, yaw rad].
fn poses_array<'py>(py: Python<'py>, poses: &[Pose2]) -> PyResult<Bound<'py, PyAny>> {
    array(py, poses.iter().flat_map(|p| [p.x, p.y, p.yaw]).collect(), &[poses.len(), 3])
}

/// Points as an (N, 2) float64 array [m].
fn points_array<'py>(py: Python<'py>, p: &[(f64, f64)]) -> PyResult<Bound<'py, PyAny>> {
    array(py, p.iter().flat_map(|q| [q.0, q.1]).collect(), &[p.len(), 2])
}

/// Checks a world document (a world file's content, parsed) and returns its description:
/// `name` (None when not given), `objects` (dicts as `SimWorld` takes them), `base_map` (the
/// path as written, or None), `interior_point`, `home`. A bad document is a `WorldError`
/// naming the object, its type and the field.
#[pyfunction]
fn parse_world<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let spec = WorldSpec::from_doc(&doc_of(doc)?).py()?;
    let out = PyDict::new(py);
    out.set_item("name", spec.name)?;
    let objects: Vec<Py<PyAny>> =
        spec.objects.iter().map(|o| py_of(py, &o.to_doc())).collect::<PyResult<_>>()?;
    out.set_item("objects", objects)?;
    out.set_item("base_map", spec.base_map)?;
    out.set_item("interior_point", spec.interior_point)?;
    out.set_item("home", spec.home.as_ref().map(pose_tuple))?;
    Ok(out)
}

/// A simulated world: vector geometry (walls, polygons, rectangles, circles) with `modeled`
/// flags and motions, optionally on top of an occupancy grid's occupied cells as exact squares.
#[pyclass(name = "SimWorld", module = "sievemcl._core", frozen)]
pub struct PySimWorld {
    pub inner: Arc<World>,
}

#[pymethods]
impl PySimWorld {
    /// `objects`: list of dicts, one per object, as in a world file (`type` 'rectangle' with
    /// `center`, `size`, `yaw`; 'circle' with `center`, `radius`; 'polygon' with `points`;
    /// 'wall' with `points`, `thickness`; 'person' with `waypoints`, `speed`, `mode`;
    /// `modeled`, `motion`: see `parse_world`); lengths in metres.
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
            .map(|(i, o)| Object::from_doc(i, &doc_of(&o)?).py())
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
    fn objects(&self, py: Python<'_>) -> PyResult<Vec<Py<PyAny>>> {
        self.inner.objects().iter().map(|o| py_of(py, &o.to_doc())).collect()
    }

    /// Free point (x, y) [m] whose 4-connected free region stays free in the raster.
    #[getter]
    fn interior_point(&self) -> Option<(f64, f64)> {
        self.inner.interior_point()
    }

    /// Pose (x, y, yaw) of the `static` path.
    #[getter]
    fn home(&self) -> Option<(f64, f64, f64)> {
        self.inner.home().as_ref().map(pose_tuple)
    }

    /// The base occupancy grid (for a world built from one).
    #[getter]
    fn base_map(&self) -> Option<PyOccupancyGrid> {
        self.inner.base_grid().map(|g| PyOccupancyGrid { inner: g.clone() })
    }

    /// The modeled geometry rasterised at `resolution` [m]: cell centre inside ⇒ occupied.
    fn rasterize(&self, py: Python<'_>, resolution: f64) -> PyResult<PyOccupancyGrid> {
        let w = self.inner.clone();
        let g = py.detach(move || w.rasterize(resolution)).py()?;
        Ok(PyOccupancyGrid { inner: Arc::new(g) })
    }

    /// Exact ranges [m] from map-frame points along headings at time `t` [s]: `x`, `y`, `theta`
    /// (N,) float64; NaN where nothing is hit within `max_range`. An origin inside an object
    /// raises WorldError naming it.
    #[pyo3(signature = (x, y, theta, max_range, t = 0.0))]
    fn cast<'py>(
        &self,
        py: Python<'py>,
        x: numpy::PyReadonlyArray1<'_, f64>,
        y: numpy::PyReadonlyArray1<'_, f64>,
        theta: numpy::PyReadonlyArray1<'_, f64>,
        max_range: f64,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, y, th) = (x.as_slice()?, y.as_slice()?, theta.as_slice()?);
        Ok(PyArray1::from_vec(py, self.inner.at(t).rays(x, y, th, max_range).py()?))
    }

    /// Reference points of every object at time `t` [s], (N, 2) float64.
    #[pyo3(signature = (t = 0.0))]
    fn object_positions<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        points_array(py, &self.inner.at(t).object_positions())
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
        let mode = PathMode::parse("path.mode", mode).py()?;
        Ok(PySimPath { inner: Path::waypoints(points, mode).py()? })
    }

    /// Standing still at `pose` (x, y, yaw).
    #[staticmethod]
    fn stationary(pose: (f64, f64, f64)) -> PyResult<Self> {
        Ok(PySimPath { inner: Path::stationary(Pose2::new(pose.0, pose.1, pose.2)).py()? })
    }

    /// The polyline, (N, 2) float64 [m] (a loop repeats its first point; empty when stationary).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        points_array(py, self.inner.points())
    }

    /// 'once', 'loop', 'back-and-forth', or 'static'.
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().map_or("static", |m| m.name())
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
    fn true_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        poses_array(py, &self.inner.true_poses)
    }
    /// Odometry odom_from_base at each scan, (T, 3) float64, odom frame (identity at t = 0).
    #[getter]
    fn odom_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        poses_array(py, &self.inner.odom_poses)
    }
    /// Ranges [m], (T, M) float32.
    #[getter]
    fn ranges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.ranges.clone(), &[self.inner.len(), self.inner.beams])
    }
    /// Odometry sample times [s], (K,) float64 (a superset of `times`).
    #[getter]
    fn odom_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.odom_times)
    }
    /// odom_from_base at every odometry sample, (K, 3) float64.
    #[getter]
    fn odom_stream<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        poses_array(py, &self.inner.odom_stream)
    }
    /// Ground truth map_from_base at every odometry sample, (K, 3) float64.
    #[getter]
    fn true_stream<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        poses_array(py, &self.inner.true_stream)
    }
    /// Reference point of every world object at each scan, (T, N, 2) float64 [m], map frame.
    #[getter]
    fn object_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (t, n) = (self.inner.len(), self.inner.objects);
        let flat: Vec<f64> = self.inner.object_positions.iter().flat_map(|p| [p.0, p.1]).collect();
        array(py, flat, &[t, n, 2])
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
        let l = &self.inner;
        format!("SimLog(scans={}, beams={}, objects={})", l.len(), l.beams, l.objects)
    }
}

/// The keyword arguments `config` (None values left out: the default) as a section of the
/// core's key table; `of` names it in errors.
fn section_of<S: Section>(config: Option<&Bound<'_, PyDict>>, of: &str) -> PyResult<S> {
    let pairs = kwargs_pairs(config)?.into_iter().filter(|(_, v)| !v.is_none()).collect();
    section_from_pairs(value_pairs(pairs, None, |_| true)?, of).py()
}

/// The simulator's default configuration as the keyword arguments of `simulate`.
#[pyfunction]
fn sim_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    defaults_dict(py, SimConfig::keys())
}

/// Runs the simulator for `duration` [s] with `seed`; every keyword is a `SimConfig` key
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
    let cfg: SimConfig = section_of(config, "the simulator")?;
    let (w, p) = (world.inner.clone(), path.inner.clone());
    let log = py.detach(move || core_simulate(&w, &p, &cfg, duration, seed)).py()?;
    Ok(PySimLog { inner: Arc::new(log) })
}

/// The default `MappingConfig` as the keyword arguments of `map_from_log`.
#[pyfunction]
fn mapping_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    defaults_dict(py, MappingConfig::keys())
}

/// An occupancy grid built from the log's scans registered at perturbed poses, as a SLAM
/// system would build it (`sievemcl::sim::map_from_log`); every keyword is a `MappingConfig`
/// key (angles [rad], lengths [m]; defaults: `mapping_config_defaults()`).
#[pyfunction]
#[pyo3(signature = (log, seed, **config))]
fn map_from_log(
    py: Python<'_>,
    log: &PySimLog,
    seed: u64,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyOccupancyGrid> {
    let cfg: MappingConfig = section_of(config, "the mapping")?;
    let log = log.inner.clone();
    let grid = py.detach(move || core_map_from_log(&log, &cfg, seed)).py()?;
    Ok(PyOccupancyGrid { inner: Arc::new(grid) })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(map_from_log, m)?)?;
    m.add_function(wrap_pyfunction!(parse_world, m)?)?;
    m.add_class::<PySimWorld>()?;
    m.add_class::<PySimPath>()?;
    m.add_class::<PySimLog>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim_config_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_config_defaults, m)?)?;
    Ok(())
}
