//! The MCL loop (Probabilistic Robotics table 8.2 / 8.3 with KLD-sampling, as amcl runs it).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

use super::centre::OdomCentre;
use super::config::Config;
use super::estimate::{max_eigen_2x2, ClusterEstimate, Estimator};
use super::fit::FitScorer;
use super::global::{global_particle_count, LostDetector, LOST_GLOBAL_MASS, RESET_HOLD_MAX_STDDEV};
use super::init::{covariance_factor, sample_gaussian, FreeSpaceSampler};
use super::modes::{Hypotheses, ModeShares};
use super::params::FilterParams;
use super::particles::{reweight_chunk, ChunkWeights, ParticleSet, Reweight};
use super::policy::{ResamplePolicy, UpdateGate};
use super::resample::{ResampleOutcome, ResampleParams, Resampler};
use super::rng::{stream, Stage, CHUNK};
use super::threads::ThreadPolicy;
use crate::error::{Error, Result};
use crate::geometry::{Pose2, PoseSlice};
use crate::map::OccupancyGrid;
use crate::motion::{DynMotionModel, DynMotionStep};
use crate::par::{self, Runner};
use crate::raycast::{BuildOptions, Caster, CasterChoice, RayCastParams, RayCaster};
use crate::sensor::{
    Combine, LaserScan, ModelContext, ModelEntry, ObservationModel, Selector, UpdateContext,
};

/// The result of one call to [`Mcl::update`]: the pose estimate and what the update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Mean of the highest-weight cluster (amcl's published pose), `map_from_base`; while that
    /// cluster's position spreads over more than 1 m, the set's densest place (`densest.rs`).
    pub pose: Pose2,
    /// Covariance of (x [m], y [m], yaw [rad]) of that cluster (circular variance for yaw).
    pub covariance: [[f64; 3]; 3],
    /// Plain weighted mean of all particles (circular mean for yaw).
    pub mean: Pose2,
    /// Whether the filter ran (false when gated by `update_min_d` / `update_min_a`; then `pose`
    /// and `mean` are the previous estimate composed with the odometry motion since that update,
    /// every other field repeats the previous estimate, and `rays_cast` is 0).
    pub updated: bool,
    /// Whether the particles were resampled in this update.
    pub resampled: bool,
    /// Whether every likelihood underflowed (or was NaN) and the weights fell back to uniform.
    pub uniform_fallback: bool,
    /// Number of particles after the update.
    pub n_particles: usize,
    /// Whether the filter has converged: its best cluster holds most of the weight and is
    /// tight (see [`super::CONVERGED_MIN_CLUSTER_WEIGHT`], [`super::CONVERGED_MAX_STDDEV`]),
    /// no distinct hypothesis holds [`super::CONVERGED_MAX_RIVAL_WEIGHT`] of the weight or more,
    /// and this scan and the recent ones fit the map at `pose` (≥ [`super::CONVERGED_MIN_FIT`]).
    pub converged: bool,
    /// The distinct hypotheses of the weighted set, heaviest first (`filter::modes`): each
    /// with its mean, covariance, weight and particle count. More than one while the scans
    /// cannot tell places apart (twin corridors, a global localization in progress).
    pub hypotheses: Hypotheses,
    /// Effective sample size `1/Σw²` after weighting, before resampling, in [1, N].
    pub ess: f64,
    /// Ray casts made in this update (observation model plus distance filter).
    pub rays_cast: u64,
    /// Beams the observation model evaluated.
    pub beams_used: usize,
    /// Random particles injected by recovery in this update (augmented MCL, or the global set
    /// added when the filter declared itself lost).
    pub injected: usize,
    /// Number of clusters of the weighted particle set.
    pub n_clusters: usize,
    /// Share of the weight in the best cluster, in [0, 1].
    pub cluster_weight: f64,
    /// Histogram bins counted by KLD-sampling (0 when not resampled or the count is fixed).
    pub kld_bins: usize,
    /// Fit of this scan at `pose` ([`FitScorer`]): the share of its valid end points within
    /// [`super::FIT_TOLERANCE`] of the map's surfaces, in [0, 1]; NaN when the scan has no valid
    /// reading. Computed for every scan, also when the update was gated.
    pub fit: f64,
}

/// Monte Carlo localization on one map: amcl's update cycle with sievemcl's observation models
/// and beam selectors.
///
/// One update ([`update`](Self::update)) composes small steps: gate on odometry motion
/// ([`gate`](Self::gate)); propagate every particle with the motion model; select beams once for
/// the scan; weight every particle with the observation model (log space, log-sum-exp
/// normalisation); update the recovery averages; estimate (clusters of the weighted set); every
/// `resample_interval` updates (and, with `selective_resampling`, only when ESS <
/// `selective_resampling_threshold`·N) resample with KLD-sampling and augmented-MCL injection;
/// score the scan's fit at the estimate (part of `converged`), and add a fresh global set when
/// the fit stays low (`filter::global`).
///
/// The observation and motion models are built from the configuration through their
/// registries (`sensor::registry`, `motion::registry`).
///
/// Random numbers come from streams keyed by `(seed, epoch, stage, chunk of 256 particles)`:
/// the particles after any sequence of calls depend on the seed only, not on `threads`.
pub struct Mcl {
    config: Config,
    params: FilterParams,
    raycast: RayCastParams,
    grid: Arc<OccupancyGrid>,
    free: FreeSpaceSampler,
    fit: FitScorer,
    lost: LostDetector,
    motion: Box<dyn DynMotionModel>,
    entry: &'static ModelEntry,
    /// Built lazily when the model casts rays: it needs a caster for the scans' max range.
    model: Option<Arc<dyn ObservationModel>>,
    combine: Combine,
    selector: Selector,
    caster: Option<Arc<Caster>>,
    progress: Arc<BuildProgress>,
    /// When a scan runs the filter, and when the set is resampled.
    gate_policy: UpdateGate,
    resampling: ResamplePolicy,
    /// Where the parallel loops run (`threads`).
    runner: Runner,
    /// Which runner each update takes (`threads: 0`: measured).
    thread_policy: ThreadPolicy,
    particles: ParticleSet,
    resampler: Resampler,
    estimator: Estimator,
    odom_at_update: Option<Pose2>,
    /// The odometry's centre of rotation, learnt (`odom_centre_std`).
    centre: OdomCentre,
    force: bool,
    epoch: u64,
    resample_count: u64,
    log_w_slow: Option<f64>,
    log_w_fast: Option<f64>,
    /// Updates that fed the recovery averages since the last initialisation.
    recovery_updates: u64,
    rays_cast: u64,
    last: Estimate,
    /// Since a reset and until the best cluster is compact again: the pose reported before it,
    /// and the odometry then ([`RESET_HOLD_MAX_STDDEV`]).
    held: Option<(Pose2, Pose2)>,
}

