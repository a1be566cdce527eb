//! Laser scans, observation models and beam selectors (the adaptive beam sieve).
//!
//! Models are two-phase: everything that depends on the scan only (beam selection, end points,
//! per-beam constants) is computed once per update, then a cheap, allocation-free per-particle
//! function runs over the particle set.

mod scan;

pub use scan::{BeamStatus, LaserScan};

/// Particle poses (`map_from_base`), structure-of-arrays, all three slices of equal length.
#[derive(Debug, Clone, Copy)]
pub struct PoseSlice<'a> {
    /// x [m] in the map frame.
    pub x: &'a [f64],
    /// y [m] in the map frame.
    pub y: &'a [f64],
    /// yaw [rad] in the map frame.
    pub yaw: &'a [f64],
}

impl PoseSlice<'_> {
    /// Number of poses.
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are no poses.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// An observation model p(z | x, m) over a set of selected beams.
pub trait ObservationModel: Send + Sync {
    /// Writes `log p(z | x_i, m)` restricted to the beams `beams` (ascending indices into
    /// `scan`) into `out[i]` for every pose `i` (`out.len() == poses.len()`).
    ///
    /// Returns the number of ray casts made (0 for models that cast none), the paper's
    /// computation metric.
    fn log_likelihoods(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        out: &mut [f64],
    ) -> u64;
}
