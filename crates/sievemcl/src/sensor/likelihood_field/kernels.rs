//! The likelihood field's per-particle kernel: the end points of a scan seen from a block of
//! laser poses, each end point's sample index and the sum of their terms. A portable definition
//! and, on x86_64 with AVX2, a block kernel that gives the same bits.

use super::field::{Field, TermSource, CODES};
use crate::geometry::{Pose2, PoseSlice};
use crate::sensor::combine::POSE_BLOCK;
use crate::sensor::LaserScan;

/// Per-beam end points of one scan in the laser frame, in cells (the conditioning phase).
pub(super) struct Endpoints {
    pub(super) ex: Vec<f64>,
    pub(super) ey: Vec<f64>,
}

/// End points in grid units of the valid beams among `beams`.
pub(super) fn endpoints(scan: &LaserScan, beams: &[usize], resolution: f64) -> Endpoints {
    let inv = 1.0 / resolution;
    let (ex, ey) = beams
        .iter()
        .filter(|&&k| scan.is_valid(k))
        .map(|&k| {
            let (x, y) = scan.endpoint_in_laser(k);
            (x * inv, y * inv)
        })
        .unzip();
    Endpoints { ex, ey }
}

/// The per-scan constants that take a base pose to its laser pose in continuous grid
/// coordinates with one `sin_cos` per particle (the heading's; the mounting yaw and the grid's
/// yaw enter through constant rotations): bench `filter_update_lf_m360`, where the two
/// `sin_cos` of `laser_pose` then `laser_in_grid` were a tenth of an update.
#[derive(Clone, Copy)]
pub(super) struct BaseToGrid {
    /// `base_from_laser` translation [m].
    bx: f64,
    by: f64,
    /// The grid origin [m] and its yaw's cosine and sine.
    ox: f64,
    oy: f64,
    co: f64,
    so: f64,
    inv_res: f64,
    /// cos and sin of `base_from_laser.yaw − origin.yaw`.
    cd: f64,
    sd: f64,
}

impl BaseToGrid {
    pub(super) fn new(field: &Field, base_from_laser: Pose2) -> Self {
        let (so, co) = field.origin.yaw.sin_cos();
        let (sd, cd) = (base_from_laser.yaw - field.origin.yaw).sin_cos();
        BaseToGrid {
            bx: base_from_laser.x,
            by: base_from_laser.y,
            ox: field.origin.x,
            oy: field.origin.y,
            co,
            so,
            inv_res: 1.0 / field.resolution,
            cd,
            sd,
        }
    }

    /// `(gx, gy, cos, sin)`: the laser of base pose `i` in grid units and its heading relative
    /// to the grid axes.
    #[inline(always)]
    pub(super) fn at(&self, poses: PoseSlice<'_>, i: usize) -> (f64, f64, f64, f64) {
        let (s, c) = crate::math::sin_cos(poses.yaw[i]);
        self.at_with(poses, i, s, c)
    }

    /// As [`Self::at`], given the sine `s` and cosine `c` of pose `i`'s yaw.
    #[inline(always)]
    pub(super) fn at_with(
        &self,
        poses: PoseSlice<'_>,
        i: usize,
        s: f64,
        c: f64,
    ) -> (f64, f64, f64, f64) {
        let lx = poses.x[i] + c * self.bx - s * self.by;
        let ly = poses.y[i] + s * self.bx + c * self.by;
        let (dx, dy) = (lx - self.ox, ly - self.oy);
        let gx = (self.co * dx + self.so * dy) * self.inv_res;
        let gy = (-self.so * dx + self.co * dy) * self.inv_res;
        (gx, gy, c * self.cd - s * self.sd, s * self.cd + c * self.sd)
    }
}

/// Added to grid coordinates [cells] before truncating to an index: `as i64` truncates toward
/// zero, which is a floor for the shifted (positive) values of any end point less than 2²⁰
/// cells off the grid; farther ones stay off the grid either way. NaN becomes 0 − offset: off.
pub(super) const GRID_OFFSET: f64 = (1u32 << 20) as f64;

/// A laser pose in shifted grid coordinates: origin `(gx, gy)` [cells] + [`GRID_OFFSET`], and the
/// cosine and sine of its heading relative to the grid axes.
#[derive(Clone, Copy)]
pub(super) struct GridPose {
    pub(super) gx: f64,
    pub(super) gy: f64,
    pub(super) co: f64,
    pub(super) si: f64,
}

