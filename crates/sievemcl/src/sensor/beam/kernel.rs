//! The beam model's per-(beam, particle) loop with tabulated normalisers: `p(z_k | z*_k)` for
//! every beam of one particle, given the expected ranges.
//!
//! Three builds of one computation: a portable one, lane by lane, and on x86-64 an AVX2 one, four
//! beams at a time, and an AVX-512 one, eight at a time, picked at run time. All do the same
//! IEEE operations in the same order (no FMA contraction, the same rounding trick, the same
//! table reads), so they give **identical bits** and a run does not depend on the CPU it runs
//! on (`tests` below checks every build the CPU has on every beam of many random blocks).
//! Everything is branch-free except the rare exact η_short (`z <= z* < 64 h`), which sends its
//! block of four (eight) to the portable code.

use super::normaliser::{short_normaliser, NormaliserTable};
use crate::math::ExpNeg;

/// Per-beam constants of one scan (the conditioning phase), as parallel arrays.
#[derive(Debug, Default)]
pub(super) struct Beams {
    /// Measured range [m] (z_max for a max-range reading).
    pub z: Vec<f64>,
    /// `z_max` weight for a max-range reading, else `z_rand / z_max`: the part of p that does
    /// not depend on z*.
    pub base: Vec<f64>,
    /// `z_short · λ · exp(−λ z)`: the short density's numerator, times η_short(z*) when z <= z*.
    pub short: Vec<f64>,
    /// Beam angle in the laser frame [rad].
    pub angle: Vec<f64>,
    /// A max-range reading.
    pub is_max: Vec<bool>,
}

/// The scan-wide constants of the loop.
#[derive(Debug, Clone, Copy)]
pub(super) struct Kernel<'a> {
    pub table: &'a NormaliserTable,
    pub exp_neg: ExpNeg,
    /// The scan's `range_max` [m].
    pub z_max: f64,
    /// `z_hit / (σ √(2π))`.
    pub hit_coef: f64,
    /// `1 / (2σ²)`.
    pub inv_2s2: f64,
    /// λ_short [1/m].
    pub lambda: f64,
}

/// The instruction set [`Kernel::eval`] dispatches to here: `"avx512f"`, `"avx2"` or
/// `"portable"`.
pub(crate) fn isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::math::has_avx512f() {
            return "avx512f";
        }
        if crate::math::has_avx2() {
            return "avx2";
        }
    }
    "portable"
}

