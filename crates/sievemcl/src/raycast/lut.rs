//! The giant lookup table of Walsh & Karaman, "CDDT: Fast Approximate 2D Ray Casting for
//! Accelerated Localization" (ICRA 2018, arXiv:1705.01167), section II-C ("Lookup Table").
//!
//! Precomputes, for every **free** cell (the cells a particle can stand in: value class
//! [`CellClass::Free`], whatever the policy) and every one of `theta_bins` heading bins, the
//! exact range (Amanatides–Woo traversal, as [`super::ExactCaster`]) of the ray from the
//! **cell centre** along the **bin centre** heading. A query then costs one table read. The
//! discretisation is the method's documented error:
//!
//! - `cast(x, y, θ)` returns `R(c, θ_k)`, the exact range from the centre `c` of the cell
//!   containing `(x, y)` along `θ_k = yaw₀ + (k + ½)·2π/theta_bins`, where bin `k` is the one
//!   containing `θ − yaw₀` (`yaw₀` the grid origin's yaw), up to the storage quantum (half of
//!   it at most; ranges are `u16` fixed point, see below);
//! - so the origin moves by at most √2/2 cell and the heading by at most `π / theta_bins`: the
//!   cast ray stays within `√2/2 + r·sin(π/theta_bins)` cells of the true ray up to range `r`
//!   [cells]. On a surface hit at incidence angle `α` from its normal, at range `r`, that
//!   changes the range by about `√2/2 + r·(π/theta_bins)·tan α` cells, and unboundedly where the
//!   perturbed ray passes an obstacle edge the true ray hits (or the reverse), as for any
//!   discretised method.
//!
//! Cells that are not free are not stored and keep the same answer, computed on the fly: 0 in
//! an obstacle cell (occupied, or unknown when unknown is an obstacle), otherwise (unknown
//! cells when unknown is free) the same traversal from the cell centre along the bin centre,
//! quantised like a table entry. Rays starting off the grid are not in the table either: with
//! off-map as an obstacle they return 0, otherwise they are cast exactly.
//!
//! **Range quantum**: ranges are stored as `u16` codes of `q = min(max_range, D) / 65534`,
//! where `D` is the grid diagonal (no ray from inside the grid hits anything farther), so
//! that an absurd `max_range` (1e9 m) keeps a fine quantum. The table is refused (an
//! [`Error::Config`] naming `max_range`) when `q` would exceed half a cell, which needs both a
//! `max_range` and a grid diagonal over 32767 cells.
//!
//! **Memory**: `2 · free_cells · theta_bins` bytes of table ([`LutCaster::table_bytes`],
//! checked against the budget before anything is allocated, [`Error::TableTooLarge`]), plus
//! one spare entry, 4 bytes per cell for the index from cell to table row, and the 1-byte
//! obstacle mask of the padded grid ([`LutCaster::memory_bytes_for`], what `auto` predicts).
//! Layout: free-cell-major with the bins of one cell adjacent, so the beams of one particle
//! read one contiguous run (particle-major locality).
//!
//! **Build**: every ray of one heading bin is a translate, by whole cells, of the ray from the
//! centre of cell (0, 0), so the traversal is computed once per bin as a *pattern* (the cell
//! offsets in visiting order and their entry ranges, bit-identical to a traversal from any
//! centre: the offsets from a centre to the grid lines are the same ½ cell). A table entry is
//! then the first pattern step that lands on a non-free cell, and 64 adjacent cells across the
//! bin's major axis (a column's rows for a flat bin, a row's columns for a steep one) walk the
//! pattern together: their cells at one step are 64 consecutive bits of a bitset of the mask
//! laid out along that line, one shift and one AND for all of them, whatever their ranges. Rows
//! are built in parallel (rayon) in bands of 64, tile by tile of 64 × 64 cells.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::exact::trace;
use super::mask::{GridRays, BLOCKED, FREE};
use super::{
    cast_each, heading_displacement_cells, Bins, Method, ObstaclePolicy, Progress, RayCastConfig,
    RayCaster,
};
use crate::error::{Error, Result};
use crate::map::{CellClass, OccupancyGrid};
use crate::par;

/// Stored value of "nothing hit within max range".
const NO_HIT: u16 = u16::MAX;
/// Largest stored range value, standing for the range cap `min(max_range, diagonal)`.
const MAX_CODE: u16 = u16::MAX - 1;
/// Index value of a cell that has no table row (not free).
const NOT_STORED: u32 = u32::MAX;
/// Cells walked together by the build (bits of a `u64`), and the rows of a build band.
const LANES: usize = 64;
/// Bits before and after each line of the build bitsets, so that the 64-bit windows of a group
/// whose live lanes are on the padded grid stay in its line.
const MARGIN: usize = LANES;
/// Largest range quantum accepted [cells].
const MAX_QUANTUM_CELLS: f64 = 0.5;

