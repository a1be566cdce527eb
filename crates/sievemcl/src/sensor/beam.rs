//! The beam model: Probabilistic Robotics section 6.3 and table 6.1; paper eqs. 5-11; NOTES §2.

use std::sync::Arc;

use rayon::prelude::*;

use super::beam_kernel::{Beams, Kernel};
use super::combine::sum_of_logs;
use super::expneg::ExpNeg;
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

/// η_short = 1 / (1 − exp(−λ z*)) for expected range `z_star` [m] > 0 and rate `lambda`
/// [1/m] (exact to rounding); infinite at z* = 0, where [`BeamModelParams::likelihood`] takes
/// the short density as 0.
#[inline]
pub fn short_normaliser(z_star: f64, lambda: f64) -> f64 {
    1.0 / -(-lambda * z_star).exp_m1()
}

/// How the per-(beam, particle) loop evaluates p(z | z*): the normalisers η_hit(z*) and
/// η_short(z*), and the Gaussian's `exp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Normaliser {
    /// [`BeamModelParams::likelihood`] per (beam, particle): `erfc` twice, `exp_m1` and `exp`,
    /// exact to rounding. The reference.
    Exact,
    /// Linear interpolation in a per-scan [`NormaliserTable`] (built once per scan) and an
    /// inlined, branch-free `exp` (relative error < 3e-13): relative error of each
    /// normaliser, hence of p(z | x, m), below 2e-4 (`tests/sensor_models.rs` measures it).
    /// The default, and the fast one.
    Tabulated,
}

/// η_hit(z*) and η_short(z*) over z* in [0, z_max], linearly interpolated with a step
/// `h = min(σ_hit, 1/λ_short)/32`.
///
/// Error bound: linear interpolation errs by at most `h²/8 · max|f''|`. For η_hit,
/// `|η''| / η <= 4/σ²` (η = 1/mass, mass ∈ [1/2, 1]), so the relative error is below
/// `(1/32)²/2 ≈ 5e-4` in the worst case and about 1e-4 in practice (measured in
/// `tests/sensor_models.rs`). For η_short, `|η''| / η <= 2.1/z*²` and `<= 2.1 λ²`, so for
/// `z* >= 64 h` the relative error is below `2.1/(8·64²) = 6.4e-5`; below `64 h` the table is
/// not used and η_short is computed exactly (one `exp_m1`).
#[derive(Debug, Clone)]
pub struct NormaliserTable {
    inv_step: f64,
    exact_below: f64,
    lambda: f64,
    /// Per node `i` (z* = i·h, i = 0..=bins): `[η_hit, Δη_hit, η_short, Δη_short]`, the deltas
    /// to node `i + 1`, so that one lookup reads one 32-byte row (η_short of node 0 unused).
    rows: Vec<[f64; 4]>,
}

impl NormaliserTable {
    /// The table for sensor range `z_max` [m] (> 0), hit std-dev `sigma` [m] (> 0) and short
    /// rate `lambda` [1/m] (> 0).
    pub fn new(z_max: f64, sigma: f64, lambda: f64) -> Self {
        let step = sigma.min(1.0 / lambda) / 32.0;
        let bins = ((z_max / step).ceil() as usize).max(1);
        let step = z_max / bins as f64;
        let node = |i: usize| {
            let z = (i as f64 * step).min(z_max);
            let short = if i == 0 { 0.0 } else { short_normaliser(z, lambda) };
            (hit_normaliser(z, z_max, sigma), short)
        };
        let rows = (0..=bins)
            .map(|i| {
                let ((h0, s0), (h1, s1)) = (node(i), node(i + 1));
                [h0, h1 - h0, s0, s1 - s0]
            })
            .collect();
        NormaliserTable { inv_step: 1.0 / step, exact_below: 64.0 * step, lambda, rows }
    }

    /// (η_hit, η_short) at the expected range `z_star` [m] in [0, z_max] (clamped); η_short is
    /// only meaningful for `z_star > 0`.
    #[inline]
    pub fn eval(&self, z_star: f64) -> (f64, f64) {
        let (hit, short) = self.interpolate(z_star);
        if z_star < self.exact_below {
            (hit, short_normaliser(z_star.max(0.0), self.lambda))
        } else {
            (hit, short)
        }
    }

    /// Expected ranges below this [m] need η_short computed exactly (see the type's docs).
    #[inline(always)]
    pub(super) fn exact_below(&self) -> f64 {
        self.exact_below
    }

