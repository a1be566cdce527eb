//! Elementary functions for the per-particle loops, without libm calls: `floor`, `sin`/`cos`,
//! `ln` and `exp` of whole slices, four lanes at a time on x86-64 with AVX2.
//!
//! On baseline x86-64 `f64::floor` is a libm call (no SSE4.1 `roundsd`), and `sin_cos` and `ln`
//! are libm calls that do not vectorise. Each particle of an update needs a few of them (its
//! yaw's sine and cosine in the motion model, the observation model and the estimate; the
//! `ln` of amcl's `1 + Σ p³`): 15–20 % of a likelihood-field update at 5000 particles × 60
//! beams went there (issue 9, `perf`). The slice functions here do the same work branch-free,
//! four lanes at a time.
//!
//! **Identical bits on every CPU.** Each function has one scalar definition; the AVX2 build
//! does the same IEEE operations in the same order (no FMA contraction, which Rust never does
//! implicitly), and lanes outside the fast path's domain go through the scalar definition in
//! both builds. A run does not depend on the CPU it runs on; the tests below check every lane
//! of many random and awkward inputs.
//!
//! **Accuracy.** Not correctly rounded: within 2 ulps of libm for `sin`/`cos` and 1 ulp for
//! `ln` over the tests' 10⁶ arguments each (the tests allow 3 and 2):
//!
//! - [`sin_cos`]: `x = k·π/2 + r`, `k = round(x · 2/π)`, with π/2 split into three parts
//!   (`P1`, `P2` of 33 significant bits, so `k·P1` and `k·P2` are exact for `|k| < 2²⁰`, and
//!   `P3`); `sin r` and `cos r` on `|r| <= π/4` by their Taylor polynomials to `r¹⁷` and `r¹⁶`
//!   (truncation below `1e-17` relative). The constants are π/2 to 80 digits, split by
//!   truncating the significand. Outside `|x| < 2¹⁹` (and for non-finite `x`) the result is
//!   libm's.
//! - [`ln_slice`]: `x = 2^e · m`, `m` in [√½, √2), `f = m − 1`, `s = f/(2 + f)`,
//!   `ln(1 + f) = f − (f²/2 − s·(f²/2 + R(s²)))` with `R` the series of `2·atanh(s)/s − 2` to
//!   `s²⁰` (truncation below `1e-18` relative, `|s| <= 0.172`), and `e · ln 2` from a split
//!   `ln 2` whose high part has 42 significant bits (exact for every exponent). For `x` that is
//!   not a positive normal number the result is libm's.
//! - [`exp_slice`]: `x = k·ln 2 + r`, `k = round(x / ln 2)` (ties to even, by adding and
//!   subtracting 1.5·2⁵²), with the same split `ln 2` (exact for `|k| < 2¹¹`), `|r| <= ln 2 / 2`;
//!   `e^r` by its Taylor polynomial to `r¹³` (truncation below `5e-18` relative), times `2^k`
//!   built from its bits. Outside `[-708, 709]` (where `2^k` would not be a normal number) and
//!   for NaN the result is libm's: within 1 ulp of libm over the tests' 10⁶ arguments.
//!
//! Also the beam model's scalar kernels: [`ExpNeg`] (`expneg.rs`), `exp(−x)` for `x >= 0` from a
//! 64-entry table, for its per-(beam, particle) loop; and [`std_normal_cdf`], Φ from libm's
//! `erfc`, for its normalisers and the distance filter.

mod expneg;

pub(crate) use expneg::ExpNeg;

/// `⌊x⌋` as an integer, without the libm `floor` call of baseline x86-64: equal to
/// `x.floor() as i64` for every `f64`, saturating at the ends and 0 for NaN as `as` does.
#[inline(always)]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

// ---------------------------------------------------------------------------------------------
// sin, cos

