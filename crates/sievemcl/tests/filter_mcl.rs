//! The MCL loop on simulated runs in the paper's room (the `sim` module: exact vector-geometry
//! laser, noisy odometry, the modeled objects rasterised at 0.05 m as the map).
//!
//! What these prove: pose tracking holds within 0.1 m / 0.05 rad mean error on a figure-8;
//! global localization from a uniform belief ends within 0.2 m; a kidnapped robot (carried 5 m
//! by the simulator, unseen by the odometry) is found again with the default recovery, flagged
//! unconverged while lost, and stays lost with recovery off; results depend on the seed only,
//! not on the thread count.

use std::sync::Arc;

use sievemcl::filter::{Config, ConfigValue, Estimate, Mcl};
use sievemcl::geometry::{angle_diff, Pose2};
use sievemcl::sim::{simulate, Object, Path, SimConfig, SimLog, World};

/// The paper's room with five more modeled objects near the walls, clear of the figure-8: a
/// richer map, in which a kidnapped filter's wrong hypothesis explains the scans clearly worse
/// than the truth (in the bare room, shifted poses explain them almost as well).
fn furnished_room() -> World {
    let mut objects = World::builtin("paper-empty").unwrap().objects().to_vec();
    objects.extend([
        Object::circle((1.0, 1.0), 0.3, true),
        Object::rectangle((4.0, 6.3), (0.8, 0.6), 0.3, true),
        Object::rectangle((8.8, 6.0), (0.5, 0.5), 0.0, true),
        Object::circle((6.5, 0.8), 0.25, true),
        Object::rectangle((0.7, 5.5), (0.4, 1.0), 0.0, true),
    ]);
    World::new("paper-furnished", objects).unwrap().with_interior_point((5.0, 3.5)).unwrap()
}

fn run_log(world: &str, path: &str, duration: f64, seed: u64) -> SimLog {
    run_log_with(world, path, duration, seed, &SimConfig::default())
}

fn run_log_with(world: &str, path: &str, duration: f64, seed: u64, cfg: &SimConfig) -> SimLog {
    let world =
        if world == "paper-furnished" { furnished_room() } else { World::builtin(world).unwrap() };
    let path = Path::builtin(path, &world).unwrap();
    simulate(&world, &path, cfg, duration, seed).unwrap()
}

fn config(pairs: &[(&str, ConfigValue)]) -> Config {
    let (c, r) = Config::from_pairs(pairs.iter().cloned()).unwrap();
    assert!(r.unknown_keys.is_empty());
    c
}

/// A filter on `log`'s map with the keys `pairs`.
fn filter_on(log: &SimLog, pairs: &[(&str, ConfigValue)]) -> Mcl {
    Mcl::new(Arc::new(log.map.clone()), config(pairs)).unwrap()
}

/// The keys of a beam-model filter of `min..=max` particles seeded `seed`, whose beams combine
/// by `combine`.
fn beam_keys(min: i64, max: i64, seed: i64, combine: &str) -> Vec<(&'static str, ConfigValue)> {
    vec![
        ("min_particles", ConfigValue::Int(min)),
        ("max_particles", ConfigValue::Int(max)),
        ("seed", ConfigValue::Int(seed)),
        ("laser_model_type", "beam".into()),
        ("combine", combine.into()),
    ]
}

fn errors(e: &Estimate, truth: &Pose2) -> (f64, f64) {
    (e.pose.distance(truth), angle_diff(e.pose.yaw, truth.yaw).abs())
}

/// Runs the filter over scans `from..to` of `log`, returning per-update (translation, rotation)
/// errors of the updates that ran.
fn drive(mcl: &mut Mcl, log: &SimLog, from: usize, to: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in from..to {
        let scan = log.scan(i).unwrap();
        let e = mcl.update(log.odom_poses[i], &scan).unwrap();
        assert!(e.n_particles > 0 && !e.uniform_fallback, "scan {i}: {e:?}");
        if e.updated {
            out.push(errors(&e, &log.true_poses[i]));
        }
    }
    out
}

fn mean(v: &[(f64, f64)]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    (v.iter().map(|e| e.0).sum::<f64>() / n, v.iter().map(|e| e.1).sum::<f64>() / n)
}

