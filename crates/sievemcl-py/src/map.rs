//! Bindings of the core `map` module: `OccupancyGrid`.

use std::sync::Arc;

use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use sievemcl::{Error, OccupancyGrid, Pose2};

use crate::errors::{to_py, IntoPyResult};

/// An occupancy grid (`nav_msgs/OccupancyGrid` layout). The Python class
/// `sievemcl.OccupancyGrid` subclasses this one and adds map_server file I/O.
#[pyclass(name = "OccupancyGrid", module = "sievemcl._core", subclass, frozen)]
pub struct PyOccupancyGrid {
    pub inner: Arc<OccupancyGrid>,
}

#[pymethods]
impl PyOccupancyGrid {
    /// `data`: (height, width) int8, row 0 at the bottom; `resolution` [m]; `origin` the map pose
    /// (x, y, yaw) of the lower-left corner of cell (0, 0).
    #[new]
    #[pyo3(signature = (data, resolution, origin = None))]
    fn new(
        data: &Bound<'_, PyAny>,
        resolution: f64,
        origin: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let data = int8_grid(data)?;
        let view = data.as_array();
        let (height, width) = (view.shape()[0], view.shape()[1]);
        let cells: Vec<i8> = view.iter().copied().collect();
        let origin = match origin.filter(|o| !o.is_none()) {
            Some(o) => crate::convert::pose_arg(o, "origin").map_err(|_| {
                to_py(Error::map("origin", "expected a finite (x, y, yaw) pose".to_string()))
            })?,
            None => Pose2::IDENTITY,
        };
        let grid = OccupancyGrid::new(width, height, resolution, origin, cells).py()?;
        Ok(PyOccupancyGrid { inner: Arc::new(grid) })
    }

    /// Cell values, (height, width) int8, row 0 at the bottom (a copy).
    #[getter]
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let g = &self.inner;
        let arr =
            numpy::ndarray::Array2::from_shape_vec((g.height(), g.width()), g.data().to_vec())
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, arr))
    }

    /// Cell side [m].
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.resolution()
    }

    /// Map pose (x, y, yaw) of the lower-left corner of cell (0, 0).
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let o = self.inner.origin();
        (o.x, o.y, o.yaw)
    }

    /// Number of columns.
    #[getter]
    fn width(&self) -> usize {
        self.inner.width()
    }

    /// Number of rows.
    #[getter]
    fn height(&self) -> usize {
        self.inner.height()
    }

    /// Counts of (free, occupied, unknown) cells.
    fn class_counts(&self) -> (usize, usize, usize) {
        self.inner.class_counts()
    }

    /// The cell (col, row) containing the map-frame point (x, y) [m]; may be off the grid.
    /// A non-finite point is an `ArgumentError`.
    fn world_to_cell(&self, x: f64, y: f64) -> PyResult<(i64, i64)> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(crate::errors::arg_err("x", format!("point ({x}, {y}) is not finite")));
        }
        Ok(self.inner.world_to_cell(x, y))
    }

    /// The map-frame centre (x, y) [m] of cell (col, row).
    fn cell_to_world(&self, col: i64, row: i64) -> (f64, f64) {
        self.inner.cell_center(col, row)
    }

    fn __repr__(&self) -> String {
        let g = &self.inner;
        let o = g.origin();
        format!(
            "OccupancyGrid(width={}, height={}, resolution={}, origin=({}, {}, {}))",
            g.width(),
            g.height(),
            g.resolution(),
            o.x,
            o.y,
            o.yaw
        )
    }
}

/// `data` as a (height, width) int8 array: any 2-D array of integers in −1..=100 is accepted
/// (converted exactly); anything else is a `MapError` on `data`.
fn int8_grid<'py>(data: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray2<'py, i8>> {
    if let Ok(a) = data.extract::<PyReadonlyArray2<'py, i8>>() {
        return Ok(a);
    }
    let fail = |why: String| to_py(Error::map("data", why));
    // None or text is no grid at all: a TypeError, as in any Python API.
    let arr = crate::convert::numbers(data, "data", |e| fail(e.to_string()))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 2 {
        return Err(fail(format!("expected a (height, width) array, got {ndim} dimensions")));
    }
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u") {
        let dtype = arr.getattr("dtype")?.str()?.to_string();
        return Err(fail(format!("expected integer cell values (int8), got dtype {dtype}")));
    }
    if arr.getattr("size")?.extract::<usize>()? > 0 {
        let lo: i64 = arr.call_method0("min")?.extract()?;
        let hi: i64 = arr.call_method0("max")?.extract()?;
        if lo < -1 || hi > 100 {
            return Err(fail(format!("cell values must be in -1..=100, got {lo}..={hi}")));
        }
    }
    Ok(arr.call_method1("astype", ("int8",))?.extract()?)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyOccupancyGrid>()?;
    Ok(())
}