/// π/2 = P1 + P2 + P3 (P1, P2: 33 significant bits).
const P1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
const P2: f64 = f64::from_bits(0x3dd0_b461_1a60_0000);
const P3: f64 = f64::from_bits(0x3ba3_198a_2e03_7073);
/// 2/π, rounded.
const TWO_OVER_PI: f64 = f64::from_bits(0x3fe4_5f30_6dc9_c883);
/// Adding and subtracting 1.5 · 2⁵² rounds to the nearest integer (ties to even) for
/// magnitudes below 2⁵¹.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// `|x|` below which the three-part reduction is used (`|k| < 2¹⁹`, `k·P1`, `k·P2` exact).
const TRIG_LIMIT: f64 = 524_288.0;

/// `(−1)^k/(2k+1)!`, k = 1..=8: the odd Taylor coefficients of `sin`.
const S: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
/// `(−1)^k/(2k)!`, k = 2..=8: the even Taylor coefficients of `cos` after `1 − r²/2`.
const C: [f64; 7] = [
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `(sin x, cos x)` [rad]; see the module docs for the method and the bound.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // NaN fails the range test too.
    if !(-TRIG_LIMIT < x && x < TRIG_LIMIT) {
        return x.sin_cos();
    }
    let kf = (x * TWO_OVER_PI + SHIFT) - SHIFT;
    let r = ((x - kf * P1) - kf * P2) - kf * P3;
    let z = r * r;
    let ps = S[0]
        + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * (S[5] + z * (S[6] + z * S[7]))))));
    let s = r + r * (z * ps);
    let pc = C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * (C[5] + z * C[6])))));
    let c = (1.0 - 0.5 * z) + (z * z) * pc;
    let q = kf as i64;
    let (a, b) = if q & 1 == 0 { (s, c) } else { (c, s) };
    let sign_sin = ((q as u64) & 2) << 62;
    let sign_cos = ((q.wrapping_add(1) as u64) & 2) << 62;
    (f64::from_bits(a.to_bits() ^ sign_sin), f64::from_bits(b.to_bits() ^ sign_cos))
}

/// The environment variable that caps the instruction set the kernels dispatch to:
/// `avx512f` (no cap), `avx2` or `portable`, read once per process. The kernels give the same
/// bits on every path (tested), so the cap changes speed only: it lets one machine time the
/// path another CPU would take (`SIEVEMCL_MAX_ISA=avx2 sievemcl bench` on an AVX-512 CPU).
/// Another value is no cap; `sievemcl bench` refuses it.
pub const MAX_ISA_ENV: &str = "SIEVEMCL_MAX_ISA";

/// 0 portable, 1 AVX2, 2 AVX-512F: the cap of [`MAX_ISA_ENV`].
#[cfg(target_arch = "x86_64")]
fn isa_cap() -> u8 {
    static CAP: std::sync::OnceLock<u8> = std::sync::OnceLock::new();
    *CAP.get_or_init(|| match std::env::var(MAX_ISA_ENV).as_deref() {
        Ok("portable") => 0,
        Ok("avx2") => 1,
        _ => 2,
    })
}

/// Whether the kernels may use AVX2 here: the CPU has it and [`MAX_ISA_ENV`] allows it.
#[inline]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        isa_cap() >= 1 && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the kernels may use AVX-512F here: the CPU has it and [`MAX_ISA_ENV`] allows it.
#[inline]
pub fn has_avx512f() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        isa_cap() >= 2 && std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The instruction set of the kernels that dispatch on AVX2 alone (the slice kernels
/// [`sin_cos_slice`] and [`ln_slice`], the likelihood fields' `field_sums`): `"avx2"` where
/// the CPU has it, else `"portable"`.
pub fn avx2_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::math::has_avx2() {
            return "avx2";
        }
    }
    "portable"
}

