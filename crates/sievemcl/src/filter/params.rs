//! The filter's own parameters: particle counts, KLD-sampling, update gating, resampling,
//! recovery, the model choices, laser limits, combination rule, ray casting, seed and threads.

use crate::config::{Group, Key};
use crate::error::{Error, Result};
use crate::params;

/// The observation model names of the registry, as `laser_model_type` choices.
fn laser_model_choices() -> Vec<(&'static str, &'static [&'static str])> {
    crate::sensor::registry::MODELS.iter().map(|m| (m.name, m.aliases)).collect()
}

/// The motion model names of the registry, as `robot_model_type` choices.
fn motion_model_choices() -> Vec<(&'static str, &'static [&'static str])> {
    crate::motion::registry::MODELS.iter().map(|m| (m.name, m.aliases)).collect()
}

/// Default of `global_particles_per_m2` [1/m²]: one particle for every pose the sensor model
/// can tell apart. With the likelihood field's `sigma_hit` of 0.2 m, a particle within ±0.2 m
/// and ±0.1 rad of the truth (an end point 2 m away moves by 0.2 m) puts its end points near
/// the surfaces the scan hit; that basin is 0.4 m × 0.4 m × 0.2 rad, 196 of them per m² over a
/// full turn. Motion and resampling carry particles into a basin over the first updates, so
/// fewer suffice: 50/m² found the pose in every Wean Hall run as well (a margin of 4). Wean
/// Hall's 485 m² get 97 000 particles, whose first updates take about 50 ms on one core before
/// KLD-sampling shrinks the set.
pub const GLOBAL_PARTICLES_PER_M2: f64 = 200.0;
/// Default of `global_max_particles` [-]: the memory bound. The filter holds about 150 bytes per
/// particle (poses, weights, resampling and clustering scratch), so 500 000 particles are about
/// 75 MB, and an update of them about 1 s on one core. Maps with more than 2500 m² of free
/// space get this many, at a lower density (a 5000 m² floor: 100/m²).
pub const GLOBAL_MAX_PARTICLES: usize = 500_000;
/// Default of `recovery_fit_threshold` [-]: lost when, over the last 10 updates, fewer than half
/// of the end points lay within 0.2 m of the map's surfaces on average. At the right pose the fit
/// is above 0.6 on 99 % of the Wean Hall scans and 99.9 % of the simulator's (whose rooms hold 8
/// unmapped obstacles); after a 5 m kidnapping it falls to 0.2–0.5.
pub const RECOVERY_FIT_THRESHOLD: f64 = 0.5;

/// Most particles [-]: ~110 bytes of filter state each (poses, weights, log-likelihoods,
/// resampling buffers), so 10⁷ particles is about 1.1 GB. Larger counts are refused with the
/// memory they would need rather than aborting on a failed allocation.
pub const MAX_PARTICLES: usize = 10_000_000;

/// Bytes of filter state per particle (see [`MAX_PARTICLES`]).
pub const BYTES_PER_PARTICLE: u64 = 110;

fn check_filter(p: &FilterParams) -> Result<()> {
    if p.max_particles > MAX_PARTICLES {
        let gb = p.max_particles as f64 * BYTES_PER_PARTICLE as f64 / 1e9;
        return Err(Error::config_value(
            "max_particles",
            format!(
                "{} particles would need about {gb:.1} GB of filter state ({BYTES_PER_PARTICLE} \
                 bytes each); at most {MAX_PARTICLES}",
                p.max_particles
            ),
            p.max_particles.to_string(),
        ));
    }
    if p.max_particles < p.min_particles {
        return Err(Error::config_value(
            "max_particles",
            format!("must be >= min_particles ({}), got {}", p.min_particles, p.max_particles),
            p.max_particles.to_string(),
        ));
    }
    if p.global_max_particles < p.max_particles {
        return Err(Error::config_value(
            "global_max_particles",
            format!(
                "must be >= max_particles ({}), got {}",
                p.max_particles, p.global_max_particles
            ),
            p.global_max_particles.to_string(),
        ));
    }
    if p.recovery_fit_threshold >= 1.0 {
        return Err(Error::config_value(
            "recovery_fit_threshold",
            format!("must be in [0, 1), got {}", p.recovery_fit_threshold),
            p.recovery_fit_threshold.to_string(),
        ));
    }
    let (s, f) = (p.recovery_alpha_slow, p.recovery_alpha_fast);
    if (s > 0.0 || f > 0.0) && !(s > 0.0 && s < f) {
        return Err(Error::config(
            "recovery_alpha_fast",
            format!(
                "recovery needs 0 < recovery_alpha_slow < recovery_alpha_fast (both 0 turns it \
                 off), got slow {s}, fast {f}"
            ),
        ));
    }
    if p.laser_min_range > 0.0 && p.laser_max_range > 0.0 && p.laser_min_range >= p.laser_max_range
    {
        return Err(Error::config_value(
            "laser_max_range",
            format!("must be > laser_min_range ({}), got {}", p.laser_min_range, p.laser_max_range),
            p.laser_max_range.to_string(),
        ));
    }
    Ok(())
}

params! {
    /// The filter's own parameters (nav2_amcl names). Defaults are nav2_amcl's, with the
    /// deliberate exceptions marked in each key's `nav2` default and explained in
    /// `docs/config.md`.
    pub struct FilterParams {
        check = check_filter;
        /// Fewest particles after resampling. Where the scans do not pin the pose down (along a
        /// corridor) the cloud's mean wanders by about σ/√N per resampling (σ its spread,
        /// 0.3–0.4 m there); over the ~100 resamplings of 10 m of corridor at one update per
        /// 5 cm that is σ·√(100/N): 0.18 m with nav2's 500, 0.09 m with 2000. An update of 2000
        /// particles costs about 1 ms on one core, far below a scan period.
        min_particles: usize = 2000
            => Key::new("min_particles").ros1("100").nav2("500").closed(1.0, 2147483647.0)
                .group(Group::Filter),
        /// Most particles while tracking (ROS 1's default; nav2's is 2000): the cap of
        /// KLD-sampling, and the count of `init_pose`; a global initialisation starts larger
        /// (`global_particles_per_m2`) and shrinks to it. Equal to `min_particles` turns
        /// KLD-sampling off. At most 10⁷ (about 1.1 GB of filter state).
        max_particles: usize = 5000
            => Key::new("max_particles").ros1("5000").nav2("2000").closed(1.0, 2147483647.0)
                .also(">= min_particles").group(Group::Filter),
        /// KLD-sampling ε: bound on the KL divergence.
        pf_err: f64 = 0.05
            => Key::new("pf_err").aliases(&["kld_err"]).ros1_named("kld_err", "0.01")
                .open(0.0, 1.0).group(Group::Filter),
        /// KLD-sampling upper standard-normal quantile z₁₋δ (δ ≈ 0.0013 at 3.0). amcl's 0.99 is
        /// accepted and used as amcl uses it, as the quantile itself (fewer particles).
        pf_z: f64 = 3.0
            => Key::new("pf_z").aliases(&["kld_z"]).ros1_named("kld_z", "0.99").nav2("0.99")
                .above(0.0).group(Group::Filter),
        /// Odometry translation since the last filter update that triggers the next one
        /// (Euclidean; amcl compares |dx| and |dy| separately). nav2's 0.25 m saves
        /// computation a 2000-particle update no longer needs (1 ms); every update is a scan's
        /// worth of evidence, and the odometry model's variance grows with the square of each
        /// step, so five 5 cm updates diffuse the particles a fifth as much as one of 25 cm.
        /// Below about one cell of a typical map (0.05 m) a new scan adds little that the last
        /// one did not, and a standing robot must not re-weight with the same scan over and
        /// over, so the gate stays.
        update_min_d: f64 = 0.05
            => Key::new("update_min_d").ros1("0.2").nav2("0.25").unit("m").at_least(0.0)
                .group(Group::Filter),
        /// Odometry rotation that triggers a filter update: turning by it moves an end point
        /// 1 m away by one 0.05 m cell, as `update_min_d` does.
        update_min_a: f64 = 0.05
            => Key::new("update_min_a").ros1("π/6").nav2("0.2").unit("rad").at_least(0.0)
                .group(Group::Filter),
        /// Resample every this many filter updates.
        resample_interval: usize = 1
            => Key::new("resample_interval").ros1("2").unit("updates")
                .closed(1.0, u32::MAX as f64).group(Group::Filter),
        /// Resample only when the effective sample size is below
        /// `selective_resampling_threshold` times N (nav2 has no such key). With an update every
        /// 5 cm most updates change the weights little, and resampling them anyway only adds
        /// noise that kills minority hypotheses before the scans have judged them (measured on
        /// Wean Hall: the converged flag is right earlier, see `docs/config.md`).
        selective_resampling: bool = true
            => Key::new("selective_resampling").ros1("false").nav2("— (off)")
                .group(Group::Filter),
        /// With `selective_resampling`: resample when the effective sample size falls below this
        /// share of the particle count (ROS 1's fixed N/2).
        selective_resampling_threshold: f64 = 0.5
            => Key::new("selective_resampling_threshold").above(0.0).at_most(1.0)
                .group(Group::Filter),
        /// Global localization: particles per m² of free space, heading uniform (amcl and nav2
        /// spread `max_particles` whatever the map's size). The initial set has
        /// ⌈`global_particles_per_m2` · free area⌉ particles, at least `max_particles` and at
        /// most `global_max_particles`; KLD-sampling then shrinks it (the resampling cap is the
        /// larger of `max_particles` and the current count, so the set never grows back). A
        /// fixed count (`min_particles == max_particles`) keeps `max_particles` here too, as
        /// amcl. The default is one particle for every pose basin the sensor model resolves
        /// (`GLOBAL_PARTICLES_PER_M2` in `filter/params.rs` explains it).
        global_particles_per_m2: f64 = GLOBAL_PARTICLES_PER_M2
            => Key::new("global_particles_per_m2").unit("1/m²").above(0.0).group(Group::Filter),
        /// Global localization: most particles of the initial set (the memory bound: about
        /// 150 bytes each); on a map whose free area asks for more, the density is lower.
        global_max_particles: usize = GLOBAL_MAX_PARTICLES
            => Key::new("global_max_particles").closed(1.0, MAX_PARTICLES as f64)
                .also(">= max_particles").group(Group::Filter),
        /// Augmented MCL long-term likelihood average rate; 0 together with
        /// `recovery_alpha_fast` 0 turns augmented MCL off (the default, as nav2 and ROS 1). It
        /// injects random particles whenever the short-term likelihood average drops below the
        /// long-term one, which happens whenever the robot drives from a well-mapped stretch
        /// into a cluttered one: with 0.001 / 0.1 it threw a well-localized filter 27 m across
        /// Wean Hall. Recovery is `recovery_fit_threshold`'s.
        recovery_alpha_slow: f64 = 0.0
            => Key::new("recovery_alpha_slow").ros1("0").closed(0.0, 1.0)
                .also("0 < slow < fast when on").group(Group::Filter),
        /// Augmented MCL short-term likelihood average rate.
        recovery_alpha_fast: f64 = 0.0
            => Key::new("recovery_alpha_fast").ros1("0").closed(0.0, 1.0)
                .group(Group::Filter),
        /// Recovery by global re-initialisation (ours; nav2 and ROS 1 have none, their recovery
        /// is augmented MCL): when the estimate's scan fit, averaged over the last 10 updates of
        /// a tracking-size set, is below this, a fresh global set of `global_particles_per_m2`
        /// is added with half the probability mass (`filter/global.rs`). 0 turns it off.
        recovery_fit_threshold: f64 = RECOVERY_FIT_THRESHOLD
            => Key::new("recovery_fit_threshold").closed(0.0, 1.0).group(Group::Filter),
        /// While the filter is converged, the scan likelihood of amcl's rule (`combine`
        /// `amcl`, the default models' `auto`) is raised to this power (ours; 1 is amcl
        /// throughout). amcl's `1 + Σ p³` is nearly flat near its peak: its curvature is that
        /// of the independent-beam product tempered to about 1/20 with 60 beams, far flatter
        /// than the beams' correlation asks for, and the heading wanders while tracking
        /// (docs/real_data.md). Global localization keeps the flat rule, which lets distinct
        /// hypotheses live until the scans tell them apart. `docs/config.md` has what 1, 2 and
        /// 4 do on the shared real logs; the product rule has `temper` instead.
        tracking_power: f64 = 4.0
            => Key::new("tracking_power").closed(1.0, 100.0)
                .group(Group::Observation),
        /// How far the odometry's centre of rotation may lie from `base_link`'s origin, a
        /// priori (ours; amcl takes the odometry for `base_link`'s own motion: 0). The filter
        /// learns the centre from windows of converged updates, the estimates' motions against
        /// the odometry's (`filter/centre.rs`), with `base_link`'s origin as the prior of this
        /// standard deviation, so that a `base_link` put off the wheels' axis (at the laser,
        /// as in logs converted from CARMEN) is not dragged sideways through every turn. 0
        /// turns it off.
        odom_centre_std: f64 = 0.1
            => Key::new("odom_centre_std").unit("m").closed(0.0, 1.0).group(Group::Motion),
        /// The odometry motion model (see the table of motion models).
        robot_model_type: String = "diff-corrected".to_string()
            => Key::new("robot_model_type").aliases(&["odom_model_type"])
                .ros1_named("odom_model_type", "diff").choices(motion_model_choices)
                .group(Group::Motion),
        /// The observation model.
        laser_model_type: String = "likelihood_field".to_string()
            => Key::new("laser_model_type").ros1("likelihood_field")
                .choices(laser_model_choices).group(Group::Observation),
        /// Readings below max(this, the scan's `range_min`) are invalid; ≤ 0 uses the scan's.
        laser_min_range: f64 = -1.0
            => Key::new("laser_min_range").ros1("-1").unit("m").group(Group::Observation),
        /// Readings at or beyond min(this, the scan's `range_max`) are max-range; ≤ 0 uses the
        /// scan's. Also the range ray casters are built for.
        laser_max_range: f64 = 100.0
            => Key::new("laser_max_range").ros1("-1").unit("m").group(Group::Observation),
        /// Seed of every random stream.
        seed: u64 = 0
            => Key::new("seed").group(Group::Runtime),
        /// Threads an update runs on: the calling thread and `threads − 1` helpers of the
        /// filter's own; 1 = the calling thread alone; 0 = measured: the calling thread alone
        /// or one per core (at most 8), whichever recent updates ran faster, probed again
        /// every 1000 updates and when the side in use slows. Results are bit-identical at any
        /// count.
        threads: usize = 0
            => Key::new("threads").unit("threads").closed(0.0, 1024.0).group(Group::Runtime),
    }
}

impl FilterParams {
    /// Whether augmented-MCL recovery is on (`recovery_alpha_slow > 0`).
    pub fn recovery_enabled(&self) -> bool {
        self.recovery_alpha_slow > 0.0
    }
}