/// Lookup-table ray casting with heading discretisation (see the module docs for the bound).
#[derive(Debug, Clone)]
pub struct LutCaster {
    rays: GridRays,
    theta_bins: usize,
    /// Bins per radian, `theta_bins / 2π`.
    bins_per_rad: f64,
    /// Metres per stored unit, `q`.
    metres_per_code: f32,
    /// Cells per stored unit, `q / resolution`.
    cells_per_code: f64,
    /// Per grid cell (row-major): its table row, or [`NOT_STORED`].
    index: Vec<u32>,
    /// `free_cells · theta_bins` entries plus one spare.
    table: Vec<u16>,
}

/// The ordered cells of the traversal of one heading bin from a cell centre, as bit offsets in
/// one bitset layout, with the stored code of the range at which each is entered.
struct Pattern {
    /// The bin's major axis is x (|cos| ≥ |sin|): lanes are a column's rows, bitsets
    /// column-major; otherwise a row's columns, bitsets row-major.
    x_major: bool,
    offsets: Vec<isize>,
    codes: Vec<u16>,
}

impl LutCaster {
    /// Bytes of the table proper on `grid` with `theta_bins` bins, `2 · free_cells ·
    /// theta_bins` (what the memory budget bounds), or `None` on overflow. The caster holds
    /// [`LutCaster::memory_bytes_for`] in all.
    pub fn table_bytes(grid: &OccupancyGrid, theta_bins: usize) -> Option<u64> {
        let free = grid.data().iter().filter(|&&v| is_free(v)).count() as u64;
        free.checked_mul(theta_bins as u64)?.checked_mul(2)
    }

    /// Bytes the caster holds on `grid` with `theta_bins` bins: the table with its one spare
    /// entry, the index (4 bytes per cell) and the obstacle mask (1 byte per padded cell);
    /// `None` on overflow.
    pub fn memory_bytes_for(grid: &OccupancyGrid, theta_bins: usize) -> Option<u64> {
        let (w, h) = (grid.width() as u64, grid.height() as u64);
        let cells = w.checked_mul(h)?;
        let padded = (w + 2).checked_mul(h + 2)?;
        Self::table_bytes(grid, theta_bins)?
            .checked_add(2)?
            .checked_add(cells.checked_mul(4)?)?
            .checked_add(padded)
    }

    /// Number of heading bins over 2π.
    pub fn theta_bins(&self) -> usize {
        self.theta_bins
    }

    /// Number of cells with a table row (the free cells).
    pub fn stored_cells(&self) -> usize {
        (self.table.len() - 1) / self.theta_bins
    }

    /// Bytes held by the table (with its one spare entry).
    pub fn table_len_bytes(&self) -> u64 {
        (self.table.len() * 2) as u64
    }

    /// Bytes held in all: table, index and mask ([`LutCaster::memory_bytes_for`] of the grid
    /// it was built on).
    pub fn memory_bytes(&self) -> u64 {
        (self.table.len() * 2 + self.index.len() * 4 + self.rays.mask.len()) as u64
    }

