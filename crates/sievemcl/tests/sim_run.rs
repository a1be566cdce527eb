//! The simulator end to end: path following, moving obstacles, odometry, the laser's noise
//! models, determinism.

use sievemcl::geometry::angle_diff;
use sievemcl::sensor::BeamStatus;
use sievemcl::sim::{simulate, Motion, MotionMode, Object, Path, PathMode, SimConfig, World};
use sievemcl::{Error, Pose2};

/// Noise-free configuration: the robot's true motion is what the controller commands.
fn quiet() -> SimConfig {
    SimConfig { odom_alphas: [0.0; 4], laser_sigma: 0.0, ..SimConfig::default() }
}

/// Largest distance from the ground truth at every odometry sample to the path.
fn max_path_error(log: &sievemcl::sim::SimLog, path: &Path) -> f64 {
    log.true_stream.iter().map(|p| path.distance_to(p.x, p.y)).fold(0.0, f64::max)
}

#[test]
fn figure8_is_followed_within_2_cm_in_every_world() {
    // Tolerance: pure pursuit has no steady error on arcs; the lemniscate's curvature changes
    // smoothly (radius ≥ 0.75 m), so the error stays small (measured: 1.1 cm over 120 s, where
    // the curvature changes fastest); 2 cm bounds it.
    for name in ["paper-empty", "paper-static", "paper-moving"] {
        let world = World::builtin(name).unwrap();
        let path = Path::builtin("figure8", &world).unwrap();
        let log = simulate(&world, &path, &quiet(), 60.0, 1).unwrap();
        let err = max_path_error(&log, &path);
        assert!(err < 0.02, "{name}: max error {err} m");
        // 1 m/s along the path: ~60 m driven in 60 s (3.4 laps of 17.8 m).
        let driven: f64 = log.true_stream.windows(2).map(|w| w[0].distance(&w[1])).sum();
        assert!((driven - 60.0).abs() < 0.5, "{name}: drove {driven} m");
        assert!((path.length() - 17.77).abs() < 0.01, "{}", path.length());
    }
}

#[test]
fn c_shape_is_followed_back_and_forth() {
    // Curvature jumps from 0 to 1/m where the lines meet the arcs: a short transient (measured:
    // 1.7 cm over 120 s), bounded by 5 cm.
    let world = World::builtin("paper-moving").unwrap();
    let path = Path::builtin("c-shape", &world).unwrap();
    let log = simulate(&world, &path, &quiet(), 60.0, 1).unwrap();
    let err = max_path_error(&log, &path);
    assert!(err < 0.05, "max error {err} m");
    // It reaches the far end (2.5.. → (8.5, 1.2)) and comes back towards the start.
    let far = log
        .true_stream
        .iter()
        .map(|p| p.distance(&Pose2::new(8.5, 1.2, 0.0)))
        .fold(f64::MAX, f64::min);
    assert!(far < 0.05, "closest approach to the end {far}");
    let back_at = log
        .true_stream
        .iter()
        .zip(&log.odom_times)
        .filter(|(p, &t)| t > 25.0 && p.distance(&Pose2::new(8.5, 5.8, 0.0)) < 0.05)
        .count();
    assert!(back_at > 0, "never came back to the start");
}

#[test]
fn static_path_stands_still() {
    let world = World::builtin("paper-static").unwrap();
    let path = Path::builtin("static", &world).unwrap();
    let log = simulate(&world, &path, &SimConfig::default(), 3.0, 3).unwrap();
    let home = world.home().unwrap();
    assert!(log.true_poses.iter().all(|p| *p == home));
    // Standing still, odometry has no noise source: the diff model's noise scales with motion
    // (the increments are rounding-level, ~1e-16, from composing a pose with its inverse).
    assert!(log
        .odom_poses
        .iter()
        .all(|p| p.distance(&Pose2::IDENTITY) < 1e-12 && p.yaw.abs() < 1e-12));
    // But the laser is noisy: two scans differ.
    assert_ne!(log.ranges_of(0), log.ranges_of(1));
}

#[test]
fn paper_person_walks_in_and_out_of_view() {
    // The person's loop is 2·8 + 2·1.6 = 19.2 m at 1 m/s: over 19.2 s it is in front of the
    // standing robot (y = 2.2) about 8 s and behind it (y = 0.6, out of the 180° view) about 8 s.
    let world = World::builtin("paper-person").unwrap();
    let path = Path::builtin("static", &world).unwrap();
    let log = simulate(&world, &path, &quiet(), 19.2, 0).unwrap();
    let empty = simulate(&World::builtin("paper-empty").unwrap(), &path, &quiet(), 0.0, 0).unwrap();
    let seen = (0..log.len()).filter(|&i| log.ranges_of(i) != empty.ranges_of(0)).count();
    let frac = seen as f64 / log.len() as f64;
    assert!((0.35..0.65).contains(&frac), "person seen in {seen} of {} scans", log.len());
    // Scans that see the person are only ever shorter than the empty room's.
    for i in 0..log.len() {
        for (a, b) in log.ranges_of(i).iter().zip(empty.ranges_of(0)) {
            assert!(a <= b);
        }
    }
    assert!(Path::builtin("figure8", &world).is_ok());
    assert!(
        simulate(&world, &Path::builtin("figure8", &world).unwrap(), &quiet(), 30.0, 0).is_err()
    );
}

