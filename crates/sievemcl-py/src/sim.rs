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
use pyo3::types::{IntoPyDict, PyDict, PyList};
use pyo3::IntoPyObjectExt;
use sievemcl::config::{section_from_pairs, NamedEnum, Section};
use sievemcl::sim::{
    map_from_log as core_map_from_log, simulate as core_simulate, Doc, MappingConfig, Path,
    PathMode, SimConfig, SimLog, World, WorldSpec,
};
use sievemcl::Pose2;

use crate::convert::{
    array, defaults_dict, doc_of, float_array, kwargs_pairs, pose_tuple, poses_array, rows_of,
    value_pairs,
};
use crate::errors::{arg_err, IntoPyResult};
use crate::gil::detach;
use crate::map::PyOccupancyGrid;
use crate::sensor::PyLaserScan;

/// A document as Python values (lists and dicts).
fn py_of(py: Python<'_>, d: &Doc) -> PyResult<Py<PyAny>> {
    match d {
        Doc::Null => Ok(py.None()),
        Doc::Bool(b) => b.into_py_any(py),
        Doc::Int(i) => i.into_py_any(py),
        Doc::Float(x) => x.into_py_any(py),
        Doc::Str(s) | Doc::Other(s) => s.into_py_any(py),
        Doc::List(v) => {
            v.iter().map(|x| py_of(py, x)).collect::<PyResult<Vec<_>>>()?.into_py_any(py)
        }
        Doc::Map(m) => {
            let items = m.iter().map(|(k, v)| Ok((k, py_of(py, v)?))).collect::<PyResult<Vec<_>>>();
            items?.into_py_dict(py)?.into_py_any(py)
        }
    }
}

/// An (N, 2) float64 array of points [m] from any array-like; `what` names it in errors.
fn points_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<(f64, f64)>> {
    let a = rows_of(&float_array(obj, what)?, 2, |got| {
        arg_err(what, format!("expected an (N, 2) array, got {got}"))
    })?;
    Ok(a.as_array().rows().into_iter().map(|r| (r[0], r[1])).collect())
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
pub fn parse_world<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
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

pymethods_with_getters! {
    #[pymethods]
    PySimWorld |s, py| {
        /// The world's name.
        name: String = s.inner.name().to_string();
        /// Free point (x, y) [m] whose 4-connected free region stays free in the raster.
        interior_point: Option<(f64, f64)> = s.inner.interior_point();
        /// Pose (x, y, yaw) of the `static` path.
        home: Option<(f64, f64, f64)> = s.inner.home().as_ref().map(pose_tuple);
        /// The base occupancy grid (for a world built from one).
        base_map: Option<PyOccupancyGrid> =
            s.inner.base_grid().map(|g| PyOccupancyGrid { inner: g.clone() });
    }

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
        let docs = objects.iter().map(|o| doc_of(&o)).collect::<PyResult<Vec<_>>>()?;
        let (base, home) = (base_map.map(|g| g.inner.clone()), home.map(Pose2::from));
        let w = World::from_docs(name, base, &docs, interior_point, home).py()?;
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

    /// The objects as dicts (the form the constructor takes).
    fn objects(&self, py: Python<'_>) -> PyResult<Vec<Py<PyAny>>> {
        self.inner.objects().iter().map(|o| py_of(py, &o.to_doc())).collect()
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
}

/// A path for the simulated robot: a polyline (once, loop or back-and-forth) or a fixed pose.
#[pyclass(name = "SimPath", module = "sievemcl._core", frozen)]
pub struct PySimPath {
    pub inner: Path,
}

pymethods_with_getters! {
    #[pymethods]
    PySimPath |s, py| {
        /// The polyline, (N, 2) float64 [m] (a loop repeats its first point; empty when
        /// stationary).
        points: PyResult<Bound<'py, PyAny>> = points_array(py, s.inner.points());
        /// 'once', 'loop', 'back-and-forth', or 'static'.
        mode: &'static str = s.inner.mode().map_or("static", |m| m.name());
        /// Start pose (x, y, yaw).
        start_pose: (f64, f64, f64) = pose_tuple(&s.inner.start_pose());
        /// Polyline length [m].
        length: f64 = s.inner.length();
    }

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
        Ok(PySimPath { inner: Path::stationary(pose.into()).py()? })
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

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("SimPath(mode={:?}, length={:.3})", self.mode(py), self.inner.length())
    }
}

/// The in-memory record of one simulation run.
#[pyclass(name = "SimLog", module = "sievemcl._core", frozen)]
pub struct PySimLog {
    pub inner: Arc<SimLog>,
}

#[pymethods]
impl PySimLog {
    /// The record as a dict of arrays: per scan (T), `times` (T,) [s], `true_poses` (T, 3)
    /// ground truth map_from_base [x m, y m, yaw rad], `odom_poses` (T, 3) odom_from_base
    /// (identity at t = 0), `ranges` (T, M) float32 [m], `object_positions` (T, N, 2) [m]; per
    /// odometry sample (K), `odom_times`, `odom_stream`, `true_stream`; the scans' `angle_min`,
    /// `angle_increment` [rad], `range_min`, `range_max` [m], `base_from_laser` (x, y, yaw);
    /// `map`, the localizer's map (the modeled geometry rasterised).
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (l, d) = (&self.inner, PyDict::new(py));
        let objects: Vec<f64> = l.object_positions.iter().flat_map(|p| [p.0, p.1]).collect();
        d.set_item("times", PyArray1::from_slice(py, &l.times))?;
        d.set_item("true_poses", poses_array(py, &l.true_poses)?)?;
        d.set_item("odom_poses", poses_array(py, &l.odom_poses)?)?;
        d.set_item("ranges", array(py, l.ranges.clone(), &[l.len(), l.beams])?)?;
        d.set_item("object_positions", array(py, objects, &[l.len(), l.objects, 2])?)?;
        d.set_item("odom_times", PyArray1::from_slice(py, &l.odom_times))?;
        d.set_item("odom_stream", poses_array(py, &l.odom_stream)?)?;
        d.set_item("true_stream", poses_array(py, &l.true_stream)?)?;
        d.set_item("angle_min", l.laser.angle_min())?;
        d.set_item("angle_increment", l.laser.angle_increment())?;
        d.set_item("range_min", l.laser.range_min)?;
        d.set_item("range_max", l.laser.range_max)?;
        d.set_item("base_from_laser", pose_tuple(&l.laser.base_from_laser))?;
        d.set_item("map", PyOccupancyGrid { inner: Arc::new(l.map.clone()) })?;
        Ok(d)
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
}

/// The keyword arguments `config` (None values left out: the default) as a section of the
/// core's key table; `of` names it in errors.
fn section_of<S: Section>(config: Option<&Bound<'_, PyDict>>, of: &str) -> PyResult<S> {
    let pairs = kwargs_pairs(config)?.into_iter().filter(|(_, v)| !v.is_none()).collect();
    section_from_pairs(value_pairs(pairs, None, |_| true)?, of).py()
}

/// The simulator's default configuration as the keyword arguments of `simulate`.
#[pyfunction]
pub fn sim_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    defaults_dict(py, SimConfig::keys())
}