    /// The ranges of the beams `angles` [rad] (laser frame) from the cell whose table row
    /// starts at entry `first`, laser yaw `yaw` [rad] (map frame), four beams at a time;
    /// bit-identical to [`Self::cast`].
    ///
    /// # Safety
    /// The CPU must support AVX2; `first + theta_bins < table.len()`;
    /// `out.len() == angles.len()`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn cast_row_avx2(&self, first: usize, yaw: f64, angles: &[f64], out: &mut [f32]) {
        use std::arch::x86_64::*;
        let n = self.theta_bins;
        let bins = &self.table[first..first + n];
        // SAFETY: a 32-bit read at entry `first + k`, k < n, ends at most at entry
        // `first + n`, which exists: the table has one spare entry after the last row.
        let words = self.table.as_ptr().add(first) as *const i32;
        let yaw_v = _mm256_set1_pd(yaw);
        let yaw0 = _mm256_set1_pd(self.rays.origin_yaw);
        let per_rad = _mm256_set1_pd(self.bins_per_rad);
        let lo = _mm256_set1_pd(-(n as f64));
        let hi = _mm256_set1_pd(2.0 * n as f64);
        let nv = _mm_set1_epi32(n as i32);
        let zero = _mm_setzero_si128();
        let low16 = _mm_set1_epi32(0xffff);
        let no_hit = _mm_set1_epi32(NO_HIT as i32);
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
                    out[k] = self.row_lane(bins, yaw, angles[k]);
                }
                continue;
            }
            // Wrap [−n, 2n) into [0, n).
            let k = _mm256_cvttpd_epi32(t);
            let k = _mm_add_epi32(k, _mm_and_si128(_mm_cmplt_epi32(k, zero), nv));
            let k = _mm_sub_epi32(k, _mm_andnot_si128(_mm_cmplt_epi32(k, nv), nv));
            let v = _mm_and_si128(_mm_i32gather_epi32::<2>(words, k), low16);
            let r = _mm_min_ps(_mm_mul_ps(_mm_cvtepi32_ps(v), per_code), max_range);
            // `NO_HIT` decodes to max_range (the cap may be the grid diagonal, below it).
            let miss = _mm_castsi128_ps(_mm_cmpeq_epi32(v, no_hit));
            let r = _mm_blendv_ps(r, max_range, miss);
            _mm_storeu_ps(out.as_mut_ptr().add(k0), r);
        }
        for k in 4 * blocks..angles.len() {
            out[k] = self.row_lane(bins, yaw, angles[k]);
        }
    }

    /// As [`Self::cast_row_avx2`], eight beams at a time: the same operations lane for lane.
    ///
    /// # Safety
    /// The CPU must support AVX-512F; `first + theta_bins < table.len()`;
    /// `out.len() == angles.len()`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn cast_row_avx512(&self, first: usize, yaw: f64, angles: &[f64], out: &mut [f32]) {
        use std::arch::x86_64::*;
        let n = self.theta_bins;
        let bins = &self.table[first..first + n];
        // SAFETY: as in `cast_row_avx2` (one spare entry after the last row).
        let words = self.table.as_ptr().add(first) as *const i32;
        let yaw_v = _mm512_set1_pd(yaw);
        let yaw0 = _mm512_set1_pd(self.rays.origin_yaw);
        let per_rad = _mm512_set1_pd(self.bins_per_rad);
        let lo = _mm512_set1_pd(-(n as f64));
        let hi = _mm512_set1_pd(2.0 * n as f64);
        let nv = _mm256_set1_epi32(n as i32);
        let zero = _mm256_setzero_si256();
        let low16 = _mm256_set1_epi32(0xffff);
        let no_hit = _mm256_set1_epi32(NO_HIT as i32);
        let per_code = _mm256_set1_ps(self.metres_per_code);
        let max_range = _mm256_set1_ps(self.rays.max_range as f32);
        let blocks = angles.len() / 8;
        for j in 0..blocks {
            let k0 = 8 * j;
            // SAFETY (loads and stores): k0 + 8 <= angles.len() == out.len().
            let a = _mm512_loadu_pd(angles.as_ptr().add(k0));
            let t = _mm512_mul_pd(_mm512_sub_pd(_mm512_add_pd(yaw_v, a), yaw0), per_rad);
            // Round toward −∞ (floor), exceptions suppressed: `_mm256_floor_pd`'s rounding.
            let t = _mm512_roundscale_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(t);
            let inside =
                _mm512_cmp_pd_mask::<_CMP_GE_OQ>(t, lo) & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(t, hi);
            if inside != 0xff {
                for k in k0..k0 + 8 {
                    out[k] = self.row_lane(bins, yaw, angles[k]);
                }
                continue;
            }
            let k = _mm512_cvttpd_epi32(t);
            let k = _mm256_add_epi32(k, _mm256_and_si256(_mm256_cmpgt_epi32(zero, k), nv));
            let k = _mm256_sub_epi32(k, _mm256_andnot_si256(_mm256_cmpgt_epi32(nv, k), nv));
            let v = _mm256_and_si256(_mm256_i32gather_epi32::<2>(words, k), low16);
            let r = _mm256_min_ps(_mm256_mul_ps(_mm256_cvtepi32_ps(v), per_code), max_range);
            let miss = _mm256_castsi256_ps(_mm256_cmpeq_epi32(v, no_hit));
            let r = _mm256_blendv_ps(r, max_range, miss);
            _mm256_storeu_ps(out.as_mut_ptr().add(k0), r);
        }
        for k in 8 * blocks..angles.len() {
            out[k] = self.row_lane(bins, yaw, angles[k]);
        }
    }

    /// Beam `a` [rad, laser frame] of a stored cell's table row `bins`, laser yaw `yaw` [rad]:
    /// the same expression as `cast`, so both give bit-identical results (the SIMD row reads'
    /// lanes outside their fast path, and the portable row read).
    #[inline(always)]
    fn row_lane(&self, bins: &[u16], yaw: f64, a: f64) -> f32 {
        let k = self.bin(self.rays.grid_angle(yaw + a));
        if a.is_finite() {
            self.decode(bins[k])
        } else {
            f32::NAN
        }
    }

    /// Whether the on-grid cell `(col, row)` is not free: every cast from it answers 0 (for a
    /// finite heading), and it has no table row.
    #[inline]
    fn blocked(&self, col: usize, row: usize) -> bool {
        self.rays.mask[self.rays.padded_index(col, row)] != FREE
    }

    /// The bin of the grid-frame heading `a` [rad], any finite value.
    #[inline(always)]
    fn bin(&self, a: f64) -> usize {
        // `floor_i64`, not `f64::floor`: a libm call on baseline x86-64 (no SSE4.1 `roundsd`);
        // inlining it took the beam model with this caster from 17.7 to 16.6 ns per
        // beam·particle (benches/sensor.rs `beam_model/lut`).
        let k = crate::math::floor_i64(a * self.bins_per_rad);
        let n = self.theta_bins as i64;
        // Headings within one turn of the bins need no division.
        let k = if k < 0 { k + n } else { k };
        (if (k as u64) < n as u64 { k } else { k.rem_euclid(n) }) as usize
    }

    /// The range [m] of a stored value (`NO_HIT`: max_range).
    #[inline(always)]
    fn decode(&self, v: u16) -> f32 {
        let max = self.rays.max_range as f32;
        let r = (v as f32 * self.metres_per_code).min(max);
        if v == NO_HIT {
            max
        } else {
            r
        }
    }

    /// The answer of a cell without a table row (not free), on the fly: 0 in an obstacle,
    /// otherwise the table's definition (traversal from the centre along the bin centre,
    /// quantised as a table entry).
    #[cold]
    fn cast_unstored(&self, col: usize, row: usize, k: usize) -> f32 {
        if self.blocked(col, row) {
            return 0.0;
        }
        let bin_width = std::f64::consts::TAU / self.theta_bins as f64;
        let (dy, dx) = ((k as f64 + 0.5) * bin_width).sin_cos();
        let t = trace(&self.rays, col as f64 + 0.5, row as f64 + 0.5, dx, dy);
        self.decode(encode(t, self.cells_per_code))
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

impl Method for LutCaster {
    const NAME: &'static str = "lut";
    const BINS: Bins = Bins::Any;

    /// √2/2 + r·sin(π/bins): the origin snapped to the cell centre, the heading to the bin
    /// centre.
    fn error_bound_cells(theta_bins: usize, range_cells: f64) -> f64 {
        std::f64::consts::FRAC_1_SQRT_2 + heading_displacement_cells(theta_bins, range_cells)
    }
    /// Exact: [`LutCaster::memory_bytes_for`].
    fn predicted_bytes(grid: &OccupancyGrid, _: ObstaclePolicy, theta_bins: usize) -> Option<u64> {
        LutCaster::memory_bytes_for(grid, theta_bins)
    }
    /// Its range quantum over half a cell ([`LutCaster::build`](Method::build) refuses it).
    fn refuse_range(range_cells: f64) -> Option<String> {
        let quantum = range_cells / f64::from(MAX_CODE);
        (quantum > MAX_QUANTUM_CELLS).then(|| format!("range quantum {quantum:.2} cells"))
    }
    /// Builds the table on `grid` (in parallel) as `config` says (its `method` is not read):
    /// returning at most `max_range` [m] (finite and positive), with `theta_bins` ≥ 1 heading
    /// bins over 2π. Refused with [`Error::TableTooLarge`] before allocating when it exceeds
    /// `memory_budget_bytes`, and with [`Error::Config`] on `max_range` when the range quantum
    /// would exceed half a cell. `progress(done, total)` is called after each band of 64 rows,
    /// `done` the rows built so far out of `total` = the grid height (from the rayon workers,
    /// so possibly from several threads at once and out of order; the last call has
    /// `done == total`).
    fn build(
        grid: &OccupancyGrid,
        config: &RayCastConfig,
        progress: Option<Progress<'_>>,
    ) -> Result<Self> {
        let RayCastConfig { max_range, policy, theta_bins, .. } = *config;
        let rays = GridRays::new(grid, max_range, policy)?;
        config.check_theta_bins()?;
        let (w, h) = (rays.width, rays.height);
        let diagonal = ((w * w + h * h) as f64).sqrt();
        let cells_per_code = rays.max_range_cells.min(diagonal) / MAX_CODE as f64;
        if cells_per_code > MAX_QUANTUM_CELLS {
            return Err(Error::config(
                "max_range",
                format!(
                    "the lut stores ranges in 65534 steps of min(max_range, grid diagonal); \
                     {max_range} m on a grid of {w}×{h} cells gives a step of \
                     {cells_per_code:.3} cells, over {MAX_QUANTUM_CELLS}; use cddt or a shorter \
                     max_range"
                ),
            ));
        }
        // Index from cell to table row, and the first table row of every grid row.
        let mut index = Vec::new();
        let mut row_first = Vec::with_capacity(h + 1);
        let mut free = 0u64;
        config.check_budget("lut", Self::table_bytes(grid, theta_bins).unwrap_or(u64::MAX))?;
        index.reserve_exact(w * h);
        for row in 0..h {
            row_first.push(free as usize);
            for &v in &grid.data()[row * w..(row + 1) * w] {
                if is_free(v) {
                    index.push(free as u32);
                    free += 1;
                } else {
                    index.push(NOT_STORED);
                }
            }
        }
        row_first.push(free as usize);
        let free = free as usize;
        let mut table = vec![0u16; free * theta_bins + 1];
        let masks = BuildMasks::new(&rays);
        let patterns = patterns(&rays, &masks, theta_bins, cells_per_code);

        // Split the table into the slices of bands of LANES rows (each band's free cells are
        // contiguous rows of the table) and build them in parallel.
        let mut bands: Vec<(usize, &mut [u16])> = Vec::with_capacity(h.div_ceil(LANES));
        let mut rest = &mut table[..free * theta_bins];
        for r0 in (0..h).step_by(LANES) {
            let r1 = (r0 + LANES).min(h);
            let len = (row_first[r1] - row_first[r0]) * theta_bins;
            let (band, tail) = rest.split_at_mut(len);
            bands.push((r0, band));
            rest = tail;
        }
        let done = AtomicU64::new(0);
        par::for_each(bands.into_par_iter(), |(r0, band)| {
            let r1 = (r0 + LANES).min(h);
            let ctx = Band { w, r0, r1, first: row_first[r0], bins: theta_bins, index: &index };
            ctx.build(&masks, &patterns, band);
            let now = done.fetch_add((r1 - r0) as u64, Ordering::Relaxed) + (r1 - r0) as u64;
            if let Some(p) = progress {
                p(now, h as u64);
            }
        });
        Ok(LutCaster {
            theta_bins,
            bins_per_rad: theta_bins as f64 / std::f64::consts::TAU,
            metres_per_code: (cells_per_code * rays.resolution) as f32,
            cells_per_code,
            rays,
            index,
            table,
        })
    }
}

impl RayCaster for LutCaster {
    #[inline]
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
        let (gx, gy) = self.rays.to_grid(x, y);
        if !self.rays.inside(gx, gy) {
            return self.cast_off_grid(gx, gy, theta);
        }
        let (col, row) = (gx as usize, gy as usize);
        let k = self.bin(self.rays.grid_angle(theta));
        let i = self.index[row * self.rays.width + col];
        if i == NOT_STORED {
            return self.cast_unstored(col, row, k);
        }
        self.decode(self.table[i as usize * self.theta_bins + k])
    }

    fn max_range(&self) -> f64 {
        self.rays.max_range
    }

    /// Locates the cell once and reads one contiguous run of the table for all beams.
    fn cast_pose(&self, x: f64, y: f64, yaw: f64, angles: &[f64], out: &mut [f32]) {
        let (gx, gy) = self.rays.to_grid(x, y);
        let stored = x.is_finite() && y.is_finite() && yaw.is_finite() && self.rays.inside(gx, gy);
        let i = if stored {
            self.index[gy as usize * self.rays.width + gx as usize]
        } else {
            NOT_STORED
        };
        if i == NOT_STORED {
            if stored && self.blocked(gx as usize, gy as usize) {
                // As `cast` (through `cast_unstored`) answers, with no per-beam look-up.
                for (o, a) in out.iter_mut().zip(angles) {
                    *o = if (yaw + a).is_finite() { 0.0 } else { f32::NAN };
                }
                return;
            }
            return cast_each(self, x, y, yaw, angles, out);
        }
        let first = i as usize * self.theta_bins;
        #[cfg(target_arch = "x86_64")]
        {
            if crate::math::has_avx512f() && out.len() == angles.len() {
                // SAFETY: AVX-512F is available, the row is in the table, the lengths agree.
                unsafe { self.cast_row_avx512(first, yaw, angles, out) };
                return;
            }
            if crate::math::has_avx2() && out.len() == angles.len() {
                // SAFETY: AVX2 is available, the row is in the table, the lengths agree.
                unsafe { self.cast_row_avx2(first, yaw, angles, out) };
                return;
            }
        }
        let bins = &self.table[first..first + self.theta_bins];
        for (o, &a) in out.iter_mut().zip(angles) {
            *o = self.row_lane(bins, yaw, a);
        }
    }
}