/// Writes the linear cell index of every end point of `e` seen from `g` into `idx`, or
/// `sentinel` for end points off the grid: the portable definition of the kernel's indexing
/// (branch-free, so that it vectorises; no FMA contraction, so that [`field_sum_avx2`] gives the
/// same indices).
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` would keep NaN; `max(0.0)` maps it to 0 (off the grid).
fn cell_indices_generic(
    e: &Endpoints,
    g: GridPose,
    w: u32,
    h: u32,
    sentinel: u32,
    idx: &mut [u32],
) {
    for ((o, &x), &y) in idx.iter_mut().zip(&e.ex).zip(&e.ey) {
        *o = cell_index(x, y, g, w, h, sentinel);
    }
}

/// The cell index of one end point `(x, y)` [cells, laser frame] seen from `g`, or `sentinel`.
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` would keep NaN; `max(0.0)` maps it to 0 (off the grid).
fn cell_index(x: f64, y: f64, g: GridPose, w: u32, h: u32, sentinel: u32) -> u32 {
    const OFF: i32 = 1 << 20;
    const HIGH: f64 = (1u32 << 30) as f64;
    // Clamped to [0, 2³⁰] (NaN → 0), both far off the grid after the shift back, so the
    // truncating conversion below is in range; the plain saturating `as` does not vectorise.
    let cx = (g.gx + g.co * x - g.si * y).max(0.0).min(HIGH);
    let cy = (g.gy + g.si * x + g.co * y).max(0.0).min(HIGH);
    // SAFETY: cx, cy are finite and in [0, 2³⁰], inside i32's range.
    let (cx, cy): (i32, i32) = unsafe { (cx.to_int_unchecked(), cy.to_int_unchecked()) };
    // The unsigned compare also rejects negative cells.
    let col = cx.wrapping_sub(OFF) as u32;
    let row = cy.wrapping_sub(OFF) as u32;
    if col < w && row < h {
        row * w + col
    } else {
        sentinel
    }
}

/// The eight lanes' sum, in a fixed order.
#[inline(always)]
fn reduce8(s: [f64; 8]) -> f64 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

/// `Σ_j term(idx[j])` in f64, accumulated in eight lanes (`j mod 8`) reduced in a fixed order:
/// the portable definition of the kernel's sum ([`field_sum_avx2`] gives the same bits). Eight
/// partial sums also break the add latency chain (bench `likelihood_field`). Every index must be
/// in bounds.
fn sum_terms_generic(terms: TermSource<'_>, idx: &[u32]) -> f64 {
    match terms {
        TermSource::PerSample(t) => sum8(idx, |k| t[k as usize]),
        TermSource::PerCode { codes, terms } => sum8(idx, |k| terms[codes[k as usize] as usize]),
    }
}

#[inline(always)]
fn sum8(idx: &[u32], term: impl Fn(u32) -> f32) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut blocks = idx.chunks_exact(8);
    for b in &mut blocks {
        for (a, &k) in acc.iter_mut().zip(b) {
            *a += term(k) as f64;
        }
    }
    for (a, &k) in acc.iter_mut().zip(blocks.remainder()) {
        *a += term(k) as f64;
    }
    reduce8(acc)
}

/// `Σ_j terms[cell(e_j)]` of every end point of `e` seen from `g` (the sentinel's term for end
/// points off the grid, `w·h`): [`cell_indices_generic`] then [`sum_terms_generic`], the
/// portable definition of the block kernel [`field_sums`]. `idx` is scratch of `e`'s length.
#[inline]
fn field_sum_generic(
    e: &Endpoints,
    g: GridPose,
    w: u32,
    h: u32,
    terms: TermSource<'_>,
    idx: &mut [u32],
) -> f64 {
    cell_indices_generic(e, g, w, h, w * h, idx);
    sum_terms_generic(terms, idx)
}

/// The laser poses of a block of at most [`POSE_BLOCK`] particles ([`GridPose`]s as a structure
/// of arrays). Entries from `len` on are padding: whatever they hold, the kernel's indices stay
/// in bounds, and their sums are not read.
pub(super) struct GridPoses {
    gx: [f64; POSE_BLOCK],
    gy: [f64; POSE_BLOCK],
    co: [f64; POSE_BLOCK],
    si: [f64; POSE_BLOCK],
    pub(super) len: usize,
}

