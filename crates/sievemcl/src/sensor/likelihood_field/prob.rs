//! ROS amcl's `likelihood_field_prob`: the likelihood field as a product, with beam skipping.

use std::sync::Arc;

use rayon::prelude::*;

use super::kernels::{endpoints, BaseToGrid};
use super::{FieldDistance, LikelihoodField, LikelihoodFieldParams};
use crate::config::{keys_of, Section};
use crate::error::Result;
use crate::geometry::{Pose2, PoseSlice};
use crate::map::OccupancyGrid;
use crate::par;
use crate::sensor::combine::CombineRule;
use crate::sensor::entry::ModelEntry;
use crate::sensor::model::{weigh, ConditionedModel, ObservationModel, UpdateContext};
use crate::sensor::select::SelectorKind;
use crate::sensor::{Combine, LaserScan, CHUNK};

crate::params! {
    /// amcl's beam skipping (ROS keys and defaults), used by `likelihood_field_prob`.
    #[derive(Copy)]
    pub struct BeamSkipParams {
        check = crate::config::no_check;
        /// Whether to skip beams that most particles do not explain (only once the filter has
        /// converged, as amcl).
        do_beamskip: bool = false => crate::config::Key::new("do_beamskip").ros1("false"),
        /// An end point this close to an obstacle agrees with the map.
        beam_skip_distance: f64 = 0.5 => crate::config::Key::new("beam_skip_distance")
            .ros1("0.5").unit("m").above(0.0),
        /// Share of particles that must agree with the map to keep a beam.
        beam_skip_threshold: f64 = 0.3 => crate::config::Key::new("beam_skip_threshold")
            .ros1("0.3").closed(0.0, 1.0),
        /// Share of skipped beams at which every beam is used again (the filter has probably
        /// converged to a wrong pose).
        beam_skip_error_threshold: f64 = 0.9
            => crate::config::Key::new("beam_skip_error_threshold").ros1("0.9").closed(0.0, 1.0),
    }
}

/// Parameters of ROS amcl's `likelihood_field_prob` model: the likelihood field and beam
/// skipping.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LikelihoodFieldProbParams {
    /// The likelihood field itself (z_hit, z_rand, sigma_hit, max_dist, …).
    pub field: LikelihoodFieldParams,
    /// Beam skipping.
    pub skip: BeamSkipParams,
}

impl LikelihoodFieldProbParams {
    /// Checks every field (the likelihood field's too); errors name the ROS key.
    pub fn validate(&self) -> Result<()> {
        self.field.validate()?;
        crate::config::Section::validate(&self.skip)
    }
}

/// ROS amcl's `likelihood_field_prob` (`LikelihoodFieldModelProb` in `amcl_laser.cpp`): the
/// likelihood field combined as a product (Σ ln p) with optional beam skipping.
///
/// Beam skipping, when on and the filter has converged: for each selected beam, count the
/// particles whose end point lies on the map within `beam_skip_distance` of an obstacle; keep
/// the beams for which that count over N exceeds `beam_skip_threshold`; if the skipped beams
/// number at least `beam_skip_error_threshold` × (selected beams), keep them all. The kept beams
/// are the same for every particle. Differences from amcl, on purpose: invalid and max-range
/// readings in the selection are never integrated (amcl reads stale buffer entries for them
/// when it falls back to all beams); the selection is the caller's (amcl's own stride is
/// [`BeamSelection::StrideCeil`](crate::sensor::BeamSelection::StrideCeil)).
pub struct LikelihoodFieldProb {
    params: LikelihoodFieldProbParams,
    lf: LikelihoodField,
}

impl std::fmt::Debug for LikelihoodFieldProb {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LikelihoodFieldProb").field("params", &self.params).finish_non_exhaustive()
    }
}

impl LikelihoodFieldProb {
    /// A validated model for `grid`; `combine` is normally [`Combine::PRODUCT`] (amcl).
    pub fn new(
        grid: &OccupancyGrid,
        params: LikelihoodFieldProbParams,
        combine: Combine,
    ) -> Result<Self> {
        params.validate()?;
        let lf = LikelihoodField::new(grid, params.field, combine)?;
        Ok(LikelihoodFieldProb { params, lf })
    }

    /// [`new`](Self::new) with the field's distance set to `distance` (beam skipping compares
    /// the same distance with `beam_skip_distance`).
    pub fn with_distance(
        grid: &OccupancyGrid,
        params: LikelihoodFieldProbParams,
        distance: FieldDistance,
        combine: Combine,
    ) -> Result<Self> {
        let field = LikelihoodFieldParams { distance, ..params.field };
        Self::new(grid, LikelihoodFieldProbParams { field, ..params }, combine)
    }

