//! The beam model: Probabilistic Robotics section 6.3 and table 6.1; paper eqs. 5-11; NOTES §2.

use std::sync::Arc;

use rayon::prelude::*;

use super::select::std_normal_cdf;
use super::{laser_pose, BeamStatus, Combine, LaserScan, ObservationModel, PoseSlice, CHUNK};
use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::raycast::RayCaster;

/// Mixture parameters of the beam model (ROS `laser_model_type: beam`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamModelParams {
    /// Weight of the hit (Gaussian) component [-], in [0, 1]. ROS `z_hit`.
    pub z_hit: f64,
    /// Weight of the short (exponential) component [-], in [0, 1]. ROS `z_short`.
    pub z_short: f64,
    /// Weight of the max-range component [-], in [0, 1]. ROS `z_max`.
    pub z_max: f64,
    /// Weight of the uniform random component [-], in [0, 1]. ROS `z_rand`.
    /// The four weights sum to 1 (within 1e-6).
    pub z_rand: f64,
    /// Std-dev of the hit Gaussian [m], finite, > 0. ROS `sigma_hit`.
    pub sigma_hit: f64,
    /// Rate of the short exponential [1/m], finite, > 0. ROS `lambda_short`.
    pub lambda_short: f64,
}

impl Default for BeamModelParams {
    /// Probabilistic Robotics-style defaults that sum to 1 (nav2's 0.5/0.05/0.05/0.5 do not).
    fn default() -> Self {
        BeamModelParams {
            z_hit: 0.8,
            z_short: 0.1,
            z_max: 0.05,
            z_rand: 0.05,
            sigma_hit: 0.2,
            lambda_short: 0.1,
        }
    }
}

impl BeamModelParams {
    /// Checks every field; errors name the ROS key.
    pub fn validate(&self) -> Result<()> {
        for (key, w) in [
            ("z_hit", self.z_hit),
            ("z_short", self.z_short),
            ("z_max", self.z_max),
            ("z_rand", self.z_rand),
        ] {
            if !(w.is_finite() && (0.0..=1.0).contains(&w)) {
                return Err(Error::config(key, format!("must be in [0, 1], got {w}")));
            }
        }
        let sum = self.z_hit + self.z_short + self.z_max + self.z_rand;
        if (sum - 1.0).abs() > 1e-6 {
            return Err(Error::config(
                "z_hit",
                format!(
                    "z_hit + z_short + z_max + z_rand must be 1, got {} + {} + {} + {} = {sum}",
                    self.z_hit, self.z_short, self.z_max, self.z_rand
                ),
            ));
        }
        if !(self.sigma_hit.is_finite() && self.sigma_hit > 0.0) {
            return Err(Error::config(
                "sigma_hit",
                format!("must be finite and > 0 [m], got {}", self.sigma_hit),
            ));
        }
        if !(self.lambda_short.is_finite() && self.lambda_short > 0.0) {
            return Err(Error::config(
                "lambda_short",
                format!("must be finite and > 0 [1/m], got {}", self.lambda_short),
            ));
        }
        Ok(())
    }

    /// `p(z | z*)` exactly per NOTES §2 for a reading `z` [m] (`is_max`: a max-range reading,
    /// then `z` is taken as `z_max`), expected range `z_star` in [0, z_max] and sensor
    /// `z_max` [m] (the scan's `range_max`). Reference implementation (two `erfc` calls).
    pub fn likelihood(&self, z: f64, is_max: bool, z_star: f64, z_max: f64) -> f64 {
        let eta_hit = hit_normaliser(z_star, z_max, self.sigma_hit);
        self.likelihood_with(z, is_max, z_star, z_max, eta_hit)
    }

    /// The four components `(p_hit, p_short, p_max, p_rand)` of NOTES §2 (unweighted).
    pub fn components(&self, z: f64, is_max: bool, z_star: f64, z_max: f64) -> [f64; 4] {
        let z = if is_max { z_max } else { z };
        let s = self.sigma_hit;
        let p_hit = if (0.0..=z_max).contains(&z) {
            hit_normaliser(z_star, z_max, s) * gauss(z - z_star, s)
        } else {
            0.0
        };
        let p_short = short_density(z, z_star, self.lambda_short);
        let p_max = if is_max { 1.0 } else { 0.0 };
        let p_rand = if !is_max && (0.0..z_max).contains(&z) { 1.0 / z_max } else { 0.0 };
        [p_hit, p_short, p_max, p_rand]
    }

