//! A Stage-like 2D simulator: the part of Stage that the paper's experiments need (its section 6;
//! `NOTES.md` §5), fast enough for parameter sweeps.
//!
//! - [`World`]: objects (rectangles, polygons, circles, thick walls) with a `modeled` flag (drawn
//!   in the localizer's map or not) and an optional [`Motion`] (back and forth or around a loop
//!   at a speed); or the occupied cells of any [`OccupancyGrid`] as exact squares plus objects
//!   and walking people ([`World::from_grid`], [`Object::person`]). Built-in worlds:
//!   `paper-empty`, `paper-static`, `paper-moving`, and `paper-person` (one person walking in
//!   and out of a standing robot's view, for the paper's peak analysis) ([`World::builtin`]).
//! - The laser is simulated by **exact ray intersection with the vector geometry** at
//!   continuous positions ([`WorldAt::cast`]), never by ray casting a grid; the localizer's map is
//!   a rasterisation of the modeled objects only ([`World::rasterize`]).
//! - [`Path`]: `figure8`, `c-shape` (the paper's room), `static`, or waypoints, followed by a
//!   differential-drive robot at a set speed (default 1 m/s) with a pure-pursuit controller.
//! - [`OdometryNoise`]: the diff motion model's error model (α1..α4) at a configurable rate;
//!   [`LaserConfig`]: FOV, beams, range limits, mounting pose, Gaussian noise, dropouts, spurious
//!   short readings (defaults like Stage's `sicklaser`: 180°, 181 beams, 8 m, σ = 0.01 m).
//! - [`Kidnap`]: the robot carried to another pose mid-run, unseen by the odometry (the
//!   kidnapped-robot test of a localizer's recovery).
//! - [`map_from_log`]: an imperfect map built from a log the way SLAM builds one (registration
//!   error, gmapping's counting model), for experiments that need the paper's gmapping-like map.
//! - [`simulate`] runs it and returns a [`SimLog`]. Seeded: the same seed gives a bit-identical
//!   log (odometry and laser draw from separate Xoshiro256++ streams seeded from `(seed, stream)`).
//!
//! ```
//! use sievemcl::sim::{simulate, Path, SimConfig, World};
//! let world = World::builtin("paper-static")?;
//! let path = Path::builtin("figure8", &world)?;
//! let log = simulate(&world, &path, &SimConfig::default(), 5.0, 42)?;
//! assert_eq!(log.len(), 51); // scans at 0, 0.1, …, 5.0 s
//! let scan = log.scan(10)?; // a sensor::LaserScan, ready for the localizer
//! assert_eq!(scan.len(), 181);
//! let map = &log.map; // the modeled objects at 0.05 m
//! assert_eq!(map.resolution(), 0.05);
//! # Ok::<(), sievemcl::Error>(())
//! ```
//!
//! Time steps: the robot is integrated exactly (constant `v`, `ω` arcs) at `control_rate`; the
//! odometry is sampled every `control_rate / odom_rate` steps and a scan taken every
//! `odom_rate / scan_rate` odometry samples (both ratios must be whole numbers), so each scan
//! has an odometry pose and a ground-truth pose at its exact time. Collisions are errors: at every
//! scan, the robot's footprint disc (`robot_radius`) must be clear of every object.

mod at;
mod builtin;
mod config;
mod doc;
mod index;
mod mapping;
mod object;
mod path;
mod raster;
mod sensors;
mod shapes;
mod squares;
mod world;

pub use at::{Occupant, WorldAt};
pub use config::{Kidnap, SimConfig};
pub use doc::{Doc, WorldSpec};
pub use mapping::{map_from_log, MappingConfig};
pub use object::{Motion, MotionMode, Object};
pub use path::{Path, PathMode};
pub use sensors::{LaserConfig, OdometryNoise};
pub use shapes::Shape;
pub use world::World;

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::map::OccupancyGrid;
use crate::sensor::LaserScan;
use path::{Controller, ControllerConfig};

/// The record of one run. Per-scan arrays have one entry per scan, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct SimLog {
    /// Scan times [s], starting at 0, step `1 / scan_rate`.
    pub times: Vec<f64>,
    /// Ground truth `map_from_base` at each scan.
    pub true_poses: Vec<Pose2>,
    /// Odometry `odom_from_base` at each scan (the odom frame is the start pose; identity at 0).
    pub odom_poses: Vec<Pose2>,
    /// Ranges [m], `times.len() × beams`, row-major (scan `i` is `ranges[i·beams..(i+1)·beams]`).
    pub ranges: Vec<f32>,
    /// Beams per scan.
    pub beams: usize,
    /// The laser that took the scans.
    pub laser: LaserConfig,
    /// Odometry sample times [s] (every odometry sample, a superset of `times`).
    pub odom_times: Vec<f64>,
    /// `odom_from_base` at every odometry sample.
    pub odom_stream: Vec<Pose2>,
    /// Ground truth `map_from_base` at every odometry sample.
    pub true_stream: Vec<Pose2>,
    /// Reference point [m] of every world object at each scan, `times.len() × objects`, row-major.
    pub object_positions: Vec<(f64, f64)>,
    /// Number of world objects.
    pub objects: usize,
    /// The localizer's map: the world's modeled geometry rasterised at `map_resolution`.
    pub map: OccupancyGrid,
}

