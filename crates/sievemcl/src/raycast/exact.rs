//! Exact grid traversal: the reference caster.
//!
//! Amanatides & Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing" (Eurographics 1987), in
//! continuous grid coordinates: the ray visits every cell its open segment passes through, in
//! order, and the range is the exact parameter at which it crosses into the first obstacle cell.
//! Cells are half-open, `[col, col + 1) × [row, row + 1)`: a ray running exactly along a grid
//! line belongs to the cells above / to the right of it, and a ray passing exactly through a
//! cell corner steps diagonally (it does not touch the two cells that share only that corner).

use super::mask::{mask_bytes, GridRays, BLOCKED, FREE};
use super::{Bins, Method, ObstaclePolicy, Progress, RayCastConfig, RayCaster};
use crate::error::Result;
use crate::map::OccupancyGrid;

/// Exact ray casting by grid traversal (Amanatides–Woo DDA).
///
/// Returns the exact distance [m] from the ray origin to the boundary of the first obstacle cell
/// (up to f64 rounding, about 1e-12 cells), the crate's range definition. Cost is linear in the
/// number of cells traversed. This is the reference other methods are checked against, and the
/// default caster of the observation models.
#[derive(Debug, Clone)]
pub struct ExactCaster {
    pub(crate) rays: GridRays,
}

impl ExactCaster {
    /// An exact caster on `grid`, returning at most `max_range` [m] (finite, > 0), with `policy`
    /// deciding which cells stop a ray.
    pub fn new(grid: &OccupancyGrid, max_range: f64, policy: ObstaclePolicy) -> Result<Self> {
        Ok(ExactCaster { rays: GridRays::new(grid, max_range, policy)? })
    }

    /// The obstacle policy in use.
    pub fn policy(&self) -> ObstaclePolicy {
        self.rays.policy
    }

    /// Bytes held: the obstacle mask of the padded grid, one per cell.
    pub fn memory_bytes(&self) -> u64 {
        self.rays.mask.len() as u64
    }
}

impl Method for ExactCaster {
    const NAME: &'static str = "exact";
    const BINS: Bins = Bins::None;

    /// Exact by construction.
    fn error_bound_cells(_theta_bins: usize, _range_cells: f64) -> f64 {
        0.0
    }
    fn predicted_bytes(grid: &OccupancyGrid, _: ObstaclePolicy, _: usize) -> Option<u64> {
        mask_bytes(grid)
    }
    fn build(grid: &OccupancyGrid, c: &RayCastConfig, _: Option<Progress<'_>>) -> Result<Self> {
        ExactCaster::new(grid, c.max_range, c.policy)
    }
}

impl RayCaster for ExactCaster {
    #[inline]
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
        let (gx, gy) = self.rays.to_grid(x, y);
        let (dx, dy) = self.rays.direction(theta);
        let t = trace(&self.rays, gx, gy, dx, dy);
        self.rays.to_range(t)
    }

    fn max_range(&self) -> f64 {
        self.rays.max_range
    }
}

/// Where a ray starts its traversal: the parameter `t` [cells] and the on-grid cell.
pub(crate) enum Start {
    /// The ray starts (or enters the grid) at `t` in cell `(col, row)`.
    At(f64, usize, usize),
    /// The ray starts off the grid, which is an obstacle: range 0.
    OffMapHit,
    /// The ray never reaches the grid (off-map is free), or reaches it beyond `max_range`.
    Miss,
}

/// The start of the traversal of the grid ray `g + t·d` (`d` a unit vector).
#[inline(always)]
pub(crate) fn start(r: &GridRays, gx: f64, gy: f64, dx: f64, dy: f64) -> Start {
    if r.inside(gx, gy) {
        return Start::At(0.0, gx as usize, gy as usize);
    }
    if r.policy.off_map_is_obstacle {
        return Start::OffMapHit;
    }
    let Some((t0, _)) = r.clip_to_box(gx, gy, dx, dy) else {
        return Start::Miss;
    };
    if t0 >= r.max_range_cells {
        return Start::Miss;
    }
    // The entry point lies on the box boundary; clamping picks the cell on the inner side.
    let col = ((gx + t0 * dx).floor().max(0.0) as usize).min(r.width - 1);
    let row = ((gy + t0 * dy).floor().max(0.0) as usize).min(r.height - 1);
    Start::At(t0, col, row)
}