/// `sin[i], cos[i] = sin_cos(x[i])` for every `i`; all three slices have one length.
pub(crate) fn sin_cos_slice(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    assert!(sin.len() == x.len() && cos.len() == x.len(), "sin_cos_slice: lengths differ");
    #[cfg(target_arch = "x86_64")]
    {
        if crate::math::has_avx2() {
            // SAFETY: AVX2 is available; the lengths are asserted equal above.
            unsafe { sin_cos_avx2(x, sin, cos) };
            return;
        }
    }
    for ((&x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        (*s, *c) = sin_cos(x);
    }
}

/// # Safety
/// The CPU must support AVX2; the three slices must have one length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sin_cos_avx2(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = x.len();
    let blocks = n / 4;
    let abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
    let limit = _mm256_set1_pd(TRIG_LIMIT);
    let two_over_pi = _mm256_set1_pd(TWO_OVER_PI);
    let shift = _mm256_set1_pd(SHIFT);
    let (p1, p2, p3) = (_mm256_set1_pd(P1), _mm256_set1_pd(P2), _mm256_set1_pd(P3));
    let s: [__m256d; 8] = std::array::from_fn(|k| _mm256_set1_pd(S[k]));
    let c: [__m256d; 7] = std::array::from_fn(|k| _mm256_set1_pd(C[k]));
    let one = _mm256_set1_pd(1.0);
    let half = _mm256_set1_pd(0.5);
    let one_i = _mm256_set1_epi64x(1);
    let two_i = _mm256_set1_epi64x(2);
    for j in 0..blocks {
        let k0 = 4 * j;
        // SAFETY (loads and stores): k0 + 4 <= n, the common length.
        let xv = _mm256_loadu_pd(x.as_ptr().add(k0));
        let ok = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_and_pd(xv, abs_mask), limit);
        if _mm256_movemask_pd(ok) != 0b1111 {
            for i in k0..k0 + 4 {
                (sin[i], cos[i]) = sin_cos(x[i]);
            }
            continue;
        }
        let kf = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(xv, two_over_pi), shift), shift);
        let r = _mm256_sub_pd(xv, _mm256_mul_pd(kf, p1));
        let r = _mm256_sub_pd(r, _mm256_mul_pd(kf, p2));
        let r = _mm256_sub_pd(r, _mm256_mul_pd(kf, p3));
        let z = _mm256_mul_pd(r, r);
        let mut ps = s[7];
        for k in (0..7).rev() {
            ps = _mm256_add_pd(s[k], _mm256_mul_pd(z, ps));
        }
        let sv = _mm256_add_pd(r, _mm256_mul_pd(r, _mm256_mul_pd(z, ps)));
        let mut pc = c[6];
        for k in (0..6).rev() {
            pc = _mm256_add_pd(c[k], _mm256_mul_pd(z, pc));
        }
        let cv = _mm256_add_pd(
            _mm256_sub_pd(one, _mm256_mul_pd(half, z)),
            _mm256_mul_pd(_mm256_mul_pd(z, z), pc),
        );
        // q = k as an integer (|k| < 2¹⁹): the quadrant's bits select and negate.
        let q = _mm256_cvtepi32_epi64(_mm256_cvttpd_epi32(kf));
        let odd = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(q, one_i), one_i));
        let a = _mm256_blendv_pd(sv, cv, odd);
        let b = _mm256_blendv_pd(cv, sv, odd);
        let sign_sin = _mm256_slli_epi64::<62>(_mm256_and_si256(q, two_i));
        let sign_cos = _mm256_slli_epi64::<62>(_mm256_and_si256(_mm256_add_epi64(q, one_i), two_i));
        let a = _mm256_xor_pd(a, _mm256_castsi256_pd(sign_sin));
        let b = _mm256_xor_pd(b, _mm256_castsi256_pd(sign_cos));
        _mm256_storeu_pd(sin.as_mut_ptr().add(k0), a);
        _mm256_storeu_pd(cos.as_mut_ptr().add(k0), b);
    }
    for i in 4 * blocks..n {
        (sin[i], cos[i]) = sin_cos(x[i]);
    }
}

// ---------------------------------------------------------------------------------------------
// ln

