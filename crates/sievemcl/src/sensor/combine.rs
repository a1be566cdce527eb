//! How per-beam likelihoods `p_k = p(z^k | x, m)` become one scan likelihood.

use crate::error::{Error, Result};

/// The rule that combines per-beam likelihoods into the value an [`ObservationModel`] writes.
///
/// Both rules write a *log* weight into `out`, so the filter always multiplies weights by
/// `exp(out[i])` (or adds `out[i]` to log weights):
///
/// - [`Product`](Combine::Product): `out = temper · Σ_k ln p_k`, the log of the product
///   `Π_k p_k` of paper eqs. 10-13 (Probabilistic Robotics table 6.1, line 2-6), raised to the
///   tempering exponent `temper` (1 for the plain product; < 1 flattens an over-confident
///   likelihood, the usual remedy for the independence assumption between beams).
/// - [`AmclCubicSum`](Combine::AmclCubicSum): `out = ln(1 + Σ_k p_k³)`, ROS amcl's ad-hoc rule
///   (`amcl_laser.cpp`, beam and likelihood_field models; beluga does the same). amcl multiplies
///   the particle weight by `1 + Σ p³`; we write its logarithm so that both rules feed the same
///   filter code. It is *not* a probability of the scan; we keep it, named, for parity with amcl.
///
/// [`ObservationModel`]: super::ObservationModel
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Combine {
    /// `temper · Σ_k ln p_k`; `temper` in (0, 1] typically, any finite value > 0 accepted.
    Product {
        /// Tempering exponent [-], finite, > 0; 1 is the plain product.
        temper: f64,
    },
    /// `ln(1 + Σ_k p_k³)` (ROS amcl, beluga).
    AmclCubicSum,
}

/// How per-beam likelihoods are combined, as configured (`combine`, ours).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CombineRule {
    /// What nav2_amcl does for the chosen model (each model's registry entry says which):
    /// amcl's `1 + Σ p³` for `beam` and `likelihood_field`, the product for
    /// `likelihood_field_prob`.
    Auto,
    /// `Σ ln p` (times `temper`): the paper's eqs. 10-13.
    Product,
    /// amcl's `1 + Σ p³`.
    Amcl,
}

impl crate::config::NamedEnum for CombineRule {
    const VARIANTS: &'static [(Self, &'static [&'static str])] = &[
        (CombineRule::Auto, &["auto"]),
        (CombineRule::Product, &["product"]),
        (CombineRule::Amcl, &["amcl"]),
    ];
}
crate::impl_config_enum!(CombineRule);

crate::params! {
    /// How the observation model combines its beams (ours; nav2 decides by model).
    #[derive(Copy)]
    pub struct CombineParams {
        check = crate::config::no_check;
        /// Combination of beam likelihoods: `product` Σ ln p (paper eqs. 10-13), `amcl`
        /// ln(1 + Σ p³); `auto` is nav2's behaviour: `amcl` for `beam` and `likelihood_field`,
        /// `product` for `likelihood_field_prob`.
        combine: CombineRule = CombineRule::Auto => crate::config::Key::new("combine")
            .choices(<CombineRule as crate::config::NamedEnum>::choices),
        /// Tempering exponent of the `product` rule.
        temper: f64 = 1.0 => crate::config::Key::new("temper").above(0.0),
    }
}

impl CombineParams {
    /// The rule in effect for a model whose `combine: auto` means `auto`.
    pub fn resolve(&self, auto: CombineRule) -> Combine {
        Combine::resolve(self.combine, auto, self.temper)
    }
}

impl Default for Combine {
    fn default() -> Self {
        Combine::Product { temper: 1.0 }
    }
}

impl Combine {
    /// The plain product (`temper = 1`).
    pub const PRODUCT: Combine = Combine::Product { temper: 1.0 };

