//! Observation-model kernels, ns per (beam · particle) on one core, and the sieve's ray-cast
//! saving on a real map.
//!
//! Map: `../shared/data/maps/tb3_sandbox.pgm` (Nav2 bring-up map, 384 × 384 at 0.05 m), read
//! here with map_server's trinary rule; a synthetic room map stands in when it is missing (the
//! bench says so). Scan: M = 360 beams over 2π, range_max 12 m, cast exactly from a free pose;
//! particles: N ∈ {1000, 5000} free poses spread over the map (fixed pseudo-random pattern).
//! The likelihood field runs with both distances (`surface`, the default, and amcl's
//! `cell_centre`, the baseline) in one group.
//! `Throughput::Elements(N·M)`: criterion's "elem/s" inverts to ns per beam·particle.
//! Every measurement runs in a one-thread rayon pool ("on one core").

#[path = "../tests/raycast_support/mod.rs"]
mod raycast_support;

use std::f64::consts::PI;
use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use raycast_support::process_cpu_seconds;
use sievemcl::config::NamedEnum;
use sievemcl::map::DistanceField;
use sievemcl::raycast::{Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCaster};
use sievemcl::sensor::{
    BeamModel, BeamModelParams, BeamSelection, Combine, FieldDistance, LaserScan, LikelihoodField,
    LikelihoodFieldParams, ObservationModel, PoseSlice,
};
use sievemcl::{OccupancyGrid, Pose2};

const M: usize = 360;
const RANGE_MAX: f64 = 12.0;

/// Minimal P5 PGM reader with map_server's trinary semantics (occupied_thresh 0.65,
/// free_thresh 0.196, negate 0): bench-only, the library does no file I/O.
fn read_pgm(path: &std::path::Path, resolution: f64, origin: Pose2) -> Option<OccupancyGrid> {
    let bytes = std::fs::read(path).ok()?;
    let mut fields = Vec::new();
    let mut pos = 0;
    while fields.len() < 4 {
        while bytes.get(pos)?.is_ascii_whitespace() {
            pos += 1;
        }
        if bytes[pos] == b'#' {
            while bytes.get(pos)? != &b'\n' {
                pos += 1;
            }
            continue;
        }
        let start = pos;
        while !bytes.get(pos)?.is_ascii_whitespace() {
            pos += 1;
        }
        fields.push(std::str::from_utf8(&bytes[start..pos]).ok()?.to_string());
    }
    pos += 1;
    if fields[0] != "P5" || fields[3] != "255" {
        return None;
    }
    let (w, h): (usize, usize) = (fields[1].parse().ok()?, fields[2].parse().ok()?);
    let pixels = bytes.get(pos..pos + w * h)?;
    let mut data = vec![0i8; w * h];
    for row in 0..h {
        for col in 0..w {
            // Image rows are top-down; grid row 0 is the bottom.
            let occ = (255.0 - pixels[(h - 1 - row) * w + col] as f64) / 255.0;
            data[row * w + col] = if occ > 0.65 {
                100
            } else if occ < 0.196 {
                0
            } else {
                -1
            };
        }
    }
    OccupancyGrid::new(w, h, resolution, origin, data).ok()
}

