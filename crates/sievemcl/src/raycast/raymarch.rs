//! Sphere tracing on a Euclidean distance transform, exact by construction.
//!
//! Far from obstacles the ray jumps ahead by a distance that provably contains no obstacle; near
//! obstacles it falls back to exact cell traversal ([`super::ExactCaster`]'s Amanatides–Woo
//! steps). The free radius of a point `p` in cell `c` follows from the [`DistanceField`] value
//! `D(c)` (centre of `c` to the nearest obstacle centre) by the triangle inequality: every
//! point of every obstacle cell lies at least `D(c) − √2` cells from `p` (each of `p` and the
//! obstacle point is within √2/2 cell of its cell centre). With off-map as an obstacle the
//! radius is also capped by the cell's distance to the grid boundary.
//!
//! Because a jump never passes an obstacle cell and the last approach is an exact traversal, the
//! result equals the exact range up to floating-point rounding of the jump end points
//! (≈ 1e-12 cells): the documented error bound is that of [`super::ExactCaster`]. It is faster
//! where rays cross open space; the benches measure by how much.

use super::exact::{start, Start};
use super::mask::{mask_bytes, GridRays, BLOCKED, FREE};
use super::{Bins, Method, ObstaclePolicy, Progress, RayCastConfig, RayCaster};
use crate::error::Result;
use crate::map::{DistanceField, OccupancyGrid};

/// A padded-cell value that stops the ray with a hit.
const STOP_HIT: f32 = -1.0;
/// A padded-cell value that stops the ray without a hit (the off-map ring, off-map free).
const STOP_EXIT: f32 = -2.0;
/// Free radii below this [cells] are walked cell by cell: a jump (a few multiplications and a
/// floor) costs about as much as two traversal steps.
const JUMP_MIN_CELLS: f32 = 2.0;

/// Sphere-tracing ray casting on a distance field (exact; see the module docs).
#[derive(Debug, Clone)]
pub struct RaymarchCaster {
    pub(crate) rays: GridRays,
    /// Per padded cell: the guaranteed free radius [cells] (≥ 0) of any point in the cell, or
    /// [`STOP_HIT`] / [`STOP_EXIT`].
    free_radius: Vec<f32>,
}

impl RaymarchCaster {
    /// A sphere-tracing caster on `grid`, returning at most `max_range` [m] (finite, > 0). Builds
    /// the distance field: O(cells) time and 4 bytes per cell.
    pub fn new(grid: &OccupancyGrid, max_range: f64, policy: ObstaclePolicy) -> Result<Self> {
        let rays = GridRays::new(grid, max_range, policy)?;
        let df = DistanceField::new(grid, policy.unknown_is_obstacle);
        let (w, h) = (rays.width, rays.height);
        let inv_res = 1.0 / rays.resolution;
        let mut free_radius: Vec<f32> = rays
            .mask
            .iter()
            .map(|&m| match m {
                FREE => 0.0,
                BLOCKED => STOP_HIT,
                _ => STOP_EXIT,
            })
            .collect();
        for row in 0..h {
            for col in 0..w {
                let i = rays.padded_index(col, row);
                if rays.mask[i] != FREE {
                    continue;
                }
                let d = df.distances()[row * w + col] as f64 * inv_res;
                // f32 distances carry a relative error of 6e-8; take it off to stay conservative.
                let mut radius = d * (1.0 - 1e-6) - std::f64::consts::SQRT_2;
                if policy.off_map_is_obstacle {
                    let edge = col.min(row).min(w - 1 - col).min(h - 1 - row) as f64;
                    radius = radius.min(edge);
                }
                free_radius[i] = radius.clamp(0.0, f32::MAX as f64) as f32;
            }
        }
        Ok(RaymarchCaster { rays, free_radius })
    }

    /// Bytes held: the obstacle mask and the free radius (4 bytes) of every padded cell.
    pub fn memory_bytes(&self) -> u64 {
        (self.rays.mask.len() + self.free_radius.len() * 4) as u64
    }