    /// Parses a rule name: `"product"` (temper 1) or `"amcl"`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "product" => Ok(Combine::PRODUCT),
            "amcl" => Ok(Combine::AmclCubicSum),
            other => Err(Error::config(
                "combine",
                format!("unknown rule `{other}`, expected `product` or `amcl`"),
            )),
        }
    }

    /// The rule `rule` means for a model whose `combine: auto` is `auto` (never `Auto`), with
    /// the product's tempering exponent `temper`.
    pub fn resolve(rule: CombineRule, auto: CombineRule, temper: f64) -> Combine {
        match (rule, auto) {
            (CombineRule::Product, _) | (CombineRule::Auto, CombineRule::Product) => {
                Combine::Product { temper }
            }
            _ => Combine::AmclCubicSum,
        }
    }

    /// The rule's name: `product` or `amcl`.
    pub fn name(&self) -> &'static str {
        match self {
            Combine::Product { .. } => "product",
            Combine::AmclCubicSum => "amcl",
        }
    }

    /// The tempering exponent (1 for amcl's rule).
    pub fn temper(&self) -> f64 {
        match self {
            Combine::Product { temper } => *temper,
            Combine::AmclCubicSum => 1.0,
        }
    }

    /// Checks the tempering exponent (finite, > 0).
    pub fn validate(&self) -> Result<()> {
        if let Combine::Product { temper } = *self {
            if !(temper.is_finite() && temper > 0.0) {
                return Err(Error::config(
                    "temper",
                    format!("must be finite and > 0, got {temper}"),
                ));
            }
        }
        Ok(())
    }

    /// The per-beam term that is summed: `ln p` for the product, `p³` for amcl's rule.
    #[inline]
    pub fn term(&self, p: f64) -> f64 {
        match self {
            Combine::Product { .. } => p.ln(),
            Combine::AmclCubicSum => p * p * p,
        }
    }

    /// The value of an empty sum of terms (0 for the product, 1 for amcl's rule).
    #[inline]
    pub fn start(&self) -> f64 {
        match self {
            Combine::Product { .. } => 0.0,
            Combine::AmclCubicSum => 1.0,
        }
    }

    /// Turns the accumulated `start() + Σ term(p_k)` into the log weight written to `out`.
    #[inline]
    pub fn finish(&self, acc: f64) -> f64 {
        match *self {
            Combine::Product { temper } => {
                if temper == 1.0 {
                    acc
                } else {
                    temper * acc
                }
            }
            Combine::AmclCubicSum => crate::math::ln(acc),
        }
    }

    /// [`Self::finish`] of every element, in place (the `ln` of amcl's rule four at a time;
    /// the same bits as `finish` element by element).
    #[inline]
    pub fn finish_slice(&self, acc: &mut [f64]) {
        match *self {
            Combine::Product { temper } => {
                if temper != 1.0 {
                    acc.iter_mut().for_each(|a| *a *= temper);
                }
            }
            Combine::AmclCubicSum => crate::math::ln_slice(acc),
        }
    }

    /// The combined log weight of a list of per-beam likelihoods (reference implementation).
    pub fn combine(&self, ps: impl IntoIterator<Item = f64>) -> f64 {
        self.finish(ps.into_iter().fold(self.start(), |acc, p| acc + self.term(p)))
    }
}

/// Poses per block of [`weigh_blocks`] (a multiple of 8: the likelihood field's block kernel
/// takes eight poses at a time).
pub(crate) const POSE_BLOCK: usize = 64;

/// `out[i] = combine.finish(acc(i, sin, cos))` for every pose `i` of `yaw` (up to `out`'s
/// length), where `acc` returns `start() + Σ term` of pose `i` given the sine and cosine of its
/// yaw: the sines and cosines, and `finish` (amcl's `ln`), a block of 64 poses at a time,
/// vectorised ([`crate::math`]). The observation models' per-particle loop.
pub(crate) fn weigh_in_blocks(
    yaw: &[f64],
    out: &mut [f64],
    combine: Combine,
    mut acc: impl FnMut(usize, f64, f64) -> f64,
) {
    weigh_blocks(yaw, out, combine, |b0, sin, cos, out| {
        for (k, o) in out.iter_mut().enumerate() {
            *o = acc(b0 + k, sin[k], cos[k]);
        }
    });
}

