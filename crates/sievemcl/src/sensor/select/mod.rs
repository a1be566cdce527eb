//! Beam selection: which beams of a scan an observation model evaluates.
//!
//! The particle-independent selectors ([`BeamSelection`]) run once per scan, before any ray is
//! cast, so a rejected beam costs nothing. The adaptive beam sieve (paper eq. 13, NOTES §3) is
//! [`BeamSelection::Sieve`]. The belief-dependent distance filter of Fox, Burgard and Thrun
//! (1999) is [`DistanceFilter`]: it casts every candidate beam from every particle to decide.

use std::sync::Arc;

use rayon::prelude::*;

use super::{BeamStatus, LaserScan, PoseSlice, CHUNK};
use crate::error::{Error, Result};
use crate::par;
use crate::raycast::RayCaster;

/// A particle-independent beam selector.
///
/// Every selector maps a list of candidate beam indices (ascending) to a sub-list. [`select`]
/// starts from all beams `0..M` and returns only [`BeamStatus::Valid`] beams;
/// [`select_with_max_range`] also lets max-range readings through where the selector does
/// (the beam model has a `z_max` component for them; amcl's beam model evaluates them).
///
/// [`select`]: BeamSelection::select
/// [`select_with_max_range`]: BeamSelection::select_with_max_range
#[derive(Debug, Clone, PartialEq)]
pub enum BeamSelection {
    /// Every candidate (then only valid ones are returned).
    All,
    /// amcl's `max_beams` rule for the beam and likelihood_field models (`amcl_laser.cpp`):
    /// candidates at positions `0, s, 2s, …` with `s = max(1, (n − 1) / (max_beams − 1))` in
    /// integer division, `n` the number of candidates. `max_beams >= 2` (ROS `max_beams`).
    Stride {
        /// Upper bound on the beams kept [-], >= 2. ROS `max_beams`.
        max_beams: usize,
    },
    /// amcl's `max_beams` rule for the likelihood_field_prob model: positions `0, s, 2s, …`
    /// with `s = max(1, ceil(n / max_beams))`. `max_beams >= 1`.
    StrideCeil {
        /// Upper bound on the beams kept [-], >= 1. ROS `max_beams`.
        max_beams: usize,
    },
    /// The adaptive beam sieve (paper eq. 13): walk the candidates in scan order, accept the
    /// first valid beam, then accept a valid beam only if its 2D end point in the laser frame
    /// lies farther than `d` [m] from the end point of the last **accepted** beam. Invalid and
    /// max-range readings are neither accepted nor used as the reference. `d = 0` accepts
    /// every valid beam, exactly [`All`](BeamSelection::All) (even two beams with the same end
    /// point, which the strict test `‖e_k − e_last‖ > 0` alone would split).
    Sieve {
        /// Sieve distance [m], finite, >= 0. Config key `sieve_distance`.
        d: f64,
    },
    /// Apply the selectors in order, each on the output of the previous one (e.g.
    /// `[Stride, Sieve]`: stride then sieve; `[Sieve, Stride]`: sieve then cap the count).
    Chain(Vec<BeamSelection>),
}

impl BeamSelection {
    /// A validated [`BeamSelection::Sieve`].
    pub fn sieve(d: f64) -> Result<Self> {
        let s = BeamSelection::Sieve { d };
        s.validate()?;
        Ok(s)
    }

    /// A validated [`BeamSelection::Stride`].
    pub fn stride(max_beams: usize) -> Result<Self> {
        let s = BeamSelection::Stride { max_beams };
        s.validate()?;
        Ok(s)
    }