/// ln 2 = LN2_HI + LN2_LO (LN2_HI: 42 significant bits, so `e · LN2_HI` is exact).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fefa_3800);
const LN2_LO: f64 = f64::from_bits(0x3d2e_f357_93c7_6730);
/// `2/(2k+1)`, k = 1..=10: `2·atanh(s) = 2s + s·Σ_k (2/(2k+1)) s^{2k}`.
const L: [f64; 10] = [
    2.0 / 3.0,
    2.0 / 5.0,
    2.0 / 7.0,
    2.0 / 9.0,
    2.0 / 11.0,
    2.0 / 13.0,
    2.0 / 15.0,
    2.0 / 17.0,
    2.0 / 19.0,
    2.0 / 21.0,
];
const MANTISSA: u64 = (1 << 52) - 1;
/// The bits of 1.0: a significand with this exponent lies in [1, 2).
const ONE_BITS: u64 = 0x3ff0_0000_0000_0000;

/// `ln x`; see the module docs for the method and the bound.
#[inline]
pub(crate) fn ln(x: f64) -> f64 {
    // Positive normal numbers only: `x >= MIN_POSITIVE` is false for NaN, 0, subnormals and
    // negatives; infinity is caught by the exponent.
    if !(f64::MIN_POSITIVE..f64::INFINITY).contains(&x) {
        return x.ln();
    }
    let bits = x.to_bits();
    let m = f64::from_bits((bits & MANTISSA) | ONE_BITS);
    let big = m > std::f64::consts::SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = ((bits >> 52) as i64 - 1023 + big as i64) as f64;
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let r = z
        * (L[0]
            + z * (L[1]
                + z * (L[2]
                    + z * (L[3]
                        + z * (L[4]
                            + z * (L[5] + z * (L[6] + z * (L[7] + z * (L[8] + z * L[9])))))))));
    let hfsq = 0.5 * f * f;
    e * LN2_HI - ((hfsq - (s * (hfsq + r) + e * LN2_LO)) - f)
}

/// `x[i] = ln(x[i])` for every `i`.
pub(crate) fn ln_slice(x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::math::has_avx2() {
            // SAFETY: AVX2 is available.
            unsafe { ln_avx2(x) };
            return;
        }
    }
    for v in x.iter_mut() {
        *v = ln(*v);
    }
}

/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn ln_avx2(x: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = x.len();
    let blocks = n / 4;
    let min_pos = _mm256_set1_pd(f64::MIN_POSITIVE);
    let inf = _mm256_set1_pd(f64::INFINITY);
    let mantissa = _mm256_set1_epi64x(MANTISSA as i64);
    let one_bits = _mm256_set1_epi64x(ONE_BITS as i64);
    let sqrt2 = _mm256_set1_pd(std::f64::consts::SQRT_2);
    let half = _mm256_set1_pd(0.5);
    let one = _mm256_set1_pd(1.0);
    let two = _mm256_set1_pd(2.0);
    let bias = _mm256_set1_epi64x(1023);
    let ln2_hi = _mm256_set1_pd(LN2_HI);
    let ln2_lo = _mm256_set1_pd(LN2_LO);
    let l: [__m256d; 10] = std::array::from_fn(|k| _mm256_set1_pd(L[k]));
    for j in 0..blocks {
        let k0 = 4 * j;
        // SAFETY (loads and stores): k0 + 4 <= n.
        let xv = _mm256_loadu_pd(x.as_ptr().add(k0));
        let ok = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(xv, min_pos),
            _mm256_cmp_pd::<_CMP_LT_OQ>(xv, inf),
        );
        if _mm256_movemask_pd(ok) != 0b1111 {
            for v in &mut x[k0..k0 + 4] {
                *v = ln(*v);
            }
            continue;
        }
        let bits = _mm256_castpd_si256(xv);
        let m = _mm256_castsi256_pd(_mm256_or_si256(_mm256_and_si256(bits, mantissa), one_bits));
        let big = _mm256_cmp_pd::<_CMP_GT_OQ>(m, sqrt2);
        let m = _mm256_blendv_pd(m, _mm256_mul_pd(half, m), big);
        // The biased exponent (x is positive: no sign bit), minus the bias, plus 1 where `big`
        // (the all-ones mask is −1 as an integer).
        let ei = _mm256_sub_epi64(
            _mm256_sub_epi64(_mm256_srli_epi64::<52>(bits), bias),
            _mm256_castpd_si256(big),
        );
        // Exponents fit in 32 bits: pack the low halves and convert exactly.
        let lo = _mm256_permutevar8x32_epi32(ei, _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6));
        let e = _mm256_cvtepi32_pd(_mm256_castsi256_si128(lo));
        let f = _mm256_sub_pd(m, one);
        let s = _mm256_div_pd(f, _mm256_add_pd(two, f));
        let z = _mm256_mul_pd(s, s);
        let mut p = l[9];
        for k in (0..9).rev() {
            p = _mm256_add_pd(l[k], _mm256_mul_pd(z, p));
        }
        let r = _mm256_mul_pd(z, p);
        let hfsq = _mm256_mul_pd(_mm256_mul_pd(half, f), f);
        let inner =
            _mm256_add_pd(_mm256_mul_pd(s, _mm256_add_pd(hfsq, r)), _mm256_mul_pd(e, ln2_lo));
        let out =
            _mm256_sub_pd(_mm256_mul_pd(e, ln2_hi), _mm256_sub_pd(_mm256_sub_pd(hfsq, inner), f));
        _mm256_storeu_pd(x.as_mut_ptr().add(k0), out);
    }
    for v in &mut x[4 * blocks..] {
        *v = ln(*v);
    }
}