impl GridPoses {
    pub(super) fn new() -> Self {
        let z = [0.0; POSE_BLOCK];
        GridPoses { gx: z, gy: z, co: z, si: z, len: 0 }
    }

    #[inline(always)]
    fn at(&self, i: usize) -> GridPose {
        GridPose { gx: self.gx[i], gy: self.gy[i], co: self.co[i], si: self.si[i] }
    }

    #[inline(always)]
    pub(super) fn set(&mut self, i: usize, g: GridPose) {
        (self.gx[i], self.gy[i], self.co[i], self.si[i]) = (g.gx, g.gy, g.co, g.si);
    }
}

/// `out[i] =` [`field_sum_generic`] of every pose `i < g.len` of the block: the same bits, with
/// the index and the term of every end point in bounds (`terms` has `w·h + 1` entries,
/// asserted: a cell of the `w × h` grid or the sentinel `w·h`). On x86_64 with AVX2 the block
/// kernel [`field_sums_avx2`] goes beam by beam over eight poses at a time, so that one gather
/// reads the cells near one beam's end points in neighbouring particles (copies of one parent
/// after resampling): the reads stay in cache where per-pose sums, eight beams at a time,
/// spread over every beam's region of the map. `prefetch` makes it prefetch one beam ahead
/// ([`PREFETCH_OVER_L2`]); no result depends on it. `idx` is scratch for the portable build,
/// of `e`'s length.
#[allow(clippy::too_many_arguments)] // The kernel's inputs, as the portable definition's.
pub(super) fn field_sums(
    e: &Endpoints,
    g: &GridPoses,
    w: u32,
    h: u32,
    terms: TermSource<'_>,
    prefetch: bool,
    idx: &mut [u32],
    out: &mut [f64],
) {
    let sentinel = w as usize * h as usize;
    match terms {
        TermSource::PerSample(t) => {
            assert!(t.len() == sentinel + 1, "term table of {} entries", t.len())
        }
        TermSource::PerCode { codes, terms } => assert!(
            codes.len() == sentinel + 2 && terms.len() == CODES,
            "{} codes and {} terms",
            codes.len(),
            terms.len()
        ),
    }
    assert!(g.len <= POSE_BLOCK && out.len() >= g.len, "a block of {} poses", g.len);
    #[cfg(target_arch = "x86_64")]
    {
        if crate::math::has_avx2() {
            // SAFETY: AVX2 is available; the tables' lengths are asserted above, g.len <=
            // POSE_BLOCK.
            unsafe {
                match terms {
                    TermSource::PerSample(t) => field_sums_avx2::<false>(
                        e,
                        g,
                        w,
                        h,
                        t.as_ptr(),
                        std::ptr::null(),
                        prefetch,
                        out,
                    ),
                    TermSource::PerCode { codes, terms } => field_sums_avx2::<true>(
                        e,
                        g,
                        w,
                        h,
                        terms.as_ptr(),
                        codes.as_ptr(),
                        prefetch,
                        out,
                    ),
                }
            };
            return;
        }
    }
    let _ = prefetch;
    for (i, o) in out.iter_mut().enumerate().take(g.len) {
        *o = field_sum_generic(e, g.at(i), w, h, terms, idx);
    }
}

