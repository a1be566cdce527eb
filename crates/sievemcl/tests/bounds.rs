//! Every parameter that sizes an allocation, or a loop, is bounded with an error naming the key
//! and the bytes (issue 15): the grid's extent and `filled`'s cells, the motion noise, the
//! initial covariance, the simulator's log (duration × rates × beams), its control steps, its
//! beams per scan, its map raster, and the SLAM map's beam walk. Each case failed before: an
//! abort on a failed allocation, an infinite or NaN estimate, or a loop without end.

use std::sync::Arc;

use sievemcl::filter::{Config, ConfigValue, Mcl, MAX_PARTICLES};
use sievemcl::geometry::Pose2;
use sievemcl::map::OccupancyGrid;
use sievemcl::motion::MAX_NOISE;
use sievemcl::sensor::LaserScan;
use sievemcl::sim::{map_from_log, simulate, MappingConfig, Path, SimConfig, World, MAX_LOG_BYTES};
use sievemcl::Error;

fn room() -> OccupancyGrid {
    let mut data = vec![0i8; 20 * 20];
    for i in 0..20 {
        for j in [0, 19] {
            data[i * 20 + j] = 100;
            data[j * 20 + i] = 100;
        }
    }
    OccupancyGrid::new(20, 20, 0.1, Pose2::IDENTITY, data).unwrap()
}

fn map_field(e: &Error) -> &str {
    match e {
        Error::Map { field, .. } => field,
        other => panic!("expected a map error, got {other:?}"),
    }
}

fn config_key(e: &Error) -> &str {
    match e {
        Error::Config { key, .. } => key,
        other => panic!("expected a configuration error, got {other:?}"),
    }
}

#[test]
fn a_grid_reaches_at_most_a_million_km() {
    // A resolution of 1e300 m or an origin at 1e308 m made the estimate's covariance infinite.
    let cells = || vec![0i8; 9];
    let e = OccupancyGrid::new(3, 3, 1e300, Pose2::IDENTITY, cells()).unwrap_err();
    assert_eq!(map_field(&e), "resolution", "{e}");
    let e = OccupancyGrid::new(3, 3, 0.1, Pose2::new(1e308, 0.0, 0.0), cells()).unwrap_err();
    assert_eq!(map_field(&e), "origin", "{e}");
    assert!(e.to_string().contains("1e9"), "{e}");
    // Measured at the corners: a 9e8 m square reaches 9e8 m, turned by 45° 1.27e9 m.
    let yaw = std::f64::consts::FRAC_PI_4;
    assert!(OccupancyGrid::new(3, 3, 3e8, Pose2::new(0.0, 0.0, 0.0), cells()).is_ok());
    assert!(OccupancyGrid::new(3, 3, 3e8, Pose2::new(0.0, 0.0, yaw), cells()).is_err());
    // UTM-sized coordinates are maps like any other.
    assert!(
        OccupancyGrid::new(3, 3, 0.05, Pose2::new(500_000.0, 5_000_000.0, 0.3), cells()).is_ok()
    );
    // `filled` allocates: past 2^27 cells it says how many bytes instead of aborting.
    let e = OccupancyGrid::filled(1 << 20, 1 << 20, 0.1, Pose2::IDENTITY, 0).unwrap_err();
    assert_eq!(map_field(&e), "data");
    assert!(e.to_string().contains("1099511627776 bytes"), "{e}");
    assert!(OccupancyGrid::filled(usize::MAX, 2, 0.1, Pose2::IDENTITY, 0).is_err());
}

#[test]
fn motion_noise_is_at_most_a_million() {
    // At 1e308 the noise draws overflowed: a NaN pose (stationary) or an infinite covariance.
    for key in ["alpha1", "alpha3", "alpha5", "odom_alpha2", "stationary_translation_stddev"] {
        let e = Config::from_pairs([(key, ConfigValue::Float(1e308))]).unwrap_err();
        assert_eq!(config_key(&e), key, "{e}");
        assert!(e.to_string().contains("10⁶"), "{e}");
        assert!(Config::from_pairs([(key, ConfigValue::Float(MAX_NOISE))]).is_ok());
    }
}

