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
            Combine::AmclCubicSum => acc.ln(),
        }
    }

    /// The combined log weight of a list of per-beam likelihoods (reference implementation).
    pub fn combine(&self, ps: impl IntoIterator<Item = f64>) -> f64 {
        self.finish(ps.into_iter().fold(self.start(), |acc, p| acc + self.term(p)))
    }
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
    fn validation() {
        assert!(Combine::Product { temper: 0.0 }.validate().is_err());
        assert!(Combine::Product { temper: f64::NAN }.validate().is_err());
        assert!(Combine::from_name("sum").is_err());
        assert_eq!(Combine::from_name("amcl").unwrap(), Combine::AmclCubicSum);
    }
}