    /// Parses a selector by name with its parameter: `all`, `stride` (`max_beams`),
    /// `stride_ceil` (`max_beams`), `sieve` (`d`), `stride_sieve` (stride then sieve),
    /// `sieve_cap` (sieve then stride to at most `max_beams`).
    pub fn from_name(name: &str, d: f64, max_beams: usize) -> Result<Self> {
        let s = match name {
            "all" => BeamSelection::All,
            "stride" => BeamSelection::Stride { max_beams },
            "stride_ceil" => BeamSelection::StrideCeil { max_beams },
            "sieve" => BeamSelection::Sieve { d },
            "stride_sieve" => BeamSelection::Chain(vec![
                BeamSelection::Stride { max_beams },
                BeamSelection::Sieve { d },
            ]),
            "sieve_cap" => BeamSelection::Chain(vec![
                BeamSelection::Sieve { d },
                BeamSelection::Stride { max_beams },
            ]),
            other => {
                return Err(Error::config(
                    "beam_selection",
                    format!(
                        "unknown selector `{other}`, expected all, stride, stride_ceil, sieve, \
                         stride_sieve or sieve_cap (distance_filter depends on the belief: \
                         use DistanceFilter)"
                    ),
                ))
            }
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks the parameters (nav2 key names in the errors).
    pub fn validate(&self) -> Result<()> {
        match self {
            BeamSelection::All => Ok(()),
            BeamSelection::Stride { max_beams } if *max_beams < 2 => Err(Error::config(
                "max_beams",
                format!("must be >= 2 (amcl divides by max_beams - 1), got {max_beams}"),
            )),
            BeamSelection::StrideCeil { max_beams } if *max_beams < 1 => {
                Err(Error::config("max_beams", format!("must be >= 1, got {max_beams}")))
            }
            BeamSelection::Stride { .. } | BeamSelection::StrideCeil { .. } => Ok(()),
            BeamSelection::Sieve { d } => {
                if d.is_finite() && *d >= 0.0 {
                    Ok(())
                } else {
                    Err(Error::config(
                        "sieve_distance",
                        format!("must be finite and >= 0 [m], got {d}"),
                    ))
                }
            }
            BeamSelection::Chain(steps) => steps.iter().try_for_each(|s| s.validate()),
        }
    }

    /// The selected beams (ascending indices), valid beams only.
    pub fn select(&self, scan: &LaserScan) -> Vec<usize> {
        self.select_filtered(scan, false)
    }

    /// The selected beams (ascending indices), valid and max-range beams where the selector
    /// passes them (`All` and `Stride` do; the sieve never accepts a max-range reading).
    pub fn select_with_max_range(&self, scan: &LaserScan) -> Vec<usize> {
        self.select_filtered(scan, true)
    }

    fn select_filtered(&self, scan: &LaserScan, keep_max_range: bool) -> Vec<usize> {
        let all: Vec<usize> = (0..scan.len()).collect();
        let mut out = self.apply(scan, &all);
        let status = scan.status();
        out.retain(|&k| match status[k] {
            BeamStatus::Valid => true,
            BeamStatus::MaxRange => keep_max_range,
            BeamStatus::Invalid => false,
        });
        out
    }

    /// Applies this selector to `candidates` (ascending indices into `scan`, each `< M`).
    /// The output may still hold invalid or max-range beams where the selector keeps them
    /// (strides do; the sieve does not).
    pub fn apply(&self, scan: &LaserScan, candidates: &[usize]) -> Vec<usize> {
        match self {
            BeamSelection::All => candidates.to_vec(),
            BeamSelection::Stride { max_beams } => {
                let n = candidates.len();
                let step = if *max_beams >= 2 { n.saturating_sub(1) / (max_beams - 1) } else { 1 };
                candidates.iter().copied().step_by(step.max(1)).collect()
            }
            BeamSelection::StrideCeil { max_beams } => {
                let step = candidates.len().div_ceil((*max_beams).max(1));
                candidates.iter().copied().step_by(step.max(1)).collect()
            }
            BeamSelection::Sieve { d } => sieve(scan, candidates, *d),
            BeamSelection::Chain(steps) => {
                let mut cur = candidates.to_vec();
                for s in steps {
                    cur = s.apply(scan, &cur);
                }
                cur
            }
        }
    }
}

/// Paper eq. 13 over `candidates`: see [`BeamSelection::Sieve`].
fn sieve(scan: &LaserScan, candidates: &[usize], d: f64) -> Vec<usize> {
    let status = scan.status();
    if d == 0.0 {
        return candidates.iter().copied().filter(|&k| status[k] == BeamStatus::Valid).collect();
    }
    let d2 = d * d;
    let mut out = Vec::with_capacity(candidates.len());
    let mut last: Option<(f64, f64)> = None;
    for &k in candidates {
        if status[k] != BeamStatus::Valid {
            continue;
        }
        let e = scan.endpoint_in_laser(k);
        let accept = match last {
            None => true,
            // Squared distances compare exactly like distances and avoid a sqrt per beam.
            Some((lx, ly)) => (e.0 - lx).powi(2) + (e.1 - ly).powi(2) > d2,
        };
        if accept {
            out.push(k);
            last = Some(e);
        }
    }
    out
}

/// Parameters of the [`DistanceFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistanceFilterParams {
    /// Rejection threshold γ [-] in (0, 1): beam k is rejected when `P_short(z_k) > γ`.
    /// Fox, Burgard, Thrun (1999) and the paper use 0.99.
    pub gamma: f64,
    /// Std-dev σ [m] of the range noise, > 0, used in `P(z* > z_k | x_i) = Φ((z*_i − z_k)/σ)`;
    /// use the beam model's `sigma_hit`.
    pub sigma: f64,
}

impl Default for DistanceFilterParams {
    fn default() -> Self {
        DistanceFilterParams { gamma: 0.99, sigma: 0.2 }
    }
}

/// The distance filter of Fox, Burgard and Thrun (1999), "Markov localization for mobile robots
/// in dynamic environments" (JAIR 11), the baseline of the paper's section 6.4 (NOTES §4).
///
/// Beam `k` with measured range `z_k` is rejected when the probability, over the current
/// weighted particles, that the reading is *shorter* than expected exceeds γ:
///
/// ```text
/// P_short(z_k) = Σ_i w̄_i · P(z* > z_k | x_i),   P(z* > z_k | x_i) = Φ((z*_i − z_k) / σ)
/// ```
///
/// with `w̄` the normalised weights, `z*_i` the expected range of beam k from particle i (cast
/// to the scan's `range_max`) and Φ the standard normal CDF: the probability that a reading of
/// the mapped obstacle at `z*_i`, with Gaussian noise σ, would have been longer than `z_k`.
/// Max-range readings are never "short" and pass; invalid readings are dropped. Deciding costs
/// one ray cast per (candidate valid beam, particle), counted in the returned `rays_cast`.
#[derive(Clone)]
pub struct DistanceFilter<C: RayCaster + ?Sized = dyn RayCaster> {
    params: DistanceFilterParams,
    caster: Arc<C>,
}

impl<C: RayCaster + ?Sized> std::fmt::Debug for DistanceFilter<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistanceFilter").field("params", &self.params).finish_non_exhaustive()
    }
}