impl Kernel<'_> {
    /// `p(z_k | z*_k)` for every beam: `pz[k]` from `expected[k]` (f32 as cast, NaN read as
    /// z_max) and the constants of beam `k`. All slices have the length of `b.z`.
    pub(super) fn eval(&self, b: &Beams, expected: &[f32], pz: &mut [f64]) {
        let m = b.z.len();
        assert!(expected.len() == m && pz.len() == m && b.base.len() == m && b.short.len() == m);
        #[cfg(target_arch = "x86_64")]
        {
            if crate::math::has_avx512f() {
                // SAFETY: the CPU supports AVX-512F (checked just above); lengths asserted above.
                unsafe { self.eval_avx512(b, expected, pz) };
                return;
            }
            if crate::math::has_avx2() {
                // SAFETY: the CPU supports AVX2 (checked just above); lengths asserted above.
                unsafe { self.eval_avx2(b, expected, pz) };
                return;
            }
        }
        self.eval_lanes(b, expected, pz, 0..m);
    }

    /// The portable build over the beams `range`.
    #[inline]
    fn eval_lanes(
        &self,
        b: &Beams,
        expected: &[f32],
        pz: &mut [f64],
        range: std::ops::Range<usize>,
    ) {
        for k in range {
            pz[k] = self.lane(expected[k], b.z[k], b.base[k], b.short[k]);
        }
    }

    /// One beam: `base + hit_coef·η_hit(z*)·exp(−(z − z*)²/(2σ²)) + [z <= z*]·short·η_short(z*)`.
    #[inline(always)]
    fn lane(&self, e: f32, z: f64, base: f64, short: f64) -> f64 {
        // NaN (a caster's answer to a non-finite pose) → z_max via `min`.
        let zs = (e as f64).min(self.z_max).max(0.0);
        let d = z - zs;
        let (eta_hit, mut eta_short) = self.table.interpolate(zs);
        let short_on = (z <= zs) & (zs > 0.0);
        if short_on & (zs < self.table.exact_below()) {
            eta_short = short_normaliser(zs, self.lambda);
        }
        let hit = self.hit_coef * eta_hit * self.exp_neg.eval(d * d * self.inv_2s2);
        let mask = (short_on as u64).wrapping_neg();
        let short = f64::from_bits((short * eta_short).to_bits() & mask);
        base + hit + short
    }

    /// The AVX2 build: four beams per step, the remainder lane by lane.
    ///
    /// # Safety
    /// The CPU must support AVX2, and `expected`, `pz`, `b.z`, `b.base`, `b.short` must have
    /// one length.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_avx2(&self, b: &Beams, expected: &[f32], pz: &mut [f64]) {
        use std::arch::x86_64::*;
        const INV_LN2_64: f64 = 64.0 / std::f64::consts::LN_2;
        const LN2_64: f64 = std::f64::consts::LN_2 / 64.0;
        const SHIFT: f64 = 6_755_399_441_055_744.0;
        let m = b.z.len();
        let blocks = m / 4;
        let (rows, last_row, inv_step) = self.table.raw();
        let rows = rows.as_ptr() as *const f64;
        let exp2 = self.exp_neg.table().as_ptr();
        let z_max = _mm256_set1_pd(self.z_max);
        let zero = _mm256_setzero_pd();
        let inv_step = _mm256_set1_pd(inv_step);
        let last_row = _mm_set1_epi32(last_row as i32);
        let exact_below = _mm256_set1_pd(self.table.exact_below());
        let hit_coef = _mm256_set1_pd(self.hit_coef);
        let inv_2s2 = _mm256_set1_pd(self.inv_2s2);
        let underflow = _mm256_set1_pd(ExpNeg::UNDERFLOW);
        let inv_ln2_64 = _mm256_set1_pd(INV_LN2_64);
        let ln2_64 = _mm256_set1_pd(LN2_64);
        let shift = _mm256_set1_pd(SHIFT);
        let one = _mm256_set1_pd(1.0);
        let c2 = _mm256_set1_pd(0.5);
        let c3 = _mm256_set1_pd(1.0 / 6.0);
        let c4 = _mm256_set1_pd(1.0 / 24.0);
        for j in 0..blocks {
            let k0 = 4 * j;
            // SAFETY (loads and stores): k0 + 4 <= m, the common length of the slices.
            let e = _mm256_cvtps_pd(_mm_loadu_ps(expected.as_ptr().add(k0)));
            let z = _mm256_loadu_pd(b.z.as_ptr().add(k0));
            let base = _mm256_loadu_pd(b.base.as_ptr().add(k0));
            let short = _mm256_loadu_pd(b.short.as_ptr().add(k0));
            // `min` returns its second operand when the first is NaN: NaN → z_max, as `f64::min`.
            let zs = _mm256_max_pd(_mm256_min_pd(e, z_max), zero);
            let short_on = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LE_OQ>(z, zs),
                _mm256_cmp_pd::<_CMP_GT_OQ>(zs, zero),
            );
            let exact = _mm256_and_pd(short_on, _mm256_cmp_pd::<_CMP_LT_OQ>(zs, exact_below));
            if _mm256_movemask_pd(exact) != 0 {
                self.eval_lanes(b, expected, pz, k0..k0 + 4);
                continue;
            }
            // Normalisers: row i = min(⌊z*/h⌋, last), both interpolants (as `interpolate`).
            let t = _mm256_mul_pd(zs, inv_step);
            let i = _mm_min_epi32(_mm256_cvttpd_epi32(t), last_row);
            let f = _mm256_sub_pd(t, _mm256_cvtepi32_pd(i));
            // The four rows [h, dh, s, ds] read whole and transposed: four loads and eight
            // shuffles instead of four gathers (AVX2's gathers are slow on AMD's Zen).
            // SAFETY: 0 <= i <= last, so the four doubles of row i are in the table.
            let row = |lane: usize| _mm256_loadu_pd(rows.add(4 * lane));
            let r0 = row(_mm_cvtsi128_si32(i) as usize);
            let r1 = row(_mm_extract_epi32::<1>(i) as usize);
            let r2 = row(_mm_extract_epi32::<2>(i) as usize);
            let r3 = row(_mm_extract_epi32::<3>(i) as usize);
            let (lo01, hi01) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
            let (lo23, hi23) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
            let h = _mm256_permute2f128_pd::<0x20>(lo01, lo23);
            let s = _mm256_permute2f128_pd::<0x31>(lo01, lo23);
            let dh = _mm256_permute2f128_pd::<0x20>(hi01, hi23);
            let ds = _mm256_permute2f128_pd::<0x31>(hi01, hi23);
            let eta_hit = _mm256_add_pd(h, _mm256_mul_pd(f, dh));
            let eta_short = _mm256_add_pd(s, _mm256_mul_pd(f, ds));
            // exp(−x), as `ExpNeg::eval`.
            let d = _mm256_sub_pd(z, zs);
            let x = _mm256_mul_pd(_mm256_mul_pd(d, d), inv_2s2);
            let y = _mm256_sub_pd(zero, _mm256_min_pd(x, underflow));
            let kf = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(y, inv_ln2_64), shift), shift);
            let r = _mm256_sub_pd(y, _mm256_mul_pd(kf, ln2_64));
            let p = _mm256_add_pd(c3, _mm256_mul_pd(r, c4));
            let p = _mm256_add_pd(c2, _mm256_mul_pd(r, p));
            let p = _mm256_add_pd(one, _mm256_mul_pd(r, p));
            let p = _mm256_add_pd(one, _mm256_mul_pd(r, p));
            let k = _mm256_cvttpd_epi32(kf);
            // SAFETY: k & 63 indexes the 64-entry table.
            let frac = _mm256_i32gather_pd::<8>(exp2, _mm_and_si128(k, _mm_set1_epi32(63)));
            let q = _mm_add_epi32(_mm_srai_epi32::<6>(k), _mm_set1_epi32(1023));
            let scale = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_cvtepi32_epi64(q)));
            let ex = _mm256_mul_pd(_mm256_mul_pd(frac, p), scale);
            let ex = _mm256_and_pd(ex, _mm256_cmp_pd::<_CMP_LT_OQ>(x, underflow));
            let hit = _mm256_mul_pd(_mm256_mul_pd(hit_coef, eta_hit), ex);
            let short = _mm256_and_pd(_mm256_mul_pd(short, eta_short), short_on);
            let out = _mm256_add_pd(_mm256_add_pd(base, hit), short);
            _mm256_storeu_pd(pz.as_mut_ptr().add(k0), out);
        }
        self.eval_lanes(b, expected, pz, 4 * blocks..m);
    }
}

