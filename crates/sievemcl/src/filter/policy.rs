//! The update's two policies, as amcl names them: when a scan runs the filter (the update gate)
//! and when the weighted set is resampled.

use super::params::FilterParams;
use crate::geometry::Pose2;

/// When a scan runs the filter: after `update_min_d` of odometry translation (Euclidean; amcl
/// compares |dx| and |dy| apart) or `update_min_a` of rotation since the last update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateGate {
    /// Translation that triggers an update [m].
    pub min_d: f64,
    /// Rotation that triggers an update [rad].
    pub min_a: f64,
}

impl UpdateGate {
    /// The gate of `p` (`update_min_d`, `update_min_a`).
    pub fn of(p: &FilterParams) -> Self {
        UpdateGate { min_d: p.update_min_d, min_a: p.update_min_a }
    }

    /// Whether the odometry moved enough from `prev` (at the last update) to `odom` to update.
    pub fn moved(&self, prev: &Pose2, odom: &Pose2) -> bool {
        let d = prev.between(odom);
        d.x.hypot(d.y) > self.min_d || d.yaw.abs() > self.min_a
    }
}

/// When the weighted set is resampled: every `interval` updates, and with selective
/// resampling only when the effective sample size is below `threshold`·N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResamplePolicy {
    /// Resample every this many updates (`resample_interval`), ≥ 1.
    pub interval: u64,
    /// `Some(threshold)` with `selective_resampling`: resample only when ESS < threshold·N.
    pub selective: Option<f64>,
}

impl ResamplePolicy {
    /// The policy of `p` (`resample_interval`, `selective_resampling`,
    /// `selective_resampling_threshold`).
    pub fn of(p: &FilterParams) -> Self {
        ResamplePolicy {
            interval: (p.resample_interval as u64).max(1),
            selective: p.selective_resampling.then_some(p.selective_resampling_threshold),
        }
    }

    /// Whether the `count`-th update since the last initialisation resamples a set of `n`
    /// particles whose effective sample size is `ess`.
    pub fn due(&self, count: u64, ess: f64, n: usize) -> bool {
        count.is_multiple_of(self.interval) && self.selective.is_none_or(|t| ess < t * n as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gate_opens_on_either_motion() {
        let g = UpdateGate { min_d: 0.05, min_a: 0.05 };
        let o = Pose2::new(1.0, 2.0, 0.5);
        assert!(!g.moved(&o, &o));
        assert!(!g.moved(&o, &(o * Pose2::new(0.03, 0.03, 0.04))));
        assert!(g.moved(&o, &(o * Pose2::new(0.04, 0.04, 0.0))), "Euclidean, not |dx| and |dy|");
        assert!(g.moved(&o, &(o * Pose2::new(0.0, 0.0, -0.06))));
    }

    #[test]
    fn resampling_every_interval_and_only_when_the_weights_degenerate() {
        let every_other = ResamplePolicy { interval: 2, selective: None };
        assert!(!every_other.due(1, 1.0, 100) && every_other.due(2, 100.0, 100));
        let selective = ResamplePolicy { interval: 1, selective: Some(0.5) };
        assert!(selective.due(7, 49.0, 100) && !selective.due(7, 50.0, 100));
    }
}
