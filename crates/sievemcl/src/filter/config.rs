//! The one validated configuration of the filter, built from key/value pairs with ROS 1 amcl and
//! nav2_amcl parameter names.
//!
//! Defaults are nav2_amcl's, with deliberate exceptions, each documented on its field and in
//! `docs/config.md`: `pf_z` is 3.0 (a real standard-normal quantile; amcl's 0.99 is accepted and
//! used as amcl uses it); the beam model's mixture weights default to values that sum to 1; and,
//! chosen from what the filter costs and what real logs need (issue 11, measured on the Wean
//! Hall logs and in the simulator): 2000 to 5000 particles, an update every 5 cm / 0.05 rad,
//! selective resampling, a global initialisation sized to the map's free area, and recovery by
//! fit-gated global re-initialisation instead of augmented MCL (whose averages stay at nav2's
//! 0, off).

use std::collections::HashMap;
use std::fmt;

use crate::error::{Error, Result};
use crate::raycast::RayCastMethod;
use crate::sensor::BeamSelection;

/// A parameter value as read from a parameter file or a keyword argument.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigValue {
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A floating-point number.
    Float(f64),
    /// A string.
    Str(String),
}

impl fmt::Display for ConfigValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigValue::Bool(b) => write!(f, "{b}"),
            ConfigValue::Int(i) => write!(f, "{i}"),
            ConfigValue::Float(x) => write!(f, "{x}"),
            ConfigValue::Str(s) => write!(f, "{s:?}"),
        }
    }
}

impl From<bool> for ConfigValue {
    fn from(v: bool) -> Self {
        ConfigValue::Bool(v)
    }
}
impl From<i64> for ConfigValue {
    fn from(v: i64) -> Self {
        ConfigValue::Int(v)
    }
}
impl From<f64> for ConfigValue {
    fn from(v: f64) -> Self {
        ConfigValue::Float(v)
    }
}
impl From<&str> for ConfigValue {
    fn from(v: &str) -> Self {
        ConfigValue::Str(v.to_string())
    }
}

/// The odometry motion model (`robot_model_type`; ROS 1 `odom_model_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionModelType {
    /// ROS 1 `diff`: differential drive, variance used as std-dev (amcl's original bug).
    Diff,
    /// `diff-corrected` (ROS 1) = `nav2_amcl::DifferentialMotionModel`: Thrun table 5.6.
    DiffCorrected,
    /// ROS 1 `omni`: omnidirectional, ROS 1 alpha layout, variance used as std-dev.
    Omni,
    /// ROS 1 `omni-corrected`: omnidirectional, ROS 1 alpha layout.
    OmniCorrected,
    /// `nav2_amcl::OmniMotionModel`: omnidirectional, nav2 alpha layout.
    OmniNav2,
    /// `stationary`: odometry ignored, Gaussian diffusion (beluga's stationary model).
    Stationary,
}

impl MotionModelType {
    /// The canonical name (what [`Config::get`] returns).
    pub fn name(self) -> &'static str {
        match self {
            MotionModelType::Diff => "diff",
            MotionModelType::DiffCorrected => "diff-corrected",
            MotionModelType::Omni => "omni",
            MotionModelType::OmniCorrected => "omni-corrected",
            MotionModelType::OmniNav2 => "nav2_amcl::OmniMotionModel",
            MotionModelType::Stationary => "stationary",
        }
    }

    /// Parses ROS 1 and nav2 names (`diff`, `diff-corrected`, `omni`, `omni-corrected`,
    /// `nav2_amcl::DifferentialMotionModel`, `nav2_amcl::OmniMotionModel`, `stationary`;
    /// also `differential`/`omnidirectional` for the nav2 models).
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "diff" => MotionModelType::Diff,
            "diff-corrected" | "nav2_amcl::DifferentialMotionModel" | "differential" => {
                MotionModelType::DiffCorrected
            }
            "omni" => MotionModelType::Omni,
            "omni-corrected" => MotionModelType::OmniCorrected,
            "nav2_amcl::OmniMotionModel" | "omnidirectional" => MotionModelType::OmniNav2,
            "stationary" => MotionModelType::Stationary,
            _ => return None,
        })
    }
}

/// The observation model (`laser_model_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LaserModelType {
    /// `beam`: the beam model (Probabilistic Robotics 6.3, NOTES §2), ray casting.
    Beam,
    /// `likelihood_field`: Thrun table 6.3.
    LikelihoodField,
    /// `likelihood_field_prob`: amcl's product likelihood field with beam skipping.
    LikelihoodFieldProb,
}

impl LaserModelType {
    /// The name as in ROS.
    pub fn name(self) -> &'static str {
        match self {
            LaserModelType::Beam => "beam",
            LaserModelType::LikelihoodField => "likelihood_field",
            LaserModelType::LikelihoodFieldProb => "likelihood_field_prob",
        }
    }
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "beam" => LaserModelType::Beam,
            "likelihood_field" => LaserModelType::LikelihoodField,
            "likelihood_field_prob" => LaserModelType::LikelihoodFieldProb,
            _ => return None,
        })
    }
}

/// How per-beam likelihoods are combined (`combine`, ours).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CombineRule {
    /// What nav2_amcl does for the chosen model: amcl's `1 + Σ p³` for `beam` and
    /// `likelihood_field`, the product for `likelihood_field_prob`.
    Auto,
    /// `Σ ln p` (times `temper`): the paper's eqs. 10-13.
    Product,
    /// amcl's `1 + Σ p³`.
    Amcl,
}

impl CombineRule {
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            CombineRule::Auto => "auto",
            CombineRule::Product => "product",
            CombineRule::Amcl => "amcl",
        }
    }
}

