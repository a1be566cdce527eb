//! The filter's hot paths on one core: a full update (motion + likelihood field + resampling +
//! estimate) for N ∈ {1k, 5k, 20k, 100k} particles and M = 360 beams, and resampling alone at
//! N = 5000 (systematic at a fixed count; KLD-sampling with recovery injection).
//!
//! World: the simulator's `paper-static` room (10 m × 7 m, 0.05 m map); laser 360 beams over
//! 360°, 8 m. Particles: a Gaussian cloud (σ 0.3 m, 0.2 rad) around the true pose, so the
//! likelihoods are spread as in tracking. `Throughput::Elements(N)`: criterion reports
//! particles per second. Every measurement runs in a one-thread rayon pool (`threads = 1`).
//!
//! `update_lf_5000x60` (issue 9's target: ≤ 1 ms on one core, ≥ 1.7× faster on 2 threads): the
//! default configuration but for the likelihood field, `max_beams` 60, a fixed 5000 particles,
//! recovery off and no update gate (as `sievemcl bench` runs it), tracking a robot along the
//! figure-8 in `paper-static` (360 beams over 360°, 10 Hz, 0.1 m between scans) with exact
//! odometry, so every call is a full update (motion, model, resampling when due, estimate, fit).
//! The walk goes back and forth along the log, so the odometry never jumps. 1 and 2 threads.
//!
//! `update_lf_many_x60`: the same with 100 000 and 200 000 particles on one thread, and the
//! process's peak RSS (issue 26's point 4).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use sievemcl::filter::{
    Config, ConfigValue, Estimate, Mcl, ParticleSet, ResampleParams, Resampler,
};
use sievemcl::sim::{simulate, Path, SimConfig, World};
use sievemcl::Pose2;

struct Setup {
    map: Arc<sievemcl::OccupancyGrid>,
    scan: sievemcl::sensor::LaserScan,
    truth: Pose2,
}

/// `duration` [s] of the figure-8 in the paper's static room, a 360-beam full-turn laser,
/// seed 1.
fn figure8(duration: f64) -> sievemcl::sim::SimLog {
    let world = World::builtin("paper-static").expect("built-in world");
    let path = Path::builtin("figure8", &world).expect("built-in path");
    let cfg = SimConfig {
        laser_fov: 2.0 * std::f64::consts::PI,
        laser_beams: 360,
        ..SimConfig::default()
    };
    simulate(&world, &path, &cfg, duration, 1).expect("simulation")
}

fn setup() -> Setup {
    let log = figure8(1.0);
    Setup {
        map: Arc::new(log.map.clone()),
        scan: log.scan(5).expect("scan"),
        truth: log.true_poses[5],
    }
}

fn config(n: usize) -> Config {
    let pairs: Vec<(&str, ConfigValue)> = vec![
        ("min_particles", ConfigValue::Int(n as i64)),
        ("max_particles", ConfigValue::Int(n as i64)),
        ("beam_selection", "all".into()),
        ("laser_model_type", "likelihood_field".into()),
        ("combine", "product".into()),
        ("update_min_d", ConfigValue::Float(0.0)),
        ("update_min_a", ConfigValue::Float(0.0)),
        ("threads", ConfigValue::Int(1)),
        ("seed", ConfigValue::Int(1)),
    ];
    Config::from_pairs(pairs).expect("valid config").0
}

fn full_update(c: &mut Criterion) {
    let s = setup();
    let mut g = c.benchmark_group("filter_update_lf_m360");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(4));
    for n in [1_000usize, 5_000, 20_000, 100_000] {
        let mut mcl = Mcl::new(s.map.clone(), config(n)).expect("filter");
        let cov = [[0.09, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.04]];
        mcl.init_pose(s.truth, cov).expect("init");
        let mut k = 0u64;
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                // A small forward step each time, so every call runs the whole update.
                k += 1;
                let odom = Pose2::new(0.01 * k as f64, 0.0, 0.0);
                let e = mcl.update(odom, &s.scan).expect("update");
                black_box(e.pose)
            })
        });
    }
    g.finish();
}

fn tracking_config(threads: i64) -> Config {
    tracking_config_n(threads, 5000)
}

fn tracking_config_n(threads: i64, n: i64) -> Config {
    let pairs: Vec<(&str, ConfigValue)> = vec![
        ("min_particles", ConfigValue::Int(n)),
        ("max_particles", ConfigValue::Int(n)),
        // amcl's stride of 60 beams: the update the README's table times (×60).
        ("beam_selection", "stride".into()),
        ("max_beams", ConfigValue::Int(60)),
        ("laser_model_type", "likelihood_field".into()),
        ("update_min_d", ConfigValue::Float(0.0)),
        ("update_min_a", ConfigValue::Float(0.0)),
        ("recovery_alpha_slow", ConfigValue::Float(0.0)),
        ("recovery_alpha_fast", ConfigValue::Float(0.0)),
        ("threads", ConfigValue::Int(threads)),
        ("seed", ConfigValue::Int(1)),
    ];
    Config::from_pairs(pairs).expect("valid config").0
}

