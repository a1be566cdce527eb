//! Bindings of the core `map` module: `OccupancyGrid`.

use std::sync::Arc;

use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use sievemcl::{Error, OccupancyGrid, Pose2};

use crate::convert::{array, numeric_array, pose_tuple};
use crate::errors::{to_py, IntoPyResult};

/// An occupancy grid (`nav_msgs/OccupancyGrid` layout). The Python class
/// `sievemcl.OccupancyGrid` subclasses this one and adds map_server file I/O.
#[pyclass(name = "OccupancyGrid", module = "sievemcl._core", subclass, frozen)]
pub struct PyOccupancyGrid {
    pub inner: Arc<OccupancyGrid>,
}

pymethods_with_getters! {
    #[pymethods]
    PyOccupancyGrid |s, py| {
        /// Cell side [m].
        resolution: f64 = s.inner.resolution();
        /// Number of columns.
        width: usize = s.inner.width();
        /// Number of rows.
        height: usize = s.inner.height();
        /// Cell values, (height, width) int8, row 0 at the bottom (a copy).
        data: PyResult<Bound<'py, PyAny>> =
            array(py, s.inner.data().to_vec(), &[s.inner.height(), s.inner.width()]);
        /// Map pose (x, y, yaw) of the lower-left corner of cell (0, 0).
        origin: (f64, f64, f64) = pose_tuple(&s.inner.origin());
    }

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

    /// Counts of (free, occupied, unknown) cells.
    fn class_counts(&self) -> (usize, usize, usize) {
        self.inner.class_counts()
    }

    /// The cell (col, row) containing the map-frame point (x, y) [m]; may be off the grid.
    /// A non-finite point is an `ArgumentError`.
    fn world_to_cell(&self, x: f64, y: f64) -> PyResult<(i64, i64)> {
        self.inner.checked_world_to_cell(x, y).py()
    }

    /// The map-frame centre (x, y) [m] of cell (col, row).
    fn cell_to_world(&self, col: i64, row: i64) -> (f64, f64) {
        self.inner.cell_center(col, row)
    }

    fn __repr__(&self) -> String {
        self.inner.to_string()
    }
}

/// `data` as a (height, width) int8 array: any 2-D array of integers in −1..=100 is accepted
/// (converted exactly); anything else is a `MapError` on `data`.
fn int8_grid<'py>(data: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray2<'py, i8>> {
    if let Ok(a) = data.extract::<PyReadonlyArray2<'py, i8>>() {
        return Ok(a);
    }
    let fail = |why: String| to_py(Error::map("data", why));
    let shape = Some((2, "a (height, width) array"));
    let wide =
        numeric_array(data, "data", shape, ("iu", "integer cell values (int8)"), "int64", fail)?;
    if wide.getattr("size")?.extract::<usize>()? > 0 {
        let lo: i64 = wide.call_method0("min")?.extract()?;
        let hi: i64 = wide.call_method0("max")?.extract()?;
        if lo < -1 || hi > 100 {
            return Err(fail(format!("cell values must be in -1..=100, got {lo}..={hi}")));
        }
    }
    Ok(wide.call_method1("astype", ("int8",))?.extract()?)
}