/// [`weigh_in_blocks`] a block at a time: `block(b0, sin, cos, out)` writes `start() + Σ term`
/// of poses `b0..b0 + out.len()` (at most [`POSE_BLOCK`]) into `out`, given their yaws' sines
/// and cosines; `finish` follows on the block.
pub(crate) fn weigh_blocks(
    yaw: &[f64],
    out: &mut [f64],
    combine: Combine,
    mut block: impl FnMut(usize, &[f64], &[f64], &mut [f64]),
) {
    let (mut sin, mut cos) = ([0.0; POSE_BLOCK], [0.0; POSE_BLOCK]);
    let n = yaw.len().min(out.len());
    for b0 in (0..n).step_by(POSE_BLOCK) {
        let b1 = (b0 + POSE_BLOCK).min(n);
        let m = b1 - b0;
        crate::math::sin_cos_slice(&yaw[b0..b1], &mut sin[..m], &mut cos[..m]);
        block(b0, &sin[..m], &cos[..m], &mut out[b0..b1]);
        combine.finish_slice(&mut out[b0..b1]);
    }
}

/// Accumulates `Σ ln p_k` as a product `m · 2^e · exp(slow)` with one multiply and a few
/// integer operations per beam instead of a `ln` (the `ln` dominated the beam model's profile;
/// bench `beam_model`). `m` is renormalised into [1, 2) after every multiply, so the product
/// never under- or overflows; a factor that would leave the normal range (0, subnormal, inf,
/// NaN) goes to `slow` through a plain `ln`. The result equals `Σ ln p_k` to within
/// `~K · 2⁻⁵³` absolute for K beams (the rounding of K multiplies), deterministic for a fixed
/// order of beams.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LogProduct {
    m: f64,
    e: i64,
    slow: f64,
}

impl LogProduct {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        LogProduct { m: 1.0, e: 0, slow: 0.0 }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, p: f64) {
        const MANTISSA: u64 = (1 << 52) - 1;
        let x = self.m * p;
        let bits = x.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as i64;
        if biased == 0 || biased == 0x7ff || x < 0.0 {
            self.slow += p.ln();
        } else {
            self.e += biased - 1023;
            self.m = f64::from_bits((bits & MANTISSA) | (1023 << 52));
        }
    }

    /// `Σ ln p_k` of the pushed factors.
    #[inline(always)]
    pub(crate) fn ln(&self) -> f64 {
        self.m.ln() + self.e as f64 * std::f64::consts::LN_2 + self.slow
    }
}