impl<C: RayCaster + ?Sized> DistanceFilter<C> {
    /// A validated filter casting expected ranges with `caster` (whose `max_range` should be
    /// at least the scans' `range_max`).
    pub fn new(params: DistanceFilterParams, caster: Arc<C>) -> Result<Self> {
        if !(params.gamma > 0.0 && params.gamma < 1.0) {
            return Err(Error::config(
                "distance_filter_gamma",
                format!("must be in (0, 1), got {}", params.gamma),
            ));
        }
        if !(params.sigma.is_finite() && params.sigma > 0.0) {
            return Err(Error::config(
                "sigma_hit",
                format!("must be finite and > 0 [m], got {}", params.sigma),
            ));
        }
        Ok(DistanceFilter { params, caster })
    }

    /// The parameters.
    pub fn params(&self) -> DistanceFilterParams {
        self.params
    }

    /// `P_short(z_k)` for each of `candidates` (NaN for invalid beams, 0 for max-range ones)
    /// and the ray casts made. `weights` (>= 0, any scale, `len == poses.len()`).
    pub fn short_probabilities(
        &self,
        scan: &LaserScan,
        candidates: &[usize],
        poses: PoseSlice<'_>,
        weights: &[f64],
    ) -> Result<(Vec<f64>, u64)> {
        if weights.len() != poses.len() || poses.y.len() != poses.len() {
            return Err(Error::arg(
                "weights",
                format!("expected {} weights, got {}", poses.len(), weights.len()),
            ));
        }
        if let Some(&k) = candidates.iter().find(|&&k| k >= scan.len()) {
            return Err(Error::arg(
                "candidates",
                format!("beam index {k} out of range 0..{}", scan.len()),
            ));
        }
        let total: f64 = weights.iter().sum();
        if !(total.is_finite() && total > 0.0) || weights.iter().any(|w| w.is_nan() || *w < 0.0) {
            return Err(Error::arg("weights", "must be >= 0, finite, with a positive sum"));
        }
        let status = scan.status();
        let tested: Vec<usize> =
            candidates.iter().copied().filter(|&k| status[k] == BeamStatus::Valid).collect();
        let z_max = scan.range_max();
        let inv_sigma = 1.0 / self.params.sigma;
        let blf = scan.base_from_laser();
        let angles: Vec<f64> = tested.iter().map(|&k| scan.beam_angle(k)).collect();
        let ranges: Vec<f64> = tested.iter().map(|&k| scan.ranges()[k] as f64).collect();
        let n = poses.len();
        // Per chunk: Σ_i w_i Φ(...) per tested beam; chunks are reduced in chunk order.
        let partial: Vec<Vec<f64>> =
            par::collect((0..n.div_ceil(CHUNK)).into_par_iter().map(|c| {
                let mut acc = vec![0.0; tested.len()];
                let end = ((c + 1) * CHUNK).min(n);
                for (i, &w) in weights.iter().enumerate().take(end).skip(c * CHUNK) {
                    if w == 0.0 {
                        // A zero-weight particle adds nothing; amcl-style sets have none, but
                        // skipping keeps `rays_cast` honest (it counts casts made).
                        continue;
                    }
                    let laser = poses.laser_pose(i, blf);
                    for (j, a) in acc.iter_mut().enumerate() {
                        let zs = (self.caster.cast(laser.x, laser.y, laser.yaw + angles[j]) as f64)
                            .min(z_max);
                        *a += w * std_normal_cdf((zs - ranges[j]) * inv_sigma);
                    }
                }
                acc
            }));
        let mut sums = vec![0.0; tested.len()];
        for p in &partial {
            for (s, v) in sums.iter_mut().zip(p) {
                *s += v;
            }
        }
        let cast_particles = weights.iter().filter(|&&w| w != 0.0).count() as u64;
        let rays = cast_particles * tested.len() as u64;
        let mut out = Vec::with_capacity(candidates.len());
        let mut t = 0;
        for &k in candidates {
            out.push(match status[k] {
                BeamStatus::Valid => {
                    t += 1;
                    sums[t - 1] / total
                }
                BeamStatus::MaxRange => 0.0,
                BeamStatus::Invalid => f64::NAN,
            });
        }
        Ok((out, rays))
    }

