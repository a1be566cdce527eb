//! The giant lookup table of Walsh & Karaman, "CDDT: Fast Approximate 2D Ray Casting for
//! Accelerated Localization" (ICRA 2018, arXiv:1705.01167), section III ("LUT").
//!
//! Precomputes, for every cell and every one of `theta_bins` heading bins, the exact range
//! (traced by [`super::RaymarchCaster`], exact) of the ray from the **cell centre** along the **bin centre** heading.
//! A query then costs one table read. The discretisation is the method's documented error:
//!
//! - `cast(x, y, θ)` returns exactly `R(c, θ_k)`, the exact range from the centre `c` of the
//!   cell containing `(x, y)` along `θ_k = yaw₀ + (k + ½)·2π/theta_bins`, where bin `k` is the
//!   one containing `θ − yaw₀` (`yaw₀` the grid origin's yaw), up to the storage quantum
//!   `max_range / 65534` (half of it at most; ranges are `u16` fixed point);
//! - so the origin moves by at most √2/2 cell and the heading by at most `π / theta_bins`;
//!   on a surface hit at incidence angle `α` from its normal, at range `r`, that changes the
//!   range by about `√2/2 + r·(π/theta_bins)·tan α` cells, and unboundedly where the perturbed
//!   ray passes an obstacle edge the true ray hits (or the reverse), as for any discretised
//!   method.
//!
//! Rays starting off the grid are not in the table: with off-map as an obstacle they return 0,
//! otherwise they are cast exactly.
//!
//! Memory: `width · height · theta_bins · 2` bytes, checked against a budget before anything is
//! allocated ([`Error::TableTooLarge`]). Layout: cell-major with the bins of one cell adjacent,
//! so the beams of one particle read one contiguous run (particle-major locality).

use rayon::prelude::*;

use super::exact::trace;
use super::mask::{check_max_range, GridRays, FREE};
use super::raymarch::RaymarchCaster;
use super::{ObstaclePolicy, RayCaster};
use crate::error::{Error, Result};
use crate::map::OccupancyGrid;

/// Stored value of "nothing hit within max range".
const NO_HIT: u16 = u16::MAX;
/// Largest stored range value, standing for `max_range`.
const MAX_CODE: u16 = u16::MAX - 1;

/// Lookup-table ray casting with heading discretisation (see the module docs for the bound).
#[derive(Debug, Clone)]
pub struct LutCaster {
    rays: GridRays,
    theta_bins: usize,
    /// Bins per radian, `theta_bins / 2π`.
    bins_per_rad: f64,
    /// Metres per stored unit, `max_range / 65534`.
    metres_per_code: f32,
    table: Vec<u16>,
}

impl LutCaster {
    /// Bytes the table of `grid` with `theta_bins` bins takes, or `None` on overflow.
    pub fn table_bytes(grid: &OccupancyGrid, theta_bins: usize) -> Option<u64> {
        (grid.width() as u64)
            .checked_mul(grid.height() as u64)?
            .checked_mul(theta_bins as u64)?
            .checked_mul(std::mem::size_of::<u16>() as u64)
    }