#[test]
fn an_initial_spread_beyond_any_map_is_refused() {
    let pairs =
        [("max_particles", ConfigValue::Int(200)), ("min_particles", ConfigValue::Int(100))];
    let cfg = Config::from_pairs(pairs).unwrap().0;
    let mut mcl = Mcl::new(Arc::new(room()), cfg).unwrap();
    let huge = [[1e300, 0.0, 0.0], [0.0, 1e300, 0.0], [0.0, 0.0, 0.1]];
    let e = mcl.init_pose(Pose2::new(1.0, 1.0, 0.0), huge).unwrap_err();
    assert!(matches!(e, Error::InvalidArgument { ref name, .. } if name == "cov"), "{e}");
    // A spread the docs allowed, 1e18 m² (10⁹ m), on a 2 m room: an estimate 4e8 m away with a
    // covariance of 3.6e-15 (issue 28). A standard deviation beyond the map's diagonal
    // (2.83 m here) puts nearly every particle off the map: refused, naming the bound; so is
    // one along a diagonal (the largest eigenvalue counts, not the diagonal entries).
    let diagonal = 2.0f64 * 2f64.sqrt();
    for cov in [
        [[1e18, 0.0, 0.0], [0.0, 1e18, 0.0], [0.0, 0.0, 0.1]],
        [[1.01 * diagonal * diagonal, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.1]],
        [[5.0, 4.99, 0.0], [4.99, 5.0, 0.0], [0.0, 0.0, 0.1]],
    ] {
        let e = mcl.init_pose(Pose2::new(1.0, 1.0, 0.0), cov).unwrap_err();
        assert!(matches!(e, Error::InvalidArgument { ref name, .. } if name == "cov"), "{e}");
        assert!(e.to_string().contains("map") && e.to_string().contains("init_global"), "{e}");
    }
    let s = 0.99 * diagonal;
    let wide = [[s * s, 0.0, 0.0], [0.0, s * s, 0.0], [0.0, 0.0, 1e6]];
    mcl.init_pose(Pose2::new(1.0, 1.0, 0.0), wide).unwrap();
    let scan = LaserScan::new(vec![0.5; 10], -1.0, 0.2, 0.0, 5.0, Pose2::IDENTITY).unwrap();
    let est = mcl.update(Pose2::IDENTITY, &scan).unwrap();
    assert!(est.pose.is_finite() && est.covariance.iter().flatten().all(|v| v.is_finite()));
    // The particle bound of issue 15's first round stands.
    let e = Config::from_pairs([("max_particles", ConfigValue::Int(MAX_PARTICLES as i64 + 1))])
        .unwrap_err();
    assert_eq!(config_key(&e), "max_particles");
}

fn static_world() -> (World, Path) {
    let world = World::builtin("paper-static").unwrap();
    let path = Path::builtin("figure8", &world).unwrap();
    (world, path)
}

#[test]
fn the_simulated_log_is_bounded_before_it_is_allocated() {
    let (world, path) = static_world();
    // 1e12 s of scans: 7e17 bytes, refused at once naming `duration` (it aborted).
    let e = simulate(&world, &path, &SimConfig::default(), 1e12, 1).unwrap_err();
    assert_eq!(config_key(&e), "duration", "{e}");
    assert!(e.to_string().contains("bytes") && e.to_string().contains(&MAX_LOG_BYTES.to_string()));
    // Beams per scan are bounded on their own (4 MiB a scan).
    let cfg = SimConfig { laser_beams: 1 << 30, ..SimConfig::default() };
    let e = simulate(&world, &path, &cfg, 1.0, 1).unwrap_err();
    assert_eq!(config_key(&e), "laser_beams", "{e}");
    // A small log whose integration would run for hours: control steps are bounded too.
    let cfg = SimConfig { control_rate: 1e7, ..SimConfig::default() };
    let e = simulate(&world, &path, &cfg, 1e4, 1).unwrap_err();
    assert_eq!(config_key(&e), "duration", "{e}");
    assert!(e.to_string().contains("control steps"), "{e}");
    // A map raster over 2^27 cells names map_resolution and the bytes.
    let cfg = SimConfig { map_resolution: 1e-4, ..SimConfig::default() };
    let e = simulate(&world, &path, &cfg, 1.0, 1).unwrap_err();
    assert_eq!(config_key(&e), "map_resolution", "{e}");
    assert!(e.to_string().contains("bytes"), "{e}");
}

#[test]
fn the_slam_map_walk_ends_at_the_grid() {
    // Max-range beams mark free space up to min(max_range_free, range_max): at 1e300 m both,
    // the walk along each beam took 1e301 steps. It now stops past the grid's farthest corner.
    let (world, path) = static_world();
    // Half the beams drop out and report range_max: those are the walks that never ended.
    let cfg = SimConfig {
        laser_range_max: 1e300,
        laser_beams: 31,
        laser_p_dropout: 0.5,
        ..SimConfig::default()
    };
    let log = simulate(&world, &path, &cfg, 1.0, 3).unwrap();
    let far = MappingConfig { max_range_free: 1e300, ..MappingConfig::default() };
    let near = MappingConfig { max_range_free: 1e3, ..MappingConfig::default() };
    // 1e3 m is past the room's far corner already, so both maps are the same.
    assert_eq!(map_from_log(&log, &far, 1).unwrap(), map_from_log(&log, &near, 1).unwrap());
}