impl SimLog {
    /// Number of scans.
    pub fn len(&self) -> usize {
        self.times.len()
    }
    /// Whether there are no scans (never, for a successful run).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
    /// The ranges [m] of scan `i` (`i < len()`).
    pub fn ranges_of(&self, i: usize) -> &[f32] {
        &self.ranges[i * self.beams..(i + 1) * self.beams]
    }
    /// Scan `i` as a [`LaserScan`] (with the laser's mounting pose).
    pub fn scan(&self, i: usize) -> Result<LaserScan> {
        if i >= self.len() {
            return Err(Error::arg("i", format!("scan {i} is past the last of {}", self.len())));
        }
        LaserScan::new(
            self.ranges_of(i).to_vec(),
            self.laser.angle_min(),
            self.laser.angle_increment(),
            self.laser.range_min,
            self.laser.range_max,
            self.laser.base_from_laser,
        )
    }
}

/// Stream ids of the random generators (fixed: they are part of the log's reproducibility).
const STREAM_ODOMETRY: u64 = 1;
const STREAM_LASER: u64 = 2;

/// A generator for `(seed, stream)`: the pair is mixed by SplitMix64 inside `seed_from_u64`.
fn stream_rng(seed: u64, stream: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// Exact pose after driving at `(v, w)` for `dt` from `p` (a circular arc, or a straight line).
fn integrate(p: &Pose2, v: f64, w: f64, dt: f64) -> Pose2 {
    let dth = w * dt;
    let (dx, dy) = if dth.abs() < 1e-9 {
        (v * dt, 0.0)
    } else {
        let r = v / w;
        (r * dth.sin(), r * (1.0 - dth.cos()))
    };
    p.compose(&Pose2::new(dx, dy, dth))
}

/// Most bytes the arrays of one [`SimLog`] may take (2 GiB; the Python bindings copy them once
/// more): `duration` × the rates × the beams would otherwise size an allocation without limit.
pub const MAX_LOG_BYTES: u64 = 2 << 30;

/// Most control steps of one run (10¹⁰, about a minute of integration here): bounds the time a
/// run takes where `control_rate` × `duration` is huge and the log itself small.
pub const MAX_CONTROL_STEPS: f64 = 1e10;

/// `(scans, odometry samples)` of a run, refused with [`Error::Config`] naming `duration` and
/// the bytes when the log would exceed [`MAX_LOG_BYTES`] or the run [`MAX_CONTROL_STEPS`].
fn log_size(
    config: &SimConfig,
    duration: f64,
    per_odom: usize,
    per_scan: usize,
    n_obj: usize,
) -> Result<(usize, usize)> {
    let scans = (duration * config.scan_rate + 1e-9).floor() + 1.0;
    let odoms = (scans - 1.0) * per_scan as f64 + 1.0;
    // Per scan: ranges (f32), time, odometry and true poses, object positions; per odometry
    // sample: time, odometry and true poses.
    let per_scan_bytes = 4.0 * config.laser_beams as f64 + 8.0 + 48.0 + 16.0 * n_obj as f64;
    let bytes = scans * per_scan_bytes + odoms * 56.0;
    if bytes.is_nan() || bytes > MAX_LOG_BYTES as f64 {
        return Err(Error::config_value(
            "duration",
            format!(
                "{duration} s at {} Hz is {scans:.0} scans of {} beams, a log of {bytes:.3e} \
                 bytes; at most {MAX_LOG_BYTES} bytes (shorten the run or lower scan_rate, \
                 odom_rate or laser_beams)",
                config.scan_rate, config.laser_beams
            ),
            duration.to_string(),
        ));
    }
    let steps = (odoms - 1.0) * per_odom as f64;
    if steps.is_nan() || steps > MAX_CONTROL_STEPS {
        return Err(Error::config_value(
            "duration",
            format!(
                "{duration} s at control_rate {} Hz is {steps:.3e} control steps; at most \
                 {MAX_CONTROL_STEPS:e} (shorten the run or lower control_rate)",
                config.control_rate
            ),
            duration.to_string(),
        ));
    }
    Ok((scans as usize, odoms as usize))
}

/// Simulates `duration` [s] (≥ 0) of the robot following `path` in `world`, seeded by `seed`.
///
/// Errors: invalid configuration (the field is named); a log over [`MAX_LOG_BYTES`] or a run
/// over [`MAX_CONTROL_STEPS`] (`Error::Config` on `duration`, with the bytes); the robot's
/// footprint overlapping an object at a scan time (`Error::World` naming the object, or
/// `base_map`).
pub fn simulate(
    world: &World,
    path: &Path,
    config: &SimConfig,
    duration: f64,
    seed: u64,
) -> Result<SimLog> {
    crate::config::Section::validate(config)?;
    let (per_odom, per_scan) = config.steps()?;
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(Error::arg("duration", format!("must be finite and >= 0, got {duration}")));
    }
    let (laser, odometry) = (config.laser(), config.odometry());
    let beams = laser.beams;
    let n_obj = world.objects().len();
    let (n_scans, n_odom) = log_size(config, duration, per_odom, per_scan, n_obj)?;
    let map = world.rasterize(config.map_resolution)?;
    let dt = 1.0 / config.control_rate;

    let mut log = SimLog {
        times: Vec::with_capacity(n_scans),
        true_poses: Vec::with_capacity(n_scans),
        odom_poses: Vec::with_capacity(n_scans),
        ranges: vec![0.0; n_scans * beams],
        beams,
        laser,
        odom_times: Vec::with_capacity(n_odom),
        odom_stream: Vec::with_capacity(n_odom),
        true_stream: Vec::with_capacity(n_odom),
        object_positions: Vec::with_capacity(n_scans * n_obj),
        objects: n_obj,
        map,
    };
    let mut odom_rng = stream_rng(seed, STREAM_ODOMETRY);
    let mut laser_rng = stream_rng(seed, STREAM_LASER);
    let mut controller = Controller::new(ControllerConfig {
        speed: config.speed,
        max_angular_speed: config.max_angular_speed,
        lookahead: config.lookahead,
    });
    let mut pose = path.start_pose();
    let mut odom = Pose2::IDENTITY;
    let mut last_odom_true = pose;
    let mut kidnap = config.kidnap();
    for k in 0..n_odom {
        // Time from the integer count, not by accumulation, so times are exact multiples.
        let t = k as f64 / config.odom_rate;
        if k > 0 {
            let inc = odometry.perturb(&last_odom_true, &pose, &mut odom_rng);
            odom = odom.compose(&inc);
            last_odom_true = pose;
        }
        if let Some(kn) = kidnap.filter(|kn| t >= kn.time - 1e-9) {
            // The odometry measured the motion up to here; the jump itself is not measured.
            pose = Pose2::new(kn.pose.x, kn.pose.y, kn.pose.yaw);
            last_odom_true = pose;
            controller.reacquire(path, &pose);
            kidnap = None;
        }
        log.odom_times.push(t);
        log.odom_stream.push(odom);
        log.true_stream.push(pose);
        if k % per_scan == 0 {
            let i = k / per_scan;
            let at = world.at(t);
            if let Some((o, d)) = at.intrusion(pose.x, pose.y, config.robot_radius) {
                let err = at::inside_error(o, pose.x, pose.y);
                return Err(match err {
                    Error::World { object, kind, field, .. } => Error::World {
                        object,
                        kind,
                        field,
                        reason: format!(
                            "the robot at t = {t:.2} s, ({:.3}, {:.3}), is {d:.3} m from it, closer \
                             than robot_radius = {} m",
                            pose.x, pose.y, config.robot_radius
                        ),
                    },
                    other => other,
                });
            }
            let map_from_laser = pose.compose(&laser.base_from_laser);
            laser.scan(
                &at,
                &map_from_laser,
                &mut laser_rng,
                &mut log.ranges[i * beams..(i + 1) * beams],
            );
            log.times.push(i as f64 / config.scan_rate);
            log.true_poses.push(pose);
            log.odom_poses.push(odom);
            log.object_positions.extend(at.object_positions());
        }
        if k + 1 < n_odom {
            for _ in 0..per_odom {
                let (v, w) = controller.command(path, &pose);
                pose = integrate(&pose, v, w, dt);
            }
        }
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrate_arcs() {
        // Quarter circle of radius 1: from (0,0,0) at v = 1, ω = 1 for π/2 s ends at (1, 1, π/2).
        let p = integrate(&Pose2::IDENTITY, 1.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12, "{p:?}");
        let q = integrate(&Pose2::new(0.0, 0.0, 0.0), 2.0, 0.0, 0.5);
        assert!((q.x - 1.0).abs() < 1e-15 && q.y == 0.0);
    }
}