#[test]
fn pose_tracking_holds_on_a_figure8() {
    // 25 s at 1 m/s: about 1.4 laps, an update at every scan (update_min_d 0.05 m).
    let log = run_log("paper-static", "figure8", 25.0, 7);
    let mut mcl = filter_on(&log, &beam_keys(500, 1000, 1, "product"));
    let t0 = log.true_poses[0];
    // amcl's default initial covariance: 0.5² m², 0.5² m², (π/12)² rad², around the truth.
    let a = std::f64::consts::PI / 12.0;
    mcl.init_pose(t0, [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, a * a]]).unwrap();
    let errs = drive(&mut mcl, &log, 0, log.len());
    assert!(errs.len() > 80, "{} updates", errs.len());
    // The first few updates shrink the initial 0.5 m cloud; the claim is about holding the pose.
    let (et, er) = mean(&errs[5..]);
    eprintln!("tracking: {} updates, mean error {et:.3} m, {er:.4} rad", errs.len());
    assert!(et < 0.1 && er < 0.05, "mean error {et:.3} m, {er:.4} rad");
    let worst = errs[5..].iter().map(|e| e.0).fold(0.0, f64::max);
    assert!(worst < 0.3, "worst {worst:.3} m");
    assert!(mcl.estimate().converged);
    assert!(mcl.particles().len() < 1000, "KLD should shrink the set when converged");
}

#[test]
fn global_localization_converges() {
    // The room with its two differently sized boxes has no rotational symmetry.
    let log = run_log("paper-empty", "figure8", 30.0, 11);
    let mut mcl = filter_on(&log, &beam_keys(300, 6000, 2, "product"));
    mcl.init_global().unwrap();
    let errs = drive(&mut mcl, &log, 0, log.len());
    let tail = &errs[errs.len() - 10..];
    let (et, er) = mean(tail);
    eprintln!("global: {} updates, last 10: {et:.3} m, {er:.4} rad", errs.len());
    assert!(et < 0.2 && er < 0.1, "last 10 updates: {et:.3} m, {er:.4} rad; all {errs:?}");
    assert!(mcl.estimate().converged);
}

#[test]
fn tracking_from_a_known_pose_keeps_it() {
    // Initialised tightly on the true pose, with augmented-MCL recovery on: the first
    // likelihood is the highest of the run, before motion noise spreads the particles. The
    // recovery averages must not read the later, lower likelihoods as a kidnapping: when both
    // started at the first likelihood, w_slow stayed above w_fast for hundreds of updates and
    // the injected random particles took the estimate 3.4 m away within 30 s.
    let log = run_log("paper-static", "figure8", 30.0, 1);
    let mut keys = beam_keys(1200, 1200, 1, "amcl");
    keys.extend([
        ("raycast_method", "bresenham".into()),
        ("laser_max_range", ConfigValue::Float(8.0)),
        ("recovery_alpha_slow", ConfigValue::Float(0.001)),
        ("recovery_alpha_fast", ConfigValue::Float(0.1)),
    ]);
    let mut mcl = filter_on(&log, &keys);
    let cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.0025]];
    mcl.init_pose(log.true_poses[0], cov).unwrap();
    let errs = drive(&mut mcl, &log, 0, log.len());
    assert!(errs.len() > 100, "{} updates", errs.len());
    let worst = errs.iter().map(|e| e.0).fold(0.0, f64::max);
    let (et, er) = mean(&errs);
    eprintln!(
        "known pose: {} updates, mean {et:.3} m, {er:.4} rad, worst {worst:.3} m",
        errs.len()
    );
    assert!(worst < 0.3 && et < 0.1, "mean {et:.3} m, worst {worst:.3} m");
}

/// Tracks the robot in the furnished room for 12 s, then the simulator carries it 5 m along
/// the figure-8 to a part of the room that looks different, without the odometry showing it.
/// Returns, per update after the kidnap, (seconds since the kidnap, error [m], converged).
fn kidnapped_log() -> (SimLog, usize) {
    let world = furnished_room();
    let path = Path::builtin("figure8", &world).unwrap();
    let plain = simulate(&world, &path, &SimConfig::default(), 12.0, 5).unwrap();
    let k = plain.len() - 1;
    // The first pose further along the path that is 5 m away as the crow flies.
    let ahead = simulate(&world, &path, &SimConfig::default(), 30.0, 5).unwrap();
    let from = plain.true_poses[k];
    let to = *ahead.true_poses[k..].iter().find(|p| p.distance(&from) >= 5.0).unwrap();
    let cfg = SimConfig {
        kidnap_time: Some(plain.times[k]),
        kidnap_pose: Some(to),
        ..SimConfig::default()
    };
    let log = run_log_with("paper-furnished", "figure8", 32.0, 5, &cfg);
    assert!(log.true_poses[k].distance(&log.true_poses[k - 1]) > 4.5);
    assert!(log.odom_poses[k].distance(&log.odom_poses[k - 1]) < 0.2);
    (log, k)
}

