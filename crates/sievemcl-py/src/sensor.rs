//! Bindings of the core `sensor` module: `LaserScan`, models, beam selection.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use sievemcl::sensor::{BeamStatus, LaserScan};
use sievemcl::Pose2;

use crate::errors::{IntoPyResult, ScanError};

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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLaserScan>()?;
    Ok(())
}
