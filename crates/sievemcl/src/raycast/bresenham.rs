//! Integer Bresenham traversal, as ROS amcl's `map_calc_range` (`amcl/src/map/map_range.c`).
//!
//! The ray is drawn as the Bresenham line from the cell containing the origin to the cell
//! containing the point at `max_range`, one cell per step of the major axis; the range is the
//! distance between the **centres** of the origin cell and of the first obstacle cell on the
//! line, as amcl computes it. It differs from the exact range ([`super::ExactCaster`]) in three
//! ways, documented and tested:
//!
//! - centre-to-centre distance: on an axis-aligned ray from a cell centre it is the exact range
//!   plus half a cell; in general the origin's offset from its cell centre (≤ √2/2 cell) and the
//!   hit point's offset from the hit cell's centre (≤ √2/2 cell) both enter;
//! - the 8-connected line skips cells that the continuous ray only clips at a corner, so it can
//!   pass diagonal gaps and glancing corners the exact ray hits (it is never shorter than the
//!   exact range from the origin cell's centre along the same line, minus √2/2 cell, because it
//!   visits only cells that line passes through);
//! - the line runs between cell centres, not along the exact ray, so over long ranges it can
//!   hit a different obstacle where the exact ray grazes one.
//!
//! Obstacles follow the [`ObstaclePolicy`] (amcl: unknown and off-map are hits). With off-map
//! free, a ray starting off the grid is clipped to the grid first and drawn from the cell where
//! it enters, the distance still measured from the origin cell's centre.

use super::exact::{start, Start};
use super::mask::{mask_bytes, GridRays, BLOCKED, FREE};
use super::{Bins, Method, ObstaclePolicy, Progress, RayCastConfig, RayCaster};
use crate::error::Result;
use crate::map::OccupancyGrid;

/// amcl-compatible integer ray casting (see the module docs for how it differs from exact).
#[derive(Debug, Clone)]
pub struct BresenhamCaster {
    rays: GridRays,
}

impl BresenhamCaster {
    /// A Bresenham caster on `grid`, returning at most `max_range` [m] (finite, > 0).
    pub fn new(grid: &OccupancyGrid, max_range: f64, policy: ObstaclePolicy) -> Result<Self> {
        Ok(BresenhamCaster { rays: GridRays::new(grid, max_range, policy)? })
    }

    /// Bytes held: the obstacle mask of the padded grid, one per cell.
    pub fn memory_bytes(&self) -> u64 {
        self.rays.mask.len() as u64
    }

    /// [`RayCaster::cast`] plus the number of cells the line visited (origin and hit cell
    /// included; 0 when the ray never reaches the grid): the work measure of the benchmarks.
    pub fn cast_counting(&self, x: f64, y: f64, theta: f64) -> (f32, u32) {
        if !(x.is_finite() && y.is_finite() && theta.is_finite()) {
            return (f32::NAN, 0);
        }
        self.trace(x, y, theta)
    }

    #[inline(always)]
    fn trace(&self, x: f64, y: f64, theta: f64) -> (f32, u32) {
        let r = &self.rays;
        let max = r.max_range as f32;
        let (gx, gy) = r.to_grid(x, y);
        let (dx, dy) = r.direction(theta);
        let (col0, row0) = (gx.floor() as i64, gy.floor() as i64);
        let (col, row) = match start(r, gx, gy, dx, dy) {
            Start::At(_, col, row) => (col as i64, row as i64),
            Start::OffMapHit => return (0.0, 0),
            Start::Miss => return (max, 0),
        };
        let mt = r.max_range_cells;
        let col1 = (gx + mt * dx).floor() as i64;
        let row1 = (gy + mt * dy).floor() as i64;
        let (dcol, drow) = (col1 - col, row1 - row);
        let stride = r.stride as i64;
        let (sc, sr) = (dcol.signum(), drow.signum());
        // Major axis: one cell per step; minor axis: a step whenever the error passes half.
        let steep = drow.abs() > dcol.abs();
        let (n_major, n_minor, step_major, step_minor) = if steep {
            (drow.abs(), dcol.abs(), sr * stride, sc)
        } else {
            (dcol.abs(), drow.abs(), sc, sr * stride)
        };
        let mask = &r.mask[..];
        let start_idx = r.padded_index(col as usize, row as usize);
        let mut idx = start_idx as i64;
        // Twice the Bresenham error term, so that the half-cell test needs no division.
        let mut err2 = 0i64;
        let (two_minor, two_major) = (2 * n_minor, 2 * n_major);
        let mut visited = 1u32;
        let mut v = mask[start_idx];
        while v == FREE {
            if visited as i64 > n_major {
                return (max, visited);
            }
            visited += 1;
            idx += step_major;
            err2 += two_minor;
            // Written as selects so that the minor step compiles branch-free (its pattern is
            // irregular, so a branch would be mispredicted often; see benches/raycast.rs).
            let minor = err2 >= n_major;
            idx += if minor { step_minor } else { 0 };
            err2 -= if minor { two_major } else { 0 };
            // The ring around the grid keeps `idx` in bounds: leaving the grid lands on it first.
            v = mask[idx as usize];
        }
        if v != BLOCKED {
            return (max, visited);
        }
        // The hit cell from its padded index (ring offset 1).
        let (hc, hr) = (idx % stride - 1, idx / stride - 1);
        let (ec, er) = ((hc - col0) as f64, (hr - row0) as f64);
        let d = (ec * ec + er * er).sqrt() * r.resolution;
        (d.min(r.max_range) as f32, visited)
    }
}

impl Method for BresenhamCaster {
    const NAME: &'static str = "bresenham";
    const BINS: Bins = Bins::None;

    /// √2: the line joins the origin cell's centre to the end cell's centre (√2/2 each).
    fn error_bound_cells(_theta_bins: usize, _range_cells: f64) -> f64 {
        std::f64::consts::SQRT_2
    }
    fn predicted_bytes(grid: &OccupancyGrid, _: ObstaclePolicy, _: usize) -> Option<u64> {
        mask_bytes(grid)
    }
    fn build(grid: &OccupancyGrid, c: &RayCastConfig, _: Option<Progress<'_>>) -> Result<Self> {
        BresenhamCaster::new(grid, c.max_range, c.policy)
    }
}

impl RayCaster for BresenhamCaster {
    #[inline]
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
        self.trace(x, y, theta).0
    }

    fn max_range(&self) -> f64 {
        self.rays.max_range
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn centre_to_centre_distance_on_axis_rays() {
        let mut g = OccupancyGrid::filled(20, 20, 0.1, Pose2::IDENTITY, 0).unwrap();
        g.set(15, 4, 100).unwrap();
        let c = BresenhamCaster::new(&g, 5.0, ObstaclePolicy::default()).unwrap();
        // Origin cell (3, 4) centre; obstacle centre 12 cells away; exact would be 11.5.
        let (x, y) = g.cell_center(3, 4);
        let (r, n) = c.cast_counting(x, y, 0.0);
        assert!((r - 1.2).abs() < 1e-6, "{r}");
        assert_eq!(n, 13);
        // Towards −x: off-map ring at col −1, 4 cells from the origin cell centre.
        assert!((c.cast(x, y, std::f64::consts::PI) - 0.4).abs() < 1e-6);
    }
}