impl std::fmt::Debug for Mcl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mcl")
            .field("config", &self.config)
            .field("n_particles", &self.particles.len())
            .field("rays_cast", &self.rays_cast)
            .finish_non_exhaustive()
    }
}

/// Fills one chunk of poses uniformly over the free cells, yaw uniform (global localization,
/// and the global set a fit-gated reset adds).
fn fill_uniform(
    free: &FreeSpaceSampler,
    rng: &mut Xoshiro256PlusPlus,
    x: &mut [f64],
    y: &mut [f64],
    yaw: &mut [f64],
) {
    for ((x, y), yaw) in x.iter_mut().zip(y.iter_mut()).zip(yaw.iter_mut()) {
        let p = free.sample(rng);
        (*x, *y, *yaw) = (p.x, p.y, p.yaw);
    }
}

/// `ln(e^a + e^b)` without overflow.
fn log_add_exp(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// The progress of a ray-casting table build, shared between the building thread and readers:
/// `(done, total)` in the build's units of work (rows or orientations); `(0, 0)` before any.
#[derive(Debug, Default)]
pub struct BuildProgress {
    done: AtomicU64,
    total: AtomicU64,
}

impl BuildProgress {
    fn start(&self) {
        self.total.store(0, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
    }
    fn set(&self, done: u64, total: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
    }
    /// `(done, total)`.
    pub fn get(&self) -> (u64, u64) {
        (self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed))
    }
}

/// The largest odometry translation between two updates [m] (1000 km). A larger step is a
/// corrupt or reset odometry, not motion: propagating it would push the particles to
/// coordinates whose squares overflow and turn the estimate into NaN.
pub const MAX_ODOM_STEP: f64 = 1e6;

/// The recovery injection probability `max(0, 1 − w_fast / w_slow)` (Thrun table 8.3 line 13),
/// from the log averages; 0 before both averages exist.
fn injection_probability(log_w_slow: Option<f64>, log_w_fast: Option<f64>) -> f64 {
    match (log_w_slow, log_w_fast) {
        (Some(s), Some(f)) => {
            let r = (f - s).exp();
            if r.is_nan() {
                0.0
            } else {
                (1.0 - r).max(0.0)
            }
        }
        _ => 0.0,
    }
}

/// Step 1 on chunk `c` of the particles (`x`, `y`, `yaw`), with the chunk's own random stream
/// of this update (`seed`, `epoch`): the same bits wherever and with whatever else it runs.
fn move_chunk(
    step: &dyn DynMotionStep,
    (seed, epoch): (u64, u64),
    c: usize,
    x: &mut [f64],
    y: &mut [f64],
    yaw: &mut [f64],
) {
    let mut rng = stream(seed, epoch, Stage::Motion, c as u64);
    step.sample_slice(x, y, yaw, &mut rng);
}

/// Step 7, judging the estimate: what it reads and writes of the filter, apart from the
/// particles (so that it runs beside the resampling).
struct Judge<'a> {
    fit: &'a FitScorer,
    model: Option<&'a dyn ObservationModel>,
    lost: &'a mut LostDetector,
    last: &'a mut Estimate,
}

impl Judge<'_> {
    /// The fit of the estimate, part of `converged`, and the fit's average for recovery (the
    /// filter restarts when it stays low). Only fits of estimates from a tracking set (at most
    /// `max_particles`: `tracking`) count, so a global localization in progress is neither
    /// judged nor restarted. `converged` needs this scan to fit, and the recent ones on average
    /// too (a kidnapped filter's cloud can find a pose that fits one scan).
    fn judge(self, scan: &LaserScan, tracking: bool) {
        let e = self.last;
        e.fit = self.fit.fit(scan, e.pose).unwrap_or(f64::NAN);
        if tracking {
            self.lost.observe(e.fit);
        } else {
            self.lost.restart();
        }
        let min_fit = super::CONVERGED_MIN_FIT;
        let fits = e.fit >= min_fit && self.lost.average().is_none_or(|a| a >= min_fit);
        e.converged = e.converged && fits;
        if e.converged {
            if let Some(model) = self.model {
                model.observe_estimate(scan, e.pose);
            }
        }
    }
}

impl Mcl {
    /// A filter on `grid` with a validated copy of `config`. The particles start uniformly over
    /// the free cells ([`init_global`](Self::init_global)); call [`init_pose`](Self::init_pose)
    /// to track from a known pose instead.
    ///
    /// Errors: an invalid config ([`Error::Config`], naming the key), a map without free cells
    /// ([`Error::Map`]), a ray caster over its memory budget.
    pub fn new(grid: Arc<OccupancyGrid>, config: Config) -> Result<Self> {
        config.validate()?;
        let params = config.filter()?;
        let raycast = config.raycast()?;
        let motion = config.motion_model()?;
        let entry = config.model()?;
        let combine = config.combine()?;
        let selector = config.selector()?;
        let n = params.threads;
        let mut thread_policy = ThreadPolicy::new(n)
            .map_err(|e| Error::config("threads", format!("cannot start {n} threads: {e}")))?;
        let runner = thread_policy.next();
        let free = FreeSpaceSampler::new(grid.clone())?;
        let fit = FitScorer::new(&grid);
        let lost = LostDetector::new(params.recovery_fit_threshold);
        let centre = OdomCentre::new(params.odom_centre_std);
        let mut mcl = Mcl {
            gate_policy: UpdateGate::of(&params),
            resampling: ResamplePolicy::of(&params),
            config,
            params,
            raycast,
            grid,
            free,
            fit,
            lost,
            motion,
            entry,
            model: None,
            combine,
            selector,
            caster: None,
            progress: Arc::new(BuildProgress::default()),
            runner,
            thread_policy,
            particles: ParticleSet::new(),
            resampler: Resampler::new(),
            estimator: Estimator::new(),
            odom_at_update: None,
            centre,
            force: true,
            epoch: 0,
            resample_count: 0,
            log_w_slow: None,
            log_w_fast: None,
            recovery_updates: 0,
            rays_cast: 0,
            last: Estimate::initial(),
            held: None,
        };
        // A model without ray casting is built now. A caster (and the model that uses it)
        // waits for the scans' range — `min(laser_max_range, scan.range_max)` — at the first
        // update or at `prepare`: built for nav2's default `laser_max_range` of 100 m, a table
        // would be ~70× the one a 12 m laser needs.
        if !mcl.needs_caster() {
            mcl.ensure_model(0.0)?;
        }
        mcl.init_global()?;
        Ok(mcl)
    }