/// The beam selectors accepted by `beam_selection`; all but `distance_filter` are
/// [`BeamSelection::from_name`]'s.
pub const BEAM_SELECTIONS: &[&str] =
    &["all", "stride", "stride_ceil", "sieve", "stride_sieve", "sieve_cap", "distance_filter"];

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

/// The filter's configuration. Field names are nav2_amcl's parameter names; every numeric field
/// documents its unit, default and valid range. Build it from pairs with [`Config::from_pairs`]
/// (which accepts the ROS 1 spellings too) or as a struct literal over [`Config::default`], then
/// [`Config::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    // --- particle filter --------------------------------------------------------------------
    /// Fewest particles [-], ≥ 1. Default **2000** (nav2: 500; ROS 1: 100). Where the scans do
    /// not pin the pose down (along a corridor), the cloud's mean wanders by about σ/√N per
    /// resampling (σ its spread, 0.3–0.4 m there); over the ~100 resamplings of 10 m of corridor
    /// at one update per 5 cm that is σ·√(100/N): 0.18 m with nav2's 500, 0.09 m with 2000. An
    /// update of 2000 particles costs about 1 ms on one core, far below a scan period.
    pub min_particles: usize,
    /// Most particles [-], ≥ `min_particles`. Default **5000** (ROS 1's; nav2: 2000). Equal to
    /// `min_particles` turns KLD-sampling off. The cap of KLD-sampling while tracking; a global
    /// initialisation starts larger (`global_particles_per_m2`) and shrinks to it.
    pub max_particles: usize,
    /// KLD-sampling ε: bound on the KL divergence [-], in (0, 1). Default 0.05 (nav2 `pf_err`;
    /// ROS 1 `kld_err`, 0.01).
    pub pf_err: f64,
    /// KLD-sampling upper standard-normal quantile z₁₋δ [-], finite, > 0. Default **3.0**
    /// (δ ≈ 0.0013). nav2 `pf_z` / ROS 1 `kld_z` default to 0.99, which amcl also uses directly
    /// as z (not as the probability 1 − δ, whose quantile would be 2.33); such files are accepted
    /// and mean the same as in amcl (z = 0.99, fewer particles).
    pub pf_z: f64,
    /// Translation [m] of the odometry since the last filter update that triggers the next one,
    /// ≥ 0 (Euclidean; amcl compares |dx| and |dy| separately). Default **0.05** (nav2: 0.25;
    /// ROS 1: 0.2). nav2's gate saves computation a 2000-particle update no longer needs (1 ms);
    /// every update is a scan's worth of evidence, and the odometry model's variance grows with
    /// the square of each step, so five 5 cm updates diffuse the particles a fifth as much as one
    /// of 25 cm. Below about one cell of a typical map (0.05 m) a new scan adds little that the
    /// last one did not, and a standing robot must not re-weight with the same scan over and
    /// over, so the gate stays.
    pub update_min_d: f64,
    /// Rotation [rad] that triggers an update, ≥ 0. Default **0.05** (nav2: 0.2; ROS 1: π/6):
    /// turning by it moves an end point 1 m away by one 0.05 m cell, as `update_min_d` does.
    pub update_min_a: f64,
    /// Resample every this many filter updates [-], ≥ 1. Default 1 (nav2; ROS 1: 2).
    pub resample_interval: usize,
    /// Resample only when the effective sample size is below `selective_resampling_threshold`
    /// times N (ROS 1 `selective_resampling`, default false; nav2 has none). Default **true**:
    /// with an update every 5 cm, most updates change the weights little, and resampling them
    /// anyway only adds noise that kills minority hypotheses before the scans have judged them
    /// (measured on Wean Hall: the converged flag is right earlier, see `docs/config.md`).
    pub selective_resampling: bool,
    /// With `selective_resampling`: resample when the effective sample size falls below this
    /// share of the particle count [-], in (0, 1]. Default 0.5 (ROS 1's fixed N/2; nav2: —).
    pub selective_resampling_threshold: f64,
    /// Global localization: particles per m² of free space [1/m²], > 0, heading uniform
    /// (ours; amcl and nav2 spread `max_particles` whatever the map's size). The initial set
    /// has `⌈global_particles_per_m2 · free area⌉` particles, at least `max_particles` and at
    /// most `global_max_particles`; KLD-sampling then shrinks it (the resampling cap is the
    /// larger of `max_particles` and the current count, so the set never grows back). A fixed
    /// count (`min_particles == max_particles`) keeps `max_particles` here too, as amcl.
    /// Default see [`GLOBAL_PARTICLES_PER_M2`].
    pub global_particles_per_m2: f64,
    /// Global localization: most particles of the initial set [-], ≥ `max_particles` (ours).
    /// On a map whose free area asks for more, the density is lower. Default see
    /// [`GLOBAL_MAX_PARTICLES`].
    pub global_max_particles: usize,
    /// Augmented MCL long-term averaging rate [-], in [0, 1). Default 0 (nav2 and ROS 1: 0,
    /// augmented MCL off). 0 together with `recovery_alpha_fast` 0 turns it off. It injects
    /// random particles whenever the short-term likelihood average drops below the long-term
    /// one, which happens whenever the robot drives from a well-mapped stretch into a cluttered
    /// one: with 0.001 / 0.1 it threw a well-localized filter 27 m across Wean Hall. Recovery
    /// is `recovery_fit_threshold`'s.
    pub recovery_alpha_slow: f64,
    /// Augmented MCL short-term averaging rate [-], in (`recovery_alpha_slow`, 1]. Default 0
    /// (nav2 and ROS 1: 0).
    pub recovery_alpha_fast: f64,
    /// Recovery by global re-initialisation (ours; nav2 and ROS 1 have none, their recovery is
    /// augmented MCL): when the estimate's scan fit, averaged over the last 10 updates of a
    /// tracking-size set, is below this [-], in [0, 1), a fresh global set of
    /// `global_particles_per_m2` is added to the particles with half the probability mass (see
    /// `filter::global`). 0 turns it off. Default see [`RECOVERY_FIT_THRESHOLD`].
    pub recovery_fit_threshold: f64,
    // --- motion -----------------------------------------------------------------------------
    /// The motion model. Default `diff-corrected` (= nav2's
    /// `nav2_amcl::DifferentialMotionModel`; ROS 1 `odom_model_type` default `diff`).
    pub robot_model_type: MotionModelType,
    /// Motion noise α1..α5 [-] (units per model, see [`crate::motion`]), each ≥ 0. Default 0.2
    /// each (nav2 `alpha1..5`; ROS 1 `odom_alpha1..5`).
    pub alphas: [f64; 5],
    /// Diffusion std-dev of the stationary model along x and y [m], ≥ 0. Default 0.02 (ours).
    pub stationary_translation_stddev: f64,
    /// Diffusion std-dev of the stationary model in yaw [rad], ≥ 0. Default 0.02 (ours).
    pub stationary_rotation_stddev: f64,
    // --- observation ------------------------------------------------------------------------
    /// The observation model. Default `likelihood_field`.
    pub laser_model_type: LaserModelType,
    /// Readings shorter than this are invalid [m]; ≤ 0 uses the scan's `range_min` only, else
    /// the larger of the two. Default −1 (nav2, ROS 1).
    pub laser_min_range: f64,
    /// Readings at or beyond this are max-range [m]; ≤ 0 uses the scan's `range_max` only, else
    /// the smaller of the two. Default 100 (nav2; ROS 1: −1).
    pub laser_max_range: f64,
    /// Beams kept by the `stride` selectors [-], ≥ 2. Default 60 (nav2; ROS 1
    /// `laser_max_beams`, 30).
    pub max_beams: usize,
    /// Hit weight [-], in [0, 1]. `None`: 0.5 for the likelihood fields (nav2), 0.8 for the beam
    /// model (nav2's 0.5/0.05/0.05/0.5 do not sum to 1, which the beam model requires).
    pub z_hit: Option<f64>,
    /// Short weight [-], in [0, 1]. `None`: 0.05 (nav2), 0.1 for the beam model.
    pub z_short: Option<f64>,
    /// Max-range weight [-], in [0, 1]. `None`: 0.05 (nav2).
    pub z_max: Option<f64>,
    /// Random weight [-], in [0, 1]. `None`: 0.5 for the likelihood fields (nav2), 0.05 for the
    /// beam model.
    pub z_rand: Option<f64>,
    /// Std-dev of the hit Gaussian [m], > 0. Default 0.2.
    pub sigma_hit: f64,
    /// Rate of the short exponential [1/m], > 0. Default 0.1.
    pub lambda_short: f64,
    /// Likelihood field distance truncation [m], > 0. Default 2.0.
    pub laser_likelihood_max_dist: f64,
    /// amcl's beam skipping (likelihood_field_prob only). Default false.
    pub do_beamskip: bool,
    /// Beam skipping: distance [m] within which an end point agrees with the map, > 0.
    /// Default 0.5.
    pub beam_skip_distance: f64,
    /// Beam skipping: share of particles that must agree [-], in [0, 1]. Default 0.3.
    pub beam_skip_threshold: f64,
    /// Beam skipping: share of skipped beams at which all are used again [-], in [0, 1].
    /// Default 0.9.
    pub beam_skip_error_threshold: f64,
    /// Beam selection (ours): one of [`BEAM_SELECTIONS`]. Default `stride` (amcl's `max_beams`
    /// rule; for `likelihood_field_prob` amcl's ceiling variant, as amcl).
    pub beam_selection: String,
    /// Sieve distance d [m] (paper eq. 13), ≥ 0; used by the sieve selectors. Default 0.7 (the
    /// paper's best trade-off).
    pub sieve_distance: f64,
    /// Distance filter threshold γ [-], in (0, 1) (Fox, Burgard, Thrun 1999). Default 0.99.
    pub distance_filter_gamma: f64,
    /// Combination of beam likelihoods (ours). Default `auto` (nav2's behaviour).
    pub combine: CombineRule,
    /// Tempering exponent of the product rule [-], > 0. Default 1.
    pub temper: f64,
    /// Ray casting method of the beam model and the distance filter (ours). Default `exact`.
    pub raycast_method: RayCastMethod,
    // --- runtime ----------------------------------------------------------------------------
    /// Seed of every random stream (ours). Default 0.
    pub seed: u64,
    /// Worker threads [-], 0 = all cores (ours). Results do not depend on it. Default 0.
    pub threads: usize,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            min_particles: 2000,
            max_particles: 5000,
            pf_err: 0.05,
            pf_z: 3.0,
            update_min_d: 0.05,
            update_min_a: 0.05,
            resample_interval: 1,
            selective_resampling: true,
            selective_resampling_threshold: 0.5,
            global_particles_per_m2: GLOBAL_PARTICLES_PER_M2,
            global_max_particles: GLOBAL_MAX_PARTICLES,
            recovery_alpha_slow: 0.0,
            recovery_alpha_fast: 0.0,
            recovery_fit_threshold: RECOVERY_FIT_THRESHOLD,
            robot_model_type: MotionModelType::DiffCorrected,
            alphas: [0.2; 5],
            stationary_translation_stddev: 0.02,
            stationary_rotation_stddev: 0.02,
            laser_model_type: LaserModelType::LikelihoodField,
            laser_min_range: -1.0,
            laser_max_range: 100.0,
            max_beams: 60,
            z_hit: None,
            z_short: None,
            z_max: None,
            z_rand: None,
            sigma_hit: 0.2,
            lambda_short: 0.1,
            laser_likelihood_max_dist: 2.0,
            do_beamskip: false,
            beam_skip_distance: 0.5,
            beam_skip_threshold: 0.3,
            beam_skip_error_threshold: 0.9,
            beam_selection: "stride".to_string(),
            sieve_distance: 0.7,
            distance_filter_gamma: 0.99,
            combine: CombineRule::Auto,
            temper: 1.0,
            raycast_method: RayCastMethod::Exact,
            seed: 0,
            threads: 0,
        }
    }
}