/// Whether a cell value is free (the cells with a table row).
#[inline]
fn is_free(v: i8) -> bool {
    OccupancyGrid::classify(v) == CellClass::Free
}

/// The stored code of a hit parameter [cells] (`INFINITY`: no hit).
#[inline]
fn encode(t: f64, cells_per_code: f64) -> u16 {
    if t.is_finite() {
        (t / cells_per_code).round().min(MAX_CODE as f64) as u16
    } else {
        NO_HIT
    }
}

/// The traversal pattern of every bin, by the arithmetic of [`super::exact::traverse`] from
/// the centre of cell (0, 0): the same steps and entry parameters as from any other centre.
fn patterns(
    rays: &GridRays,
    masks: &BuildMasks,
    theta_bins: usize,
    cells_per_code: f64,
) -> Vec<Pattern> {
    let bin_width = std::f64::consts::TAU / theta_bins as f64;
    // Bits per line of the column-major and row-major bitsets.
    let col_bits = (masks.col_words * 64) as isize;
    let row_bits = (masks.row_words * 64) as isize;
    // Every ray from a centre on the grid reaches the off-map ring within the diagonal.
    let (w, h) = (rays.width as f64, rays.height as f64);
    let max_t = rays.max_range_cells.min((w * w + h * h).sqrt() + 2.0);
    par::collect((0..theta_bins).into_par_iter().map(|k| {
        let (dy, dx) = ((k as f64 + 0.5) * bin_width).sin_cos();
        let x_major = dx.abs() >= dy.abs();
        let (gx, gy) = (0.5, 0.5);
        let (sx, mut t_x, dt_x) = if dx > 0.0 {
            (1isize, (1.0 - gx) / dx, 1.0 / dx)
        } else if dx < 0.0 {
            (-1isize, (0.0 - gx) / dx, -1.0 / dx)
        } else {
            (0isize, f64::INFINITY, f64::INFINITY)
        };
        let (sy, mut t_y, dt_y) = if dy > 0.0 {
            (1isize, (1.0 - gy) / dy, 1.0 / dy)
        } else if dy < 0.0 {
            (-1isize, (0.0 - gy) / dy, -1.0 / dy)
        } else {
            (0isize, f64::INFINITY, f64::INFINITY)
        };
        let (mut dc, mut dr) = (0isize, 0isize);
        let (mut offsets, mut codes) = (Vec::new(), Vec::new());
        loop {
            let t;
            if t_x < t_y {
                t = t_x;
                t_x += dt_x;
                dc += sx;
            } else if t_y < t_x {
                t = t_y;
                t_y += dt_y;
                dr += sy;
            } else {
                t = t_x;
                t_x += dt_x;
                t_y += dt_y;
                dc += sx;
                dr += sy;
            }
            if t >= max_t {
                break;
            }
            offsets.push(if x_major { dc * col_bits + dr } else { dr * row_bits + dc });
            codes.push(encode(t, cells_per_code));
        }
        Pattern { x_major, offsets, codes }
    }))
}