// ---------------------------------------------------------------------------------------------
// exp

/// 1/ln 2.
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// `1/k!`, k = 2..=13.
const E: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];
/// The fast path's domain: `2^k` is a normal number and `e^x` neither overflows nor is
/// subnormal.
const EXP_LO: f64 = -708.0;
const EXP_HI: f64 = 709.0;

/// `e^x`; see the module docs for the method and the bound.
#[inline]
pub(crate) fn exp(x: f64) -> f64 {
    if !(EXP_LO..=EXP_HI).contains(&x) {
        return x.exp();
    }
    let t = x * LOG2_E + SHIFT;
    let k = t - SHIFT;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = E[11];
    for c in E[..11].iter().rev() {
        p = c + r * p;
    }
    let p = 1.0 + r * (1.0 + r * p);
    // k = the low bits of t (two's complement): 2^k from its biased exponent.
    let ki = t.to_bits().wrapping_sub(SHIFT.to_bits()) as i64;
    p * f64::from_bits(((ki + 1023) as u64) << 52)
}

/// `x[i] = e^x[i]` for every `i`.
pub(crate) fn exp_slice(x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::math::has_avx2() {
            // SAFETY: AVX2 is available.
            unsafe { exp_avx2(x) };
            return;
        }
    }
    for v in x.iter_mut() {
        *v = exp(*v);
    }
}