    /// The candidates (ascending beam indices) that survive the filter: valid beams with
    /// `P_short <= γ` and max-range beams; and the ray casts made to decide.
    pub fn select(
        &self,
        scan: &LaserScan,
        candidates: &[usize],
        poses: PoseSlice<'_>,
        weights: &[f64],
    ) -> Result<(Vec<usize>, u64)> {
        let (p, rays) = self.short_probabilities(scan, candidates, poses, weights)?;
        let status = scan.status();
        let kept = candidates
            .iter()
            .zip(&p)
            .filter(|(&k, &pk)| match status[k] {
                BeamStatus::Valid => pk <= self.params.gamma,
                BeamStatus::MaxRange => true,
                BeamStatus::Invalid => false,
            })
            .map(|(&k, _)| k)
            .collect();
        Ok((kept, rays))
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
    use crate::geometry::Pose2;

    fn scan(ranges: Vec<f32>, angle_min: f64, inc: f64) -> LaserScan {
        LaserScan::new(ranges, angle_min, inc, 0.0, 10.0, Pose2::IDENTITY).unwrap()
    }

    #[test]
    fn stride_follows_amcl_integer_division() {
        // 10 beams, max_beams 4: step = (10 - 1) / (4 - 1) = 3 -> 0, 3, 6, 9.
        let s = scan(vec![1.0; 10], 0.0, 0.1);
        assert_eq!(BeamSelection::Stride { max_beams: 4 }.select(&s), vec![0, 3, 6, 9]);
        // max_beams 3: step = 9 / 2 = 4 -> 0, 4, 8.
        assert_eq!(BeamSelection::Stride { max_beams: 3 }.select(&s), vec![0, 4, 8]);
        // More beams asked than exist: step 9 / 19 = 0 -> clamped to 1 (amcl's LF guard).
        assert_eq!(BeamSelection::Stride { max_beams: 20 }.select(&s).len(), 10);
        // Prob rule: ceil(10 / 4) = 3 -> 0, 3, 6, 9; ceil(10 / 3) = 4 -> 0, 4, 8.
        assert_eq!(BeamSelection::StrideCeil { max_beams: 4 }.select(&s), vec![0, 3, 6, 9]);
        assert_eq!(BeamSelection::StrideCeil { max_beams: 3 }.select(&s), vec![0, 4, 8]);
        assert!(BeamSelection::stride(1).is_err());
    }

    #[test]
    fn sieve_by_hand() {
        // Beams along +x, +y, -x, -y (increment π/2) plus a repeat of +x.
        // Ranges: 1, 1, 1, NaN, 1.05 (beam 4 points at angle 2π ≡ +x).
        // End points: e0 = (1,0), e1 = (0,1), e2 = (-1,0), e3 invalid, e4 = (1.05, 0).
        // d = 1.5: e0 accepted; |e1 - e0| = √2 ≈ 1.414 <= 1.5 rejected; |e2 - e0| = 2 > 1.5
        // accepted (reference is now e2); e3 skipped; |e4 - e2| = 2.05 accepted.
        let s = scan(vec![1.0, 1.0, 1.0, f32::NAN, 1.05], 0.0, std::f64::consts::FRAC_PI_2);
        assert_eq!(BeamSelection::Sieve { d: 1.5 }.select(&s), vec![0, 2, 4]);
        // d = 1.0: e1 accepted (1.414 > 1); |e2 - e1| = 1.414 accepted; |e4 - e2| = 2.05.
        assert_eq!(BeamSelection::Sieve { d: 1.0 }.select(&s), vec![0, 1, 2, 4]);
        // d = 2.1: e0 only (|e2 - e0| = 2, |e4 - e0| = 0.05).
        assert_eq!(BeamSelection::Sieve { d: 2.1 }.select(&s), vec![0]);
    }

    #[test]
    fn sieve_reference_is_last_kept_not_last_seen() {
        // Beams all along +x (increment 2π), ranges 0, 0.3, 0.6, 0.9: with d = 0.5 a
        // "last seen" reference would reject everything after beam 0 (steps of 0.3); the
        // last-kept reference accepts 0.6 (0.6 > 0.5 from 0.0), then 0.9 is 0.3 from 0.6.
        let s = scan(vec![0.0, 0.3, 0.6, 0.9], 0.0, std::f64::consts::TAU);
        assert_eq!(BeamSelection::Sieve { d: 0.5 }.select(&s), vec![0, 2]);
    }

    #[test]
    fn d_zero_is_all_and_skips_bad_beams() {
        let ranges = vec![1.0, f32::NAN, 10.0, f32::INFINITY, 2.0, -1.0, 3.0, f32::NEG_INFINITY];
        let s = scan(ranges, -1.0, 0.01);
        let all = BeamSelection::All.select(&s);
        assert_eq!(all, vec![0, 4, 6]);
        assert_eq!(BeamSelection::Sieve { d: 0.0 }.select(&s), all);
        assert_eq!(BeamSelection::All.select_with_max_range(&s), vec![0, 2, 3, 4, 6]);
        // The sieve never takes a max-range reading, not even as a reference.
        assert_eq!(BeamSelection::Sieve { d: 0.0 }.select_with_max_range(&s), vec![0, 4, 6]);
    }

    #[test]
    fn chains_compose_in_order() {
        // 9 beams along +x with ranges 0, 0.1, …, 0.8.
        let r: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect();
        let s = scan(r, 0.0, std::f64::consts::TAU);
        // Stride 5 (step 8/4 = 2): 0, 2, 4, 6, 8 (ranges 0, .2, .4, .6, .8); then sieve
        // d = 0.3: 0 (0.0), 4 (0.4 > 0.3), 8 (0.8 - 0.4 = 0.4 > 0.3).
        let c = BeamSelection::from_name("stride_sieve", 0.3, 5).unwrap();
        assert_eq!(c.select(&s), vec![0, 4, 8]);
        // Sieve d = 0.15 first: 0, 2, 4, 6, 8 (each 0.2 apart); cap to 3 (step 4/2 = 2):
        // 0, 4, 8.
        let c = BeamSelection::from_name("sieve_cap", 0.15, 3).unwrap();
        assert_eq!(c.select(&s), vec![0, 4, 8]);
        assert!(BeamSelection::from_name("sieve", -0.1, 2).is_err());
        assert!(BeamSelection::from_name("distance_filter", 0.1, 2).is_err());
    }

    #[test]
    fn normal_cdf_values() {
        assert!((std_normal_cdf(0.0) - 0.5).abs() < 1e-16);
        // Φ(1.959963984540054) = 0.975.
        assert!((std_normal_cdf(1.959963984540054) - 0.975).abs() < 1e-15);
        assert!(std_normal_cdf(-40.0) >= 0.0 && std_normal_cdf(-40.0) < 1e-300);
    }
}

/// The beam selectors by name (`beam_selection`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SelectorKind {
    /// Every valid beam.
    All,
    /// amcl's `max_beams` stride for the model (the floor rule, or the ceiling rule for the
    /// models whose registry entry asks for it, as amcl's `likelihood_field_prob` does).
    Stride,
    /// amcl likelihood_field_prob's ceiling stride.
    StrideCeil,
    /// The adaptive beam sieve (paper eq. 13).
    Sieve,
    /// Stride, then sieve.
    StrideSieve,
    /// Sieve, then stride to at most `max_beams`.
    SieveCap,
    /// The distance filter of Fox, Burgard and Thrun (1999) over all beams.
    DistanceFilter,
}

