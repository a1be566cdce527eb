//! `exp(−x)` without a libm call, for the beam model's per-(beam, particle) loop.
//!
//! `f64::exp` is a libm call on baseline x86-64: a call, a branchy argument reduction and no
//! inlining, so it was the largest single cost of the beam model's loop once the ray casts came
//! from a table (bench `beam_model/lut`). [`ExpNeg::eval`] is branch-free and inlines:
//!
//! `e^{−x} = 2^{k/64} · e^r` with `k = round(−x · 64/ln 2)`, `r = −x − k·ln 2/64`,
//! `|r| <= ln 2/128 + 2⁻⁴⁰`; `2^{k/64} = 2^{⌊k/64⌋} · T[k mod 64]` from a 64-entry table, and
//! `e^r` by its degree-4 Taylor polynomial.
//!
//! Error bound, relative to `exp(−x)`, for `0 <= x < 708`: the polynomial's truncation error
//! `|r|⁵/5! · e^{|r|} < 4e-14`; the reduction `r` carries the rounding of `k·ln 2/64` and of the
//! subtraction, `< 708 · 2⁻⁵² ≈ 1.6e-13` absolute, hence relative in the result; the table
//! entries and the final products add a few ulps. Total below `3e-13` (measured, with a margin,
//! by the test below over 10⁶ arguments). For `x >= 708` (where `exp(−x) < 3.3e-308` is at or
//! below the smallest normal `f64`) the result is 0, and so it is for a NaN `x`.

use std::sync::LazyLock;

/// `2^{j/64}`, `j = 0..64`.
static EXP2_FRAC: LazyLock<[f64; 64]> =
    LazyLock::new(|| std::array::from_fn(|j| (j as f64 / 64.0).exp2()));

/// `exp(−x)` for `x >= 0` (see the module docs for the bound). Copy it out of the loop once:
/// [`ExpNeg::new`] touches a lazily built table.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ExpNeg {
    table: &'static [f64; 64],
}

impl ExpNeg {
    /// Argument at and above which the result is 0.
    pub(crate) const UNDERFLOW: f64 = 708.0;

    #[inline]
    pub(crate) fn new() -> Self {
        ExpNeg { table: &EXP2_FRAC }
    }

    /// The table `2^{j/64}`, `j = 0..64`, for the vectorised beam kernel.
    #[inline]
    pub(crate) fn table(&self) -> &'static [f64; 64] {
        self.table
    }

    /// `exp(−x)` for `x >= 0`: relative error below `3e-13` for `x < 708`, 0 from 708 on
    /// (and for NaN).
    #[inline(always)]
    pub(crate) fn eval(&self, x: f64) -> f64 {
        const INV_LN2_64: f64 = 64.0 / std::f64::consts::LN_2;
        const LN2_64: f64 = std::f64::consts::LN_2 / 64.0;
        // Adding and subtracting 1.5 · 2⁵² rounds to the nearest integer (ties to even) without
        // a libm `round`, for |y · 64/ln 2| < 2⁵¹.
        const SHIFT: f64 = 6_755_399_441_055_744.0;
        let y = -x.min(Self::UNDERFLOW); // in [−708, 0]; `min` maps NaN to 708
        let kf = (y * INV_LN2_64 + SHIFT) - SHIFT;
        let r = y - kf * LN2_64;
        let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0))));
        let k = kf as i64;
        let frac = self.table[(k & 63) as usize];
        // ⌊k/64⌋ >= −1022 for y >= −708: a normal power of two.
        let scale = f64::from_bits((((k >> 6) + 1023) as u64) << 52);
        let e = frac * p * scale;
        if x < Self::UNDERFLOW {
            e
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_within_the_stated_bound() {
        let e = ExpNeg::new();
        let mut worst = 0f64;
        for i in 0..1_000_000u32 {
            // Dense near 0, where the beam model's hit terms matter, and over the whole range.
            let x = if i % 2 == 0 { i as f64 * 4e-5 } else { i as f64 * 7.079e-4 };
            if x >= ExpNeg::UNDERFLOW {
                continue;
            }
            let exact = (-x).exp();
            worst = worst.max(((e.eval(x) - exact) / exact).abs());
        }
        assert!(worst < 3e-13, "worst relative error {worst:e}");
        // Exactly representable points and the ends of the range.
        assert_eq!(e.eval(0.0), 1.0);
        assert!(((e.eval(707.9) - (-707.9f64).exp()) / (-707.9f64).exp()).abs() < 3e-13);
        assert_eq!(e.eval(708.0), 0.0);
        assert_eq!(e.eval(1e300), 0.0);
        assert_eq!(e.eval(f64::INFINITY), 0.0);
        assert_eq!(e.eval(f64::NAN), 0.0);
    }
}
