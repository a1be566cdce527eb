//! The particle filter: particle set, resampling, KLD-sampling, recovery, estimate, the
//! validated configuration and the MCL loop.
//!
//! The filter composes small functions — propagate (motion model), reweight (observation model,
//! log-sum-exp), resample (systematic / KLD / recovery), estimate (clusters) — under the update
//! policies of amcl: update only after `update_min_d` / `update_min_a` of odometry motion,
//! resample every `resample_interval` updates, optionally only when the effective sample size
//! drops below a share of N. Beyond amcl: a global set sized to the map's free area, the scan
//! fit of the estimate ([`FitScorer`]), and recovery by adding a global set when that fit stays
//! low (`global.rs`).

mod bins;
mod centre;
mod config;
mod dense;
mod densest;
mod estimate;
mod fit;
mod global;
mod init;
mod kld;
mod mcl;
mod modes;
mod params;
mod particles;
mod policy;
mod resample;
pub mod rng;
mod threads;

pub use centre::OdomCentre;
pub use config::{canonical_key, Config, ConfigReport, IGNORED_KEYS};
pub use estimate::{
    stats, Alternative, ClusterEstimate, Estimator, PoseStats, ALTERNATIVE_MIN_DISTANCE,
    CONVERGED_MAX_RIVAL_WEIGHT, CONVERGED_MAX_STDDEV, CONVERGED_MIN_CLUSTER_WEIGHT,
    CONVERGED_MIN_FIT,
};
pub use fit::{FitScorer, FIT_TOLERANCE};
pub use global::{
    global_particle_count, LostDetector, LOST_FIT_UPDATES, LOST_GLOBAL_MASS, RESET_HOLD_MAX_STDDEV,
};
pub use init::{covariance_factor, sample_gaussian, FreeSpaceSampler};
pub use kld::{kld_sample_bound, BIN_XY, BIN_YAW};
pub use mcl::{BuildProgress, Estimate, Mcl, MAX_ODOM_STEP};
pub use modes::{Hypotheses, ModeShares, MAX_HYPOTHESES, MODE_FLOOR_SHARE, MODE_KEEP_MIN_WEIGHT};
pub use params::{
    FilterParams, BYTES_PER_PARTICLE, GLOBAL_MAX_PARTICLES, GLOBAL_PARTICLES_PER_M2, MAX_PARTICLES,
    RECOVERY_FIT_THRESHOLD,
};
pub use particles::{ParticleSet, Reweight};
pub use policy::{ResamplePolicy, UpdateGate};
pub use resample::{systematic_indices, AliasTable, ResampleOutcome, ResampleParams, Resampler};

pub use crate::config::ConfigValue;
pub use crate::sensor::CombineRule;

impl std::fmt::Display for Estimate {
    /// `Estimate(pose=(x, y, yaw), updated=…, n_particles=…, converged=…, rays_cast=…)`, the
    /// pose to 4 decimals.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = &self.pose;
        write!(
            f,
            "Estimate(pose=({:.4}, {:.4}, {:.4}), updated={}, n_particles={}, converged={}, \
             rays_cast={})",
            p.x, p.y, p.yaw, self.updated, self.n_particles, self.converged, self.rays_cast
        )
    }
}
