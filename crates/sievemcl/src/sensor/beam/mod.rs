//! The beam model: Probabilistic Robotics section 6.3 and table 6.1; paper eqs. 5-11; NOTES §2.

mod kernel;
pub(crate) use kernel::isa as kernel_isa;
mod normaliser;

use std::sync::{Arc, Mutex};

use kernel::{Beams, Kernel};
use normaliser::gauss;
pub(crate) use normaliser::short_density;
pub use normaliser::{hit_normaliser, short_normaliser, Normaliser, NormaliserTable};

use super::combine::CombineRule;
use super::combine::{sum_of_cubes, sum_of_logs, weigh_in_blocks};
use super::entry::ModelEntry;
use super::model::{ConditionedModel, ObservationModel, UpdateContext};
use super::select::SelectorKind;
use super::{BeamStatus, Combine, LaserScan};
use crate::config::keys_of;
use crate::config::Section;
use crate::error::{Error, Result};
use crate::geometry::{Pose2, PoseSlice};
use crate::math::ExpNeg;
use crate::raycast::RayCaster;

fn check_beam(p: &BeamModelParams) -> Result<()> {
    let sum = p.z_hit + p.z_short + p.z_max + p.z_rand;
    if sum <= 0.0 {
        return Err(Error::config("z_hit", "z_hit + z_short + z_max + z_rand must be > 0"));
    }
    Ok(())
}

crate::params! {
    /// Mixture parameters of the beam model (Probabilistic Robotics table 6.1, NOTES §2; ROS
    /// `laser_model_type: beam`). Defaults sum to 1 (nav2's 0.5/0.05/0.05/0.5 do not). Weights
    /// that do not sum to 1 (ROS 1 amcl's defaults sum to 1.15) are used divided by their sum
    /// ([`BeamModelParams::normalised`]): amcl uses them as given, which scales every beam's
    /// likelihood by the same factor.
    #[derive(Copy)]
    pub struct BeamModelParams {
        check = check_beam;
        /// Hit weight.
        z_hit: f64 = 0.8 => super::keys::Z_HIT,
        /// Short-reading weight (the beam model's exponential).
        z_short: f64 = 0.1 => super::keys::Z_SHORT,
        /// Max-range weight.
        z_max: f64 = 0.05 => super::keys::Z_MAX,
        /// Random-reading weight; the beam model divides the four weights by their sum.
        z_rand: f64 = 0.05 => super::keys::Z_RAND,
        /// Std-dev of the hit Gaussian (also the distance filter's σ).
        sigma_hit: f64 = 0.2 => super::keys::SIGMA_HIT,
        /// Rate of the short-reading exponential.
        lambda_short: f64 = 0.1 => crate::config::Key::new("lambda_short")
            .aliases(&["laser_lambda_short"]).ros1_named("laser_lambda_short", "0.1")
            .unit("1/m").above(0.0),
        /// Evaluate η_hit exactly (two `erfc` per beam·particle) instead of from the per-scan
        /// table (relative error < 2e-4); ours.
        exact_normaliser: bool = false => crate::config::Key::new("exact_normaliser"),
    }
}

impl BeamModelParams {
    /// Checks every field; errors name the ROS key.
    pub fn validate(&self) -> Result<()> {
        crate::config::Section::validate(self)
    }