#[test]
fn waypoint_paths_once_and_loop() {
    let world = World::builtin("paper-empty").unwrap();
    let pts = vec![(1.0, 1.0), (8.0, 1.0), (8.0, 6.0)];
    let once = Path::waypoints(pts.clone(), PathMode::Once).unwrap();
    let log = simulate(&world, &once, &quiet(), 20.0, 0).unwrap();
    let last = log.true_poses.last().unwrap();
    assert!(last.distance(&Pose2::new(8.0, 6.0, 0.0)) < 0.05, "{last:?}");
    // The sharp corner is cut by at most about the lookahead distance (0.4 m) times sin 45°.
    assert!(max_path_error(&log, &once) < 0.3);
    let e = Path::waypoints(vec![(0.0, 0.0)], PathMode::Once).unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "path.waypoints"));
    let e = Path::builtin("figure9", &world).unwrap_err();
    assert!(e.to_string().contains("figure9"));
}

#[test]
fn figure8_is_rejected_outside_the_paper_room() {
    let world =
        World::new("box", vec![Object::rectangle((0.0, 0.0), (1.0, 1.0), 0.0, true)]).unwrap();
    let e = Path::builtin("figure8", &world).unwrap_err();
    assert!(e.to_string().contains("paper"), "{e}");
    assert!(Path::builtin("static", &world).is_err());
}

#[test]
fn paper_paths_keep_clear_of_every_obstacle() {
    // The built-in worlds are laid out so that neither path comes near an obstacle, moving or
    // not: the closest approach of the footprint (0.2 m) must leave ≥ 0.3 m. Checked on the
    // driven trajectory at every odometry sample over two minutes.
    for name in ["paper-empty", "paper-static", "paper-moving"] {
        let world = World::builtin(name).unwrap();
        for p in ["figure8", "c-shape"] {
            let path = Path::builtin(p, &world).unwrap();
            let log = simulate(&world, &path, &quiet(), 120.0, 0).unwrap();
            for (pose, &t) in log.true_stream.iter().zip(&log.odom_times) {
                let hit = world.at(t).intrusion(pose.x, pose.y, 0.5);
                assert!(hit.is_none(), "{name}/{p}: at t={t} {pose:?} near {hit:?}");
            }
        }
    }
}

#[test]
fn moving_obstacles_move_and_static_ones_do_not() {
    let world = World::builtin("paper-moving").unwrap();
    let path = Path::builtin("figure8", &world).unwrap();
    let log = simulate(&world, &path, &quiet(), 10.0, 0).unwrap();
    let n = log.objects;
    assert_eq!(n, 12); // walls, 3 modeled, 8 unmodeled
    let first = &log.object_positions[..n];
    let last = &log.object_positions[(log.len() - 1) * n..];
    for k in 0..4 {
        assert_eq!(first[k], last[k], "object {k} is fixed");
    }
    for (k, start) in first.iter().enumerate().skip(4) {
        let d = (0..log.len())
            .map(|i| {
                let p = log.object_positions[i * n + k];
                (start.0 - p.0).hypot(start.1 - p.1)
            })
            .fold(0.0, f64::max);
        assert!(d > 0.3, "object {k} moved only {d} m");
    }
    // Speed along the motion: object 4 moves at 0.3 m/s on a 0.8 m segment, back and forth.
    let m = world.objects()[4].motion.as_ref().unwrap();
    assert_eq!(m.position(0.0), (4.6, 2.1));
    let p = m.position(2.0);
    assert!((p.0 - 5.2).abs() < 1e-12 && (p.1 - 2.1).abs() < 1e-12);
    let p = m.position(4.0); // 1.2 m travelled: at the end (0.8) and 0.4 back.
    assert!((p.0 - 5.0).abs() < 1e-12, "{p:?}");
    // The laser sees them: the scans of the static and moving worlds differ.
    let s = simulate(&World::builtin("paper-static").unwrap(), &path, &quiet(), 10.0, 0).unwrap();
    assert_ne!(s.ranges_of(50), log.ranges_of(50));
}

