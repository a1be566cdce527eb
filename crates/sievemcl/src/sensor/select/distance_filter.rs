//! The distance filter of Fox, Burgard and Thrun (1999): the baseline the paper compares the
//! sieve with (its section 6.4), which decides from the belief.

use std::sync::Arc;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::math::std_normal_cdf;
use crate::par;
use crate::raycast::RayCaster;
use crate::sensor::{BeamStatus, LaserScan, PoseSlice, CHUNK};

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
        let tested = scan.valid_beams(candidates);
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
