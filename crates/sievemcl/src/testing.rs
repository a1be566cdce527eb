//! Helpers of the unit tests.

use crate::geometry::Pose2;
use crate::sensor::LaserScan;

mod rng;
pub(crate) use rng::{lcg, xorshift};

/// A scan of `ranges` [m] from `angle_min` [rad] in steps of `inc` [rad], range 0 to 10 m, the
/// laser at the base.
pub(crate) fn scan_along(ranges: Vec<f32>, angle_min: f64, inc: f64) -> LaserScan {
    LaserScan::new(ranges, angle_min, inc, 0.0, 10.0, Pose2::IDENTITY).unwrap()
}
