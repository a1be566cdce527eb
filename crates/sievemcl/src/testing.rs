//! Helpers of the unit tests.

use crate::geometry::Pose2;
use crate::sensor::LaserScan;

/// Uniform numbers in [0, 1) from a 64-bit LCG (Knuth's MMIX constants): fixed, cheap and the
/// same on every platform, for the tests' random inputs.
pub(crate) fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Uniform numbers in [0, 1) from Marsaglia's xorshift64 (13, 7, 17), `seed` ≠ 0: the
/// sequence the kernel and combination tests were written against.
pub(crate) fn xorshift(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A scan of `ranges` [m] from `angle_min` [rad] in steps of `inc` [rad], range 0 to 10 m, the
/// laser at the base.
pub(crate) fn scan_along(ranges: Vec<f32>, angle_min: f64, inc: f64) -> LaserScan {
    LaserScan::new(ranges, angle_min, inc, 0.0, 10.0, Pose2::IDENTITY).unwrap()
}