    #[inline]
    fn likelihood_with(&self, z: f64, is_max: bool, z_star: f64, z_max: f64, eta_hit: f64) -> f64 {
        let z = if is_max { z_max } else { z };
        let mut p = 0.0;
        if (0.0..=z_max).contains(&z) {
            p += self.z_hit * eta_hit * gauss(z - z_star, self.sigma_hit);
        }
        p += self.z_short * short_density(z, z_star, self.lambda_short);
        if is_max {
            p += self.z_max;
        } else if (0.0..z_max).contains(&z) {
            p += self.z_rand / z_max;
        }
        p
    }
}

/// N(d; 0, σ²), the normal density [1/m].
#[inline]
fn gauss(d: f64, sigma: f64) -> f64 {
    const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;
    INV_SQRT_2PI / sigma * (-0.5 * (d / sigma) * (d / sigma)).exp()
}

/// η_hit = 1 / ∫_0^{z_max} N(z; z*, σ²) dz for expected range `z_star` [m], sensor range
/// `z_max` [m] and std-dev `sigma` [m] (exact to rounding: two `erfc`).
#[inline]
pub fn hit_normaliser(z_star: f64, z_max: f64, sigma: f64) -> f64 {
    let mass = std_normal_cdf((z_max - z_star) / sigma) - std_normal_cdf(-z_star / sigma);
    1.0 / mass
}

/// η_short · λ · exp(−λ z) for 0 <= z <= z*, else 0; η_short = 1 / (1 − exp(−λ z*)).
/// For z* = 0 the truncated exponential is degenerate and the density is taken as 0.
#[inline]
pub(crate) fn short_density(z: f64, z_star: f64, lambda: f64) -> f64 {
    if z >= 0.0 && z <= z_star && z_star > 0.0 {
        lambda * (-lambda * z).exp() / -(-lambda * z_star).exp_m1()
    } else {
        0.0
    }
}

/// How the hit normaliser η_hit(z*) is evaluated in the per-particle loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HitNormaliser {
    /// Two `erfc` per (beam, particle): exact to rounding.
    Exact,
    /// Linear interpolation in a per-scan table over z* in [0, z_max] with a step of
    /// σ_hit/32 (built once per scan: `32·z_max/σ_hit + 2` entries). Relative error of η_hit
    /// below 2e-4 (a bound on |log p| error of the same size; `tests/sensor_beam.rs` measures
    /// it over 10⁵ points for several σ, z_max).
    Tabulated,
}

/// The beam model p(z | x, m) (Probabilistic Robotics table 6.1, NOTES §2), with expected
/// ranges from a [`RayCaster`] (generic, or `dyn` by default).
///
/// Expected ranges are cast from the laser pose `map_from_base * scan.base_from_laser()` and
/// clamped to the scan's `range_max` (the caster's `max_range` should be at least that).
/// Valid and max-range beams are evaluated (one ray cast each); invalid beams are skipped (no
/// cast, factor 1).
pub struct BeamModel<C: RayCaster + ?Sized = dyn RayCaster> {
    params: BeamModelParams,
    combine: Combine,
    caster: Arc<C>,
    normaliser: HitNormaliser,
}

impl<C: RayCaster + ?Sized> Clone for BeamModel<C> {
    fn clone(&self) -> Self {
        BeamModel {
            params: self.params,
            combine: self.combine,
            caster: Arc::clone(&self.caster),
            normaliser: self.normaliser,
        }
    }
}

impl<C: RayCaster + ?Sized> std::fmt::Debug for BeamModel<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BeamModel")
            .field("params", &self.params)
            .field("combine", &self.combine)
            .field("normaliser", &self.normaliser)
            .finish_non_exhaustive()
    }
}

impl<C: RayCaster + ?Sized> BeamModel<C> {
    /// A validated beam model (tabulated hit normaliser).
    pub fn new(params: BeamModelParams, caster: Arc<C>, combine: Combine) -> Result<Self> {
        params.validate()?;
        combine.validate()?;
        Ok(BeamModel { params, combine, caster, normaliser: HitNormaliser::Tabulated })
    }

    /// The same model with another evaluation of η_hit.
    pub fn with_normaliser(mut self, normaliser: HitNormaliser) -> Self {
        self.normaliser = normaliser;
        self
    }

    /// The parameters.
    pub fn params(&self) -> &BeamModelParams {
        &self.params
    }
    /// The combination rule.
    pub fn combine(&self) -> Combine {
        self.combine
    }
    /// The ray caster.
    pub fn caster(&self) -> &Arc<C> {
        &self.caster
    }