fn kidnap(recovery: bool) -> Vec<(f64, f64, bool)> {
    let (log, k) = kidnapped_log();
    let mut pairs = vec![("seed", ConfigValue::Int(3))];
    if !recovery {
        pairs.push(("recovery_fit_threshold", ConfigValue::Float(0.0)));
    }
    let mut mcl = filter_on(&log, &pairs);
    let cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.003]];
    mcl.init_pose(log.true_poses[0], cov).unwrap();
    let before = drive(&mut mcl, &log, 0, k);
    assert!(mean(&before[3..]).0 < 0.3, "{:?}", mean(&before[3..]));
    let mut out = Vec::new();
    for i in k..log.len() {
        let e = mcl.update(log.odom_poses[i], &log.scan(i).unwrap()).unwrap();
        out.push((log.times[i] - log.times[k], e.pose.distance(&log.true_poses[i]), e.converged));
    }
    eprintln!(
        "kidnap (recovery {recovery}): errors {:?}",
        out.iter().step_by(5).map(|e| (e.1 * 100.0).round() / 100.0).collect::<Vec<_>>()
    );
    out
}

#[test]
fn kidnapped_robot_found_with_the_default_recovery() {
    let run = kidnap(true);
    // Found: from some time on every estimate is within 0.5 m (the room's tracking error with
    // the default likelihood field reaches 0.3 m); the bound is 10 s.
    let last_off = run.iter().rposition(|e| e.1 > 0.5).unwrap();
    let found = run[last_off + 1].0;
    assert!(found < 10.0, "found after {found:.1} s");
    // While lost (more than 1 m off), the filter says so.
    let lost: Vec<_> = run.iter().filter(|e| e.1 > 1.0).collect();
    assert!(!lost.is_empty());
    assert!(lost.iter().all(|e| !e.2), "converged while lost: {lost:?}");
    assert!(run.last().unwrap().2, "not converged at the end");
}

#[test]
fn kidnapped_robot_stays_lost_with_recovery_off() {
    let run = kidnap(false);
    let tail = &run[run.len() - 20..];
    assert!(tail.iter().all(|e| e.1 > 1.0), "recovery off should stay lost: {tail:?}");
}

#[test]
fn a_recovery_reset_is_the_same_at_any_thread_count() {
    let (log, k) = kidnapped_log();
    let run = |threads: i64| {
        let pairs = [("seed", ConfigValue::Int(3)), ("threads", ConfigValue::Int(threads))];
        let mut mcl = filter_on(&log, &pairs);
        mcl.init_pose(log.true_poses[0], [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.003]])
            .unwrap();
        let mut injected = 0;
        for i in 0..k + 15 {
            injected += mcl.update(log.odom_poses[i], &log.scan(i).unwrap()).unwrap().injected;
        }
        let p = mcl.particles();
        let bits: Vec<u64> = p
            .x()
            .iter()
            .chain(p.y())
            .chain(p.yaw())
            .chain(p.weights())
            .map(|v| v.to_bits())
            .collect();
        (injected, bits)
    };
    let (a, b) = (run(1), run(2));
    assert!(a.0 > 10_000, "no global set was added: {}", a.0);
    assert_eq!(a.0, b.0);
    assert!(a.1 == b.1, "particles differ between 1 and 2 threads");
}