/// The obstacle mask as bitsets in the two layouts the build walks: bit set where the cell is
/// not free (`nonfree`) or an obstacle (`blocked`, else the off-map ring when off-map is free).
struct BuildMasks {
    /// Column-major, one line of `col_words` words per padded column: padded cell
    /// `(col, row)` at bit `(col + 1)·64·col_words + MARGIN + row + 1`.
    col_nonfree: Vec<u64>,
    col_blocked: Vec<u64>,
    col_words: usize,
    /// Row-major, one line of `row_words` words per padded row: padded cell `(col, row)` at bit
    /// `(row + 1)·64·row_words + MARGIN + col + 1`.
    row_nonfree: Vec<u64>,
    row_blocked: Vec<u64>,
    row_words: usize,
}

impl BuildMasks {
    fn new(rays: &GridRays) -> Self {
        let (ws, hs) = (rays.width + 2, rays.height + 2);
        let col_words = (MARGIN + hs + MARGIN).div_ceil(64);
        let row_words = (MARGIN + ws + MARGIN).div_ceil(64);
        // One spare word at the end: `window` reads two.
        let mut m = BuildMasks {
            col_nonfree: vec![0; ws * col_words + 1],
            col_blocked: vec![0; ws * col_words + 1],
            col_words,
            row_nonfree: vec![0; hs * row_words + 1],
            row_blocked: vec![0; hs * row_words + 1],
            row_words,
        };
        for r in 0..hs {
            for c in 0..ws {
                let v = rays.mask[r * ws + c];
                let at_col = c * col_words * 64 + MARGIN + r;
                let at_row = r * row_words * 64 + MARGIN + c;
                if v != FREE {
                    m.col_nonfree[at_col / 64] |= 1 << (at_col % 64);
                    m.row_nonfree[at_row / 64] |= 1 << (at_row % 64);
                }
                if v == BLOCKED {
                    m.col_blocked[at_col / 64] |= 1 << (at_col % 64);
                    m.row_blocked[at_row / 64] |= 1 << (at_row % 64);
                }
            }
        }
        m
    }
}