impl crate::config::NamedEnum for SelectorKind {
    const VARIANTS: &'static [(Self, &'static [&'static str])] = &[
        (SelectorKind::All, &["all"]),
        (SelectorKind::Stride, &["stride"]),
        (SelectorKind::StrideCeil, &["stride_ceil"]),
        (SelectorKind::Sieve, &["sieve"]),
        (SelectorKind::StrideSieve, &["stride_sieve"]),
        (SelectorKind::SieveCap, &["sieve_cap"]),
        (SelectorKind::DistanceFilter, &["distance_filter"]),
    ];
}
crate::impl_config_enum!(SelectorKind);

crate::params! {
    /// Which beams the observation model evaluates (ours; amcl has only `max_beams`).
    pub struct SelectionParams {
        check = crate::config::no_check;
        /// Which beams are evaluated: `stride` is amcl's `max_beams` rule (with
        /// `likelihood_field_prob`, amcl's ceiling variant, as amcl); `sieve` is the paper's
        /// eq. 13; `distance_filter` (Fox, Burgard, Thrun 1999) runs on all valid beams and its
        /// ray casts are counted.
        beam_selection: SelectorKind = SelectorKind::Stride
            => crate::config::Key::new("beam_selection")
                .choices(<SelectorKind as crate::config::NamedEnum>::choices),
        /// The `stride` selectors' beam count (amcl's rule: step `(M−1)//(max_beams−1)`, so up
        /// to `max_beams + 1` beams).
        max_beams: usize = 60
            => crate::config::Key::new("max_beams").aliases(&["laser_max_beams"])
                .ros1_named("laser_max_beams", "30").unit("beams").closed(2.0, 1e9),
        /// The sieve's `d` (paper eq. 13; 0 keeps every valid beam).
        sieve_distance: f64 = 0.7
            => crate::config::Key::new("sieve_distance").unit("m").at_least(0.0),
        /// The distance filter's rejection threshold γ.
        distance_filter_gamma: f64 = 0.99
            => crate::config::Key::new("distance_filter_gamma").open(0.0, 1.0),
    }
}