/// Canonical keys (nav2 names, then ours) and their other accepted spellings (ROS 1).
pub const KEYS: &[(&str, &[&str])] = &[
    ("min_particles", &[]),
    ("max_particles", &[]),
    ("pf_err", &["kld_err"]),
    ("pf_z", &["kld_z"]),
    ("update_min_d", &[]),
    ("update_min_a", &[]),
    ("resample_interval", &[]),
    ("selective_resampling", &[]),
    ("selective_resampling_threshold", &[]),
    ("global_particles_per_m2", &[]),
    ("global_max_particles", &[]),
    ("recovery_alpha_slow", &[]),
    ("recovery_alpha_fast", &[]),
    ("recovery_fit_threshold", &[]),
    ("robot_model_type", &["odom_model_type"]),
    ("alpha1", &["odom_alpha1"]),
    ("alpha2", &["odom_alpha2"]),
    ("alpha3", &["odom_alpha3"]),
    ("alpha4", &["odom_alpha4"]),
    ("alpha5", &["odom_alpha5"]),
    ("stationary_translation_stddev", &[]),
    ("stationary_rotation_stddev", &[]),
    ("laser_model_type", &[]),
    ("laser_min_range", &[]),
    ("laser_max_range", &[]),
    ("max_beams", &["laser_max_beams"]),
    ("z_hit", &["laser_z_hit"]),
    ("z_short", &["laser_z_short"]),
    ("z_max", &["laser_z_max"]),
    ("z_rand", &["laser_z_rand"]),
    ("sigma_hit", &["laser_sigma_hit"]),
    ("lambda_short", &["laser_lambda_short"]),
    ("laser_likelihood_max_dist", &[]),
    ("do_beamskip", &[]),
    ("beam_skip_distance", &[]),
    ("beam_skip_threshold", &[]),
    ("beam_skip_error_threshold", &[]),
    ("beam_selection", &[]),
    ("sieve_distance", &[]),
    ("distance_filter_gamma", &[]),
    ("combine", &[]),
    ("temper", &[]),
    ("raycast_method", &[]),
    ("seed", &[]),
    ("threads", &[]),
];