    /// Builds the table on `grid` (in parallel), returning at most `max_range` [m] (finite and
    /// positive), with `theta_bins` ≥ 1 heading bins over 2π. Refused with
    /// [`Error::TableTooLarge`] before allocating when the table exceeds `memory_budget_bytes`.
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f64,
        policy: ObstaclePolicy,
        theta_bins: usize,
        memory_budget_bytes: u64,
    ) -> Result<Self> {
        check_max_range(max_range)?;
        if theta_bins == 0 {
            return Err(Error::config("theta_bins", "must be ≥ 1, got 0"));
        }
        let needed = Self::table_bytes(grid, theta_bins).unwrap_or(u64::MAX);
        if needed > memory_budget_bytes {
            return Err(Error::TableTooLarge {
                method: "lut".into(),
                needed_bytes: needed,
                budget_bytes: memory_budget_bytes,
            });
        }
        // The table entries are traced by sphere tracing, exact and several times faster than
        // plain traversal in open space (benches/raycast.rs prints the build time).
        let marcher = RaymarchCaster::new(grid, max_range, policy)?;
        let rays = marcher.rays.clone();
        let (w, h) = (rays.width, rays.height);
        let bin_width = std::f64::consts::TAU / theta_bins as f64;
        let dirs: Vec<(f64, f64)> = (0..theta_bins)
            .map(|k| {
                let (s, c) = ((k as f64 + 0.5) * bin_width).sin_cos();
                (c, s)
            })
            .collect();
        let cells_per_code = rays.max_range_cells / MAX_CODE as f64;
        // One spare entry after the last cell: the vectorised `cast_pose` reads entries as
        // 32-bit words, two bytes past the one it keeps.
        let mut table = vec![0u16; w * h * theta_bins + 1];
        table[..w * h * theta_bins].par_chunks_mut(w * theta_bins).enumerate().for_each(
            |(row, line)| {
                for (col, bins) in line.chunks_exact_mut(theta_bins).enumerate() {
                    if rays.mask[rays.padded_index(col, row)] != FREE {
                        continue; // the centre lies in an obstacle: 0 in every direction
                    }
                    let (cx, cy) = (col as f64 + 0.5, row as f64 + 0.5);
                    for (v, &(dx, dy)) in bins.iter_mut().zip(&dirs) {
                        let t = marcher.trace(cx, cy, dx, dy);
                        *v = if t.is_finite() {
                            (t / cells_per_code).round().min(MAX_CODE as f64) as u16
                        } else {
                            NO_HIT
                        };
                    }
                }
            },
        );
        Ok(LutCaster {
            theta_bins,
            bins_per_rad: theta_bins as f64 / std::f64::consts::TAU,
            metres_per_code: (rays.max_range / MAX_CODE as f64) as f32,
            rays,
            table,
        })
    }

    /// Number of heading bins over 2π.
    pub fn theta_bins(&self) -> usize {
        self.theta_bins
    }

    /// Bytes held by the table (with its one spare entry).
    pub fn table_len_bytes(&self) -> u64 {
        (self.table.len() * std::mem::size_of::<u16>()) as u64
    }

    /// The ranges of the beams `angles` [rad] (laser frame) from the on-grid cell `cell` and
    /// laser yaw `yaw` [rad] (map frame), four beams at a time; bit-identical to [`Self::cast`].
    ///
    /// # Safety
    /// The CPU must support AVX2; `cell` must be on the grid; `out.len() == angles.len()`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn cast_cell_avx2(&self, cell: usize, yaw: f64, angles: &[f64], out: &mut [f32]) {
        use std::arch::x86_64::*;
        let n = self.theta_bins;
        let first = cell * n;
        let bins = &self.table[first..first + n];
        // SAFETY: a 32-bit read at entry `first + k`, k < n, ends at most at entry
        // `first + n`, which exists: the table has one spare entry after the last cell.
        let words = self.table.as_ptr().add(first) as *const i32;
        let yaw_v = _mm256_set1_pd(yaw);
        let yaw0 = _mm256_set1_pd(self.rays.origin_yaw);
        let per_rad = _mm256_set1_pd(self.bins_per_rad);
        let lo = _mm256_set1_pd(-(n as f64));
        let hi = _mm256_set1_pd(2.0 * n as f64);
        let nv = _mm_set1_epi32(n as i32);
        let zero = _mm_setzero_si128();
        let low16 = _mm_set1_epi32(0xffff);
        let per_code = _mm_set1_ps(self.metres_per_code);
        let max_range = _mm_set1_ps(self.rays.max_range as f32);
        let blocks = angles.len() / 4;
        for j in 0..blocks {
            let k0 = 4 * j;
            // SAFETY (loads and stores): k0 + 4 <= angles.len() == out.len().
            let a = _mm256_loadu_pd(angles.as_ptr().add(k0));
            // As `cast`: grid_angle(yaw + a) · bins_per_rad, then `floor`.
            let t = _mm256_mul_pd(_mm256_sub_pd(_mm256_add_pd(yaw_v, a), yaw0), per_rad);
            let t = _mm256_floor_pd(t);
            let inside = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GE_OQ>(t, lo),
                _mm256_cmp_pd::<_CMP_LT_OQ>(t, hi),
            );
            if _mm256_movemask_pd(inside) != 0b1111 {
                // More than a turn away, or not finite: the general path.
                for k in k0..k0 + 4 {
                    let b = self.bin(self.rays.grid_angle(yaw + angles[k]));
                    out[k] = if angles[k].is_finite() { self.decode(bins[b]) } else { f32::NAN };
                }
                continue;
            }
            // Wrap [−n, 2n) into [0, n).
            let k = _mm256_cvttpd_epi32(t);
            let k = _mm_add_epi32(k, _mm_and_si128(_mm_cmplt_epi32(k, zero), nv));
            let k = _mm_sub_epi32(k, _mm_andnot_si128(_mm_cmplt_epi32(k, nv), nv));
            let v = _mm_and_si128(_mm_i32gather_epi32::<2>(words, k), low16);
            let r = _mm_min_ps(_mm_mul_ps(_mm_cvtepi32_ps(v), per_code), max_range);
            _mm_storeu_ps(out.as_mut_ptr().add(k0), r);
        }
        for k in 4 * blocks..angles.len() {
            let b = self.bin(self.rays.grid_angle(yaw + angles[k]));
            out[k] = if angles[k].is_finite() { self.decode(bins[b]) } else { f32::NAN };
        }
    }

    /// The bin of the grid-frame heading `a` [rad], any finite value.
    #[inline(always)]
    fn bin(&self, a: f64) -> usize {
        // `floor` by truncation and a correction: `f64::floor` is a libm call on baseline x86-64
        // (no SSE4.1 `roundsd`); inlining it took the beam model with this caster from 17.7 to
        // 16.6 ns per beam·particle (benches/sensor.rs `beam_model/lut`). Casts saturate, so the
        // result equals `floor` for every finite `t`.
        let t = a * self.bins_per_rad;
        let k = t as i64;
        let k = if (k as f64) > t { k - 1 } else { k };
        let n = self.theta_bins as i64;
        // Headings within one turn of the bins need no division.
        let k = if k < 0 { k + n } else { k };
        (if (k as u64) < n as u64 { k } else { k.rem_euclid(n) }) as usize
    }

    /// The range [m] of a stored value; `NO_HIT` (one code above `MAX_CODE`) decodes above
    /// `max_range` and is clamped to it with the rest, without a branch.
    #[inline(always)]
    fn decode(&self, v: u16) -> f32 {
        (v as f32 * self.metres_per_code).min(self.rays.max_range as f32)
    }

    /// Exact cast for origins off the grid (not in the table).
    #[cold]
    fn cast_off_grid(&self, gx: f64, gy: f64, theta: f64) -> f32 {
        if self.rays.policy.off_map_is_obstacle {
            return 0.0;
        }
        let (dx, dy) = self.rays.direction(theta);
        let t = trace(&self.rays, gx, gy, dx, dy);
        self.rays.to_range(t)
    }
}

