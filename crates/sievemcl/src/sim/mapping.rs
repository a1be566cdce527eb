//! Maps built the way a SLAM system builds them, for experiments that need an *imperfect* map.
//!
//! The paper's localizer used a map made by gmapping (NOTES.md §5), not the simulator's ground
//! truth: walls a little thick or doubled where the scans were registered with small pose errors,
//! small objects blurred. [`map_from_log`] reproduces that mechanism without a scan matcher: it
//! integrates the scans of a [`SimLog`] into an occupancy grid at poses that carry a bounded,
//! slowly varying error (what remains of a SLAM system's error after its corrections), plus
//! white jitter, using gmapping's counting model (Grisetti et al. 2007; `occ_thresh` 0.25).
//!
//! The pose error is an Ornstein–Uhlenbeck process in the distance driven: per scan, with `s` the
//! distance moved since the previous scan and `ρ = exp(−s / correlation_length)`,
//! `e ← ρ·e + √(1 − ρ²)·σ·n`, `n ~ N(0, 1)` per component, so `e` has the stationary standard
//! deviation `σ` (`translation_error` per axis, `rotation_error`) and decorrelates over
//! `correlation_length` metres. The first scan's error is drawn from that stationary law.

use rand::Rng;
use rand_distr::StandardNormal;

use super::{stream_rng, SimLog};
use crate::config::{Key, Section};
use crate::error::Result;
use crate::geometry::Pose2;
use crate::map::OccupancyGrid;

/// Stream id of the mapping pose errors (distinct from the simulator's odometry and laser).
const STREAM_MAPPING: u64 = 3;

crate::params! {
    /// Settings of [`map_from_log`]: the keyword arguments of Python's `sievemcl.sim.slam_map`.
    /// The defaults, a well-converged SLAM map of a small room: 2 cm and 0.5° registration
    /// error decorrelating over 2 m, 1 cm and 0.2° jitter.
    #[derive(Copy)]
    pub struct MappingConfig {
        check = crate::config::no_check;
        /// Stationary std-dev of the registration error per axis.
        translation_error: f64 = 0.02
            => Key::new("translation_error").unit("m").at_least(0.0),
        /// Stationary std-dev of the heading registration error.
        rotation_error: f64 = 0.5_f64.to_radians()
            => Key::new("rotation_error").unit("rad").at_least(0.0),
        /// Distance over which the error decorrelates.
        correlation_length: f64 = 2.0
            => Key::new("correlation_length").unit("m").above(0.0),
        /// White per-scan jitter added on top, per axis.
        jitter_translation: f64 = 0.01
            => Key::new("jitter_translation").unit("m").at_least(0.0),
        /// White per-scan heading jitter.
        jitter_rotation: f64 = 0.2_f64.to_radians()
            => Key::new("jitter_rotation").unit("rad").at_least(0.0),
        /// A visited cell is occupied when hits / visits exceeds this (gmapping's `occ_thresh`,
        /// 0.25).
        occupied_threshold: f64 = 0.25 => Key::new("occupied_threshold").open(0.0, 1.0),
        /// Beams at max range mark free space up to this distance (gmapping's `maxUrange`
        /// role; 0 ignores max-range beams).
        max_range_free: f64 = 0.0 => Key::new("max_range_free").unit("m").at_least(0.0),
    }
}

/// Builds an occupancy grid from the scans of `log` registered at perturbed poses (see the
/// module docs), on the geometry (size, resolution, origin) of `log.map`. Cells never seen are
/// unknown (−1), visited cells free (0) or occupied (100). Seeded: the same `seed` gives the
/// same map.
pub fn map_from_log(log: &SimLog, config: &MappingConfig, seed: u64) -> Result<OccupancyGrid> {
    config.validate()?;
    let template = &log.map;
    let (w, h) = (template.width(), template.height());
    let res = template.resolution();
    let mut hits = vec![0u32; w * h];
    let mut visits = vec![0u32; w * h];
    let mut rng = stream_rng(seed, STREAM_MAPPING);
    let mut normal = || -> f64 { rng.sample(StandardNormal) };
    let laser = &log.laser;
    let base_from_laser = laser.base_from_laser;
    let mut err = [
        config.translation_error * normal(),
        config.translation_error * normal(),
        config.rotation_error * normal(),
    ];
    let sigma = [config.translation_error, config.translation_error, config.rotation_error];
    let mut prev: Option<Pose2> = None;
    let step = 0.5 * res; // sample spacing along a beam: at most every half cell
    for i in 0..log.len() {
        let truth = log.true_poses[i];
        if let Some(p) = prev {
            let s = p.distance(&truth);
            let rho = (-s / config.correlation_length).exp();
            let k = (1.0 - rho * rho).max(0.0).sqrt();
            for (e, sg) in err.iter_mut().zip(sigma) {
                *e = rho * *e + k * sg * normal();
            }
        }
        prev = Some(truth);
        let used = Pose2::new(
            truth.x + err[0] + config.jitter_translation * normal(),
            truth.y + err[1] + config.jitter_translation * normal(),
            truth.yaw + err[2] + config.jitter_rotation * normal(),
        );
        let map_from_laser = used * base_from_laser;
        let ranges = &log.ranges[i * log.beams..(i + 1) * log.beams];
        for (k, &r) in ranges.iter().enumerate() {
            let r = r as f64;
            let hit = r.is_finite() && r >= laser.range_min && r < laser.range_max;
            let length = if hit { r } else { config.max_range_free.min(laser.range_max) };
            if length <= 0.0 {
                continue;
            }
            let theta = map_from_laser.yaw + laser.angle_min() + k as f64 * laser.angle_increment();
            let (s, c) = theta.sin_cos();
            let (ox, oy) = (map_from_laser.x, map_from_laser.y);
            let end = template.world_to_cell(ox + c * length, oy + s * length);
            // Free along the beam up to (not into) the end cell; each cell counted once.
            let mut last = (i64::MIN, i64::MIN);
            // Past the grid's farthest corner every cell is off the map: the walk stops there
            // (a max_range_free and range_max of 10³⁰⁰ m made it run for ever).
            let walk = length.min(farthest_corner(template, ox, oy) + res);
            let n = (walk / step).ceil() as usize;
            for j in 0..n {
                let t = j as f64 * step;
                let cell = template.world_to_cell(ox + c * t, oy + s * t);
                if cell == last || (hit && cell == end) {
                    continue;
                }
                last = cell;
                if template.contains(cell.0, cell.1) {
                    visits[template.index(cell.0 as usize, cell.1 as usize)] += 1;
                }
            }
            if hit && template.contains(end.0, end.1) {
                let idx = template.index(end.0 as usize, end.1 as usize);
                visits[idx] += 1;
                hits[idx] += 1;
            }
        }
    }
    let data = hits
        .iter()
        .zip(&visits)
        .map(|(&hc, &vc)| {
            if vc == 0 {
                -1
            } else if hc as f64 / vc as f64 > config.occupied_threshold {
                100
            } else {
                0
            }
        })
        .collect();
    OccupancyGrid::new(w, h, res, template.origin(), data)
}