/// Runs the simulator for `duration` [s] with `seed`; every keyword is a `SimConfig` key
/// (see `sievemcl.sim.simulate` for units; defaults: `sim_config_defaults()`).
#[pyfunction]
#[pyo3(signature = (world, path, duration, seed = 0, **config))]
pub fn simulate(
    py: Python<'_>,
    world: &PySimWorld,
    path: &PySimPath,
    duration: f64,
    seed: u64,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<PySimLog> {
    let cfg: SimConfig = section_of(config, "the simulator")?;
    let (w, p) = (world.inner.clone(), path.inner.clone());
    let log = detach(py, move || core_simulate(&w, &p, &cfg, duration, seed)).py()?;
    Ok(PySimLog { inner: Arc::new(log) })
}

/// The default `MappingConfig` as the keyword arguments of `map_from_log`.
#[pyfunction]
pub fn mapping_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    defaults_dict(py, MappingConfig::keys())
}

/// An occupancy grid built from the log's scans registered at perturbed poses, as a SLAM
/// system would build it (`sievemcl::sim::map_from_log`); every keyword is a `MappingConfig`
/// key (angles [rad], lengths [m]; defaults: `mapping_config_defaults()`).
#[pyfunction]
#[pyo3(signature = (log, seed, **config))]
pub fn map_from_log(
    py: Python<'_>,
    log: &PySimLog,
    seed: u64,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyOccupancyGrid> {
    let cfg: MappingConfig = section_of(config, "the mapping")?;
    let log = log.inner.clone();
    let grid = detach(py, move || core_map_from_log(&log, &cfg, seed)).py()?;
    Ok(PyOccupancyGrid { inner: Arc::new(grid) })
}