    /// Builds what the updates will need for scans of range `range_max` [m] (the ray caster of
    /// the beam model or the distance filter, for `min(laser_max_range, range_max)`), now
    /// rather than at the first update; the progress of a table build is readable meanwhile
    /// through [`build_progress`](Self::build_progress). Errors: a caster that cannot be built
    /// (e.g. a configured table over `raycast_memory_budget`).
    pub fn prepare(&mut self, range_max: f64) -> Result<()> {
        if !(range_max.is_finite() && range_max > 0.0) {
            return Err(Error::arg(
                "range_max",
                format!("must be finite and > 0, got {range_max}"),
            ));
        }
        let r = if self.params.laser_max_range > 0.0 {
            range_max.min(self.params.laser_max_range)
        } else {
            range_max
        };
        self.ensure_model(r)
    }

    /// The progress of the current or last ray-casting table build: `(done, total)` units of
    /// work, shared (readable from another thread while [`prepare`](Self::prepare) runs).
    pub fn build_progress(&self) -> Arc<BuildProgress> {
        Arc::clone(&self.progress)
    }

    /// What ray caster the filter uses and why (`auto`'s choice), once it is built.
    pub fn caster_choice(&self) -> Option<&CasterChoice> {
        self.caster.as_ref().map(|c| c.choice())
    }

    fn needs_caster(&self) -> bool {
        self.entry.needs_caster || self.selector.needs_caster()
    }

    /// Builds the model (and, if it or the selector casts rays, the ray caster for
    /// `max_range` [m]; rebuilt when a longer range is needed).
    fn ensure_model(&mut self, max_range: f64) -> Result<()> {
        let mut rebuilt = false;
        if self.needs_caster() {
            let enough = self.caster.as_ref().is_some_and(|c| c.max_range() >= max_range);
            if !enough {
                let rc = self.raycast.config(max_range);
                let sigma = self.entry.f64_value(self.config.values(), "sigma_hit").unwrap_or(0.2);
                let progress = Arc::clone(&self.progress);
                progress.start();
                let report = move |done: u64, total: u64| progress.set(done, total);
                let options = BuildOptions {
                    progress: Some(&report),
                    auto: self.raycast.auto_rule(self.grid.resolution(), sigma),
                };
                let grid = &self.grid;
                let caster = self.install(|| Caster::build_with(grid, &rc, &options))?;
                self.caster = Some(Arc::new(caster));
                rebuilt = true;
            }
        }
        if self.model.is_none() || (rebuilt && self.entry.needs_caster) {
            let ctx = ModelContext {
                values: self.config.values(),
                grid: &self.grid,
                combine: self.combine,
                caster: self.caster.as_ref(),
            };
            self.model = Some((self.entry.build)(&ctx)?);
        }
        Ok(())
    }