    /// Both interpolants, branch-free; η_short is only within the bound from `exact_below` on.
    #[inline(always)]
    pub(super) fn interpolate(&self, z_star: f64) -> (f64, f64) {
        // `max` also maps NaN to 0; the cast saturates, `min` keeps the index in range.
        let t = z_star.max(0.0) * self.inv_step;
        let i = (t as usize).min(self.rows.len() - 1);
        let f = t - i as f64;
        let [h, dh, s, ds] = self.rows[i];
        (h + f * dh, s + f * ds)
    }

    /// The rows, the last row's index and `1/h`, for the vectorised kernel.
    pub(super) fn raw(&self) -> (&[[f64; 4]], usize, f64) {
        (&self.rows, self.rows.len() - 1, self.inv_step)
    }

    /// Whether the table for these parameters stays within [`Self::MAX_ROWS`] rows (else the
    /// beam model evaluates its normalisers exactly).
    pub fn fits(z_max: f64, sigma: f64, lambda: f64) -> bool {
        let step = sigma.min(1.0 / lambda) / 32.0;
        z_max / step < Self::MAX_ROWS as f64
    }

    /// The most rows a table may have (32 MiB): above it, [`NormaliserTable::fits`] is false.
    pub const MAX_ROWS: usize = 1 << 20;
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
    normaliser: Normaliser,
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
        Ok(BeamModel { params, combine, caster, normaliser: Normaliser::Tabulated })
    }

    /// The same model with another evaluation of η_hit.
    pub fn with_normaliser(mut self, normaliser: Normaliser) -> Self {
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

impl<C: RayCaster + ?Sized> BeamModel<C> {
    /// The per-beam constants of the valid and max-range beams among `beams`.
    fn condition(&self, scan: &LaserScan, beams: &[usize]) -> Beams {
        let status = scan.status();
        let z_max = scan.range_max();
        let p = &self.params;
        let mut out = Beams::default();
        for &k in beams {
            if k >= scan.len() || status[k] == BeamStatus::Invalid {
                continue;
            }
            let is_max = status[k] == BeamStatus::MaxRange;
            let z = if is_max { z_max } else { (scan.ranges()[k] as f64).min(z_max) };
            out.z.push(z);
            out.base.push(if is_max { p.z_max } else { p.z_rand / z_max });
            out.short.push(p.z_short * p.lambda_short * (-p.lambda_short * z).exp());
            out.angle.push(scan.beam_angle(k));
            out.is_max.push(is_max);
        }
        out
    }
}

impl<C: RayCaster + ?Sized> ObservationModel for BeamModel<C> {
    fn log_likelihoods(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        out: &mut [f64],
    ) -> u64 {
        let z_max = scan.range_max();
        let p = &self.params;
        let hit_coef = p.z_hit * 0.398_942_280_401_432_7 / p.sigma_hit;
        let inv_2s2 = 0.5 / (p.sigma_hit * p.sigma_hit);
        let b = self.condition(scan, beams);
        let tabulated = self.normaliser == Normaliser::Tabulated
            && NormaliserTable::fits(z_max, p.sigma_hit, p.lambda_short);
        let table = tabulated.then(|| NormaliserTable::new(z_max, p.sigma_hit, p.lambda_short));
        let kernel = table.as_ref().map(|table| Kernel {
            table,
            exp_neg: ExpNeg::new(),
            z_max,
            hit_coef,
            inv_2s2,
            lambda: p.lambda_short,
        });
        let blf = scan.base_from_laser();
        let n = poses.len().min(out.len());
        let combine = self.combine;
        let product = matches!(combine, Combine::Product { .. });
        out[..n].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            // One buffer per chunk, none per particle.
            let mut expected = vec![0f32; b.z.len()];
            let mut pz_buf = vec![0f64; b.z.len()];
            for (o, i) in chunk.iter_mut().zip(c * CHUNK..) {
                let laser = laser_pose(poses, i, blf);
                // `cast_pose` lets table-driven casters share the cell lookup between beams.
                self.caster.cast_pose(laser.x, laser.y, laser.yaw, &b.angle, &mut expected);
                match &kernel {
                    Some(kernel) => kernel.eval(&b, &expected, &mut pz_buf),
                    None => {
                        for k in 0..pz_buf.len() {
                            let zs = (expected[k] as f64).min(z_max).max(0.0);
                            pz_buf[k] = p.likelihood(b.z[k], b.is_max[k], zs, z_max);
                        }
                    }
                }
                // Product: no `ln` per beam (see `sum_of_logs`); amcl: 1 + Σ p³.
                let total = if product {
                    sum_of_logs(&pz_buf)
                } else {
                    pz_buf.iter().fold(combine.start(), |a, &pz| a + pz * pz * pz)
                };
                *o = combine.finish(total);
            }
        });
        (n * b.z.len()) as u64
    }
}