fn synthetic_room() -> OccupancyGrid {
    let n = 384;
    let mut data = vec![0i8; n * n];
    for i in 0..n {
        for j in 0..n {
            let wall = i == 0 || j == 0 || i == n - 1 || j == n - 1 || (i % 96 == 0 && j % 96 > 20);
            if wall {
                data[j * n + i] = 100;
            }
        }
    }
    OccupancyGrid::new(n, n, 0.05, Pose2::new(-9.6, -9.6, 0.0), data)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn map() -> (OccupancyGrid, &'static str) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/maps/tb3_sandbox.pgm");
    match read_pgm(&path, 0.05, Pose2::new(-10.0, -10.0, 0.0)) {
        Some(g) => (g, "tb3_sandbox.pgm"),
        None => {
            eprintln!("note: {} not found, benchmarking a synthetic room map", path.display());
            (synthetic_room(), "synthetic")
        }
    }
}

/// Free poses at least 0.2 m from any obstacle, by a fixed xorshift pattern.
fn free_poses(grid: &OccupancyGrid, n: usize, seed: u64) -> Vec<Pose2> {
    let df = DistanceField::new(grid, true);
    let mut next = raycast_support::rng::xorshift(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let c = (next() * grid.width() as f64) as i64;
        let r = (next() * grid.height() as f64) as i64;
        if grid.get(c, r) == Some(0) && df.get(c, r).is_some_and(|d| d > 0.2) {
            let (x, y) = grid.cell_center(c, r);
            out.push(Pose2::new(x, y, (next() * 2.0 - 1.0) * PI));
        }
    }
    out
}

struct Setup {
    grid: OccupancyGrid,
    scan: LaserScan,
    /// Poses spread over the whole map (global localization).
    x: Vec<f64>,
    y: Vec<f64>,
    yaw: Vec<f64>,
    /// Poses within ±0.25 m, ±0.1 rad of the scan's pose (tracking).
    cx: Vec<f64>,
    cy: Vec<f64>,
    cyaw: Vec<f64>,
}

fn setup() -> Setup {
    let (grid, name) = map();
    eprintln!("map: {name}, {}×{} cells at {} m", grid.width(), grid.height(), grid.resolution());
    let exact = sievemcl::raycast::ExactCaster::new(&grid, RANGE_MAX, ObstaclePolicy::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let truth = free_poses(&grid, 1, 7)[0];
    let inc = 2.0 * PI / M as f64;
    let ranges = (0..M).map(|k| exact.cast(truth.x, truth.y, truth.yaw + k as f64 * inc)).collect();
    let scan = LaserScan::new(ranges, -PI, inc, 0.0, RANGE_MAX, Pose2::IDENTITY)
        .unwrap_or_else(|e| panic!("{e}"));
    let poses = free_poses(&grid, 5000, 99);
    let jitter = |i: usize, k: u64| {
        let h = (i as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(k).rotate_left(17);
        ((h >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    Setup {
        cx: (0..5000).map(|i| truth.x + 0.25 * jitter(i, 1)).collect(),
        cy: (0..5000).map(|i| truth.y + 0.25 * jitter(i, 2)).collect(),
        cyaw: (0..5000).map(|i| truth.yaw + 0.1 * jitter(i, 3)).collect(),
        x: poses.iter().map(|p| p.x).collect(),
        y: poses.iter().map(|p| p.y).collect(),
        yaw: poses.iter().map(|p| p.yaw).collect(),
        grid,
        scan,
    }
}

/// CPU ns per element of `run` (which processes `elems` elements): repeats it for at least
/// 2 s of CPU time so that the 10 ms tick resolution costs under 1 %. On a machine shared with
/// other builds, CPU time is a steadier figure than criterion's wall-clock time.
fn cpu_ns_per_elem(elems: u64, mut run: impl FnMut()) -> Option<f64> {
    let start = process_cpu_seconds()?;
    let mut reps = 0u64;
    loop {
        run();
        reps += 1;
        let used = process_cpu_seconds()? - start;
        if used >= 2.0 {
            return Some(used * 1e9 / (reps * elems) as f64);
        }
    }
}

/// Whether the CPU-time measurement `name` runs: every one without a criterion filter, else
/// those whose name contains the filter (`cargo bench --bench sensor -- beam_model/lut`), so that
/// a filtered run (or a `--profile-time` profile) measures only what it names.
fn wanted(name: &str) -> bool {
    const WITH_VALUE: [&str; 7] = [
        "--save-baseline",
        "--baseline",
        "--output-format",
        "--color",
        "--plotting-backend",
        "--format",
        "--logfile",
    ];
    let args: Vec<String> = std::env::args().skip(1).collect();
    let filters: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| {
            !a.starts_with('-')
                && a.parse::<f64>().is_err()
                && (*i == 0 || !WITH_VALUE.contains(&args[i - 1].as_str()))
        })
        .map(|(_, a)| a)
        .collect();
    filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()))
}

fn one_core() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap_or_else(|e| panic!("{e}"))
}

fn bench_models(c: &mut Criterion) {
    let s = setup();
    let pool = one_core();
    let all: Vec<usize> = (0..M).collect();
    let valid = BeamSelection::All.select_with_max_range(&s.scan);
    eprintln!("scan: {} of {M} beams valid or max-range", valid.len());

    // The surface field (the default) beside amcl's cell-centre field, the baseline, in one
    // group: `likelihood_field/{surface,cell_centre}/{product,amcl}/{spread,clustered}/N`.
    let distances = [FieldDistance::Surface, FieldDistance::CellCentre];
    let field = |distance, combine| {
        let p = LikelihoodFieldParams::default();
        LikelihoodField::with_distance(&s.grid, p, distance, combine)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let mut g = c.benchmark_group("likelihood_field");
    for distance in distances {
        for combine in [Combine::PRODUCT, Combine::AmclCubicSum] {
            let lf = field(distance, combine);
            let name = if combine == Combine::PRODUCT { "product" } else { "amcl" };
            for (spread, x, y, yaw) in
                [("spread", &s.x, &s.y, &s.yaw), ("clustered", &s.cx, &s.cy, &s.cyaw)]
            {
                for n in [1000usize, 5000] {
                    let poses = PoseSlice { x: &x[..n], y: &y[..n], yaw: &yaw[..n] };
                    let mut out = vec![0.0; n];
                    g.throughput(Throughput::Elements((n * M) as u64));
                    let id = format!("{}/{name}/{spread}", distance.name());
                    g.bench_with_input(BenchmarkId::new(id, n), &n, |b, _| {
                        b.iter(|| {
                            pool.install(|| {
                                lf.log_likelihoods(&s.scan, black_box(&all), poses, &mut out)
                            })
                        })
                    });
                }
            }
        }
    }
    g.finish();
    for distance in distances {
        for combine in [Combine::PRODUCT, Combine::AmclCubicSum] {
            let lf = field(distance, combine);
            let name = format!(
                "{}/{}",
                distance.name(),
                if combine == Combine::PRODUCT { "product" } else { "amcl" }
            );
            for (spread, x, y, yaw) in
                [("spread", &s.x, &s.y, &s.yaw), ("clustered", &s.cx, &s.cy, &s.cyaw)]
            {
                for n in [1000usize, 5000] {
                    if !wanted(&format!("likelihood_field/{name}/{spread}/{n}")) {
                        continue;
                    }
                    let poses = PoseSlice { x: &x[..n], y: &y[..n], yaw: &yaw[..n] };
                    let mut out = vec![0.0; n];
                    let ns = cpu_ns_per_elem((n * M) as u64, || {
                        pool.install(|| {
                            lf.log_likelihoods(&s.scan, black_box(&all), poses, &mut out)
                        });
                    });
                    if let Some(ns) = ns {
                        eprintln!(
                            "cpu-time: likelihood_field/{name}/{spread}/{n}: {ns:.2} ns per \
                             beam·particle"
                        );
                    }
                }
            }
        }
    }

    let mut g = c.benchmark_group("beam_model");
    g.sample_size(10);
    for &method in RayCastMethod::ALL {
        let config = RayCastConfig::new(method, RANGE_MAX, ObstaclePolicy::default());
        let caster = match Caster::build(&s.grid, &config) {
            Ok(c) => Arc::new(c),
            Err(e) => {
                eprintln!("beam_model/{method}: skipped ({e})");
                continue;
            }
        };
        let model = BeamModel::new(BeamModelParams::default(), caster.clone(), Combine::PRODUCT)
            .unwrap_or_else(|e| panic!("{e}"));
        let angles: Vec<f64> = valid.iter().map(|&k| s.scan.beam_angle(k)).collect();
        for (spread, x, y, yaw) in
            [("spread", &s.x, &s.y, &s.yaw), ("clustered", &s.cx, &s.cy, &s.cyaw)]
        {
            for n in [1000usize, 5000] {
                let poses = PoseSlice { x: &x[..n], y: &y[..n], yaw: &yaw[..n] };
                let mut out = vec![0.0; n];
                g.throughput(Throughput::Elements((n * valid.len()) as u64));
                g.bench_with_input(
                    BenchmarkId::new(format!("{}/{spread}", method.name()), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            pool.install(|| {
                                model.log_likelihoods(&s.scan, black_box(&valid), poses, &mut out)
                            })
                        })
                    },
                );
                let wanted = wanted(&format!("beam_model/{}/{spread}/{n}", method.name()));
                let ns = wanted.then(|| {
                    cpu_ns_per_elem((n * valid.len()) as u64, || {
                        pool.install(|| {
                            model.log_likelihoods(&s.scan, black_box(&valid), poses, &mut out)
                        });
                    })
                });
                if let Some(Some(ns)) = ns {
                    eprintln!(
                        "cpu-time: beam_model/{}/{spread}/{n}: {ns:.2} ns per beam·particle",
                        method.name()
                    );
                }
                // Reference: the ray casts alone (same poses and beams), to show the model's
                // own cost per beam·particle.
                if n == 5000 {
                    let mut buf = vec![0f32; angles.len()];
                    g.bench_with_input(
                        BenchmarkId::new(format!("{}/{spread}/casts_only", method.name()), n),
                        &n,
                        |b, _| {
                            b.iter(|| {
                                for i in 0..n {
                                    caster.cast_pose(
                                        x[i],
                                        y[i],
                                        yaw[i],
                                        black_box(&angles),
                                        &mut buf,
                                    );
                                }
                                buf[0]
                            })
                        },
                    );
                }
            }
        }
    }
    g.finish();

    // The sieve's saving: beams kept and ray casts made by the beam model, per d.
    let exact = Arc::new(
        Caster::build(
            &s.grid,
            &RayCastConfig::new(RayCastMethod::Exact, RANGE_MAX, ObstaclePolicy::default()),
        )
        .unwrap_or_else(|e| panic!("{e}")),
    );
    let model = BeamModel::new(BeamModelParams::default(), exact, Combine::PRODUCT)
        .unwrap_or_else(|e| panic!("{e}"));
    let n = 1000;
    let poses = PoseSlice { x: &s.x[..n], y: &s.y[..n], yaw: &s.yaw[..n] };
    let mut out = vec![0.0; n];
    let base = model.log_likelihoods(&s.scan, &BeamSelection::All.select(&s.scan), poses, &mut out);
    eprintln!("sieve saving (beam model, exact caster, N = {n}, M = {M}):");
    eprintln!("  {:>6} {:>6} {:>10} {:>8}", "d [m]", "beams", "rays_cast", "ratio");
    let mut g = c.benchmark_group("sieve_beam_model_exact");
    g.sample_size(10);
    for d in [0.0, 0.05, 0.1, 0.3, 0.5, 0.7, 1.0, 1.5] {
        let beams = BeamSelection::Sieve { d }.select(&s.scan);
        let rays = model.log_likelihoods(&s.scan, &beams, poses, &mut out);
        eprintln!("  {d:>6.2} {:>6} {rays:>10} {:>8.4}", beams.len(), rays as f64 / base as f64);
        if [0.0, 0.7].contains(&d) {
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new("d", d), &d, |b, _| {
                b.iter(|| {
                    pool.install(|| {
                        let beams = BeamSelection::Sieve { d }.select(&s.scan);
                        model.log_likelihoods(&s.scan, &beams, poses, &mut out)
                    })
                })
            });
        }
    }
    g.finish();
}