    /// The parameters.
    pub fn params(&self) -> &LikelihoodFieldProbParams {
        &self.params
    }

    /// `p(z_k | x, m)` for every beam (NaN for max-range and invalid beams).
    pub fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> Vec<f64> {
        self.lf.beam_likelihoods(scan, map_from_base)
    }

    /// The beams (a subset of the valid ones in `beams`) that beam skipping integrates for
    /// these particles; all valid beams when beam skipping is off or `converged` is false.
    pub fn integrated_beams(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        converged: bool,
    ) -> Vec<usize> {
        let valid = scan.valid_beams(beams);
        if !(self.params.skip.do_beamskip && converged) || poses.is_empty() {
            return valid;
        }
        let field = &self.lf.field;
        // Beam skipping runs only in a converged filter: its band.
        let band = self.lf.band(true);
        let e = endpoints(scan, &valid, field.resolution);
        let skip = self.params.skip.beam_skip_distance;
        let to_grid = BaseToGrid::new(field, scan.base_from_laser());
        let n = poses.len();
        let counts: Vec<Vec<u32>> = par::collect((0..n.div_ceil(CHUNK)).into_par_iter().map(|c| {
            let mut cnt = vec![0u32; valid.len()];
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let (gx, gy, co, si) = to_grid.at(poses, i);
                for (j, (&ex, &ey)) in e.ex.iter().zip(&e.ey).enumerate() {
                    let x = gx + co * ex - si * ey;
                    let y = gy + si * ex + co * ey;
                    if let Some(idx) = field.cell_of_grid(x, y) {
                        if field.closer_than(idx, skip, band) {
                            cnt[j] += 1;
                        }
                    }
                }
            }
            cnt
        }));
        let mut total = vec![0u64; valid.len()];
        for c in &counts {
            for (t, &v) in total.iter_mut().zip(c) {
                *t += v as u64;
            }
        }
        // amcl counts the stride slots, invalid ones included, as beams: they are never kept.
        let slots = beams.len();
        let kept: Vec<usize> = valid
            .iter()
            .zip(&total)
            .filter(|(_, &t)| t as f64 / n as f64 > self.params.skip.beam_skip_threshold)
            .map(|(&k, _)| k)
            .collect();
        let skipped = slots - kept.len();
        if skipped as f64 >= slots as f64 * self.params.skip.beam_skip_error_threshold {
            valid
        } else {
            kept
        }
    }

    /// As [`ObservationModel::log_likelihoods`], with amcl's convergence gate: beam skipping
    /// runs only when `do_beamskip` and `converged` (amcl's `set->converged`). Returns 0 (no
    /// ray casts).
    pub fn log_likelihoods_converged(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        converged: bool,
        out: &mut [f64],
    ) -> u64 {
        let c = self.condition(scan, &UpdateContext { beams, poses, converged });
        weigh(c.as_ref(), poses, out)
    }
}

impl ObservationModel for LikelihoodFieldProb {
    /// Beam skipping reads the particles.
    fn condition_reads_poses(&self) -> bool {
        self.params.skip.do_beamskip
    }

    /// Beam skipping (when `do_beamskip` and `ctx.converged`) decides the beams over
    /// `ctx.poses`, the same beams for every particle.
    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        let used = self.integrated_beams(scan, ctx.beams, ctx.poses, ctx.converged);
        Box::new(self.lf.condition_beams(scan, &used, ctx.converged))
    }

    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        (self.lf.beam_likelihoods(scan, map_from_base), 0)
    }

    fn observe_estimate(&self, scan: &LaserScan, map_from_base: Pose2) {
        self.lf.observe(scan, map_from_base);
    }

    fn learnt(&self) -> Vec<(&'static str, f64)> {
        self.lf.learnt_band()
    }
}

/// The registry entry of amcl's `likelihood_field_prob` (product, beam skipping).
pub(crate) const PROB_MODEL: ModelEntry = ModelEntry {
    name: "likelihood_field_prob",
    aliases: &[],
    summary: "amcl's likelihood field as a product, with beam skipping",
    sections: &[keys_of::<LikelihoodFieldParams>, keys_of::<BeamSkipParams>],
    auto_combine: CombineRule::Product,
    stride: SelectorKind::StrideCeil,
    needs_caster: false,
    check: |v| {
        LikelihoodFieldParams::from_values(v)?;
        BeamSkipParams::from_values(v).map(|_| ())
    },
    build: |ctx| {
        let params = LikelihoodFieldProbParams {
            field: LikelihoodFieldParams::from_values(ctx.values)?,
            skip: BeamSkipParams::from_values(ctx.values)?,
        };
        Ok(Arc::new(LikelihoodFieldProb::new(ctx.grid, params, ctx.combine)?))
    },
};