#[test]
fn loop_motion_wraps() {
    let m = Motion {
        waypoints: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)],
        speed: 1.0,
        mode: MotionMode::Loop,
        start_offset: 0.5,
    };
    // Loop length 2 + √2; at t = 2 + √2 it is back where it started (0.5, 0).
    let l = 2.0 + 2f64.sqrt();
    assert!((m.length() - l).abs() < 1e-12);
    let p = m.position(l);
    assert!((p.0 - 0.5).abs() < 1e-9 && p.1.abs() < 1e-9, "{p:?}");
    let bad = Motion { speed: -1.0, ..m.clone() };
    let e = World::new("w", vec![Object::circle((0.0, 0.0), 0.1, false).moving(bad)]).unwrap_err();
    assert!(
        matches!(e, Error::World { object: Some(0), ref field, .. } if field == "motion.speed"),
        "{e}"
    );
}

#[test]
fn collisions_are_errors_naming_the_object() {
    let world = World::builtin("paper-empty").unwrap();
    // Straight through the modeled obstacle at (7.0, 3.5): object 1.
    let path = Path::waypoints(vec![(5.0, 3.5), (9.0, 3.5)], PathMode::Once).unwrap();
    let e = simulate(&world, &path, &quiet(), 5.0, 0).unwrap_err();
    match e {
        Error::World { object: Some(1), .. } => {}
        other => panic!("{other}"),
    }
    // A person walking into a standing robot.
    let person = Object::person(vec![(5.0, 5.0), (5.0, 1.0)], 1.0, MotionMode::Loop, 0.2);
    let mut objs = world.objects().to_vec();
    objs.push(person);
    let w2 = World::new("paper-person", objs).unwrap();
    let stand = Path::stationary(Pose2::new(5.0, 3.0, 0.0)).unwrap();
    let e = simulate(&w2, &stand, &quiet(), 5.0, 0).unwrap_err();
    assert!(matches!(e, Error::World { object: Some(4), .. }), "{e}");
    assert!(e.to_string().contains("robot at t ="), "{e}");
}

#[test]
fn odometry_matches_truth_without_noise_and_drifts_with_it() {
    let world = World::builtin("paper-static").unwrap();
    let path = Path::builtin("figure8", &world).unwrap();
    let log = simulate(&world, &path, &quiet(), 20.0, 0).unwrap();
    let start = log.true_poses[0];
    for (o, t) in log.odom_poses.iter().zip(&log.true_poses) {
        let expect = start.inverse() * *t;
        assert!(o.distance(&expect) < 1e-9 && angle_diff(o.yaw, expect.yaw).abs() < 1e-9);
    }
    let noisy = simulate(&world, &path, &SimConfig::default(), 20.0, 0).unwrap();
    assert_eq!(noisy.true_poses, log.true_poses, "odometry noise must not change the motion");
    let last = noisy.len() - 1;
    let drift = noisy.odom_poses[last].distance(&(start.inverse() * noisy.true_poses[last]));
    assert!(drift > 0.01 && drift < 2.0, "drift {drift}");
}

#[test]
fn odometry_noise_has_the_diff_model_spread() {
    // Straight line at 1 m/s, odometry at 10 Hz: each increment has δtrans = 0.1 m, δrot = 0,
    // so the translation error of one increment has σ = sqrt(α3)·0.1 m and the heading error
    // σ = sqrt(2·α2)·0.1 rad (rot1 and rot2 both get sqrt(α2)·δtrans). 1000 increments: the
    // sample std-dev is within 10% of σ with overwhelming probability (relative s.e. ≈ 2.2%).
    let world =
        World::new("line", vec![Object::rectangle((-5.0, 0.0), (0.5, 0.5), 0.0, true)]).unwrap();
    let path = Path::waypoints(vec![(0.0, 0.0), (200.0, 0.0)], PathMode::Once).unwrap();
    let cfg = SimConfig { odom_alphas: [0.0, 0.01, 0.04, 0.0], ..quiet() };
    let log = simulate(&world, &path, &cfg, 100.0, 9).unwrap();
    let mut dtrans = Vec::new();
    let mut dyaw = Vec::new();
    for k in 1..log.odom_stream.len() {
        let o = log.odom_stream[k - 1].between(&log.odom_stream[k]);
        let t = log.true_stream[k - 1].between(&log.true_stream[k]);
        dtrans.push(o.x.hypot(o.y) - t.x.hypot(t.y));
        dyaw.push(angle_diff(o.yaw, t.yaw));
    }
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        ((v.iter().map(|x| (x - m).powi(2)).sum::<f64>()) / (v.len() - 1) as f64).sqrt()
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (st, sy) = (sd(&dtrans), sd(&dyaw));
    assert!((st / (0.2 * 0.1) - 1.0).abs() < 0.1, "trans sd {st}");
    assert!((sy / (2f64.sqrt() * 0.1 * 0.1) - 1.0).abs() < 0.1, "yaw sd {sy}");
    // Zero mean: |mean| < 4 standard errors.
    assert!(mean(&dtrans).abs() < 4.0 * st / (dtrans.len() as f64).sqrt());
}