/// amcl's `Σ p³` in four lanes (`k mod 4`) reduced in a fixed order: no add-latency chain through
/// the beams, and the same bits in every build.
#[inline]
pub(crate) fn sum_of_cubes(ps: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut blocks = ps.chunks_exact(4);
    for b in &mut blocks {
        for (a, &p) in acc.iter_mut().zip(b) {
            *a += p * p * p;
        }
    }
    for (a, &p) in acc.iter_mut().zip(blocks.remainder()) {
        *a += p * p * p;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `Σ ln p_k` over `ps` without a `ln` per element: blocks of eight factors all within
/// [2⁻¹⁰⁰, 2¹⁰⁰] are multiplied as a balanced tree (the block product stays within 2^±800, no
/// under- or overflow) and pushed into a [`LogProduct`] once; other blocks are pushed factor by
/// factor. Fixed order: deterministic. Agrees with the plain sum of logarithms to about
/// `len · 2⁻⁵²` absolute.
pub(crate) fn sum_of_logs(ps: &[f64]) -> f64 {
    const LO: f64 = 7.888_609_052_210_118e-31; // 2^-100
    const HI: f64 = 1.267_650_600_228_229_4e30; // 2^100
    let mut acc = LogProduct::new();
    let mut blocks = ps.chunks_exact(8);
    for b in &mut blocks {
        let in_range = b.iter().fold(true, |ok, &p| ok & (LO..=HI).contains(&p));
        if in_range {
            let q = ((b[0] * b[1]) * (b[2] * b[3])) * ((b[4] * b[5]) * (b[6] * b[7]));
            acc.push(q);
        } else {
            b.iter().for_each(|&p| acc.push(p));
        }
    }
    blocks.remainder().iter().for_each(|&p| acc.push(p));
    acc.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_by_hand() {
        // Product: ln(0.5) + ln(0.25) = ln(0.125); tempered by 0.5: 0.5·ln(0.125).
        let ps = [0.5, 0.25];
        assert!((Combine::PRODUCT.combine(ps) - 0.125f64.ln()).abs() < 1e-15);
        let t = Combine::Product { temper: 0.5 };
        assert!((t.combine(ps) - 0.5 * 0.125f64.ln()).abs() < 1e-15);
        // amcl: 1 + 0.125 + 0.015625 = 1.140625.
        assert!((Combine::AmclCubicSum.combine(ps) - 1.140625f64.ln()).abs() < 1e-15);
        // Empty scan: product 0 (= ln 1), amcl ln 1 = 0.
        assert_eq!(Combine::PRODUCT.combine([]), 0.0);
        assert_eq!(Combine::AmclCubicSum.combine([]), 0.0);
    }

    #[test]
    fn log_product_matches_sum_of_logs() {
        let mut next = crate::testing::xorshift(99);
        for _ in 0..100 {
            let ps: Vec<f64> = (0..360).map(|_| (next() * 700.0 - 690.0).exp()).collect();
            let mut lp = LogProduct::new();
            ps.iter().for_each(|&p| lp.push(p));
            let direct: f64 = ps.iter().map(|p| p.ln()).sum();
            assert!(
                (lp.ln() - direct).abs() < 1e-9 * direct.abs().max(1.0),
                "{} {direct}",
                lp.ln()
            );
        }
        // Zero, subnormal and huge factors.
        let mut lp = LogProduct::new();
        for p in [0.5, 1e-310, 1e300, 1e300, 2.0] {
            lp.push(p);
        }
        let direct = 0.5f64.ln() + 1e-310f64.ln() + 2.0 * 1e300f64.ln() + 2.0f64.ln();
        assert!((lp.ln() - direct).abs() < 1e-9 * direct.abs());
        let mut lp = LogProduct::new();
        lp.push(0.3);
        lp.push(0.0);
        assert_eq!(lp.ln(), f64::NEG_INFINITY);
    }

    #[test]
    fn sum_of_logs_matches_plain_sum() {
        let mut next = crate::testing::xorshift(7);
        for len in [0usize, 1, 7, 8, 9, 17, 360, 1081] {
            // Mostly ordinary likelihoods, some far outside [2^-100, 2^100].
            let ps: Vec<f64> = (0..len)
                .map(|i| {
                    if i % 13 == 5 {
                        1e-200
                    } else if i % 29 == 3 {
                        1e120
                    } else {
                        next() * 3.0 + 1e-3
                    }
                })
                .collect();
            let direct: f64 = ps.iter().map(|p| p.ln()).sum();
            let fast = sum_of_logs(&ps);
            assert!(
                (fast - direct).abs() <= 1e-12 * direct.abs().max(1.0),
                "{len}: {fast} {direct}"
            );
        }
        assert_eq!(sum_of_logs(&[0.5, 0.0, 2.0]), f64::NEG_INFINITY);
        assert!(sum_of_logs(&[0.5, f64::NAN]).is_nan());
    }

    #[test]
    fn validation() {
        assert!(Combine::Product { temper: 0.0 }.validate().is_err());
        assert!(Combine::Product { temper: f64::NAN }.validate().is_err());
        assert!(Combine::from_name("sum").is_err());
        assert_eq!(Combine::from_name("amcl").unwrap(), Combine::AmclCubicSum);
    }
}