/// Exact traversal of the grid ray `g + t·d` (`g` in cells, `d` a unit vector in the grid
/// frame). Returns the parameter [cells] at which the ray enters the first obstacle cell (0 if it
/// starts in one), or `f64::INFINITY` when nothing is hit within `max_range_cells`.
#[inline(always)]
pub(crate) fn trace(r: &GridRays, gx: f64, gy: f64, dx: f64, dy: f64) -> f64 {
    let (t, col, row) = match start(r, gx, gy, dx, dy) {
        Start::At(t, col, row) => (t, col, row),
        Start::OffMapHit => return 0.0,
        Start::Miss => return f64::INFINITY,
    };
    traverse(r, gx, gy, dx, dy, t, col, row)
}

/// The DDA loop from cell `(col, row)`, entered at parameter `t` [cells].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn traverse(
    r: &GridRays,
    gx: f64,
    gy: f64,
    dx: f64,
    dy: f64,
    mut t: f64,
    col: usize,
    row: usize,
) -> f64 {
    let max_t = r.max_range_cells;
    // Parameter of the next vertical / horizontal grid line, and the spacing of such lines.
    let (step_x, mut t_x, dt_x) = if dx > 0.0 {
        (1isize, (col as f64 + 1.0 - gx) / dx, 1.0 / dx)
    } else if dx < 0.0 {
        (-1isize, (col as f64 - gx) / dx, -1.0 / dx)
    } else {
        (0isize, f64::INFINITY, f64::INFINITY)
    };
    let stride = r.stride as isize;
    let (step_y, mut t_y, dt_y) = if dy > 0.0 {
        (stride, (row as f64 + 1.0 - gy) / dy, 1.0 / dy)
    } else if dy < 0.0 {
        (-stride, (row as f64 - gy) / dy, -1.0 / dy)
    } else {
        (0isize, f64::INFINITY, f64::INFINITY)
    };
    let mask = &r.mask[..];
    let mut idx = r.padded_index(col, row) as isize;
    loop {
        // The ring around the grid keeps `idx` in bounds: leaving the grid lands on it first.
        let v = mask[idx as usize];
        if v != FREE {
            return if v == BLOCKED { t } else { f64::INFINITY };
        }
        // Branches, not selects: a branch-free version of this step (and a major-axis walk
        // reading two cells per column) measured 10 % and 70–90 % slower on the bench room.
        if t_x < t_y {
            t = t_x;
            t_x += dt_x;
            idx += step_x;
        } else if t_y < t_x {
            t = t_y;
            t_y += dt_y;
            idx += step_y;
        } else {
            // Exactly through a corner: step diagonally.
            t = t_x;
            t_x += dt_x;
            t_y += dt_y;
            idx += step_x + step_y;
        }
        if t >= max_t {
            return f64::INFINITY;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    fn room() -> OccupancyGrid {
        // 10 × 6 cells of 0.5 m, one occupied column at col 7.
        let mut g = OccupancyGrid::filled(10, 6, 0.5, Pose2::IDENTITY, 0).unwrap();
        for row in 0..6 {
            g.set(7, row, 100).unwrap();
        }
        g
    }

    #[test]
    fn hits_the_near_face_of_the_wall() {
        let c = ExactCaster::new(&room(), 20.0, ObstaclePolicy::default()).unwrap();
        // From x = 1.3 m towards +x: the wall's face is at x = 3.5 m.
        assert!((c.cast(1.3, 1.1, 0.0) - 2.2).abs() < 1e-6);
        // Towards −x: leaves the map at x = 0.
        assert!((c.cast(1.3, 1.1, std::f64::consts::PI) - 1.3).abs() < 1e-6);
        // Inside the wall: 0.
        assert_eq!(c.cast(3.6, 1.1, 0.0), 0.0);
        // Off-map start with off-map = obstacle: 0.
        assert_eq!(c.cast(-1.0, 1.1, 0.0), 0.0);
    }

    #[test]
    fn off_map_free_enters_the_grid_and_caps_at_max_range() {
        let p = ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: false };
        let c = ExactCaster::new(&room(), 20.0, p).unwrap();
        assert!((c.cast(-1.0, 1.1, 0.0) - 4.5).abs() < 1e-6);
        assert_eq!(c.cast(1.0, 1.1, std::f64::consts::PI), 20.0);
        let short = ExactCaster::new(&room(), 1.0, ObstaclePolicy::default()).unwrap();
        assert_eq!(short.cast(1.3, 1.1, 0.0), 1.0);
    }

    #[test]
    fn rejects_bad_max_range() {
        for m in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(ExactCaster::new(&room(), m, ObstaclePolicy::default()).is_err());
        }
    }
}