/// The sieve's saving on real scans: `../shared/data/csm_laserazos/laserazosSM3.log` (CARMEN
/// `FLASER` lines, 361 beams over 180°, readings up to 8 m). The selection depends on the scan
/// only, and the beam model casts one ray per selected beam and particle, so the fraction of
/// beams kept is the fraction of ray casts made (the paper's Table 1 reports 0.128 at d = 0.7).
fn sieve_on_real_scans(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/csm_laserazos/laserazosSM3.log");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("note: {} not found, skipping the real-scan sieve table", path.display());
        return;
    };
    let scans: Vec<LaserScan> = text
        .lines()
        .filter(|l| l.starts_with("FLASER "))
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let n: usize = f.get(1)?.parse().ok()?;
            let r: Vec<f32> = f.get(2..2 + n)?.iter().filter_map(|v| v.parse().ok()).collect();
            LaserScan::new(r, -PI / 2.0, PI / (n - 1) as f64, 0.0, 8.0, Pose2::IDENTITY).ok()
        })
        .collect();
    let beams: usize = scans.iter().map(|s| BeamSelection::All.select(s).len()).sum();
    eprintln!(
        "sieve on {} real scans (laserazosSM3.log, 361 beams, 180°), {beams} valid beams:",
        scans.len()
    );
    eprintln!("  {:>6} {:>10} {:>12}", "d [m]", "beams kept", "ray ratio");
    for d in [0.0, 0.05, 0.1, 0.3, 0.5, 0.7, 1.0, 1.5] {
        let sel = BeamSelection::Sieve { d };
        let kept: usize = scans.iter().map(|s| sel.select(s).len()).sum();
        eprintln!("  {d:>6.2} {kept:>10} {:>12.4}", kept as f64 / beams as f64);
    }
    let mut g = c.benchmark_group("sieve_select");
    g.throughput(Throughput::Elements(scans.len() as u64));
    g.bench_function("real_scans_d0.7", |b| {
        let sel = BeamSelection::Sieve { d: 0.7 };
        b.iter(|| scans.iter().map(|s| sel.select(black_box(s)).len()).sum::<usize>())
    });
    g.finish();
}

criterion_group!(benches, bench_models, sieve_on_real_scans);
criterion_main!(benches);