#[test]
fn laser_noise_models() {
    let world = World::builtin("paper-empty").unwrap();
    let path = Path::builtin("static", &world).unwrap();
    let exact = simulate(&world, &path, &quiet(), 10.0, 5).unwrap();
    // Noise-free scans are all identical and equal to the exact geometry.
    assert!((1..exact.len()).all(|i| exact.ranges_of(i) == exact.ranges_of(0)));
    let at = world.at(0.0);
    let laser = exact.true_poses[0].compose(&exact.laser.base_from_laser);
    let scan = exact.scan(0).unwrap();
    for k in 0..scan.len() {
        let z = at.cast(laser.x, laser.y, laser.yaw + scan.beam_angle(k), 8.0).unwrap_or(8.0);
        assert_eq!(scan.ranges()[k], z as f32);
    }
    // Gaussian noise: residuals over 101 scans × 181 beams have σ ≈ 0.01 m.
    let noisy = simulate(&world, &path, &SimConfig::default(), 10.0, 5).unwrap();
    let mut res = Vec::new();
    for i in 0..noisy.len() {
        for (a, b) in noisy.ranges_of(i).iter().zip(exact.ranges_of(0)) {
            if *b < 8.0 {
                res.push((*a - *b) as f64);
            }
        }
    }
    let sd = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
    assert!((sd / 0.01 - 1.0).abs() < 0.05, "σ = {sd} over {} beams", res.len());
    // Dropouts and short readings at 10% each: counts within 5 σ of binomial expectations.
    let cfg = SimConfig {
        laser_p_dropout: 0.1,
        laser_p_short: 0.1,
        laser_lambda_short: 1.0,
        laser_sigma: 0.0,
        ..quiet()
    };
    let log = simulate(&world, &path, &cfg, 10.0, 5).unwrap();
    let (mut drops, mut shorts, mut n) = (0usize, 0usize, 0usize);
    for i in 0..log.len() {
        for (a, b) in log.ranges_of(i).iter().zip(exact.ranges_of(0)) {
            if *b >= 8.0 {
                continue;
            }
            n += 1;
            if *a == 8.0 {
                drops += 1;
            } else if *a < *b {
                shorts += 1;
                assert!(*a >= 0.0);
            }
        }
    }
    let expect = 0.1 * n as f64;
    let five_sigma = 5.0 * (n as f64 * 0.1 * 0.9).sqrt();
    assert!((drops as f64 - expect).abs() < five_sigma, "{drops} of {n}");
    assert!((shorts as f64 - expect).abs() < five_sigma, "{shorts} of {n}");
    let st = log.scan(0).unwrap();
    assert!(st.status().contains(&BeamStatus::MaxRange));
}

#[test]
fn same_seed_same_log_bit_for_bit() {
    let world = World::builtin("paper-moving").unwrap();
    let path = Path::builtin("c-shape", &world).unwrap();
    let cfg = SimConfig { laser_p_dropout: 0.05, laser_p_short: 0.05, ..SimConfig::default() };
    let a = simulate(&world, &path, &cfg, 30.0, 1234).unwrap();
    let b = simulate(&world, &path, &cfg, 30.0, 1234).unwrap();
    assert_eq!(a, b);
    let bits = |l: &sievemcl::sim::SimLog| l.ranges.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    let c = simulate(&world, &path, &cfg, 30.0, 1235).unwrap();
    assert_ne!(a.ranges, c.ranges);
    assert_ne!(a.odom_poses, c.odom_poses);
    // The ground truth does not depend on the seed.
    assert_eq!(a.true_poses, c.true_poses);
}

#[test]
fn log_shapes_and_times() {
    let world = World::builtin("paper-static").unwrap();
    let path = Path::builtin("figure8", &world).unwrap();
    let cfg = SimConfig { odom_rate: 50.0, ..SimConfig::default() };
    let log = simulate(&world, &path, &cfg, 2.0, 0).unwrap();
    assert_eq!(log.len(), 21);
    assert_eq!(log.odom_times.len(), 101);
    assert_eq!(log.ranges.len(), 21 * 181);
    assert_eq!(log.times[20], 2.0);
    assert_eq!(log.object_positions.len(), 21 * log.objects);
    // Every scan coincides with an odometry sample.
    for (i, t) in log.times.iter().enumerate() {
        assert_eq!(log.odom_times[5 * i], *t);
        assert_eq!(log.odom_stream[5 * i], log.odom_poses[i]);
    }
    assert!(log.scan(21).is_err());
    let e = simulate(&world, &path, &cfg, -1.0, 0).unwrap_err();
    assert!(matches!(e, Error::InvalidArgument { ref name, .. } if name == "duration"));
}