/// Keys of amcl and nav2 that configure ROS plumbing (frames, topics, TF, initial pose
/// services), not the filter: accepted and reported as ignored, not as unknown.
pub const IGNORED_KEYS: &[&str] = &[
    "always_reset_initial_pose",
    "base_frame_id",
    "bond_disable_heartbeat_timeout",
    "first_map_only",
    "first_map_only_",
    "global_frame_id",
    "gui_publish_rate",
    "initial_cov_aa",
    "initial_cov_xx",
    "initial_cov_yy",
    "initial_pose",
    "initial_pose.x",
    "initial_pose.y",
    "initial_pose.z",
    "initial_pose.yaw",
    "initial_pose_a",
    "initial_pose_x",
    "initial_pose_y",
    "map_topic",
    "odom_frame_id",
    "receive_map_topic",
    "restore_defaults",
    "save_pose_rate",
    "scan_topic",
    "service_introspection_mode",
    "set_initial_pose",
    "tf_broadcast",
    "transform_tolerance",
    "use_map_topic",
    "use_sim_time",
];

/// The canonical key for a spelling (canonical or ROS 1), if it is a filter parameter.
pub fn canonical_key(key: &str) -> Option<&'static str> {
    KEYS.iter().find(|(c, aliases)| *c == key || aliases.contains(&key)).map(|(c, _)| *c)
}

/// What [`Config::from_pairs`] did not use.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ConfigReport {
    /// Keys that are neither filter parameters nor known ROS plumbing, in input order.
    pub unknown_keys: Vec<String>,
    /// Known ROS plumbing keys ([`IGNORED_KEYS`]), in input order.
    pub ignored_keys: Vec<String>,
}

fn as_f64(key: &str, v: &ConfigValue) -> Result<f64> {
    match v {
        ConfigValue::Float(x) => Ok(*x),
        ConfigValue::Int(i) => Ok(*i as f64),
        other => Err(Error::config(key, format!("expected a number, got {other}"))),
    }
}

fn as_usize(key: &str, v: &ConfigValue) -> Result<usize> {
    let bad = || Error::config(key, format!("expected a non-negative integer, got {v}"));
    match v {
        ConfigValue::Int(i) if *i >= 0 => usize::try_from(*i).map_err(|_| bad()),
        // `500.0` in a parameter file is a whole number.
        ConfigValue::Float(x) if x.fract() == 0.0 && *x >= 0.0 && *x < 9.0e15 => Ok(*x as usize),
        _ => Err(bad()),
    }
}

fn as_bool(key: &str, v: &ConfigValue) -> Result<bool> {
    match v {
        ConfigValue::Bool(b) => Ok(*b),
        ConfigValue::Str(s) if s.eq_ignore_ascii_case("true") => Ok(true),
        ConfigValue::Str(s) if s.eq_ignore_ascii_case("false") => Ok(false),
        other => Err(Error::config(key, format!("expected true or false, got {other}"))),
    }
}

fn as_str<'a>(key: &str, v: &'a ConfigValue) -> Result<&'a str> {
    match v {
        ConfigValue::Str(s) => Ok(s),
        other => Err(Error::config(key, format!("expected a string, got {other}"))),
    }
}