impl RayCaster for LutCaster {
    #[inline]
    fn cast(&self, x: f64, y: f64, theta: f64) -> f32 {
        if !(x.is_finite() && y.is_finite() && theta.is_finite()) {
            return f32::NAN;
        }
        let (gx, gy) = self.rays.to_grid(x, y);
        if !self.rays.inside(gx, gy) {
            return self.cast_off_grid(gx, gy, theta);
        }
        let cell = gy as usize * self.rays.width + gx as usize;
        let k = self.bin(self.rays.grid_angle(theta));
        self.decode(self.table[cell * self.theta_bins + k])
    }

    fn max_range(&self) -> f64 {
        self.rays.max_range
    }

    /// Locates the cell once and reads one contiguous run of the table for all beams.
    fn cast_pose(&self, x: f64, y: f64, yaw: f64, angles: &[f64], out: &mut [f32]) {
        let (gx, gy) = self.rays.to_grid(x, y);
        if !(x.is_finite() && y.is_finite() && yaw.is_finite() && self.rays.inside(gx, gy)) {
            for (o, a) in out.iter_mut().zip(angles) {
                *o = self.cast(x, y, yaw + a);
            }
            return;
        }
        let cell = gy as usize * self.rays.width + gx as usize;
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && out.len() == angles.len() {
                // SAFETY: AVX2 is available, the cell is on the grid, the lengths agree.
                unsafe { self.cast_cell_avx2(cell, yaw, angles, out) };
                return;
            }
        }
        let bins = &self.table[cell * self.theta_bins..(cell + 1) * self.theta_bins];
        for (o, a) in out.iter_mut().zip(angles) {
            // The same expression as `cast`, so both give bit-identical results.
            let k = self.bin(self.rays.grid_angle(yaw + a));
            *o = if a.is_finite() { self.decode(bins[k]) } else { f32::NAN };
        }
    }
}