/// A beam selector ready to run: particle-independent, belief-dependent, or given indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Selector {
    /// A particle-independent selector.
    Beams(BeamSelection),
    /// The distance filter over all beams (casts every candidate from every particle).
    DistanceFilter(DistanceFilterParams),
    /// These beams (ascending, each `< M`; checked against the scan).
    Indices(Vec<usize>),
}

impl Selector {
    /// The selector `params` name. `stride` resolves to `stride_kind` (the model's
    /// variant of amcl's rule); `sigma` [m] is the distance filter's σ (the model's
    /// `sigma_hit`).
    pub fn new(params: &SelectionParams, stride_kind: SelectorKind, sigma: f64) -> Result<Self> {
        let (d, m) = (params.sieve_distance, params.max_beams);
        let kind = match params.beam_selection {
            SelectorKind::Stride => stride_kind,
            k => k,
        };
        Ok(match kind {
            SelectorKind::DistanceFilter => {
                let p = DistanceFilterParams { gamma: params.distance_filter_gamma, sigma };
                if !(sigma.is_finite() && sigma > 0.0) {
                    return Err(Error::config("sigma_hit", format!("must be > 0, got {sigma}")));
                }
                Selector::DistanceFilter(p)
            }
            k => {
                let name = crate::config::NamedEnum::name(k);
                Selector::Beams(BeamSelection::from_name(name, d, m)?)
            }
        })
    }