/// One band of rows `r0..r1` (at most [`LANES`]) of the table being built.
struct Band<'a> {
    w: usize,
    r0: usize,
    r1: usize,
    /// Table row of the band's first free cell.
    first: usize,
    bins: usize,
    /// The caster's cell → table row index.
    index: &'a [u32],
}

impl Band<'_> {
    /// Fills `out` (the band's slice of the table), tile by tile of LANES × LANES cells so
    /// that the entries written for one tile stay in cache.
    fn build(&self, masks: &BuildMasks, patterns: &[Pattern], out: &mut [u16]) {
        let mut codes = [NO_HIT; LANES];
        let n_rows = self.r1 - self.r0;
        let mut tile = vec![[NOT_STORED; LANES]; LANES];
        for c0 in (0..self.w).step_by(LANES) {
            let n_cols = (self.w - c0).min(LANES);
            // tile[r][c]: the band-relative table row of cell (c0 + c, r0 + r); the lanes of
            // each row group (bits c) and of each column group (bits r) that have one.
            let mut row_alive = [0u64; LANES];
            let mut col_alive = [0u64; LANES];
            for (r, tile_row) in tile.iter_mut().enumerate().take(n_rows) {
                let first_cell = (self.r0 + r) * self.w + c0;
                for (c, &i) in self.index[first_cell..first_cell + n_cols].iter().enumerate() {
                    tile_row[c] = i;
                    if i != NOT_STORED {
                        tile_row[c] = i - self.first as u32;
                        row_alive[r] |= 1 << c;
                        col_alive[c] |= 1 << r;
                    }
                }
            }
            if row_alive.iter().all(|&b| b == 0) {
                continue;
            }
            for (k, pat) in patterns.iter().enumerate() {
                if pat.x_major {
                    // One group per column: lanes are the band's rows.
                    for c in 0..n_cols {
                        let alive = col_alive[c];
                        if alive == 0 {
                            continue;
                        }
                        let base = (c0 + c + 1) * masks.col_words * 64 + MARGIN + self.r0 + 1;
                        walk(&masks.col_nonfree, &masks.col_blocked, base, pat, alive, &mut codes);
                        for_each_lane(alive, |r| {
                            out[tile[r][c] as usize * self.bins + k] = codes[r];
                        });
                    }
                } else {
                    // One group per row: lanes are the tile's columns.
                    for r in 0..n_rows {
                        let alive = row_alive[r];
                        if alive == 0 {
                            continue;
                        }
                        let base = (self.r0 + r + 1) * masks.row_words * 64 + MARGIN + c0 + 1;
                        walk(&masks.row_nonfree, &masks.row_blocked, base, pat, alive, &mut codes);
                        for_each_lane(alive, |c| {
                            out[tile[r][c] as usize * self.bins + k] = codes[c];
                        });
                    }
                }
            }
        }
    }
}