/// The walk of the `update_lf_*` groups: 20 s of the figure-8, its map and its scans.
struct Tracking {
    log: sievemcl::sim::SimLog,
    map: Arc<sievemcl::OccupancyGrid>,
    scans: Vec<sievemcl::sensor::LaserScan>,
}

impl Tracking {
    fn new() -> Self {
        let log = figure8(20.0);
        let map = Arc::new(log.map.clone());
        let scans = (0..log.len()).map(|i| log.scan(i).expect("scan")).collect();
        Tracking { log, map, scans }
    }

    /// A filter with `cfg`, tracking from the log's first pose, after one update there.
    fn filter(&self, cfg: Config) -> Mcl {
        let mut mcl = Mcl::new(self.map.clone(), cfg).expect("filter");
        let cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]];
        mcl.init_pose(self.log.true_poses[0], cov).expect("init");
        mcl.update(self.log.true_poses[0], &self.scans[0]).expect("update");
        mcl
    }

    /// Update `k` of the walk back and forth along the log (scans 1, 2, …, n−1, n−2, …, 0,
    /// 1, …), so the odometry never jumps.
    fn step(&self, mcl: &mut Mcl, k: usize) -> Estimate {
        let n = self.scans.len();
        let period = 2 * (n - 1);
        let j = k % period;
        let i = if j < n { j } else { period - j };
        mcl.update(self.log.true_poses[i], &self.scans[i]).expect("update")
    }
}

fn update_lf_tracking(c: &mut Criterion) {
    let walk = Tracking::new();
    let mut g = c.benchmark_group("update_lf_5000x60");
    g.sample_size(20);
    g.measurement_time(std::time::Duration::from_secs(5));
    g.throughput(Throughput::Elements(5000));
    for threads in [1i64, 2] {
        let mut mcl = walk.filter(tracking_config(threads));
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, _| {
            b.iter(|| {
                k += 1;
                let e = walk.step(&mut mcl, k);
                assert!(e.updated);
                black_box(e.pose)
            })
        });
    }
    g.finish();
}

/// The process's resident-set high-water mark [MiB] (Linux; NaN elsewhere).
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_owned();
            line.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(f64::NAN, |kib| kib / 1024.0)
}

/// `update_lf_many_x60`: as `update_lf_5000x60` on one thread with 100 000 and 200 000
/// particles (issue 26: ≤ 40 ms median at 200 000, and ≤ 60 MB of RSS on a small map). Prints
/// the process's peak RSS after each count, the whole benchmark process included: this runs
/// first, so the peak is this group's.
fn update_lf_many(c: &mut Criterion) {
    let walk = Tracking::new();
    let mut g = c.benchmark_group("update_lf_many_x60");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(6));
    for particles in [100_000i64, 200_000] {
        g.throughput(Throughput::Elements(particles as u64));
        let mut mcl = walk.filter(tracking_config_n(1, particles));
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(particles), &particles, |b, _| {
            b.iter(|| {
                k += 1;
                black_box(walk.step(&mut mcl, k).pose)
            })
        });
        eprintln!("update_lf_many_x60/{particles}: peak RSS {:.1} MiB", peak_rss_mib());
    }
    g.finish();
}

fn spread_set(n: usize, seed: u64) -> ParticleSet {
    use rand::Rng;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    let mut ll = Vec::with_capacity(n);
    for _ in 0..n {
        let (dx, dy, dt): (f64, f64, f64) =
            (rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
        x.push(5.0 + 2.0 * dx);
        y.push(3.5 + 2.0 * dy);
        t.push(dt);
        // A peaked likelihood over the cloud, like a scan's.
        ll.push(-20.0 * (dx * dx + dy * dy) - 5.0 * dt * dt);
    }
    let mut s = ParticleSet::from_poses(&x, &y, &t);
    s.reweight(&ll);
    s
}

fn resampling(c: &mut Criterion) {
    let n = 5_000;
    let template = spread_set(n, 3);
    let mut g = c.benchmark_group("resample_5000");
    g.throughput(Throughput::Elements(n as u64));
    let fixed = ResampleParams { min_particles: n, max_particles: n, err: 0.05, z: 3.0 };
    let kld = ResampleParams { min_particles: 500, max_particles: n, err: 0.05, z: 3.0 };
    for (name, params, inject) in
        [("systematic", fixed, 0.0), ("kld", kld, 0.0), ("kld_recovery_10pct", kld, 0.1)]
    {
        let mut r = Resampler::new();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut set = template.clone();
        g.bench_function(name, |b| {
            b.iter(|| {
                set.clone_from(&template);
                let o = r.resample(
                    &mut set,
                    &params,
                    inject,
                    |_| Pose2::new(1.0, 1.0, 0.0),
                    None,
                    &mut rng,
                );
                black_box(o)
            })
        });
    }
    // The copy of the template alone, to subtract from the figures above.
    let mut set = template.clone();
    g.bench_function("copy_only", |b| {
        b.iter(|| {
            set.clone_from(&template);
            black_box(set.len())
        })
    });
    g.finish();
}

criterion_group!(benches, update_lf_many, full_update, update_lf_tracking, resampling);
criterion_main!(benches);