/// Distance [m] from the map point `(x, y)` to the farthest corner of `grid`.
fn farthest_corner(grid: &OccupancyGrid, x: f64, y: f64) -> f64 {
    let (w, h) =
        (grid.width() as f64 * grid.resolution(), grid.height() as f64 * grid.resolution());
    [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .map(|&(gx, gy)| {
            let (cx, cy) = grid.origin().transform_point(gx, gy);
            (cx - x).hypot(cy - y)
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::sim::{simulate, Path, SimConfig, World};

    fn log() -> SimLog {
        let world = World::builtin("paper-empty").unwrap();
        let path = Path::builtin("figure8", &world).unwrap();
        simulate(&world, &path, &SimConfig::default(), 20.0, 5).unwrap()
    }

    #[test]
    fn exact_poses_reproduce_the_walls() {
        // With no pose error the built map agrees with the rasterised ground truth on the cells
        // it saw: nearly every occupied map cell lies within one cell of a true obstacle cell.
        let log = log();
        let zero = MappingConfig {
            translation_error: 0.0,
            rotation_error: 0.0,
            jitter_translation: 0.0,
            jitter_rotation: 0.0,
            ..MappingConfig::default()
        };
        let built = map_from_log(&log, &zero, 1).unwrap();
        let truth = &log.map;
        let (mut occ, mut near) = (0usize, 0usize);
        for row in 0..built.height() as i64 {
            for col in 0..built.width() as i64 {
                if built.get(col, row) == Some(100) {
                    occ += 1;
                    let close = (-1..=1)
                        .any(|dr| (-1..=1).any(|dc| truth.get(col + dc, row + dr) == Some(100)));
                    near += close as usize;
                }
            }
        }
        assert!(occ > 300, "{occ} occupied cells");
        assert!(near as f64 / occ as f64 > 0.99, "{near} of {occ} near a true obstacle");
        let (free, _, unknown) = built.class_counts();
        assert!(free > 1000 && unknown > 0);
    }

    #[test]
    fn pose_errors_blur_the_map_and_are_seeded() {
        let log = log();
        let cfg = MappingConfig { translation_error: 0.05, ..MappingConfig::default() };
        let a = map_from_log(&log, &cfg, 7).unwrap();
        let b = map_from_log(&log, &cfg, 7).unwrap();
        let c = map_from_log(&log, &cfg, 8).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let zero = MappingConfig {
            translation_error: 0.0,
            rotation_error: 0.0,
            jitter_translation: 0.0,
            jitter_rotation: 0.0,
            ..cfg
        };
        let exact = map_from_log(&log, &zero, 7).unwrap();
        let (_, occ_blur, _) = a.class_counts();
        let (_, occ_exact, _) = exact.class_counts();
        assert!(occ_blur > occ_exact, "blurred {occ_blur} vs exact {occ_exact} occupied cells");
    }

    #[test]
    fn validation_names_the_field() {
        let log = log();
        let bad = MappingConfig { correlation_length: 0.0, ..MappingConfig::default() };
        let e = map_from_log(&log, &bad, 1).unwrap_err();
        assert!(matches!(e, Error::Config { ref key, .. } if key == "correlation_length"));
        let bad = MappingConfig { occupied_threshold: 1.0, ..MappingConfig::default() };
        assert!(map_from_log(&log, &bad, 1).is_err());
    }
}