impl Kernel<'_> {
    /// The AVX-512 build: eight beams per step, the remainder lane by lane; the same
    /// operations as [`Self::eval_avx2`] lane for lane (masks where that uses blends).
    ///
    /// # Safety
    /// The CPU must support AVX-512F, and `expected`, `pz`, `b.z`, `b.base`, `b.short` must
    /// have one length.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn eval_avx512(&self, b: &Beams, expected: &[f32], pz: &mut [f64]) {
        use std::arch::x86_64::*;
        const INV_LN2_64: f64 = 64.0 / std::f64::consts::LN_2;
        const LN2_64: f64 = std::f64::consts::LN_2 / 64.0;
        const SHIFT: f64 = 6_755_399_441_055_744.0;
        let m = b.z.len();
        let blocks = m / 8;
        let (rows, last_row, inv_step) = self.table.raw();
        let rows = rows.as_ptr() as *const f64;
        let exp2 = self.exp_neg.table().as_ptr();
        let z_max = _mm512_set1_pd(self.z_max);
        let zero = _mm512_setzero_pd();
        let inv_step = _mm512_set1_pd(inv_step);
        let last_row = _mm256_set1_epi32(last_row as i32);
        let exact_below = _mm512_set1_pd(self.table.exact_below());
        let hit_coef = _mm512_set1_pd(self.hit_coef);
        let inv_2s2 = _mm512_set1_pd(self.inv_2s2);
        let underflow = _mm512_set1_pd(ExpNeg::UNDERFLOW);
        let inv_ln2_64 = _mm512_set1_pd(INV_LN2_64);
        let ln2_64 = _mm512_set1_pd(LN2_64);
        let shift = _mm512_set1_pd(SHIFT);
        let one = _mm512_set1_pd(1.0);
        let c2 = _mm512_set1_pd(0.5);
        let c3 = _mm512_set1_pd(1.0 / 6.0);
        let c4 = _mm512_set1_pd(1.0 / 24.0);
        for j in 0..blocks {
            let k0 = 8 * j;
            // SAFETY (loads and stores): k0 + 8 <= m, the common length of the slices.
            let e = _mm512_cvtps_pd(_mm256_loadu_ps(expected.as_ptr().add(k0)));
            let z = _mm512_loadu_pd(b.z.as_ptr().add(k0));
            let base = _mm512_loadu_pd(b.base.as_ptr().add(k0));
            let short = _mm512_loadu_pd(b.short.as_ptr().add(k0));
            // `min` returns its second operand when the first is NaN: NaN → z_max.
            let zs = _mm512_max_pd(_mm512_min_pd(e, z_max), zero);
            let short_on = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(z, zs)
                & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(zs, zero);
            let exact = short_on & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(zs, exact_below);
            if exact != 0 {
                self.eval_lanes(b, expected, pz, k0..k0 + 8);
                continue;
            }
            let t = _mm512_mul_pd(zs, inv_step);
            let i = _mm256_min_epi32(_mm512_cvttpd_epi32(t), last_row);
            let f = _mm512_sub_pd(t, _mm512_cvtepi32_pd(i));
            // As in the AVX2 build: the eight rows read whole, two to a register, transposed.
            let mut idx = [0i32; 8];
            _mm256_storeu_si256(idx.as_mut_ptr() as *mut __m256i, i);
            // SAFETY: 0 <= i <= last, so the four doubles of row i are in the table.
            let pair = |a: i32, b: i32| {
                let lo = _mm512_castpd256_pd512(_mm256_loadu_pd(rows.add(4 * a as usize)));
                _mm512_insertf64x4::<1>(lo, _mm256_loadu_pd(rows.add(4 * b as usize)))
            };
            // [h0 dh0 s0 ds0 | h1 dh1 s1 ds1] and so on; unpacking two pairs gives
            // [h0 h2 s0 s2 h1 h3 s1 s3] (lo) and [dh0 dh2 ds0 ds2 dh1 dh3 ds1 ds3] (hi).
            let (p01, p23) = (pair(idx[0], idx[1]), pair(idx[2], idx[3]));
            let (p45, p67) = (pair(idx[4], idx[5]), pair(idx[6], idx[7]));
            let (lo03, hi03) = (_mm512_unpacklo_pd(p01, p23), _mm512_unpackhi_pd(p01, p23));
            let (lo47, hi47) = (_mm512_unpacklo_pd(p45, p67), _mm512_unpackhi_pd(p45, p67));
            let first = _mm512_setr_epi64(0, 4, 1, 5, 8, 12, 9, 13);
            let second = _mm512_setr_epi64(2, 6, 3, 7, 10, 14, 11, 15);
            let h = _mm512_permutex2var_pd(lo03, first, lo47);
            let s = _mm512_permutex2var_pd(lo03, second, lo47);
            let dh = _mm512_permutex2var_pd(hi03, first, hi47);
            let ds = _mm512_permutex2var_pd(hi03, second, hi47);
            let eta_hit = _mm512_add_pd(h, _mm512_mul_pd(f, dh));
            let eta_short = _mm512_add_pd(s, _mm512_mul_pd(f, ds));
            let d = _mm512_sub_pd(z, zs);
            let x = _mm512_mul_pd(_mm512_mul_pd(d, d), inv_2s2);
            let y = _mm512_sub_pd(zero, _mm512_min_pd(x, underflow));
            let kf = _mm512_sub_pd(_mm512_add_pd(_mm512_mul_pd(y, inv_ln2_64), shift), shift);
            let r = _mm512_sub_pd(y, _mm512_mul_pd(kf, ln2_64));
            let p = _mm512_add_pd(c3, _mm512_mul_pd(r, c4));
            let p = _mm512_add_pd(c2, _mm512_mul_pd(r, p));
            let p = _mm512_add_pd(one, _mm512_mul_pd(r, p));
            let p = _mm512_add_pd(one, _mm512_mul_pd(r, p));
            let k = _mm512_cvttpd_epi32(kf);
            // SAFETY: k & 63 indexes the 64-entry table.
            let frac = _mm512_i32gather_pd::<8>(_mm256_and_si256(k, _mm256_set1_epi32(63)), exp2);
            let q = _mm256_add_epi32(_mm256_srai_epi32::<6>(k), _mm256_set1_epi32(1023));
            let scale = _mm512_castsi512_pd(_mm512_slli_epi64::<52>(_mm512_cvtepi32_epi64(q)));
            let ex = _mm512_mul_pd(_mm512_mul_pd(frac, p), scale);
            let ex = _mm512_maskz_mov_pd(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, underflow), ex);
            let hit = _mm512_mul_pd(_mm512_mul_pd(hit_coef, eta_hit), ex);
            let short = _mm512_maskz_mov_pd(short_on, _mm512_mul_pd(short, eta_short));
            let out = _mm512_add_pd(_mm512_add_pd(base, hit), short);
            _mm512_storeu_pd(pz.as_mut_ptr().add(k0), out);
        }
        self.eval_lanes(b, expected, pz, 8 * blocks..m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random scan's beams and expected ranges, with the awkward cases mixed in:
    /// NaN and over-range expected ranges, z* = 0, z = z*, short readings near the sensor.
    fn case(seed: u64, m: usize, z_max: f64) -> (Beams, Vec<f32>) {
        let mut next = crate::testing::xorshift(seed);
        let mut b = Beams::default();
        let mut expected = Vec::new();
        for k in 0..m {
            let is_max = k % 11 == 3;
            let z = if is_max { z_max } else { next() * z_max };
            let e = match k % 17 {
                0 => f32::NAN,
                1 => (z_max * 1.5) as f32,
                2 => 0.0,
                3 => z as f32,
                4 => (next() * 0.3) as f32,
                _ => (next() * z_max) as f32,
            };
            b.z.push(if k % 17 == 4 { next() * 0.3 } else { z });
            b.base.push(if is_max { 0.05 } else { 0.05 / z_max });
            b.short.push(0.1 * 0.7 * (-0.7 * z).exp());
            b.angle.push(0.0);
            b.is_max.push(is_max);
            expected.push(e);
        }
        (b, expected)
    }

    #[test]
    fn avx2_and_portable_builds_give_identical_bits() {
        for (sigma, lambda, z_max) in [(0.2, 0.7, 12.0), (0.05, 2.0, 4.0), (1.0, 0.1, 30.0)] {
            let table = NormaliserTable::new(z_max, sigma, lambda);
            let kernel = Kernel {
                table: &table,
                exp_neg: ExpNeg::new(),
                z_max,
                hit_coef: 0.8 * 0.398_942_280_401_432_7 / sigma,
                inv_2s2: 0.5 / (sigma * sigma),
                lambda,
            };
            for seed in 1..40u64 {
                let m = 357 + (seed as usize % 4);
                let (b, expected) = case(seed, m, z_max);
                let mut fast = vec![0.0; m];
                kernel.eval(&b, &expected, &mut fast);
                let mut portable = vec![0.0; m];
                kernel.eval_lanes(&b, &expected, &mut portable, 0..m);
                // Each SIMD build the CPU has, not only the one `eval` picks.
                #[cfg(target_arch = "x86_64")]
                if crate::math::has_avx2() {
                    let mut avx2 = vec![0.0; m];
                    // SAFETY: AVX2 is available; all slices have length m.
                    unsafe { kernel.eval_avx2(&b, &expected, &mut avx2) };
                    let same = avx2.iter().zip(&portable).all(|(a, p)| a.to_bits() == p.to_bits());
                    assert!(same, "σ {sigma} seed {seed}: the AVX2 build differs");
                }
                for k in 0..m {
                    assert_eq!(
                        fast[k].to_bits(),
                        portable[k].to_bits(),
                        "σ {sigma} seed {seed} beam {k}: {} vs {}",
                        fast[k],
                        portable[k]
                    );
                }
            }
        }
    }
}
