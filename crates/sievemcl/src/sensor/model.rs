//! The observation-model interface: two-phase, as beluga's sensor models.
//!
//! 1. [`ObservationModel::condition`] runs once per update with the scan, the selected beams and
//!    an [`UpdateContext`] (the particles about to be weighted, whether the filter had
//!    converged). Everything that depends on the scan (end points, per-beam constants, term
//!    tables) and on the belief as a whole (amcl's beam skipping) is computed here.
//! 2. The returned [`ConditionedModel`] weighs any sub-slice of the particles: cheap, allocation
//!    free per particle, deterministic. [`weigh`] runs it over fixed chunks in parallel, so the
//!    result does not depend on the thread count.
//!
//! A model is registered in [`super::registry`] with its parameter sections; the filter and the
//! Python bindings build it from a configuration through the registry.

use rayon::prelude::*;

use super::{LaserScan, CHUNK};
use crate::geometry::{Pose2, PoseSlice};
use crate::par;

/// What the filter knows at an update besides the scan: the beams it selected and the particles.
#[derive(Debug, Clone, Copy)]
pub struct UpdateContext<'a> {
    /// The selected beams (ascending indices; invalid beams and, for models that do not
    /// evaluate them, max-range beams are ignored).
    pub beams: &'a [usize],
    /// The particles (`map_from_base`) about to be weighted.
    pub poses: PoseSlice<'a>,
    /// Whether the filter had converged before this update (amcl's `converged` flag, which
    /// gates beam skipping).
    pub converged: bool,
}

/// An observation model conditioned on one scan: the per-particle phase.
pub trait ConditionedModel: Sync {
    /// Writes `log p(z | x_i, m)` over the integrated beams for every pose of `poses` (any
    /// sub-slice of the particles) into `out` (the same length). For amcl's rule the value is
    /// `ln(1 + Σ p³)`, see [`Combine`](super::Combine).
    fn log_likelihoods(&self, poses: PoseSlice<'_>, out: &mut [f64]);
    /// The beams integrated (ascending indices into the scan).
    fn beams(&self) -> &[usize];
    /// Ray casts that [`log_likelihoods`](Self::log_likelihoods) makes per pose (0 for models
    /// without ray casting): the paper's computation metric.
    fn rays_per_pose(&self) -> u64;
}

/// An observation model p(z | x, m).
pub trait ObservationModel: Send + Sync {
    /// Whether max-range readings are evaluated (the beam model's `z_max` component): beam
    /// selection then keeps them where the selector does.
    fn evaluates_max_range(&self) -> bool {
        false
    }

    /// Called by the filter after an update whose estimate `map_from_base` has converged,
    /// with the scan of that update, before the next update conditions on a scan: a model
    /// that adapts to the map as the scans see it (the likelihood field's measured surface
    /// band) learns here. Called in update order on one thread, so a model's state, and the
    /// run, are the same at any thread count. The default does nothing.
    fn observe_estimate(&self, _scan: &LaserScan, _map_from_base: Pose2) {}

    /// What the model has learnt from the scans so far, as `(name, value)` pairs named after
    /// the config key they stand in for, with the unit (the likelihood field's
    /// `likelihood_field_surface_band_m`); empty for models that learn nothing.
    fn learnt(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Whether [`condition`](Self::condition) reads `ctx.poses` (amcl's beam skipping looks at
    /// the particles to choose its beams). When it does not, the filter conditions before the
    /// motion step and then moves and weighs each chunk of particles in one pass, and
    /// `ctx.poses` holds the poses before this update's motion. The default, `true`, is the
    /// safe answer for a model that does not say.
    fn condition_reads_poses(&self) -> bool {
        true
    }

    /// Conditions on one scan and the beams `ctx.beams` selected of it.
    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a>;

    /// `p(z_k | x, m)` for every beam of `scan` at the base pose `map_from_base` (NaN for beams
    /// the model does not evaluate), and the ray casts made. A reference path: exact, slow.
    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64);

    /// Condition and weigh in one call, as if the filter had converged: writes
    /// `log p(z | x_i, m)` restricted to `beams` for every pose into `out`
    /// (`out.len() == poses.len()`) and returns the ray casts made.
    fn log_likelihoods(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        out: &mut [f64],
    ) -> u64 {
        let c = self.condition(scan, &UpdateContext { beams, poses, converged: true });
        weigh(c.as_ref(), poses, out)
    }
}

/// A shared model is a model: `Arc<M>` delegates to `M`.
impl<M: ObservationModel + ?Sized> ObservationModel for std::sync::Arc<M> {
    fn evaluates_max_range(&self) -> bool {
        (**self).evaluates_max_range()
    }
    fn condition_reads_poses(&self) -> bool {
        (**self).condition_reads_poses()
    }
    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        (**self).condition(scan, ctx)
    }
    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        (**self).beam_likelihoods(scan, map_from_base)
    }
    fn observe_estimate(&self, scan: &LaserScan, map_from_base: Pose2) {
        (**self).observe_estimate(scan, map_from_base)
    }
    fn learnt(&self) -> Vec<(&'static str, f64)> {
        (**self).learnt()
    }
}

/// Weighs `poses` with a conditioned model, in parallel over fixed chunks of particles (so the
/// result is bit-identical at any thread count), writing `out[i]` for every pose
/// (`out.len() == poses.len()`); returns the ray casts made.
pub fn weigh(model: &dyn ConditionedModel, poses: PoseSlice<'_>, out: &mut [f64]) -> u64 {
    let n = poses.len().min(out.len());
    par::for_each(out[..n].par_chunks_mut(CHUNK).enumerate(), |(c, chunk)| {
        model.log_likelihoods(poses.sub(c * CHUNK, chunk.len()), chunk);
    });
    model.rays_per_pose() * n as u64
}
