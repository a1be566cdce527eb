//! Ray casting on occupancy grids: the hot path of the beam model.
//!
//! One trait, [`RayCaster`], several methods, each in its own file. What counts as an obstacle
//! is explicit ([`ObstaclePolicy`]): occupied cells always, unknown cells when configured (amcl
//! treats unknown and off-map cells as hits). The range returned is the distance from the ray
//! origin to the point where the ray enters the first obstacle cell, or `max_range` when nothing
//! is hit within `max_range`.

/// Which cells stop a ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObstaclePolicy {
    /// Unknown cells (−1 or intermediate values) are obstacles. amcl: true.
    pub unknown_is_obstacle: bool,
    /// Leaving the grid counts as a hit at the grid boundary. amcl: true.
    pub off_map_is_obstacle: bool,
}

impl Default for ObstaclePolicy {
    fn default() -> Self {
        ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: true }
    }
}

/// A ray casting method bound to one map.
///
/// Implementations are immutable after construction (all precomputation happens there) and safe
/// to share between threads.
pub trait RayCaster: Send + Sync {
    /// Range [m] from the map-frame point `(x, y)` [m] along the map-frame heading `theta` [rad]
    /// to the first obstacle, in `[0, max_range]`; `max_range` when nothing is hit.
    fn cast(&self, x: f64, y: f64, theta: f64) -> f32;

    /// The largest range this caster returns [m].
    fn max_range(&self) -> f64;
}