fn finite_in(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Error::config(key, format!("must be {what}, got {v}")))
    }
}

impl Config {
    /// Builds a validated configuration from `(key, value)` pairs over the defaults.
    ///
    /// Keys may be nav2 names, ROS 1 names (`laser_z_hit`, `odom_alpha1`, `kld_err`, …) or ours.
    /// A parameter given twice under different spellings with different values is an error;
    /// unknown keys and ROS plumbing keys are returned in the [`ConfigReport`].
    pub fn from_pairs<I, K>(pairs: I) -> Result<(Config, ConfigReport)>
    where
        I: IntoIterator<Item = (K, ConfigValue)>,
        K: AsRef<str>,
    {
        let mut cfg = Config::default();
        let mut report = ConfigReport::default();
        let mut seen: HashMap<&'static str, (String, ConfigValue)> = HashMap::new();
        for (key, value) in pairs {
            let key = key.as_ref();
            let Some(canon) = canonical_key(key) else {
                if IGNORED_KEYS.contains(&key) {
                    report.ignored_keys.push(key.to_string());
                } else {
                    report.unknown_keys.push(key.to_string());
                }
                continue;
            };
            if let Some((prev_key, prev)) = seen.get(canon) {
                if *prev != value {
                    return Err(Error::config(
                        key,
                        format!("given twice with different values: `{prev_key}` = {prev} and `{key}` = {value}"),
                    ));
                }
                continue;
            }
            cfg.set(canon, key, &value)?;
            seen.insert(canon, (key.to_string(), value));
        }
        // Range errors name the key as the user spelled it (`kld_z`, not `pf_z`).
        cfg.validate().map_err(|e| match e {
            Error::Config { key, reason } => match seen.get(key.as_str()) {
                Some((given, _)) if *given != key => {
                    Error::config(given.clone(), format!("{reason} (nav2 `{key}`)"))
                }
                _ => Error::Config { key, reason },
            },
            other => other,
        })?;
        Ok((cfg, report))
    }

    /// Sets one parameter. `canon` is the canonical key, `key` the spelling to name in errors.
    /// Only the value's type and parsing are checked here; ranges are checked by
    /// [`validate`](Self::validate).
    fn set(&mut self, canon: &str, key: &str, v: &ConfigValue) -> Result<()> {
        match canon {
            "min_particles" => self.min_particles = as_usize(key, v)?,
            "max_particles" => self.max_particles = as_usize(key, v)?,
            "pf_err" => self.pf_err = as_f64(key, v)?,
            "pf_z" => self.pf_z = as_f64(key, v)?,
            "update_min_d" => self.update_min_d = as_f64(key, v)?,
            "update_min_a" => self.update_min_a = as_f64(key, v)?,
            "resample_interval" => self.resample_interval = as_usize(key, v)?,
            "selective_resampling" => self.selective_resampling = as_bool(key, v)?,
            "selective_resampling_threshold" => {
                self.selective_resampling_threshold = as_f64(key, v)?
            }
            "global_particles_per_m2" => self.global_particles_per_m2 = as_f64(key, v)?,
            "global_max_particles" => self.global_max_particles = as_usize(key, v)?,
            "recovery_alpha_slow" => self.recovery_alpha_slow = as_f64(key, v)?,
            "recovery_alpha_fast" => self.recovery_alpha_fast = as_f64(key, v)?,
            "recovery_fit_threshold" => self.recovery_fit_threshold = as_f64(key, v)?,
            "robot_model_type" => {
                let s = as_str(key, v)?;
                self.robot_model_type = MotionModelType::from_name(s).ok_or_else(|| {
                    Error::config(
                        key,
                        format!(
                            "unknown motion model {s:?}; expected diff, diff-corrected, omni, \
                             omni-corrected, nav2_amcl::DifferentialMotionModel, \
                             nav2_amcl::OmniMotionModel or stationary"
                        ),
                    )
                })?;
            }
            "alpha1" | "alpha2" | "alpha3" | "alpha4" | "alpha5" => {
                let i = (canon.as_bytes()[5] - b'1') as usize;
                self.alphas[i] = as_f64(key, v)?;
            }
            "stationary_translation_stddev" => self.stationary_translation_stddev = as_f64(key, v)?,
            "stationary_rotation_stddev" => self.stationary_rotation_stddev = as_f64(key, v)?,
            "laser_model_type" => {
                let s = as_str(key, v)?;
                self.laser_model_type = LaserModelType::from_name(s).ok_or_else(|| {
                    Error::config(
                        key,
                        format!(
                            "unknown laser model {s:?}; expected beam, likelihood_field or \
                             likelihood_field_prob"
                        ),
                    )
                })?;
            }
            "laser_min_range" => self.laser_min_range = as_f64(key, v)?,
            "laser_max_range" => self.laser_max_range = as_f64(key, v)?,
            "max_beams" => self.max_beams = as_usize(key, v)?,
            "z_hit" => self.z_hit = Some(as_f64(key, v)?),
            "z_short" => self.z_short = Some(as_f64(key, v)?),
            "z_max" => self.z_max = Some(as_f64(key, v)?),
            "z_rand" => self.z_rand = Some(as_f64(key, v)?),
            "sigma_hit" => self.sigma_hit = as_f64(key, v)?,
            "lambda_short" => self.lambda_short = as_f64(key, v)?,
            "laser_likelihood_max_dist" => self.laser_likelihood_max_dist = as_f64(key, v)?,
            "do_beamskip" => self.do_beamskip = as_bool(key, v)?,
            "beam_skip_distance" => self.beam_skip_distance = as_f64(key, v)?,
            "beam_skip_threshold" => self.beam_skip_threshold = as_f64(key, v)?,
            "beam_skip_error_threshold" => self.beam_skip_error_threshold = as_f64(key, v)?,
            "beam_selection" => {
                let s = as_str(key, v)?;
                if !BEAM_SELECTIONS.contains(&s) {
                    return Err(Error::config(
                        key,
                        format!(
                            "unknown selector {s:?}; expected one of {}",
                            BEAM_SELECTIONS.join(", ")
                        ),
                    ));
                }
                self.beam_selection = s.to_string();
            }
            "sieve_distance" => self.sieve_distance = as_f64(key, v)?,
            "distance_filter_gamma" => self.distance_filter_gamma = as_f64(key, v)?,
            "combine" => {
                self.combine = match as_str(key, v)? {
                    "auto" => CombineRule::Auto,
                    "product" => CombineRule::Product,
                    "amcl" => CombineRule::Amcl,
                    s => {
                        return Err(Error::config(
                            key,
                            format!("unknown rule {s:?}; expected auto, product or amcl"),
                        ))
                    }
                }
            }
            "temper" => self.temper = as_f64(key, v)?,
            "raycast_method" => {
                let s = as_str(key, v)?;
                self.raycast_method = s.parse().map_err(|e: Error| match e {
                    Error::Config { reason, .. } => Error::config(key, reason),
                    other => other,
                })?;
            }
            "seed" => {
                self.seed = match v {
                    ConfigValue::Int(i) => *i as u64,
                    other => {
                        return Err(Error::config(key, format!("expected an integer, got {other}")))
                    }
                }
            }
            "threads" => self.threads = as_usize(key, v)?,
            _ => return Err(Error::config(key, "not a filter parameter")),
        }
        Ok(())
    }