/// The block kernel. `CODED`: `terms` has [`CODES`] entries and an end point's term is
/// `terms[codes[index]]` ([`TermSource::PerCode`]); otherwise `terms[index]` and `codes` is
/// not read.
///
/// # Safety
/// The CPU must support AVX2; `g.len <= POSE_BLOCK`; `terms` holds `w·h + 1` entries, or for
/// `CODED` [`CODES`] entries and `codes` `w·h + 2`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)] // As field_sums, the tables as pointers.
unsafe fn field_sums_avx2<const CODED: bool>(
    e: &Endpoints,
    g: &GridPoses,
    w: u32,
    h: u32,
    terms: *const f32,
    codes: *const u16,
    prefetch: bool,
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    const OFF: i32 = 1 << 20;
    const HIGH: f64 = (1u32 << 30) as f64;
    let n = e.ex.len().min(e.ey.len());
    let sentinel = w * h;
    let zero = _mm256_setzero_pd();
    let high = _mm256_set1_pd(HIGH);
    // `OFF <= c < OFF + w` (c in [0, 2³⁰]) is `c > OFF − 1 && OFF + w > c`.
    let lo_bound = _mm256_set1_epi32(OFF - 1);
    let (col_hi, row_hi) = (_mm256_set1_epi32(OFF + w as i32), _mm256_set1_epi32(OFF + h as i32));
    let off = _mm256_set1_epi32(OFF);
    let wv = _mm256_set1_epi32(w as i32);
    let sent = _mm256_set1_epi32(sentinel as i32);
    let low_half = _mm256_set1_epi32(0xFFFF);
    let groups = g.len.div_ceil(8);
    let (pgx, pgy, pco, psi) = (g.gx.as_ptr(), g.gy.as_ptr(), g.co.as_ptr(), g.si.as_ptr());
    // The cell indices of beam j's end point from poses k..k + 8: as `cell_index`, operation
    // for operation (`(gx + co·x) − si·y`, `(gy + si·x) + co·y`, clamped to [0, 2³⁰] with NaN
    // → 0, truncated; the sentinel off the grid).
    let indices = |j: usize, k: usize| {
        let (x, y) = (_mm256_set1_pd(e.ex[j]), _mm256_set1_pd(e.ey[j]));
        let cells = |k: usize| {
            // SAFETY: k + 4 <= 8 · groups <= POSE_BLOCK, the arrays' length.
            let (gx, gy) = (_mm256_loadu_pd(pgx.add(k)), _mm256_loadu_pd(pgy.add(k)));
            let (co, si) = (_mm256_loadu_pd(pco.add(k)), _mm256_loadu_pd(psi.add(k)));
            let cx = _mm256_sub_pd(_mm256_add_pd(gx, _mm256_mul_pd(co, x)), _mm256_mul_pd(si, y));
            let cy = _mm256_add_pd(_mm256_add_pd(gy, _mm256_mul_pd(si, x)), _mm256_mul_pd(co, y));
            let cx = _mm256_min_pd(_mm256_max_pd(cx, zero), high);
            let cy = _mm256_min_pd(_mm256_max_pd(cy, zero), high);
            (_mm256_cvttpd_epi32(cx), _mm256_cvttpd_epi32(cy))
        };
        let (ax, ay) = cells(k);
        let (bx, by) = cells(k + 4);
        let cx = _mm256_set_m128i(bx, ax);
        let cy = _mm256_set_m128i(by, ay);
        let inside = _mm256_and_si256(
            _mm256_and_si256(_mm256_cmpgt_epi32(cx, lo_bound), _mm256_cmpgt_epi32(col_hi, cx)),
            _mm256_and_si256(_mm256_cmpgt_epi32(cy, lo_bound), _mm256_cmpgt_epi32(row_hi, cy)),
        );
        let index = _mm256_add_epi32(
            _mm256_mullo_epi32(_mm256_sub_epi32(cy, off), wv),
            _mm256_sub_epi32(cx, off),
        );
        _mm256_blendv_epi8(sent, index, inside)
    };
    // The eight terms of eight indices (cells of the grid, < w·h, or the sentinel w·h).
    let gather = |index: __m256i| {
        if CODED {
            // SAFETY: a 32-bit read at code `index` covers codes `index` and `index + 1`, both
            // among the w·h + 2 entries; its low half is the code, < CODES = terms' length.
            let c = _mm256_i32gather_epi32::<2>(codes as *const i32, index);
            _mm256_i32gather_ps::<4>(terms, _mm256_and_si256(c, low_half))
        } else {
            // SAFETY: `terms` has w·h + 1 entries.
            _mm256_i32gather_ps::<4>(terms, index)
        }
    };
    // What the prefetch of one beam ahead reads: the codes, or the per-sample terms.
    let first_read = |index: usize| -> *const i8 {
        if CODED {
            codes.add(index) as *const i8
        } else {
            terms.add(index) as *const i8
        }
    };
    // Per pose, the eight lanes of `sum_terms_generic` (beam j into lane j mod 8, in order).
    let mut acc = [[0.0f64; POSE_BLOCK]; 8];
    if !prefetch {
        for j in 0..n {
            let lane = acc[j & 7].as_mut_ptr();
            for q in 0..groups {
                let k = 8 * q;
                // SAFETY: indices in bounds as above; k + 8 <= POSE_BLOCK, the lanes' length.
                add_terms(lane.add(k), gather(indices(j, k)));
            }
        }
    } else {
        // One beam ahead: the indices of beam j are computed and their cells prefetched while
        // beam j − 1's are gathered, so that the misses of a table far larger than the cache
        // overlap (the prefetches retire at once; a gather waits for its eight loads).
        let mut ahead = [[0i32; POSE_BLOCK]; 2];
        for j in 0..=n {
            if j < n {
                let buf = ahead[j & 1].as_mut_ptr();
                for q in 0..groups {
                    let k = 8 * q;
                    _mm256_storeu_si256(buf.add(k) as *mut __m256i, indices(j, k));
                    for l in 0..8 {
                        // SAFETY: an index just computed, in bounds as above.
                        _mm_prefetch::<_MM_HINT_T0>(first_read(*buf.add(k + l) as usize));
                    }
                }
            }
            if j > 0 {
                let (lane, buf) = (acc[(j - 1) & 7].as_mut_ptr(), ahead[(j - 1) & 1].as_ptr());
                for q in 0..groups {
                    let k = 8 * q;
                    let index = _mm256_loadu_si256(buf.add(k) as *const __m256i);
                    // SAFETY: as above.
                    add_terms(lane.add(k), gather(index));
                }
            }
        }
    }
    for (i, o) in out.iter_mut().enumerate().take(g.len) {
        *o = reduce8(std::array::from_fn(|l| acc[l][i]));
    }
}