    fn install<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        self.runner.install(f)
    }

    /// Step 5: the clusters of the weighted set and the estimate (on the filter's runner).
    fn cluster(&mut self) -> Option<ClusterEstimate> {
        let (estimator, particles) = (&mut self.estimator, &self.particles);
        self.runner.install(|| estimator.estimate(particles))
    }

    fn reset_after_init(&mut self) {
        self.odom_at_update = None;
        self.centre.interrupt();
        self.force = true;
        self.log_w_slow = None;
        self.log_w_fast = None;
        self.recovery_updates = 0;
        self.lost.restart();
        self.resample_count = 0;
        self.held = None;
        if let Some(e) = self.cluster() {
            self.set_estimate_from(&e);
        }
        self.last.n_particles = self.particles.len();
        self.last.updated = false;
        // No scan has been seen since: nothing says the pose fits the map yet.
        self.last.converged = false;
        self.last.fit = f64::NAN;
    }

    fn set_estimate_from(&mut self, e: &ClusterEstimate) {
        self.last.pose = super::densest::reported_pose(&e.best, &self.particles, self.last.pose);
        self.last.covariance = e.best.covariance;
        self.last.mean = e.all.mean;
        self.last.converged = e.converged;
        self.last.n_clusters = e.n_clusters;
        self.last.cluster_weight = e.best.weight;
        self.last.hypotheses = e.hypotheses;
    }

    /// Starts tracking: `max_particles` particles drawn from a Gaussian around `map_from_base`
    /// with covariance `cov` of (x [m], y [m], yaw [rad]) (symmetric positive semi-definite),
    /// as amcl's initial pose. The next update is forced (no motion needed) and re-anchors the
    /// odometry; the recovery averages restart. The pose must lie on the map and the position's
    /// largest standard deviation be at most the map's diagonal ([`Error::InvalidArgument`]
    /// `pose` / `cov` otherwise).
    pub fn init_pose(&mut self, map_from_base: Pose2, cov: [[f64; 3]; 3]) -> Result<()> {
        if !map_from_base.is_finite() {
            return Err(Error::arg("pose", format!("must be finite, got {map_from_base:?}")));
        }
        if self.grid.cell_of(map_from_base.x, map_from_base.y).is_none() {
            let (w, h) = (self.grid.width() as f64, self.grid.height() as f64);
            let r = self.grid.resolution();
            let o = self.grid.origin();
            return Err(Error::arg(
                "pose",
                format!(
                    "({}, {}) lies outside the map (a {w}×{h}-cell grid of {r} m, origin ({}, {}, \
                     {})): wrong frame or units?",
                    map_from_base.x, map_from_base.y, o.x, o.y, o.yaw
                ),
            ));
        }
        let l = covariance_factor(&cov)?;
        // A spread beyond the map only puts particles where no map is: at 10⁹ m on a room the
        // estimate went 4·10⁸ m away, sure of itself (issue 28), and at 10¹⁵⁰ m its covariance
        // overflowed. The bound is the map's diagonal, on the position's largest standard
        // deviation (the 2 × 2 block's largest eigenvalue: a spread along a diagonal counts).
        let (a, b, c) = (cov[0][0], 0.5 * (cov[0][1] + cov[1][0]), cov[1][1]);
        let largest_var = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let res = self.grid.resolution();
        let (w, h) = (self.grid.width() as f64 * res, self.grid.height() as f64 * res);
        let diagonal = w.hypot(h).min(OccupancyGrid::MAX_COORDINATE);
        if largest_var.is_nan() || largest_var > diagonal * diagonal {
            return Err(Error::arg(
                "cov",
                format!(
                    "a position standard deviation of {:.4e} m spreads the particles beyond the \
                     map (its diagonal is {diagonal:.4} m, the most allowed); for an unknown \
                     pose use init_global()",
                    largest_var.sqrt()
                ),
            ));
        }
        let mean = Pose2::new(map_from_base.x, map_from_base.y, map_from_base.yaw);
        let n = self.params.max_particles;
        self.reinitialise(n, |_, rng, x, y, yaw| sample_gaussian(&mean, &l, x, y, yaw, rng));
        Ok(())
    }

    /// Particles of a global initialisation: `global_particles_per_m2` times the free area,
    /// clamped to [`max_particles`, `global_max_particles`]; `max_particles` when the count is
    /// fixed (`min_particles == max_particles`, KLD-sampling off).
    pub fn global_particle_count(&self) -> usize {
        let c = &self.params;
        if c.min_particles == c.max_particles {
            return c.max_particles;
        }
        let area = self.free.len() as f64 * self.grid.resolution() * self.grid.resolution();
        global_particle_count(
            area,
            c.global_particles_per_m2,
            c.max_particles,
            c.global_max_particles,
        )
    }

    /// Global localization: [`global_particle_count`](Self::global_particle_count) particles
    /// uniform over the free cells, yaw uniform. The next update is forced and re-anchors the
    /// odometry. Resampling shrinks the set with KLD-sampling: its cap is the larger of
    /// `max_particles` and the current count, so the set never grows back beyond its size.
    pub fn init_global(&mut self) -> Result<()> {
        let n = self.global_particle_count();
        self.reinitialise(n, fill_uniform);
        Ok(())
    }

    /// Replaces the particle set by `n` poses drawn chunk by chunk by `fill` (each chunk from
    /// its own stream of a new epoch, so the draw is the same at any thread count), then resets
    /// the filter state for a fresh start.
    fn reinitialise<F>(&mut self, n: usize, fill: F)
    where
        F: Fn(&FreeSpaceSampler, &mut Xoshiro256PlusPlus, &mut [f64], &mut [f64], &mut [f64])
            + Send
            + Sync,
    {
        self.particles.resize_uniform(n);
        self.draw_from(0, fill);
        self.reset_after_init();
    }

    /// Draws the poses of the particles from index `first` on, chunk by chunk with `fill`, each
    /// chunk from its own stream of a new epoch (so the draw is the same at any thread count).
    fn draw_from<F>(&mut self, first: usize, fill: F)
    where
        F: Fn(&FreeSpaceSampler, &mut Xoshiro256PlusPlus, &mut [f64], &mut [f64], &mut [f64])
            + Send
            + Sync,
    {
        self.epoch += 1;
        let (seed, epoch) = (self.params.seed, self.epoch);
        let free = &self.free;
        let (x, y, yaw) = self.particles.poses_mut();
        let (x, y, yaw) = (&mut x[first..], &mut y[first..], &mut yaw[first..]);
        let fill = &fill;
        let job = move || {
            let chunks =
                x.par_chunks_mut(CHUNK).zip(y.par_chunks_mut(CHUNK)).zip(yaw.par_chunks_mut(CHUNK));
            par::for_each(chunks.enumerate(), |(c, ((x, y), yaw))| {
                let mut rng = stream(seed, epoch, Stage::Init, c as u64);
                fill(free, &mut rng, x, y, yaw);
            })
        };
        self.runner.install(job)
    }

    /// Makes the next [`update`](Self::update) run whatever the motion (amcl's
    /// `request_nomotion_update`).
    pub fn force_update(&mut self) {
        self.force = true;
    }

    /// One filter step with the robot's odometry pose `odom_from_base` (the pose of base_link in
    /// the odom frame) and a scan taken there.
    ///
    /// The filter runs only when the odometry moved more than `update_min_d` or turned more than
    /// `update_min_a` since the last filter update, or when forced (first update after an
    /// initialisation, [`force_update`](Self::force_update)); otherwise the previous estimate is
    /// returned with `updated == false` ([`gate`](Self::gate)).
    ///
    /// Errors: a non-finite odometry pose; laser range overrides that leave the scan without a
    /// valid range interval; a ray caster that cannot be built for the scan's range.
    pub fn update(&mut self, odom_from_base: Pose2, scan: &LaserScan) -> Result<Estimate> {
        // The whole update runs on one of the pool's threads: its parallel stages then start
        // from inside the pool instead of each waking it from the caller's thread. (`install`
        // from one of its own threads runs the job in place; with one thread it runs here, in
        // order, without a pool: `par::Runner`.)
        // `threads: 0` picks the runner update by update, by the time updates took (see
        // `threads.rs`); the results are the same bits on either.
        let runner = self.thread_policy.next();
        self.runner = runner.clone();
        let start = std::time::Instant::now();
        let out = runner.install(|| self.update_in_pool(odom_from_base, scan));
        if let Ok(e) = &out {
            if e.updated {
                self.thread_policy.record(start.elapsed(), e.n_particles);
            }
        }
        out
    }

    /// The threads updates run on now: `threads`, or for `threads: 0` the side its measurements
    /// chose (1, or one per core up to 8).
    pub fn threads_in_use(&self) -> usize {
        self.thread_policy.threads_in_use()
    }

    /// [`update`](Self::update), run by the filter's runner (a pool thread, or the caller's):
    /// the steps of ARCHITECTURE.md's "one update", in order.
    fn update_in_pool(&mut self, odom_from_base: Pose2, scan: &LaserScan) -> Result<Estimate> {
        let odom = self.checked_odometry(odom_from_base)?;
        if let Some(mut e) = self.gate(odom) {
            e.fit = self.scan_fit(scan, e.pose)?;
            return Ok(e);
        }
        let limited = self.effective_scan(scan)?;
        let scan = limited.as_ref().unwrap_or(scan);
        self.ensure_model(scan.range_max())?;
        self.force = false;
        self.epoch += 1;
        // 1. Motion: here, or fused into the weighing's loop (the same bits either way).
        let fused_step = self.move_unless_fused(odom);
        // 2. Beam selection, once for the scan.
        let (beams, select_rays) = self.select(scan)?;
        // 3. Weights: the observation model's log likelihoods, into the reweight's first pass.
        let power = self.likelihood_power();
        let (parts, model_rays) = self.weigh(scan, &beams, fused_step.as_deref(), power);
        self.odom_at_update = Some(odom);
        // 4-5. Normalise (log-sum-exp) and estimate (clusters, hypotheses) in one pass.
        let rw = self.normalise_and_estimate(&parts, odom);
        // 6. The recovery averages.
        self.update_recovery(&rw, beams.len(), power);
        // 7-8. Resampling (when due) beside judging the estimate (fit, converged).
        let outcome = self.resample_and_judge(scan, rw.ess);
        self.record(&rw, outcome, beams.len(), select_rays + model_rays);
        // 9. Recovery: a fresh global set when the fit stays low.
        self.recover_if_lost(odom);
        // 10. The odometry's centre of rotation, from the converged estimates.
        self.learn_centre(odom);
        Ok(self.last)
    }

    /// Step 10: a converged update with one hypothesis and no reset under way feeds the
    /// centre's window with the odometry and the estimate; anything else ends the window.
    fn learn_centre(&mut self, odom: Pose2) {
        let e = &self.last;
        let tracking = self.particles.len() <= self.params.max_particles;
        if !(e.converged && tracking && e.hypotheses.len() == 1 && self.held.is_none()) {
            self.centre.interrupt();
            return;
        }
        self.centre.observe(odom, e.pose);
    }

    /// The odometry's centre of rotation in use (`base_link`'s pose in the frame of the point
    /// the odometry reports; the origin until learnt, `odom_centre_std`), and the windows of
    /// updates it was learnt from.
    pub fn odom_centre(&self) -> (Pose2, u64) {
        (self.centre.centre(), self.centre.windows())
    }

    /// `odom_from_base`, checked: finite, and not moved implausibly far since the last update.
    fn checked_odometry(&self, odom_from_base: Pose2) -> Result<Pose2> {
        if !odom_from_base.is_finite() {
            return Err(Error::arg("odom_pose", format!("must be finite, got {odom_from_base:?}")));
        }
        let odom = Pose2::new(odom_from_base.x, odom_from_base.y, odom_from_base.yaw);
        if let Some(prev) = self.odom_at_update {
            let d = prev.between(&odom);
            let step = d.x.hypot(d.y);
            // NaN (a non-finite delta of finite poses) fails the comparison too.
            if step.is_nan() || step > MAX_ODOM_STEP {
                return Err(Error::arg(
                    "odom_pose",
                    format!(
                        "the odometry moved {step} m since the last update (at most \
                         {MAX_ODOM_STEP} m): a corrupt pose, or a reset odometry that needs \
                         init_pose / init_global"
                    ),
                ));
            }
        }
        Ok(odom)
    }

    /// Step 1: moves every particle now when the beam choice or the model's conditioning looks
    /// at the moved particles; otherwise returns the motion step for the weighing's loop to
    /// apply chunk by chunk (`None` on the first update after an initialisation).
    fn move_unless_fused(&mut self, odom: Pose2) -> Option<Box<dyn DynMotionStep>> {
        let reads_poses = self.selector.reads_belief()
            || self.model.as_ref().is_none_or(|m| m.condition_reads_poses());
        let step = self.motion_step(odom);
        if !reads_poses {
            return step;
        }
        if let Some(s) = step {
            self.propagate(s.as_ref());
        }
        None
    }

    /// Steps 4-5: the reweight's second pass run inside the estimate's first (one loop), the
    /// estimate taken (held through a reset, [`hold_through_reset`](Self::hold_through_reset)).
    fn normalise_and_estimate(&mut self, parts: &[ChunkWeights], odom: Pose2) -> Reweight {
        let (rw, estimate) = match self.particles.reweight_scales(parts) {
            Ok(scales) => {
                let (estimator, particles) = (&mut self.estimator, &mut self.particles);
                self.runner.install(|| estimator.estimate_reweighting(particles, &scales))
            }
            Err(uniform) => (uniform, self.cluster()),
        };
        if let Some(e) = estimate {
            self.set_estimate_from(&e);
        }
        self.hold_through_reset(odom);
        rw
    }

    /// Steps 7-8: when resampling is due ([`ResamplePolicy`]), resampling (KLD-sampling,
    /// injection, the hypotheses kept alive) and judging the estimate run side by side (on two
    /// threads when there are): resampling reads the weighted set and writes the next one;
    /// judging reads the estimate and the scan.
    fn resample_and_judge(&mut self, scan: &LaserScan, ess: f64) -> Option<ResampleOutcome> {
        let tracking = self.particles.len() <= self.params.max_particles;
        let plan = self.resample_plan(ess);
        let weights: Vec<f64> = self.last.hypotheses.as_slice().iter().map(|h| h.weight).collect();
        let shares = ModeShares::new(&weights);
        let modes = shares.as_ref().zip(self.estimator.modes(self.particles.len()));
        let (particles, resampler, free) = (&mut self.particles, &mut self.resampler, &self.free);
        let judge = Judge {
            fit: &self.fit,
            model: self.model.as_deref(),
            lost: &mut self.lost,
            last: &mut self.last,
        };
        match plan {
            Some((params, inject, mut rng)) => {
                let (outcome, ()) = par::join(
                    move || {
                        let random = |r: &mut _| free.sample(r);
                        resampler.resample(particles, &params, inject, random, modes, &mut rng)
                    },
                    move || judge.judge(scan, tracking),
                );
                Some(outcome)
            }
            // Nothing to resample: the judge's own loops have the team.
            None => {
                judge.judge(scan, tracking);
                None
            }
        }
    }

    /// What the update did, into the estimate it returns.
    fn record(&mut self, rw: &Reweight, outcome: Option<ResampleOutcome>, beams: usize, rays: u64) {
        self.rays_cast += rays;
        let e = &mut self.last;
        e.updated = true;
        e.resampled = outcome.is_some();
        e.uniform_fallback = rw.uniform_fallback;
        e.ess = rw.ess;
        e.rays_cast = rays;
        e.beams_used = beams;
        e.injected = outcome.map_or(0, |o| o.injected);
        e.kld_bins = outcome.map_or(0, |o| o.bins);
        e.n_particles = self.particles.len();
    }

    /// Step 9: when the [`LostDetector`] says the fit stayed low, a fresh global set with
    /// [`LOST_GLOBAL_MASS`], the reported pose held until a compact cluster takes over.
    fn recover_if_lost(&mut self, odom: Pose2) {
        if !self.lost.lost() {
            return;
        }
        self.held = Some((self.last.pose, odom));
        let m = self.global_particle_count();
        self.add_global_set(m);
        self.lost.restart();
        let e = &mut self.last;
        e.injected += m;
        e.n_particles = self.particles.len();
    }

    /// Since a reset, while the best cluster is not compact (position standard deviation above
    /// [`RESET_HOLD_MAX_STDDEV`]): the pose before the reset carried by the odometry, instead of
    /// the mean of a cluster that spans the map. A reset never moves the estimate by itself;
    /// only a compact cluster elsewhere does.
    fn hold_through_reset(&mut self, odom: Pose2) {
        let Some((pose, at)) = self.held else { return };
        let sd = max_eigen_2x2(&self.last.covariance).sqrt();
        if sd <= RESET_HOLD_MAX_STDDEV {
            self.held = None;
        } else {
            self.last.pose = pose * self.centre.base_motion(at.between(&odom));
        }
    }

    /// Adds `m` particles uniform over the free cells holding [`LOST_GLOBAL_MASS`] of the
    /// probability mass (drawn chunk by chunk from streams of a new epoch, as an
    /// initialisation).
    fn add_global_set(&mut self, m: usize) {
        let first = self.particles.append_with_mass(m, LOST_GLOBAL_MASS);
        self.draw_from(first, fill_uniform);
    }

    /// The fit of `scan` (with the configured range limits) at `pose`, NaN without valid beams.
    fn scan_fit(&self, scan: &LaserScan, pose: Pose2) -> Result<f64> {
        let s = self.effective_scan(scan)?;
        Ok(self.fit.fit(s.as_ref().unwrap_or(scan), pose).unwrap_or(f64::NAN))
    }

    /// The update gate: `Some(estimate)` (the previous one carried forward by the odometry
    /// since that update, `updated == false`) when the odometry moved less than `update_min_d`
    /// and turned less than `update_min_a` and no update is forced; `None` when the filter
    /// should run.
    pub fn gate(&self, odom: Pose2) -> Option<Estimate> {
        let moved = self.odom_at_update.is_some_and(|prev| self.gate_policy.moved(&prev, &odom));
        if moved || self.force {
            return None;
        }
        let mut e = self.last;
        // Carry the last estimate forward by the odometry since that update: the pose a ROS
        // user reads through map → odom → base_link between filter updates. Without it the
        // estimate would lag the robot by up to `update_min_d`.
        if let Some(prev) = self.odom_at_update {
            let delta = self.centre.base_motion(prev.between(&odom));
            e.pose = e.pose * delta;
            e.mean = e.mean * delta;
            e.hypotheses.move_by(delta);
        }
        e.updated = false;
        e.resampled = false;
        e.rays_cast = 0;
        e.injected = 0;
        e.kld_bins = 0;
        e.uniform_fallback = false;
        Some(e)
    }

    /// Step 1 on its own: every particle through the motion step `step`.
    fn propagate(&mut self, step: &dyn DynMotionStep) {
        let (seed, epoch) = (self.params.seed, self.epoch);
        let (x, y, yaw) = self.particles.poses_mut();
        let job = move || {
            let chunks =
                x.par_chunks_mut(CHUNK).zip(y.par_chunks_mut(CHUNK)).zip(yaw.par_chunks_mut(CHUNK));
            par::for_each(chunks.enumerate(), |(c, ((x, y), yaw))| {
                move_chunk(step, (seed, epoch), c, x, y, yaw)
            })
        };
        self.runner.install(job)
    }

    /// The motion step from the odometry at the last update to `odom` (`None` on the first
    /// update after an initialisation, which moves nothing and re-anchors the odometry).
    fn motion_step(&self, odom: Pose2) -> Option<Box<dyn DynMotionStep>> {
        let step = self.odom_at_update.map(|prev| self.motion.condition_dyn(&prev, &odom))?;
        Some(self.centre.about_centre(step))
    }

    /// Step 2: the beams to evaluate, once per scan (the distance filter also looks at the
    /// belief), and the ray casts made to choose them.
    fn select(&self, scan: &LaserScan) -> Result<(Vec<usize>, u64)> {
        let keep_max = self.model.as_ref().is_some_and(|m| m.evaluates_max_range());
        let caster: Option<Arc<dyn RayCaster>> =
            self.caster.as_ref().map(|c| Arc::clone(c) as Arc<dyn RayCaster>);
        let poses = self.particles.poses();
        let weights = self.particles.weights();
        self.install(|| self.selector.select(scan, keep_max, poses, weights, caster.as_ref()))
    }

    /// Step 3: the log likelihoods, taken into the reweight's first pass (its per-chunk
    /// results, for [`ParticleSet::reweight_scales`]), and the ray casts made; with `step`,
    /// step 1 as well (the model's conditioning must not read the poses: it sees them before
    /// the motion). One loop over the chunks moves each chunk ([`move_chunk`], as
    /// [`propagate`](Self::propagate)), weighs it and takes it into the reweight while its
    /// numbers are in cache: the same bits as moving, then weighing, then
    /// [`ParticleSet::reweight`] of all the log likelihoods.
    fn weigh(
        &mut self,
        scan: &LaserScan,
        beams: &[usize],
        step: Option<&dyn DynMotionStep>,
        power: f64,
    ) -> (Vec<ChunkWeights>, u64) {
        let (seed, epoch) = (self.params.seed, self.epoch);
        let converged = self.last.converged;
        let Some(model) = self.model.as_deref() else {
            // Unreachable (ensure_model ran before): every likelihood 1.
            let (_, _, _, log_w, w) = self.particles.parts_mut();
            let ones = [0.0; CHUNK];
            let chunks = log_w.chunks_mut(CHUNK).zip(w.chunks_mut(CHUNK));
            return (chunks.map(|(lw, w)| reweight_chunk(lw, w, &ones[..w.len()])).collect(), 0);
        };
        let (x, y, yaw, log_w, w) = self.particles.parts_mut();
        let n = x.len();
        let (parts, rays) = self.runner.install(|| {
            let c = {
                let poses = PoseSlice { x: &*x, y: &*y, yaw: &*yaw };
                model.condition(scan, &UpdateContext { beams, poses, converged })
            };
            let chunks = (x.par_chunks_mut(CHUNK).zip(y.par_chunks_mut(CHUNK)))
                .zip(yaw.par_chunks_mut(CHUNK))
                .zip(log_w.par_chunks_mut(CHUNK).zip(w.par_chunks_mut(CHUNK)))
                .enumerate();
            let parts: Vec<ChunkWeights> =
                par::collect(chunks.map(|(k, (((x, y), yaw), (log_w, w)))| {
                    if let Some(step) = step {
                        move_chunk(step, (seed, epoch), k, x, y, yaw);
                    }
                    let mut ll = [0.0; CHUNK];
                    let ll = &mut ll[..w.len()];
                    c.log_likelihoods(PoseSlice { x: &*x, y: &*y, yaw: &*yaw }, ll);
                    if power != 1.0 {
                        ll.iter_mut().for_each(|l| *l *= power);
                    }
                    reweight_chunk(log_w, w, ll)
                }));
            (parts, c.rays_per_pose() * n as u64)
        });
        (parts, rays)
    }

    /// The power the scan likelihoods are raised to in this update: `tracking_power` while
    /// converged under amcl's rule, else 1.
    fn likelihood_power(&self) -> f64 {
        match self.combine {
            Combine::AmclCubicSum if self.last.converged => self.params.tracking_power,
            _ => 1.0,
        }
    }

    /// Step 4: the recovery averages (Thrun table 8.3 lines 7-10, in log space). With the
    /// product rule the scan log-likelihood grows with the number of beams, so it is taken per
    /// beam (the log geometric mean); otherwise one slightly worse scan would look like a
    /// kidnapping. amcl's rule is averaged as amcl averages it. A likelihood raised to
    /// `power` (`tracking_power`) is taken back to the likelihood's scale: the `power`-mean
    /// `(Σ w p^power)^(1/power)`, the plain mean's value for a tight cloud, so the averages do
    /// not jump when the filter converges or stops being converged.
    fn update_recovery(&mut self, rw: &Reweight, n_beams: usize, power: f64) {
        if !self.params.recovery_enabled() || rw.log_mean_likelihood.is_nan() {
            return;
        }
        let l = match self.combine {
            Combine::Product { .. } => rw.log_mean_likelihood / n_beams.max(1) as f64,
            Combine::AmclCubicSum => rw.log_mean_likelihood / power,
        };
        if l == f64::INFINITY {
            return;
        }
        // Exponential averages with their start-up bias removed: the k-th update uses the
        // rate max(α, 1/k), so each average is the plain mean of the likelihoods seen until
        // 1/α updates have passed, then the book's exponential average. Starting both at the
        // first l and averaging with α alone made a filter initialised on the right pose (a
        // high first l, before motion noise spreads the particles) keep w_slow above w_fast
        // for ~1/α_slow updates, injecting random particles all along until it lost the pose
        // (`tracking_from_a_known_pose_keeps_it`); starting at 0, as the book and amcl do,
        // blinds recovery for those ~1/α_slow updates instead.
        self.recovery_updates += 1;
        let k = self.recovery_updates as f64;
        let upd = |prev: Option<f64>, a: f64| match prev {
            None => l,
            Some(p) => {
                let a = a.max(1.0 / k);
                log_add_exp((1.0 - a).ln() + p, a.ln() + l)
            }
        };
        self.log_w_slow = Some(upd(self.log_w_slow, self.params.recovery_alpha_slow));
        self.log_w_fast = Some(upd(self.log_w_fast, self.params.recovery_alpha_fast));
    }

    /// Step 6: whether resampling is due (every `resample_interval` updates, and with
    /// `selective_resampling` only when ESS < `selective_resampling_threshold`·N), and if so its
    /// limits, the augmented-MCL injection probability and its random stream (resampling with
    /// KLD-sampling and injection, by [`Resampler::resample`]).
    fn resample_plan(&mut self, ess: f64) -> Option<(ResampleParams, f64, Xoshiro256PlusPlus)> {
        self.resample_count += 1;
        let n = self.particles.len();
        if !self.resampling.due(self.resample_count, ess, n) {
            return None;
        }
        let p = &self.params;
        // amcl restarts both averages after injecting (`pf->w_slow = pf->w_fast = 0`), which
        // makes it inject once per drop of the likelihood and then wait; Thrun's table 8.3
        // keeps them, so injection goes on while the short-term average stays below the
        // long-term one. We keep them, as the book does: a kidnapped robot is found in tens of
        // updates instead of by the luck of one injection.
        let inject = if self.params.recovery_enabled() {
            injection_probability(self.log_w_slow, self.log_w_fast)
        } else {
            0.0
        };
        let params = ResampleParams {
            min_particles: p.min_particles,
            // After a global initialisation the set is larger than max_particles; it may shrink
            // (KLD) but never grow back.
            max_particles: p.max_particles.max(n),
            err: p.pf_err,
            z: p.pf_z,
        };
        Some((params, inject, stream(p.seed, self.epoch, Stage::Resample, 0)))
    }

    /// The scan with `laser_min_range` / `laser_max_range` applied, or `None` when they change
    /// nothing.
    fn effective_scan(&self, scan: &LaserScan) -> Result<Option<LaserScan>> {
        let mut lo = scan.range_min();
        let mut hi = scan.range_max();
        if self.params.laser_min_range > 0.0 {
            lo = lo.max(self.params.laser_min_range);
        }
        if self.params.laser_max_range > 0.0 {
            hi = hi.min(self.params.laser_max_range);
        }
        if lo == scan.range_min() && hi == scan.range_max() {
            return Ok(None);
        }
        if hi <= lo {
            return Err(Error::config(
                "laser_max_range",
                format!("with the scan's limits the valid range interval is empty: [{lo}, {hi}]"),
            ));
        }
        LaserScan::new(
            scan.ranges().to_vec(),
            scan.angle_min(),
            scan.angle_increment(),
            lo,
            hi,
            scan.base_from_laser(),
        )
        .map(Some)
    }

    /// The particles (poses and weights).
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    /// The current estimate (as last returned by [`update`](Self::update), or after an
    /// initialisation).
    pub fn estimate(&self) -> Estimate {
        self.last
    }
    /// What the observation model has learnt from the scans
    /// ([`crate::sensor::ObservationModel::learnt`]); empty before the
    /// model is built (the first update) and for models that learn nothing.
    pub fn model_learnt(&self) -> Vec<(&'static str, f64)> {
        self.model.as_ref().map_or_else(Vec::new, |m| m.learnt())
    }

    /// What the filter has learnt from the scans: [`model_learnt`](Self::model_learnt), and
    /// once a window of updates has measured it, the odometry's centre of rotation
    /// (`odom_centre_x_m`, `odom_centre_y_m`: `base_link`'s position in the odometry's frame,
    /// [`odom_centre`](Self::odom_centre)).
    pub fn learnt(&self) -> Vec<(&'static str, f64)> {
        let mut out = self.model_learnt();
        let (c, windows) = self.odom_centre();
        if windows > 0 {
            out.extend([("odom_centre_x_m", c.x), ("odom_centre_y_m", c.y)]);
        }
        out
    }

    /// Ray casts made since construction.
    pub fn rays_cast(&self) -> u64 {
        self.rays_cast
    }
    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }
    /// The filter's own parameters (as configured).
    pub fn params(&self) -> &FilterParams {
        &self.params
    }
    /// The map.
    pub fn grid(&self) -> &Arc<OccupancyGrid> {
        &self.grid
    }
    /// The ray caster in use, if the model or the selector casts rays and it has been built.
    pub fn caster(&self) -> Option<&Arc<Caster>> {
        self.caster.as_ref()
    }
    /// The recovery averages `(w_slow, w_fast)` (per-beam geometric-mean likelihoods with the
    /// product rule), `None` until the first weighted update after a (re)start.
    pub fn recovery_averages(&self) -> Option<(f64, f64)> {
        Some((self.log_w_slow?.exp(), self.log_w_fast?.exp()))
    }
}