    /// Exact range parameter [cells], `f64::INFINITY` when nothing is hit within max range.
    #[inline(always)]
    pub(crate) fn trace(&self, gx: f64, gy: f64, dx: f64, dy: f64) -> f64 {
        let r = &self.rays;
        let (mut t, mut col, mut row) = match start(r, gx, gy, dx, dy) {
            Start::At(t, col, row) => (t, col, row),
            Start::OffMapHit => return 0.0,
            Start::Miss => return f64::INFINITY,
        };
        let max_t = r.max_range_cells;
        let stride = r.stride as isize;
        let (step_x, inv_dx) = if dx > 0.0 {
            (1isize, 1.0 / dx)
        } else if dx < 0.0 {
            (-1isize, 1.0 / dx)
        } else {
            (0, f64::INFINITY)
        };
        let (step_y, inv_dy) = if dy > 0.0 {
            (stride, 1.0 / dy)
        } else if dy < 0.0 {
            (-stride, 1.0 / dy)
        } else {
            (0, f64::INFINITY)
        };
        let (dt_x, dt_y) = (inv_dx.abs(), inv_dy.abs());
        // Parameter of the next grid line crossed on each axis, from cell (col, row).
        let next_x = |col: usize| next_line(col, gx, dx, inv_dx);
        let next_y = |row: usize| next_line(row, gy, dy, inv_dy);
        let fr = &self.free_radius[..];
        let mut t_x = next_x(col);
        let mut t_y = next_y(row);
        let mut idx = r.padded_index(col, row) as isize;
        loop {
            let v = fr[idx as usize];
            if v < 0.0 {
                return if v == STOP_HIT { t } else { f64::INFINITY };
            }
            if v >= JUMP_MIN_CELLS {
                t += v as f64;
                if t >= max_t {
                    return f64::INFINITY;
                }
                let (px, py) = (gx + t * dx, gy + t * dy);
                if !r.inside(px, py) {
                    // Only reachable through rounding at the boundary (the radius is capped by
                    // the boundary distance when off-map is an obstacle), or off-map free.
                    return if r.policy.off_map_is_obstacle { t } else { f64::INFINITY };
                }
                col = px as usize;
                row = py as usize;
                t_x = next_x(col);
                t_y = next_y(row);
                idx = r.padded_index(col, row) as isize;
                continue;
            }
            // Kept monotone (`t.max`): after a jump, the landing cell's grid lines are
            // recomputed from the ray origin and may lie a rounding error behind `t`; a step
            // back could undo the jump forever. Branches, not selects: measured faster here.
            if t_x < t_y {
                t = t.max(t_x);
                t_x += dt_x;
                idx += step_x;
            } else if t_y < t_x {
                t = t.max(t_y);
                t_y += dt_y;
                idx += step_y;
            } else {
                t = t.max(t_x);
                t_x += dt_x;
                t_y += dt_y;
                idx += step_x + step_y;
            }
            if t >= max_t {
                return f64::INFINITY;
            }
        }
    }
}

impl Method for RaymarchCaster {
    const NAME: &'static str = "raymarch";
    const BINS: Bins = Bins::None;

    /// Exact by construction.
    fn error_bound_cells(_theta_bins: usize, _range_cells: f64) -> f64 {
        0.0
    }
    /// The mask plus the f32 free radius of every padded cell.
    fn predicted_bytes(grid: &OccupancyGrid, _: ObstaclePolicy, _: usize) -> Option<u64> {
        mask_bytes(grid)?.checked_mul(5)
    }
    fn build(grid: &OccupancyGrid, c: &RayCastConfig, _: Option<Progress<'_>>) -> Result<Self> {
        RaymarchCaster::new(grid, c.max_range, c.policy)
    }
}

impl RayCaster for RaymarchCaster {
    #[inline]
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
        let (gx, gy) = self.rays.to_grid(x, y);
        let (dx, dy) = self.rays.direction(theta);
        let t = self.trace(gx, gy, dx, dy);
        self.rays.to_range(t)
    }

    fn max_range(&self) -> f64 {
        self.rays.max_range
    }
}

/// Parameter `t` of the ray `g + t·d` (one axis, in cells; `inv_d = 1/d`) at the next grid
/// line it crosses from cell `cell`: the cell's upper side when `d > 0`, its lower side when
/// `d < 0`, never when `d = 0`.
#[inline(always)]
fn next_line(cell: usize, g: f64, d: f64, inv_d: f64) -> f64 {
    if d > 0.0 {
        (cell as f64 + 1.0 - g) * inv_d
    } else if d < 0.0 {
        (cell as f64 - g) * inv_d
    } else {
        f64::INFINITY
    }
}