/// Runs 50 forced updates (KLD, recovery and resampling active) and returns the particles.
fn particles_after_50(threads: usize, pool_threads: Option<usize>) -> (Vec<f64>, Vec<f64>, u64) {
    let log = run_log("paper-static", "figure8", 5.0, 3);
    let cfg = config(&[
        ("max_particles", ConfigValue::Int(3000)),
        ("min_particles", ConfigValue::Int(100)),
        ("threads", ConfigValue::Int(threads as i64)),
        ("seed", ConfigValue::Int(42)),
        ("update_min_d", ConfigValue::Float(0.0)),
        ("update_min_a", ConfigValue::Float(0.0)),
    ]);
    let job = || {
        let mut mcl = Mcl::new(Arc::new(log.map.clone()), cfg).unwrap();
        for i in 0..50 {
            let e = mcl.update(log.odom_poses[i], &log.scan(i).unwrap()).unwrap();
            assert!(e.updated || i == 0);
        }
        let p = mcl.particles();
        let all: Vec<f64> = p.x().iter().chain(p.y()).chain(p.yaw()).copied().collect();
        (all, p.weights().to_vec(), mcl.rays_cast())
    };
    match pool_threads {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(job),
        None => job(),
    }
}

#[test]
fn same_seed_same_particles_at_any_thread_count() {
    let a = particles_after_50(1, None);
    let b = particles_after_50(2, None);
    // Bit-identical, not just close.
    assert_eq!(a.0.len(), b.0.len());
    assert!(a.0.iter().zip(&b.0).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(a.2, b.2);
    // threads: 0 inside rayon pools of 1 and 2 threads (it takes the pool's size).
    let c = particles_after_50(0, Some(1));
    let d = particles_after_50(0, Some(2));
    assert!(a.0.iter().zip(&c.0).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(c.0.iter().zip(&d.0).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn gated_updates_carry_the_estimate_forward_by_odometry() {
    // Between filter updates the estimate must follow the odometry (map → odom → base_link),
    // not stay where the last update left it: at 1 m/s and update_min_d = 0.25 m a frozen
    // estimate lags the robot by up to 0.25 m.
    let log = run_log("paper-empty", "figure8", 1.0, 3);
    let gates =
        [("update_min_d", 0.25), ("update_min_a", 0.2)].map(|(k, v)| (k, ConfigValue::Float(v)));
    let mut mcl =
        filter_on(&log, &[("seed", ConfigValue::Int(2)), gates[0].clone(), gates[1].clone()]);
    mcl.init_pose(log.true_poses[0], [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]])
        .unwrap();
    let scan = log.scan(0).unwrap();
    let odom0 = Pose2::new(1.0, 2.0, 0.5);
    let first = mcl.update(odom0, &scan).unwrap();
    assert!(first.updated);
    // 0.1 m forward and 0.05 rad left in the robot frame: below both gates (0.25 m, 0.2 rad).
    let step = Pose2::new(0.1, 0.0, 0.05);
    let gated = mcl.update(odom0 * step, &scan).unwrap();
    assert!(!gated.updated && gated.rays_cast == 0);
    let expected = first.pose * step;
    assert!(gated.pose.distance(&expected) < 1e-12, "{:?} vs {expected:?}", gated.pose);
    assert!(angle_diff(gated.pose.yaw, expected.yaw).abs() < 1e-12);
    assert!(gated.mean.distance(&(first.mean * step)) < 1e-12);
    assert_eq!(gated.covariance, first.covariance);
}

#[test]
fn corrupt_inputs_are_errors_not_nan() {
    let log = run_log("paper-empty", "figure8", 2.0, 3);
    let mut mcl = filter_on(
        &log,
        &[
            ("min_particles", ConfigValue::Int(500)),
            ("max_particles", ConfigValue::Int(600)),
            ("seed", ConfigValue::Int(2)),
        ],
    );
    let cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]];
    // An initial pose off the map is a wrong frame or unit, not a pose to track.
    let e = mcl.init_pose(Pose2::new(1000.0, 5.0, 0.0), cov).unwrap_err();
    assert!(e.to_string().contains("outside the map"), "{e}");
    mcl.init_pose(log.true_poses[0], cov).unwrap();
    let scan = log.scan(0).unwrap();
    mcl.update(log.odom_poses[0], &scan).unwrap();
    // A 1e300 m odometry jump used to give a NaN pose and covariance with finite weights.
    let far = Pose2::new(1e300, 0.0, 0.0);
    let e = mcl.update(far, &scan).unwrap_err();
    assert!(e.to_string().contains("odometry moved"), "{e}");
    // The filter is untouched and goes on.
    let est = mcl.update(log.odom_poses[1], &log.scan(1).unwrap()).unwrap();
    assert!(est.pose.is_finite() && est.covariance.iter().flatten().all(|c| c.is_finite()));
    assert!(est.pose.distance(&log.true_poses[1]) < 0.3, "{est:?}");
}