    /// Expected range [m] of beam `k` from the base pose `map_from_base`, clamped to
    /// `range_max`.
    pub fn expected_range(&self, scan: &LaserScan, map_from_base: Pose2, k: usize) -> f64 {
        let laser = map_from_base * scan.base_from_laser();
        (self.caster.cast(laser.x, laser.y, laser.yaw + scan.beam_angle(k)) as f64)
            .min(scan.range_max())
    }

    /// `p(z_k | x, m)` for every beam of `scan` (exact normaliser), NaN for invalid beams, and
    /// the ray casts made.
    pub fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        let z_max = scan.range_max();
        let mut rays = 0;
        let ps = (0..scan.len())
            .map(|k| {
                let is_max = match scan.status()[k] {
                    BeamStatus::Invalid => return f64::NAN,
                    BeamStatus::MaxRange => true,
                    BeamStatus::Valid => false,
                };
                rays += 1;
                let zs = self.expected_range(scan, map_from_base, k);
                self.params.likelihood(scan.ranges()[k] as f64, is_max, zs, z_max)
            })
            .collect();
        (ps, rays)
    }
}

/// η_hit(z*) over z* in [0, z_max], linearly interpolated (see [`HitNormaliser::Tabulated`]).
#[derive(Debug, Clone)]
pub struct HitNormaliserTable {
    inv_step: f64,
    values: Vec<f64>,
}

impl HitNormaliserTable {
    /// The table for sensor range `z_max` [m] (> 0) and hit std-dev `sigma` [m] (> 0).
    pub fn new(z_max: f64, sigma: f64) -> Self {
        let bins = ((32.0 * z_max / sigma).ceil() as usize).max(1);
        let step = z_max / bins as f64;
        let values = (0..=bins + 1)
            .map(|i| hit_normaliser((i as f64 * step).min(z_max), z_max, sigma))
            .collect();
        HitNormaliserTable { inv_step: 1.0 / step, values }
    }

    /// η_hit at the expected range `z_star` [m] in [0, z_max] (clamped).
    #[inline]
    pub fn eval(&self, z_star: f64) -> f64 {
        let z_star = z_star.max(0.0);
        let t = z_star * self.inv_step;
        let i = t as usize; // z* >= 0; the two trailing entries cover t = bins exactly.
        let i = i.min(self.values.len() - 2);
        let f = t - i as f64;
        self.values[i] + f * (self.values[i + 1] - self.values[i])
    }
}

/// Per-beam constants of one scan (the conditioning phase).
struct Beam {
    angle: f64,
    z: f64,
    is_max: bool,
}

impl<C: RayCaster + ?Sized> ObservationModel for BeamModel<C> {
    fn log_likelihoods(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        out: &mut [f64],
    ) -> u64 {
        let status = scan.status();
        let z_max = scan.range_max();
        let prepared: Vec<Beam> = beams
            .iter()
            .filter(|&&k| k < scan.len() && status[k] != BeamStatus::Invalid)
            .map(|&k| Beam {
                angle: scan.beam_angle(k),
                z: (scan.ranges()[k] as f64).min(z_max),
                is_max: status[k] == BeamStatus::MaxRange,
            })
            .collect();
        let table = match self.normaliser {
            HitNormaliser::Tabulated => Some(HitNormaliserTable::new(z_max, self.params.sigma_hit)),
            HitNormaliser::Exact => None,
        };
        let blf = scan.base_from_laser();
        let n = poses.len().min(out.len());
        let combine = self.combine;
        let p = &self.params;
        let angles: Vec<f64> = prepared.iter().map(|b| b.angle).collect();
        out[..n].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            // One buffer per chunk, none per particle.
            let mut expected = vec![0f32; prepared.len()];
            for (o, i) in chunk.iter_mut().zip(c * CHUNK..) {
                let laser = laser_pose(poses, i, blf);
                // `cast_pose` lets table-driven casters share the cell lookup between beams.
                self.caster.cast_pose(laser.x, laser.y, laser.yaw, &angles, &mut expected);
                let mut acc = combine.start();
                for (b, &e) in prepared.iter().zip(&expected) {
                    let zs = (e as f64).min(z_max);
                    let eta = match &table {
                        Some(t) => t.eval(zs),
                        None => hit_normaliser(zs, z_max, p.sigma_hit),
                    };
                    acc += combine.term(p.likelihood_with(b.z, b.is_max, zs, z_max, eta));
                }
                *o = combine.finish(acc);
            }
        });
        (n * prepared.len()) as u64
    }
}