/// Calls `f` with the index of every set bit of `bits`, ascending.
#[inline(always)]
fn for_each_lane(mut bits: u64, mut f: impl FnMut(usize)) {
    while bits != 0 {
        f(bits.trailing_zeros() as usize);
        bits &= bits - 1;
    }
}

/// The 64 bits of `words` from bit `at` on (bit `at + a` as bit `a`).
#[inline(always)]
fn window(words: &[u64], at: usize) -> u64 {
    let (w, sh) = (at / 64, at % 64);
    (((words[w] as u128) | ((words[w + 1] as u128) << 64)) >> sh) as u64
}

/// Walks `pat` for the lanes `alive` of the group whose lane 0 sits at bit `base` of the
/// bitsets (lane `a` at `base + a`), writing each lane's code (the entry code of its first
/// non-free cell if that cell is an obstacle, `NO_HIT` for the off-map ring when off-map is
/// free or when the pattern ends at max range) into `codes`.
#[inline]
fn walk(
    nonfree: &[u64],
    blocked: &[u64],
    base: usize,
    pat: &Pattern,
    alive: u64,
    codes: &mut [u16; LANES],
) {
    let mut remaining = alive;
    for (&off, &code) in pat.offsets.iter().zip(&pat.codes) {
        // In its line: a live lane's cell is on the padded grid (the ring stops every lane),
        // and the group's other lanes lie within 63 bits of it, inside the line's margins.
        let at = (base as isize + off) as usize;
        let hit = window(nonfree, at) & remaining;
        if hit != 0 {
            let obstacle = window(blocked, at);
            for_each_lane(hit, |a| {
                codes[a] = if (obstacle >> a) & 1 == 1 { code } else { NO_HIT };
            });
            remaining &= !hit;
            if remaining == 0 {
                return;
            }
        }
    }
    for_each_lane(remaining, |a| codes[a] = NO_HIT);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;
    use crate::raycast::RayCastMethod;

    #[test]
    fn table_equals_exact_traversal_from_every_centre() {
        // Every stored entry against the exact traversal from its cell centre along its bin
        // centre, on a map wider and taller than a group (tiles, bands, both layouts).
        let (w, h) = (150, 131);
        let mut g = OccupancyGrid::filled(w, h, 0.1, Pose2::new(1.0, 2.0, 0.3), 0).unwrap();
        let mut s = 7u64;
        for i in 0..w * h {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let v = match (s >> 33) % 20 {
                0 | 1 => 100,
                2 => -1,
                _ => 0,
            };
            g.set(i % w, i / w, v).unwrap();
        }
        for policy in [
            ObstaclePolicy::default(),
            ObstaclePolicy { unknown_is_obstacle: false, off_map_is_obstacle: false },
        ] {
            let bins = 37;
            let lut = LutCaster::build(
                &g,
                &RayCastConfig::new(RayCastMethod::Lut, 8.0, policy).with_table(bins, u64::MAX),
                None,
            )
            .unwrap();
            let rays = GridRays::new(&g, 8.0, policy).unwrap();
            for row in 0..h {
                for col in 0..w {
                    for k in 0..bins {
                        let (dy, dx) =
                            ((k as f64 + 0.5) * std::f64::consts::TAU / bins as f64).sin_cos();
                        let t = trace(&rays, col as f64 + 0.5, row as f64 + 0.5, dx, dy);
                        let want = lut.decode(encode(t, lut.cells_per_code));
                        let got = match lut.index[row * w + col] {
                            NOT_STORED => lut.cast_unstored(col, row, k),
                            i => lut.decode(lut.table[i as usize * bins + k]),
                        };
                        assert_eq!(got, want, "{policy:?} cell ({col}, {row}) bin {k}");
                    }
                }
            }
        }
    }

    #[test]
    fn every_simd_build_of_a_row_equals_cast() {
        // `cast_pose` dispatches to the widest build the CPU has; the narrower ones are checked
        // here directly, beam by beam against `cast`, where the CPU has them.
        let (w, h) = (60, 45);
        let mut g = OccupancyGrid::filled(w, h, 0.05, Pose2::new(-1.0, 0.5, -0.4), 0).unwrap();
        for i in 0..w {
            g.set(i, 0, 100).unwrap();
            g.set(i, h - 1, 100).unwrap();
            g.set(i, (i * 7) % h, 100).unwrap();
        }
        let lut = LutCaster::build(
            &g,
            &RayCastConfig::new(RayCastMethod::Lut, 5.0, ObstaclePolicy::default())
                .with_table(360, u64::MAX),
            None,
        )
        .unwrap();
        let mut next = crate::testing::lcg(3);
        let mut checked = 0;
        for m in [1usize, 7, 8, 9, 361] {
            let mut angles: Vec<f64> = (0..m).map(|_| (next() - 0.5) * 12.0).collect();
            if m == 361 {
                angles[3] = f64::NAN;
                angles[17] = 1e9;
            }
            for _ in 0..40 {
                let (col, row) = (
                    1 + (next() * (w - 2) as f64) as usize,
                    1 + (next() * (h - 2) as f64) as usize,
                );
                let i = lut.index[row * w + col];
                if i == NOT_STORED {
                    continue;
                }
                let yaw = (next() - 0.5) * 50.0;
                let first = i as usize * lut.theta_bins;
                let (x, y) = g.cell_center(col as i64, row as i64);
                let want: Vec<f32> = angles.iter().map(|a| lut.cast(x, y, yaw + a)).collect();
                let same = |got: &[f32]| {
                    got.iter()
                        .zip(&want)
                        .all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()))
                };
                #[cfg(target_arch = "x86_64")]
                {
                    let mut out = vec![0f32; m];
                    if crate::math::has_avx2() {
                        // SAFETY: AVX2 is available; the row is stored; lengths agree.
                        unsafe { lut.cast_row_avx2(first, yaw, &angles, &mut out) };
                        assert!(same(&out), "AVX2, {m} beams, yaw {yaw}");
                    }
                    if crate::math::has_avx512f() {
                        // SAFETY: AVX-512F is available; the row is stored; lengths agree.
                        unsafe { lut.cast_row_avx512(first, yaw, &angles, &mut out) };
                        assert!(same(&out), "AVX-512, {m} beams, yaw {yaw}");
                    }
                }
                let _ = (first, &same);
                checked += 1;
            }
        }
        assert!(checked > 100, "only {checked} stored cells drawn");
    }
}