    /// The parameters with the four weights divided by their sum (what the model evaluates).
    pub fn normalised(&self) -> Self {
        let sum = self.z_hit + self.z_short + self.z_max + self.z_rand;
        if sum == 1.0 || sum <= 0.0 {
            return *self;
        }
        BeamModelParams {
            z_hit: self.z_hit / sum,
            z_short: self.z_short / sum,
            z_max: self.z_max / sum,
            z_rand: self.z_rand / sum,
            ..*self
        }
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
    /// The last scan's normaliser table and its `z_max` [m]: scans of one laser share it
    /// (building it costs about a twentieth of a 1000 × 360 update).
    table: Mutex<Option<(f64, Arc<NormaliserTable>)>>,
}

impl<C: RayCaster + ?Sized> Clone for BeamModel<C> {
    fn clone(&self) -> Self {
        BeamModel {
            params: self.params,
            combine: self.combine,
            caster: Arc::clone(&self.caster),
            normaliser: self.normaliser,
            table: Mutex::new(self.table.lock().unwrap_or_else(|e| e.into_inner()).clone()),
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
    /// The four weights are used divided by their sum ([`BeamModelParams::normalised`]);
    /// `params.exact_normaliser` picks [`Normaliser::Exact`].
    pub fn new(params: BeamModelParams, caster: Arc<C>, combine: Combine) -> Result<Self> {
        params.validate()?;
        combine.validate()?;
        let normaliser =
            if params.exact_normaliser { Normaliser::Exact } else { Normaliser::Tabulated };
        Ok(BeamModel {
            params: params.normalised(),
            combine,
            caster,
            normaliser,
            table: Mutex::new(None),
        })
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
    /// The normaliser table for scans of range `z_max` [m], built once per `z_max`.
    fn table_for(&self, z_max: f64) -> Arc<NormaliserTable> {
        let mut cache = self.table.lock().unwrap_or_else(|e| e.into_inner());
        match &*cache {
            Some((z, t)) if z.to_bits() == z_max.to_bits() => Arc::clone(t),
            _ => {
                let p = &self.params;
                let t = Arc::new(NormaliserTable::new(z_max, p.sigma_hit, p.lambda_short));
                *cache = Some((z_max, Arc::clone(&t)));
                t
            }
        }
    }

    /// The per-beam constants of the valid and max-range beams among `beams`, and those beams.
    fn beam_constants(&self, scan: &LaserScan, beams: &[usize]) -> (Beams, Vec<usize>) {
        let status = scan.status();
        let z_max = scan.range_max();
        let p = &self.params;
        let mut out = Beams::default();
        let mut used = Vec::with_capacity(beams.len());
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
            used.push(k);
        }
        (out, used)
    }
}

/// The beam model conditioned on one scan.
struct BeamConditioned<'a, C: RayCaster + ?Sized> {
    model: &'a BeamModel<C>,
    base_from_laser: Pose2,
    z_max: f64,
    beams: Beams,
    used: Vec<usize>,
    table: Option<Arc<NormaliserTable>>,
}

impl<C: RayCaster + ?Sized> ConditionedModel for BeamConditioned<'_, C> {
    fn log_likelihoods(&self, poses: PoseSlice<'_>, out: &mut [f64]) {
        let p = &self.model.params;
        let z_max = self.z_max;
        let b = &self.beams;
        let kernel = self.table.as_ref().map(|table| Kernel {
            table,
            exp_neg: ExpNeg::new(),
            z_max,
            hit_coef: p.z_hit * 0.398_942_280_401_432_7 / p.sigma_hit,
            inv_2s2: 0.5 / (p.sigma_hit * p.sigma_hit),
            lambda: p.lambda_short,
        });
        let combine = self.model.combine;
        let product = matches!(combine, Combine::Product { .. });
        // One buffer per call (a chunk of particles), none per particle.
        let mut expected = vec![0f32; b.z.len()];
        let mut pz_buf = vec![0f64; b.z.len()];
        weigh_in_blocks(poses.yaw, out, combine, |i, sin, cos| {
            let laser = poses.laser_pose_with(i, sin, cos, self.base_from_laser);
            // `cast_pose` lets table-driven casters share the cell lookup between beams.
            self.model.caster.cast_pose(laser.x, laser.y, laser.yaw, &b.angle, &mut expected);
            match &kernel {
                Some(kernel) => kernel.eval(b, &expected, &mut pz_buf),
                None => {
                    for k in 0..pz_buf.len() {
                        let zs = (expected[k] as f64).min(z_max).max(0.0);
                        pz_buf[k] = p.likelihood(b.z[k], b.is_max[k], zs, z_max);
                    }
                }
            }
            // Product: no `ln` per beam (see `sum_of_logs`); amcl: 1 + Σ p³.
            if product {
                sum_of_logs(&pz_buf)
            } else {
                combine.start() + sum_of_cubes(&pz_buf)
            }
        });
    }
    fn beams(&self) -> &[usize] {
        &self.used
    }
    fn rays_per_pose(&self) -> u64 {
        self.used.len() as u64
    }
}

impl<C: RayCaster + ?Sized> ObservationModel for BeamModel<C> {
    fn evaluates_max_range(&self) -> bool {
        true
    }

    fn condition_reads_poses(&self) -> bool {
        false
    }

    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        let z_max = scan.range_max();
        let p = &self.params;
        let (b, used) = self.beam_constants(scan, ctx.beams);
        let tabulated = self.normaliser == Normaliser::Tabulated
            && NormaliserTable::fits(z_max, p.sigma_hit, p.lambda_short);
        let table = tabulated.then(|| self.table_for(z_max));
        Box::new(BeamConditioned {
            model: self,
            base_from_laser: scan.base_from_laser(),
            z_max,
            beams: b,
            used,
            table,
        })
    }

    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        BeamModel::beam_likelihoods(self, scan, map_from_base)
    }
}

/// The registry entry of the beam model (`laser_model_type: beam`).
pub(crate) const MODEL: ModelEntry = ModelEntry {
    name: "beam",
    aliases: &[],
    summary: "the beam model (Probabilistic Robotics 6.3, NOTES §2), one ray cast per beam",
    sections: &[keys_of::<BeamModelParams>],
    auto_combine: CombineRule::Amcl,
    stride: SelectorKind::Stride,
    needs_caster: true,
    check: |v| BeamModelParams::from_values(v).map(|_| ()),
    build: |ctx| {
        let caster = ctx
            .caster
            .ok_or_else(|| Error::config("raycast_method", "the beam model needs a ray caster"))?;
        let params = BeamModelParams::from_values(ctx.values)?;
        Ok(Arc::new(BeamModel::new(params, Arc::clone(caster), ctx.combine)?))
    },
};