    /// Whether selecting needs a ray caster (the distance filter).
    pub fn needs_caster(&self) -> bool {
        matches!(self, Selector::DistanceFilter(_))
    }

    /// Whether the choice depends on the belief (the distance filter's `poses` and
    /// `weights`); the others look at the scan only.
    pub fn reads_belief(&self) -> bool {
        matches!(self, Selector::DistanceFilter(_))
    }

    /// The beams of `scan` to evaluate, and the ray casts made to choose them. `keep_max_range`:
    /// the model evaluates max-range readings (the beam model), so they pass where the selector
    /// lets them. `poses`/`weights` (the belief, weights normalised or not; empty = uniform) and
    /// `caster` are used by the distance filter only.
    ///
    /// Errors: an index out of range ([`Error::InvalidArgument`] `select`); the distance filter
    /// without a caster or with weights of the wrong length.
    pub fn select(
        &self,
        scan: &LaserScan,
        keep_max_range: bool,
        poses: PoseSlice<'_>,
        weights: &[f64],
        caster: Option<&Arc<dyn RayCaster>>,
    ) -> Result<(Vec<usize>, u64)> {
        let pick = |s: &BeamSelection| {
            if keep_max_range {
                s.select_with_max_range(scan)
            } else {
                s.select(scan)
            }
        };
        match self {
            Selector::Beams(s) => Ok((pick(s), 0)),
            Selector::Indices(idx) => {
                if let Some(&k) = idx.iter().find(|&&k| k >= scan.len()) {
                    return Err(Error::arg(
                        "select",
                        format!("beam index {k} out of range 0..{}", scan.len()),
                    ));
                }
                Ok((idx.clone(), 0))
            }
            Selector::DistanceFilter(p) => {
                let caster = caster.ok_or_else(|| {
                    Error::config("beam_selection", "the distance filter needs a ray caster")
                })?;
                let uniform;
                let w = if weights.is_empty() {
                    uniform = vec![1.0; poses.len()];
                    &uniform[..]
                } else {
                    weights
                };
                let candidates = pick(&BeamSelection::All);
                DistanceFilter::new(*p, Arc::clone(caster))?.select(scan, &candidates, poses, w)
            }
        }
    }
}
