//! The grid geometry and obstacle mask shared by the traversal-based casters.

use super::ObstaclePolicy;
use crate::error::{Error, Result};
use crate::map::{CellClass, OccupancyGrid};

/// A free cell: the ray continues.
pub(crate) const FREE: u8 = 0;
/// An obstacle cell: the ray stops and reports a hit.
pub(crate) const BLOCKED: u8 = 1;
/// A cell of the border ring when off-map is not an obstacle: the ray stops without a hit.
pub(crate) const EXIT: u8 = 2;

/// The grid frame of an [`OccupancyGrid`] plus its obstacle mask under an [`ObstaclePolicy`].
///
/// The mask is padded with a one-cell ring around the grid (`BLOCKED` when off-map cells are
/// obstacles, `EXIT` otherwise). Any 4- or 8-connected walk that leaves the grid steps on the
/// ring first, so the traversal loops need no bounds test of their own.
#[derive(Debug, Clone)]
pub(crate) struct GridRays {
    pub width: usize,
    pub height: usize,
    /// Row stride of `mask` [cells]: `width + 2`.
    pub stride: usize,
    /// Cell side [m].
    pub resolution: f64,
    inv_resolution: f64,
    origin_x: f64,
    origin_y: f64,
    cos_yaw: f64,
    sin_yaw: f64,
    pub origin_yaw: f64,
    pub policy: ObstaclePolicy,
    /// Padded mask, `(height + 2) × stride`; cell `(col, row)` at `(row + 1)·stride + col + 1`.
    pub mask: Vec<u8>,
    /// Largest range returned [m], > 0.
    pub max_range: f64,
    /// `max_range` in cells.
    pub max_range_cells: f64,
}

/// Bytes of the obstacle mask of `grid`: one per cell of the grid padded by one cell on every
/// side; `None` on overflow.
pub(crate) fn mask_bytes(grid: &OccupancyGrid) -> Option<u64> {
    (grid.width() as u64 + 2).checked_mul(grid.height() as u64 + 2)
}

/// Validates a `max_range` argument [m]: finite and > 0.
pub(crate) fn check_max_range(max_range: f64) -> Result<()> {
    if max_range.is_finite() && max_range > 0.0 {
        Ok(())
    } else {
        Err(Error::config("max_range", format!("must be finite and > 0, got {max_range}")))
    }
}

impl GridRays {
    pub fn new(grid: &OccupancyGrid, max_range: f64, policy: ObstaclePolicy) -> Result<Self> {
        check_max_range(max_range)?;
        let (w, h) = (grid.width(), grid.height());
        let stride = w + 2;
        let ring = if policy.off_map_is_obstacle { BLOCKED } else { EXIT };
        let mut mask = vec![ring; stride * (h + 2)];
        for row in 0..h {
            let src = &grid.data()[row * w..(row + 1) * w];
            let dst = &mut mask[(row + 1) * stride + 1..(row + 1) * stride + 1 + w];
            for (d, &v) in dst.iter_mut().zip(src) {
                *d = match OccupancyGrid::classify(v) {
                    CellClass::Free => FREE,
                    CellClass::Occupied => BLOCKED,
                    CellClass::Unknown if policy.unknown_is_obstacle => BLOCKED,
                    CellClass::Unknown => FREE,
                };
            }
        }
        let origin = grid.origin();
        let (sin_yaw, cos_yaw) = origin.yaw.sin_cos();
        let resolution = grid.resolution();
        Ok(GridRays {
            width: w,
            height: h,
            stride,
            resolution,
            inv_resolution: 1.0 / resolution,
            origin_x: origin.x,
            origin_y: origin.y,
            cos_yaw,
            sin_yaw,
            origin_yaw: origin.yaw,
            policy,
            mask,
            max_range,
            max_range_cells: max_range / resolution,
        })
    }

    /// Map-frame point [m] → continuous grid coordinates [cells].
    #[inline(always)]
    pub fn to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        let dx = x - self.origin_x;
        let dy = y - self.origin_y;
        (
            (self.cos_yaw * dx + self.sin_yaw * dy) * self.inv_resolution,
            (-self.sin_yaw * dx + self.cos_yaw * dy) * self.inv_resolution,
        )
    }

    /// Map-frame heading [rad] → grid-frame heading [rad] (not normalised).
    #[inline(always)]
    pub fn grid_angle(&self, theta: f64) -> f64 {
        theta - self.origin_yaw
    }

    /// Grid-frame unit direction of the map-frame heading `theta` [rad].
    #[inline(always)]
    pub fn direction(&self, theta: f64) -> (f64, f64) {
        let (s, c) = self.grid_angle(theta).sin_cos();
        (c, s)
    }

    /// Whether the grid point lies on the grid, `[0, width) × [0, height)`.
    #[inline(always)]
    pub fn inside(&self, gx: f64, gy: f64) -> bool {
        gx >= 0.0 && gy >= 0.0 && gx < self.width as f64 && gy < self.height as f64
    }

    /// The grid point of the map-frame point `(x, y)` [m] when it and the yaw `yaw` [rad] are
    /// finite and it lies on the grid: where a caster answers all the beams of
    /// [`RayCaster::cast_pose`](super::RayCaster::cast_pose) from one cell (elsewhere it casts
    /// them one by one, [`cast_each`](super::cast_each)).
    #[inline(always)]
    pub fn locate(&self, x: f64, y: f64, yaw: f64) -> Option<(f64, f64)> {
        let (gx, gy) = self.to_grid(x, y);
        (x.is_finite() && y.is_finite() && yaw.is_finite() && self.inside(gx, gy))
            .then_some((gx, gy))
    }

    /// Padded mask index of the on-grid cell `(col, row)`.
    #[inline(always)]
    pub fn padded_index(&self, col: usize, row: usize) -> usize {
        (row + 1) * self.stride + col + 1
    }

    /// Parameter interval `[t_enter, t_exit]` [cells] over which the ray `g + t·d`, `t ≥ 0`,
    /// lies in the closed grid box `[0, width] × [0, height]`, or `None` if it misses the box.
    #[inline]
    pub fn clip_to_box(&self, gx: f64, gy: f64, dx: f64, dy: f64) -> Option<(f64, f64)> {
        let mut t0 = 0.0_f64;
        let mut t1 = f64::INFINITY;
        for (p, d, hi) in [(gx, dx, self.width as f64), (gy, dy, self.height as f64)] {
            if d == 0.0 {
                // Half-open, as cells are: a ray running along the top or right edge is off-map.
                if !(0.0..hi).contains(&p) {
                    return None;
                }
            } else {
                let inv = 1.0 / d;
                let (a, b) = ((0.0 - p) * inv, (hi - p) * inv);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
        }
        (t0 < t1).then_some((t0, t1))
    }

    /// Converts a hit parameter [cells] to the returned range [m], capped at `max_range`; "no hit"
    /// (`t = +inf`) gives `max_range`.
    #[inline(always)]
    pub fn to_range(&self, t_cells: f64) -> f32 {
        (t_cells * self.resolution).min(self.max_range) as f32
    }
}