impl Estimate {
    /// The estimate before any update.
    fn initial() -> Self {
        Estimate {
            pose: Pose2::IDENTITY,
            covariance: [[0.0; 3]; 3],
            mean: Pose2::IDENTITY,
            updated: false,
            resampled: false,
            uniform_fallback: false,
            n_particles: 0,
            converged: false,
            hypotheses: Hypotheses::default(),
            ess: 0.0,
            rays_cast: 0,
            beams_used: 0,
            injected: 0,
            n_clusters: 0,
            cluster_weight: 0.0,
            kld_bins: 0,
            fit: f64::NAN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ConfigValue;
    use crate::sim::{simulate, Path, SimConfig, World};

    /// A model that says its conditioning reads the particles (and does not): the filter then
    /// moves, selects and weighs in three passes instead of one.
    struct ReadsPoses(Arc<dyn ObservationModel>);

    impl ObservationModel for ReadsPoses {
        fn evaluates_max_range(&self) -> bool {
            self.0.evaluates_max_range()
        }
        fn condition<'a>(
            &'a self,
            scan: &'a LaserScan,
            ctx: &UpdateContext<'_>,
        ) -> Box<dyn crate::sensor::ConditionedModel + 'a> {
            self.0.condition(scan, ctx)
        }
        fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
            self.0.beam_likelihoods(scan, map_from_base)
        }
        fn observe_estimate(&self, scan: &LaserScan, map_from_base: Pose2) {
            self.0.observe_estimate(scan, map_from_base)
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Moving and weighing each chunk in one pass gives the bits of the three passes (move
    /// all, select, weigh all), for both models, at 1 and 2 threads.
    #[test]
    fn moving_and_weighing_in_one_pass_gives_the_bits_of_three() {
        let world = World::builtin("paper-static").unwrap();
        let path = Path::builtin("figure8", &world).unwrap();
        let log = simulate(&world, &path, &SimConfig::default(), 4.0, 3).unwrap();
        let map = Arc::new(log.map.clone());
        for (model, threads) in [("likelihood_field", 1), ("likelihood_field", 2), ("beam", 2)] {
            let config = || {
                let pairs: Vec<(&str, ConfigValue)> = vec![
                    ("laser_model_type", model.into()),
                    ("raycast_method", "bresenham".into()),
                    ("min_particles", ConfigValue::Int(700)),
                    ("max_particles", ConfigValue::Int(1500)),
                    ("threads", ConfigValue::Int(threads)),
                    ("seed", ConfigValue::Int(5)),
                ];
                Config::from_pairs(pairs).unwrap().0
            };
            let cov = [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.02]];
            let (mut one, mut three) = (
                Mcl::new(Arc::clone(&map), config()).unwrap(),
                Mcl::new(Arc::clone(&map), config()).unwrap(),
            );
            for m in [&mut one, &mut three] {
                m.init_pose(log.true_poses[0], cov).unwrap();
                m.update(log.odom_poses[0], &log.scan(0).unwrap()).unwrap();
            }
            let inner = three.model.take().unwrap();
            assert!(!inner.condition_reads_poses(), "{model}");
            three.model = Some(Arc::new(ReadsPoses(inner)));
            let mut updated = 0;
            for i in 1..log.len() {
                let scan = log.scan(i).unwrap();
                let (a, b) = (
                    one.update(log.odom_poses[i], &scan).unwrap(),
                    three.update(log.odom_poses[i], &scan).unwrap(),
                );
                assert_eq!(a, b, "{model} at {threads} threads, scan {i}");
                updated += usize::from(a.updated);
            }
            assert!(updated > 10, "{model}: {updated} updates");
            let (p, q) = (one.particles(), three.particles());
            for (u, v) in [
                (p.x(), q.x()),
                (p.y(), q.y()),
                (p.yaw(), q.yaw()),
                (p.log_weights(), q.log_weights()),
            ] {
                assert_eq!(bits(u), bits(v), "{model} at {threads} threads");
            }
        }
    }
}
