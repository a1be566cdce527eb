//! Laser scans, observation models and beam selectors (the adaptive beam sieve).
//!
//! Models are two-phase ([`model`]): everything that depends on the scan only (beam selection,
//! end points, per-beam constants) and on the belief as a whole (beam skipping) is computed
//! once per update by [`ObservationModel::condition`]; the returned [`ConditionedModel`] then
//! weighs particles cheaply and without allocating per particle.
//!
//! # Interface for the filter
//!
//! Per update, with a [`LaserScan`] `scan` and particles as a [`PoseSlice`] (`map_from_base`):
//!
//! 1. Select beams once per scan with a [`Selector`] (built from [`SelectionParams`]): a
//!    particle-independent [`BeamSelection`] (`All`, `Stride`, `StrideCeil`, `Sieve`,
//!    `Chain(..)`; no ray cast), or the belief-dependent [`DistanceFilter`] (which casts every
//!    candidate beam from every particle and counts those casts). Models that evaluate
//!    max-range readings ([`ObservationModel::evaluates_max_range`], the beam model) keep them.
//! 2. Condition and weigh: `let c = model.condition(&scan, &ctx);` (`ctx`: an
//!    [`UpdateContext`] of the beams and the particles) then
//!    `let rays = weigh(c.as_ref(), poses, &mut out);`. `out[i]` is a **log** weight for both
//!    combination rules ([`Combine::Product`]: `temper · Σ ln p_k`; [`Combine::AmclCubicSum`]:
//!    `ln(1 + Σ p_k³)`). With the product rule `out[i]` can be `−inf` (a beam of likelihood 0,
//!    only when `z_rand = 0`).
//! 3. `rays` counts ray casts actually made (only the beam model and the distance filter cast).
//!
//! Models are built from a configuration through the [`registry`] ([`registry::MODELS`]):
//! [`BeamModel`], [`LikelihoodField`], [`LikelihoodFieldProb`]. Each owns a parameter section
//! ([`BeamModelParams`], [`LikelihoodFieldParams`], [`BeamSkipParams`]) with its keys, defaults
//! and validation.
//!
//! Beyond the filter: [`crate::analysis`] (models by name outside the filter, EM learning of
//! the beam model, the paper's Fig. 3 peak analysis).
//!
//! Constructors validate their parameters and fail with [`Error::Config`](crate::Error) naming
//! the nav2 key (`z_hit`, `sigma_hit`, `laser_likelihood_max_dist`, `sieve_distance`,
//! `max_beams`, `beam_skip_distance`, …); the per-particle loops are infallible and run in
//! parallel (rayon) over fixed chunks of 256 particles, bit-identical at any thread count.
//! Expected ranges are cast from `map_from_base * scan.base_from_laser()` and clamped to the
//! scan's `range_max`.

mod beam;
mod combine;
mod entry;
mod keys;
mod likelihood_field;
pub mod model;
pub mod registry;
mod scan;
mod select;

pub(crate) use beam::short_density;
pub use beam::{
    hit_normaliser, short_normaliser, BeamModel, BeamModelParams, Normaliser, NormaliserTable,
};
pub use combine::{Combine, CombineParams, CombineRule};
pub use entry::{ModelContext, ModelEntry};
pub use likelihood_field::{
    BeamSkipParams, FieldDistance, LikelihoodField, LikelihoodFieldParams, LikelihoodFieldProb,
    LikelihoodFieldProbParams, SurfaceBand, SurfaceDistanceField, AUTO_BAND_GAIN,
    AUTO_BAND_HYSTERESIS_CELLS, AUTO_BAND_MIN_POINTS, AUTO_BAND_WINDOW_SIGMAS, REPLICATE_MAX_L2,
    SAMPLES_PER_CELL, TWO_TABLES_MAX_BYTES,
};
pub use model::{weigh, ConditionedModel, ObservationModel, UpdateContext};
pub use scan::{BeamStatus, LaserScan, MIN_RANGE_MAX};
pub use select::{
    BeamSelection, DistanceFilter, DistanceFilterParams, SelectionParams, Selector, SelectorKind,
};

pub use crate::geometry::PoseSlice;

/// The instruction sets the per-beam kernels run on, on this CPU (runtime dispatch): the beam
/// model's, the likelihood fields' and the slice maths' (sin/cos, ln), as `(kernel, isa)`.
pub fn kernel_isas() -> [(&'static str, &'static str); 3] {
    [
        ("beam model", beam::kernel_isa()),
        ("likelihood field", crate::math::avx2_isa()),
        ("slice maths", crate::math::avx2_isa()),
    ]
}

/// Particles per parallel work item: fixed, so results do not depend on the thread count.
pub(crate) const CHUNK: usize = 256;