/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn exp_avx2(x: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = x.len();
    let blocks = n / 4;
    let lo = _mm256_set1_pd(EXP_LO);
    let hi = _mm256_set1_pd(EXP_HI);
    let log2e = _mm256_set1_pd(LOG2_E);
    let shift = _mm256_set1_pd(SHIFT);
    let shift_bits = _mm256_set1_epi64x(SHIFT.to_bits() as i64);
    let bias = _mm256_set1_epi64x(1023);
    let ln2_hi = _mm256_set1_pd(LN2_HI);
    let ln2_lo = _mm256_set1_pd(LN2_LO);
    let one = _mm256_set1_pd(1.0);
    let e: [__m256d; 12] = std::array::from_fn(|k| _mm256_set1_pd(E[k]));
    for j in 0..blocks {
        let k0 = 4 * j;
        // SAFETY (loads and stores): k0 + 4 <= n.
        let xv = _mm256_loadu_pd(x.as_ptr().add(k0));
        let ok =
            _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(xv, lo), _mm256_cmp_pd::<_CMP_LE_OQ>(xv, hi));
        if _mm256_movemask_pd(ok) != 0b1111 {
            for v in &mut x[k0..k0 + 4] {
                *v = exp(*v);
            }
            continue;
        }
        let t = _mm256_add_pd(_mm256_mul_pd(xv, log2e), shift);
        let k = _mm256_sub_pd(t, shift);
        let r =
            _mm256_sub_pd(_mm256_sub_pd(xv, _mm256_mul_pd(k, ln2_hi)), _mm256_mul_pd(k, ln2_lo));
        let mut p = e[11];
        for c in e[..11].iter().rev() {
            p = _mm256_add_pd(*c, _mm256_mul_pd(r, p));
        }
        let p = _mm256_add_pd(one, _mm256_mul_pd(r, _mm256_add_pd(one, _mm256_mul_pd(r, p))));
        let ki = _mm256_sub_epi64(_mm256_castpd_si256(t), shift_bits);
        let scale = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(ki, bias)));
        _mm256_storeu_pd(x.as_mut_ptr().add(k0), _mm256_mul_pd(p, scale));
    }
    for v in &mut x[4 * blocks..] {
        *v = exp(*v);
    }
}