    /// Checks every value's range (errors name the nav2 key).
    pub fn validate(&self) -> Result<()> {
        if self.min_particles < 1 {
            return Err(Error::config("min_particles", "must be >= 1, got 0"));
        }
        if self.max_particles < self.min_particles {
            return Err(Error::config(
                "max_particles",
                format!(
                    "must be >= min_particles ({}), got {}",
                    self.min_particles, self.max_particles
                ),
            ));
        }
        if self.max_particles > u32::MAX as usize / 2 {
            return Err(Error::config(
                "max_particles",
                format!("must be <= {}, got {}", u32::MAX / 2, self.max_particles),
            ));
        }
        if !(self.pf_err.is_finite() && self.pf_err > 0.0 && self.pf_err < 1.0) {
            return Err(Error::config("pf_err", format!("must be in (0, 1), got {}", self.pf_err)));
        }
        if !(self.pf_z.is_finite() && self.pf_z > 0.0) {
            return Err(Error::config(
                "pf_z",
                format!("must be finite and > 0, got {}", self.pf_z),
            ));
        }
        finite_in("update_min_d", self.update_min_d, 0.0, f64::MAX, "finite and >= 0 [m]")?;
        finite_in("update_min_a", self.update_min_a, 0.0, f64::MAX, "finite and >= 0 [rad]")?;
        if self.resample_interval < 1 {
            return Err(Error::config("resample_interval", "must be >= 1, got 0"));
        }
        let t = self.selective_resampling_threshold;
        if !(t.is_finite() && t > 0.0 && t <= 1.0) {
            return Err(Error::config(
                "selective_resampling_threshold",
                format!("must be in (0, 1], got {t}"),
            ));
        }
        finite_in(
            "global_particles_per_m2",
            self.global_particles_per_m2,
            f64::MIN_POSITIVE,
            f64::MAX,
            "finite and > 0 [1/m²]",
        )?;
        if self.global_max_particles < self.max_particles
            || self.global_max_particles > u32::MAX as usize / 2
        {
            return Err(Error::config(
                "global_max_particles",
                format!(
                    "must be in [max_particles ({}), {}], got {}",
                    self.max_particles,
                    u32::MAX / 2,
                    self.global_max_particles
                ),
            ));
        }
        let r = self.recovery_fit_threshold;
        if !(r.is_finite() && (0.0..1.0).contains(&r)) {
            return Err(Error::config(
                "recovery_fit_threshold",
                format!("must be in [0, 1), got {r}"),
            ));
        }
        let (s, f) = (self.recovery_alpha_slow, self.recovery_alpha_fast);
        finite_in("recovery_alpha_slow", s, 0.0, 1.0, "in [0, 1]")?;
        finite_in("recovery_alpha_fast", f, 0.0, 1.0, "in [0, 1]")?;
        if (s > 0.0 || f > 0.0) && !(s > 0.0 && s < f) {
            return Err(Error::config(
                "recovery_alpha_fast",
                format!(
                    "recovery needs 0 < recovery_alpha_slow < recovery_alpha_fast (both 0 turns \
                     it off), got slow {s}, fast {f}"
                ),
            ));
        }
        for (i, a) in self.alphas.iter().enumerate() {
            finite_in(&format!("alpha{}", i + 1), *a, 0.0, f64::MAX, "finite and >= 0")?;
        }
        finite_in(
            "stationary_translation_stddev",
            self.stationary_translation_stddev,
            0.0,
            f64::MAX,
            "finite and >= 0 [m]",
        )?;
        finite_in(
            "stationary_rotation_stddev",
            self.stationary_rotation_stddev,
            0.0,
            f64::MAX,
            "finite and >= 0 [rad]",
        )?;
        for (key, v) in
            [("laser_min_range", self.laser_min_range), ("laser_max_range", self.laser_max_range)]
        {
            if !v.is_finite() {
                return Err(Error::config(key, format!("must be finite [m], got {v}")));
            }
        }
        if self.laser_min_range > 0.0
            && self.laser_max_range > 0.0
            && self.laser_min_range >= self.laser_max_range
        {
            return Err(Error::config(
                "laser_max_range",
                format!(
                    "must be > laser_min_range ({}), got {}",
                    self.laser_min_range, self.laser_max_range
                ),
            ));
        }
        if self.max_beams < 2 {
            return Err(Error::config(
                "max_beams",
                format!("must be >= 2, got {}", self.max_beams),
            ));
        }
        let (zh, zs, zm, zr) = self.z_weights();
        for (key, w) in [("z_hit", zh), ("z_short", zs), ("z_max", zm), ("z_rand", zr)] {
            finite_in(key, w, 0.0, 1.0, "in [0, 1]")?;
        }
        if self.laser_model_type == LaserModelType::Beam {
            let sum = zh + zs + zm + zr;
            if (sum - 1.0).abs() > 1e-6 {
                return Err(Error::config(
                    "z_hit",
                    format!(
                        "the beam model needs z_hit + z_short + z_max + z_rand = 1, got \
                         {zh} + {zs} + {zm} + {zr} = {sum}"
                    ),
                ));
            }
        } else if zh + zr <= 0.0 {
            return Err(Error::config("z_hit", "z_hit + z_rand must be > 0"));
        }
        finite_in("sigma_hit", self.sigma_hit, f64::MIN_POSITIVE, f64::MAX, "finite and > 0 [m]")?;
        finite_in(
            "lambda_short",
            self.lambda_short,
            f64::MIN_POSITIVE,
            f64::MAX,
            "finite and > 0 [1/m]",
        )?;
        finite_in(
            "laser_likelihood_max_dist",
            self.laser_likelihood_max_dist,
            f64::MIN_POSITIVE,
            f64::MAX,
            "finite and > 0 [m]",
        )?;
        finite_in(
            "beam_skip_distance",
            self.beam_skip_distance,
            f64::MIN_POSITIVE,
            f64::MAX,
            "finite and > 0 [m]",
        )?;
        finite_in("beam_skip_threshold", self.beam_skip_threshold, 0.0, 1.0, "in [0, 1]")?;
        finite_in(
            "beam_skip_error_threshold",
            self.beam_skip_error_threshold,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        if !BEAM_SELECTIONS.contains(&self.beam_selection.as_str()) {
            return Err(Error::config(
                "beam_selection",
                format!(
                    "unknown selector {:?}; expected one of {}",
                    self.beam_selection,
                    BEAM_SELECTIONS.join(", ")
                ),
            ));
        }
        finite_in("sieve_distance", self.sieve_distance, 0.0, f64::MAX, "finite and >= 0 [m]")?;
        if !(self.distance_filter_gamma > 0.0 && self.distance_filter_gamma < 1.0) {
            return Err(Error::config(
                "distance_filter_gamma",
                format!("must be in (0, 1), got {}", self.distance_filter_gamma),
            ));
        }
        finite_in("temper", self.temper, f64::MIN_POSITIVE, f64::MAX, "finite and > 0")?;
        if self.threads > 1024 {
            return Err(Error::config(
                "threads",
                format!("must be <= 1024 (0 = all cores), got {}", self.threads),
            ));
        }
        Ok(())
    }

    /// The mixture weights `(z_hit, z_short, z_max, z_rand)` in effect for the configured model
    /// (the defaults depend on it, see the fields).
    pub fn z_weights(&self) -> (f64, f64, f64, f64) {
        let beam = self.laser_model_type == LaserModelType::Beam;
        (
            self.z_hit.unwrap_or(if beam { 0.8 } else { 0.5 }),
            self.z_short.unwrap_or(if beam { 0.1 } else { 0.05 }),
            self.z_max.unwrap_or(0.05),
            self.z_rand.unwrap_or(if beam { 0.05 } else { 0.5 }),
        )
    }

    /// Whether augmented-MCL recovery is on (`recovery_alpha_slow > 0`).
    pub fn recovery_enabled(&self) -> bool {
        self.recovery_alpha_slow > 0.0
    }

    /// The value in effect for a key (any accepted spelling), or `None` for an unknown key.
    pub fn get(&self, key: &str) -> Option<ConfigValue> {
        let canon = canonical_key(key)?;
        let (zh, zs, zm, zr) = self.z_weights();
        let f = ConfigValue::Float;
        let u = |v: usize| ConfigValue::Int(v as i64);
        let s = |v: &str| ConfigValue::Str(v.to_string());
        Some(match canon {
            "min_particles" => u(self.min_particles),
            "max_particles" => u(self.max_particles),
            "pf_err" => f(self.pf_err),
            "pf_z" => f(self.pf_z),
            "update_min_d" => f(self.update_min_d),
            "update_min_a" => f(self.update_min_a),
            "resample_interval" => u(self.resample_interval),
            "selective_resampling" => ConfigValue::Bool(self.selective_resampling),
            "selective_resampling_threshold" => f(self.selective_resampling_threshold),
            "global_particles_per_m2" => f(self.global_particles_per_m2),
            "global_max_particles" => u(self.global_max_particles),
            "recovery_alpha_slow" => f(self.recovery_alpha_slow),
            "recovery_alpha_fast" => f(self.recovery_alpha_fast),
            "recovery_fit_threshold" => f(self.recovery_fit_threshold),
            "robot_model_type" => s(self.robot_model_type.name()),
            "alpha1" => f(self.alphas[0]),
            "alpha2" => f(self.alphas[1]),
            "alpha3" => f(self.alphas[2]),
            "alpha4" => f(self.alphas[3]),
            "alpha5" => f(self.alphas[4]),
            "stationary_translation_stddev" => f(self.stationary_translation_stddev),
            "stationary_rotation_stddev" => f(self.stationary_rotation_stddev),
            "laser_model_type" => s(self.laser_model_type.name()),
            "laser_min_range" => f(self.laser_min_range),
            "laser_max_range" => f(self.laser_max_range),
            "max_beams" => u(self.max_beams),
            "z_hit" => f(zh),
            "z_short" => f(zs),
            "z_max" => f(zm),
            "z_rand" => f(zr),
            "sigma_hit" => f(self.sigma_hit),
            "lambda_short" => f(self.lambda_short),
            "laser_likelihood_max_dist" => f(self.laser_likelihood_max_dist),
            "do_beamskip" => ConfigValue::Bool(self.do_beamskip),
            "beam_skip_distance" => f(self.beam_skip_distance),
            "beam_skip_threshold" => f(self.beam_skip_threshold),
            "beam_skip_error_threshold" => f(self.beam_skip_error_threshold),
            "beam_selection" => s(&self.beam_selection),
            "sieve_distance" => f(self.sieve_distance),
            "distance_filter_gamma" => f(self.distance_filter_gamma),
            "combine" => s(self.combine.name()),
            "temper" => f(self.temper),
            "raycast_method" => s(self.raycast_method.name()),
            "seed" => ConfigValue::Int(self.seed as i64),
            "threads" => u(self.threads),
            _ => return None,
        })
    }

    /// Every canonical key with its value in effect, in [`KEYS`] order.
    pub fn entries(&self) -> Vec<(&'static str, ConfigValue)> {
        KEYS.iter().filter_map(|(k, _)| self.get(k).map(|v| (*k, v))).collect()
    }

    /// The particle-independent beam selection for the configured model (`None` for
    /// `distance_filter`, whose candidates are all beams).
    pub fn beam_selection(&self) -> Result<Option<BeamSelection>> {
        let name = match (self.beam_selection.as_str(), self.laser_model_type) {
            ("distance_filter", _) => return Ok(None),
            // amcl's likelihood_field_prob strides with a ceiling.
            ("stride", LaserModelType::LikelihoodFieldProb) => "stride_ceil",
            (n, _) => n,
        };
        BeamSelection::from_name(name, self.sieve_distance, self.max_beams).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_recovery_is_fit_gated() {
        let c = Config::default();
        c.validate().unwrap();
        // Augmented MCL off (as nav2 and ROS 1), the fit-gated global reset on.
        assert!(!c.recovery_enabled());
        assert!(c.recovery_fit_threshold > 0.0);
        assert!(c.selective_resampling);
        assert_eq!(c.z_weights(), (0.5, 0.05, 0.05, 0.5));
        let b = Config { laser_model_type: LaserModelType::Beam, ..Config::default() };
        b.validate().unwrap();
        assert_eq!(b.z_weights(), (0.8, 0.1, 0.05, 0.05));
    }

    #[test]
    fn synonyms_and_conflicts() {
        let (c, r) = Config::from_pairs([
            ("laser_z_hit", ConfigValue::Float(0.7)),
            ("odom_alpha3", ConfigValue::Float(0.4)),
            ("kld_z", ConfigValue::Float(0.99)),
            ("odom_model_type", "omni-corrected".into()),
            ("base_frame_id", "base_link".into()),
            ("no_such_key", ConfigValue::Int(3)),
            ("min_particles", ConfigValue::Float(100.0)),
        ])
        .unwrap();
        assert_eq!(c.z_hit, Some(0.7));
        assert_eq!(c.alphas[2], 0.4);
        assert_eq!(c.pf_z, 0.99);
        assert_eq!(c.robot_model_type, MotionModelType::OmniCorrected);
        assert_eq!(c.min_particles, 100);
        assert_eq!(r.unknown_keys, vec!["no_such_key"]);
        assert_eq!(r.ignored_keys, vec!["base_frame_id"]);
        assert_eq!(c.get("kld_z"), Some(ConfigValue::Float(0.99)));
        let e = Config::from_pairs([
            ("z_hit", ConfigValue::Float(0.7)),
            ("laser_z_hit", ConfigValue::Float(0.6)),
        ])
        .unwrap_err();
        assert!(e.to_string().contains("laser_z_hit") && e.to_string().contains("twice"), "{e}");
    }

    #[test]
    fn errors_name_the_key() {
        let cases: Vec<(&str, ConfigValue)> = vec![
            ("min_particles", ConfigValue::Int(-1)),
            ("pf_err", ConfigValue::Float(1.5)),
            ("odom_model_type", "tank".into()),
            ("laser_model_type", "sonar".into()),
            ("beam_selection", "random".into()),
            ("sigma_hit", ConfigValue::Float(0.0)),
            ("resample_interval", ConfigValue::Int(0)),
            ("do_beamskip", ConfigValue::Int(1)),
            ("raycast_method", "magic".into()),
            ("recovery_alpha_slow", ConfigValue::Float(0.5)),
        ];
        for (k, v) in cases {
            let e = Config::from_pairs([(k, v.clone())]).unwrap_err();
            let msg = e.to_string();
            let named = msg.contains(k)
                || (k == "recovery_alpha_slow" && msg.contains("recovery_alpha_fast"));
            assert!(named, "{k} = {v}: {msg}");
            assert!(matches!(e, Error::Config { .. }));
        }
        let e = Config::from_pairs([
            ("laser_model_type", ConfigValue::from("beam")),
            ("z_hit", ConfigValue::Float(0.95)),
        ])
        .unwrap_err();
        assert!(e.to_string().contains("= 1"), "{e}");
        let e = Config::from_pairs([("max_particles", ConfigValue::Int(10))]).unwrap_err();
        assert!(e.to_string().contains("max_particles"));
    }

    #[test]
    fn every_key_round_trips() {
        let c = Config::default();
        for (k, v) in c.entries() {
            let (c2, r) = Config::from_pairs([(k, v.clone())]).unwrap();
            assert!(r.unknown_keys.is_empty());
            assert_eq!(c2.get(k), Some(v), "{k}");
        }
        assert_eq!(c.entries().len(), KEYS.len());
    }
}