/// `lane[0..8] += v` in f64.
///
/// # Safety
/// AVX2; `lane` valid for eight f64.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn add_terms(lane: *mut f64, v: std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let (lo, hi) = (lane, lane.add(4));
    let vlo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
    let vhi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v));
    _mm256_storeu_pd(lo, _mm256_add_pd(_mm256_loadu_pd(lo), vlo));
    _mm256_storeu_pd(hi, _mm256_add_pd(_mm256_loadu_pd(hi), vhi));
}

/// The kernel prefetches the cells of one beam ahead when the term table is larger than this
/// many L2 caches (a core's, read from the OS; 1 MiB where it does not say). Measured on the
/// bench's walk (`sievemcl bench`, 5000 × 60, one core, this project's 2 MiB-L2 machine):
/// warehouse's 27 MB table took 0.89–0.92 ms per update without, 0.76 with; willow's 17 MB,
/// the same either way; turtlebot3_world's 2.4 MB, 0.81–0.84 without and 0.90–0.96 with (its
/// table stays in L2, and the prefetches cost instructions).
pub const PREFETCH_OVER_L2: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;

    /// The two kinds of tables for a `w × h` grid, the same terms in both: random terms per code,
    /// random codes per sample (the sentinel's and the spare half-word last), and the per-sample
    /// table they make.
    struct Tables {
        dense: Vec<f32>,
        codes: Vec<u16>,
        per_code: Vec<f32>,
    }

    impl Tables {
        fn random(r: &mut impl FnMut() -> f64, w: u32, h: u32) -> Self {
            let per_code: Vec<f32> = (0..CODES).map(|_| (r() * 20.0 - 10.0) as f32).collect();
            let mut codes: Vec<u16> = (0..=w * h).map(|_| (r() * 65535.99) as u16).collect();
            codes.push(0xFFFF);
            let dense = codes[..=(w * h) as usize].iter().map(|&c| per_code[c as usize]).collect();
            Tables { dense, codes, per_code }
        }

        fn sources(&self) -> [TermSource<'_>; 2] {
            [
                TermSource::PerSample(&self.dense),
                TermSource::PerCode { codes: &self.codes, terms: &self.per_code },
            ]
        }
    }

    /// `len` end points around and beyond a grid of up to 40 × 30 cells, with NaN, −0.5 (floor
    /// −1: off the grid, where truncation alone would say 0) and `far` among them; y on whole
    /// cells (exact cell edges) when `edges`.
    fn random_endpoints(
        r: &mut impl FnMut() -> f64,
        len: usize,
        edges: bool,
        far: f64,
    ) -> Endpoints {
        let mut ex: Vec<f64> = (0..len).map(|_| r() * 80.0 - 20.0).collect();
        let ey: Vec<f64> = (0..len)
            .map(|_| r() * 60.0 - 20.0)
            .map(|y| if edges { y.round() } else { y })
            .collect();
        if len > 3 {
            ex[1] = f64::NAN;
            ex[2] = -0.5;
            ex[3] = far;
        }
        Endpoints { ex, ey }
    }

    #[test]
    fn dispatched_kernels_match_portable_ones_bit_for_bit() {
        let mut r = lcg(5);
        let (w, h) = (37u32, 23u32);
        let sentinel = w * h;
        let tables = Tables::random(&mut r, w, h);
        for len in [0usize, 1, 7, 8, 9, 360, 1081] {
            let e = random_endpoints(&mut r, len, true, 1e300);
            for trial in 0..40 {
                // Axis-aligned poses (against floor-based indexing below), then rotated ones.
                let (si, co) = if trial < 20 { (0.0, 1.0) } else { (r() * 7.0).sin_cos() };
                let g =
                    GridPose { gx: r() * 40.0 + GRID_OFFSET, gy: r() * 25.0 + GRID_OFFSET, co, si };
                let mut a = vec![0u32; len];
                cell_indices_generic(&e, g, w, h, sentinel, &mut a);
                let want = sum_terms_generic(tables.sources()[0], &a).to_bits();
                // The dispatched block kernel on a block of this one pose, with either table.
                let mut block = GridPoses::new();
                block.set(0, g);
                block.len = 1;
                for (terms, prefetch) in
                    tables.sources().into_iter().flat_map(|t| [(t, false), (t, true)])
                {
                    assert_eq!(sum_terms_generic(terms, &a).to_bits(), want);
                    let (mut out, mut scratch) = ([0.0], vec![0u32; len]);
                    field_sums(&e, &block, w, h, terms, prefetch, &mut scratch, &mut out);
                    assert_eq!(out[0].to_bits(), want, "{len} end points, trial {trial}");
                }
                if trial >= 20 {
                    continue;
                }
                // Against floor-based indexing.
                for (j, &k) in a.iter().enumerate() {
                    let x = (g.gx - GRID_OFFSET) + e.ex[j];
                    let y = (g.gy - GRID_OFFSET) + e.ey[j];
                    let (c, rr) = (x.floor(), y.floor());
                    let want = if c >= 0.0 && rr >= 0.0 && c < w as f64 && rr < h as f64 {
                        rr as u32 * w + c as u32
                    } else {
                        sentinel
                    };
                    assert_eq!(k, want, "x {x} y {y}");
                }
            }
        }
    }

    #[test]
    fn block_kernel_matches_the_per_pose_sums_bit_for_bit() {
        let mut r = lcg(6);
        let (w, h) = (41u32, 29u32);
        let tables = Tables::random(&mut r, w, h);
        for len in [0usize, 1, 7, 8, 9, 60, 361] {
            let e = random_endpoints(&mut r, len, false, -1e300);
            for poses in [0usize, 1, 3, 8, 13, 63, POSE_BLOCK] {
                let mut block = GridPoses::new();
                // Padding left by an earlier block: anything, NaN included, must be harmless.
                for v in block.gx.iter_mut() {
                    *v = if r() < 0.1 { f64::NAN } else { r() * 1e9 };
                }
                for i in 0..poses {
                    let (si, co) = if i % 4 == 0 { (0.0, 1.0) } else { (r() * 7.0).sin_cos() };
                    let g = GridPose {
                        gx: r() * 50.0 - 5.0 + GRID_OFFSET,
                        gy: if i == 5 { f64::INFINITY } else { r() * 35.0 - 5.0 + GRID_OFFSET },
                        co,
                        si,
                    };
                    block.set(i, g);
                }
                block.len = poses;
                let mut idx = vec![0u32; len];
                let want: Vec<u64> = (0..poses)
                    .map(|i| {
                        let terms = tables.sources()[0];
                        field_sum_generic(&e, block.at(i), w, h, terms, &mut idx).to_bits()
                    })
                    .collect();
                for (terms, prefetch) in
                    tables.sources().into_iter().flat_map(|t| [(t, false), (t, true)])
                {
                    let mut out = vec![7.0; POSE_BLOCK];
                    field_sums(&e, &block, w, h, terms, prefetch, &mut idx, &mut out);
                    let got: Vec<u64> = out[..poses].iter().map(|v| v.to_bits()).collect();
                    assert_eq!(got, want, "{len} end points, {poses} poses, {prefetch}");
                    assert!(out[poses..].iter().all(|&v| v == 7.0), "wrote past the block");
                }
            }
        }
    }
}