/// Standard normal CDF Φ(x) = erfc(−x/√2)/2, accurate in both tails.
#[inline]
pub(crate) fn std_normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::xorshift;

    /// Distance in units in the last place between two finite values of one sign.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let key = |v: f64| {
            let i = v.to_bits() as i64;
            if i < 0 {
                i64::MIN - i
            } else {
                i
            }
        };
        key(a).abs_diff(key(b))
    }

    #[test]
    fn floor_i64_equals_floor_everywhere() {
        let mut next = xorshift(7);
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1e300,
            -1e300,
            9.3e18,
            -9.3e18,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            4503599627370495.5,
            -4503599627370495.5,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        for &x in &special {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
        for _ in 0..100_000 {
            let x = (next() - 0.5) * 10f64.powf(next() * 20.0);
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn sin_cos_within_a_few_ulps_of_libm() {
        let mut next = xorshift(11);
        let (mut worst_s, mut worst_c) = (0u64, 0u64);
        let mut worst_abs = 0f64;
        for i in 0..1_000_000 {
            // Mostly particle yaws, some far out, some near multiples of π/2.
            let x = match i % 4 {
                0 | 1 => (next() - 0.5) * 4.0 * std::f64::consts::PI,
                2 => (next() - 0.5) * 2.0 * 1e5,
                _ => (next() * 40.0).round() * std::f64::consts::FRAC_PI_2 + (next() - 0.5) * 1e-6,
            };
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            worst_abs = worst_abs.max((s - ls).abs()).max((c - lc).abs());
            // ulps are meaningful away from the zeros; there the absolute error is bounded.
            if ls.abs() > 1e-3 {
                worst_s = worst_s.max(ulps(s, ls));
            }
            if lc.abs() > 1e-3 {
                worst_c = worst_c.max(ulps(c, lc));
            }
        }
        assert!(worst_s <= 3 && worst_c <= 3, "sin {worst_s} ulps, cos {worst_c} ulps");
        assert!(worst_abs < 1e-15, "absolute {worst_abs}");
        // Outside the fast path: libm, bit for bit.
        for x in [1e6, -3e7, 1e300, f64::NAN, f64::INFINITY] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert!(s.to_bits() == ls.to_bits() || (s.is_nan() && ls.is_nan()));
            assert!(c.to_bits() == lc.to_bits() || (c.is_nan() && lc.is_nan()));
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }

    #[test]
    fn ln_within_a_few_ulps_of_libm() {
        let mut next = xorshift(13);
        let mut worst = 0u64;
        for i in 0..1_000_000 {
            let x = match i % 3 {
                0 => 1.0 + next() * 400.0,
                1 => 10f64.powf((next() - 0.5) * 600.0),
                _ => 1.0 + (next() - 0.5) * 1e-6,
            };
            let (a, b) = (ln(x), x.ln());
            if x != 1.0 {
                worst = worst.max(ulps(a, b));
            }
        }
        assert!(worst <= 2, "ln: {worst} ulps");
        assert_eq!(ln(1.0), 0.0);
        for x in [0.0, -1.0, 1e-310, f64::NAN, f64::INFINITY, -0.0] {
            let (a, b) = (ln(x), x.ln());
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{x}");
        }
    }

    #[test]
    fn exp_within_an_ulp_of_libm() {
        let mut next = xorshift(19);
        let mut worst = 0u64;
        for i in 0..1_000_000 {
            let x = match i % 3 {
                // Log weights relative to the largest: mostly ≤ 0.
                0 => -next() * 50.0,
                1 => (next() - 0.5) * 2.0 * 708.0,
                _ => (next() - 0.5) * 1e-6,
            };
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        assert!(worst <= 1, "exp: {worst} ulps");
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
        for x in [-708.5, -745.0, -800.0, 709.5, 710.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
        {
            let (a, b) = (exp(x), x.exp());
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{x}");
        }
        // The ends of the fast path are normal numbers.
        assert!(exp(EXP_LO).is_normal() && exp(EXP_HI).is_finite());
    }

    #[test]
    fn slice_builds_equal_the_scalar_definitions_bit_for_bit() {
        let mut next = xorshift(17);
        for len in [0usize, 1, 3, 4, 5, 8, 63, 64, 1001] {
            let mut x: Vec<f64> = (0..len)
                .map(|i| match i % 9 {
                    0 => (next() - 0.5) * 1e7, // some lanes off the fast path
                    1 => f64::NAN,
                    _ => (next() - 0.5) * 20.0,
                })
                .collect();
            if len > 2 {
                x[2] = f64::INFINITY;
            }
            let (mut s, mut c) = (vec![0.0; len], vec![0.0; len]);
            sin_cos_slice(&x, &mut s, &mut c);
            for i in 0..len {
                let (es, ec) = sin_cos(x[i]);
                assert!(s[i].to_bits() == es.to_bits() || (s[i].is_nan() && es.is_nan()), "{i}");
                assert!(c[i].to_bits() == ec.to_bits() || (c[i].is_nan() && ec.is_nan()), "{i}");
            }
            let mut y: Vec<f64> = (0..len)
                .map(|i| match i % 7 {
                    0 => -next(),
                    1 => 0.0,
                    2 => 1e-310,
                    _ => 10f64.powf((next() - 0.5) * 40.0),
                })
                .collect();
            let want: Vec<f64> = y.iter().map(|&v| ln(v)).collect();
            ln_slice(&mut y);
            for i in 0..len {
                assert!(y[i].to_bits() == want[i].to_bits() || (y[i].is_nan() && want[i].is_nan()));
            }
            let mut z: Vec<f64> = (0..len)
                .map(|i| match i % 8 {
                    0 => -1000.0, // off the fast path
                    1 => f64::NAN,
                    2 => 0.0,
                    3 => f64::NEG_INFINITY,
                    _ => (next() - 0.9) * 1400.0,
                })
                .collect();
            let want: Vec<f64> = z.iter().map(|&v| exp(v)).collect();
            exp_slice(&mut z);
            for i in 0..len {
                assert!(z[i].to_bits() == want[i].to_bits() || (z[i].is_nan() && want[i].is_nan()));
            }
        }
    }

    #[test]
    fn normal_cdf_values() {
        assert!((std_normal_cdf(0.0) - 0.5).abs() < 1e-16);
        // Φ(1.959963984540054) = 0.975.
        assert!((std_normal_cdf(1.959963984540054) - 0.975).abs() < 1e-15);
        assert!(std_normal_cdf(-40.0) >= 0.0 && std_normal_cdf(-40.0) < 1e-300);
    }
}
