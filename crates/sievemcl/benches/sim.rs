//! The simulator: a whole 60 s run of the paper's room, and one scan's exact ray casting (bin
//! index against brute force over every primitive).
//!
//! `simulate_60s`: 60 s on the `figure8` path with the default configuration (1 m/s, control at
//! 100 Hz, odometry and scans at 10 Hz, 181 beams, σ = 0.01 m, map rasterised at 0.05 m once per
//! run): 601 scans. `Throughput::Elements(601 · 181)`: "elem/s" is simulated beams per second.
//! `scan_181`: the 181 exact casts of one scan at fixed poses along the path, in `paper-moving`
//! (vector geometry, 11 objects: 24 static segments, 8 moving bodies), in a world built from the
//! rasterised `paper-static` map (occupied 0.05 m cells as exact squares: their boundary merges
//! into 16 edges), and in `clutter`: the same room's grid with 400 random 1–4-cell blocks added
//! (1,222 edges), where the bin index has something to prune.
//! `simulate` is single-threaded, so every figure is for one core.

use std::hint::black_box;
use std::sync::Arc;

use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput,
};
use sievemcl::sim::{simulate, Path, SimConfig, World};
use sievemcl::Pose2;

fn simulate_60s(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim/simulate_60s");
    let cfg = SimConfig::default();
    for name in ["paper-empty", "paper-static", "paper-moving"] {
        let world = World::builtin(name).expect("built-in world");
        let path = Path::builtin("figure8", &world).expect("built-in path");
        g.throughput(Throughput::Elements(601 * 181));
        g.bench_function(BenchmarkId::new("figure8", name), |b| {
            b.iter(|| simulate(black_box(&world), &path, &cfg, 60.0, 7).expect("simulate"))
        });
    }
    g.finish();
}

fn scan_181(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim/scan_181");
    let paper = World::builtin("paper-moving").expect("built-in world");
    let map = World::builtin("paper-static").and_then(|w| w.rasterize(0.05)).expect("raster");
    let mut clutter_map = map.clone();
    let mut state = 12345u64;
    let mut next = |n: usize| {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) as usize) % n
    };
    let mut placed = 0;
    while placed < 400 {
        let (c, r, w, h) =
            (next(clutter_map.width()), next(clutter_map.height()), 1 + next(4), 1 + next(4));
        // Keep a corridor of 0.6 m around the figure-8 free so the probe poses stay outside.
        let (x, y) = clutter_map.cell_center(c as i64, r as i64);
        let u_hit = (0..400).any(|k| {
            let u = k as f64 * std::f64::consts::TAU / 400.0;
            (5.0 + 3.2 * u.sin() - x).hypot(3.5 + 1.3 * (2.0 * u).sin() - y) < 0.6
        });
        if u_hit {
            continue;
        }
        for rr in r..(r + h).min(clutter_map.height()) {
            for cc in c..(c + w).min(clutter_map.width()) {
                clutter_map.set(cc, rr, 100).expect("on the grid");
            }
        }
        placed += 1;
    }
    let edges = World::from_grid("paper-map", Arc::new(map), vec![]).expect("grid world");
    let clutter = World::from_grid("clutter", Arc::new(clutter_map), vec![]).expect("grid world");
    let path = Path::builtin("figure8", &paper).expect("path");
    // 20 laser poses along the driven figure-8.
    let log = simulate(&paper, &path, &SimConfig::default(), 19.0, 0).expect("simulate");
    let poses: Vec<_> = log.true_poses.iter().step_by(10).copied().collect();
    let angles: Vec<f64> = (0..181)
        .map(|k| -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 180.0)
        .collect();
    g.throughput(Throughput::Elements((poses.len() * angles.len()) as u64));
    for (label, world) in
        [("paper-moving", &paper), ("grid-squares", &edges), ("clutter", &clutter)]
    {
        println!("{label}: {} static primitives", world.static_primitive_count());
    }
    for (label, world) in
        [("paper-moving", &paper), ("grid-squares", &edges), ("clutter", &clutter)]
    {
        let at = world.at(3.0);
        let id = |method| BenchmarkId::new(method, label);
        bench_casts(&mut g, id("bin_index"), &poses, &angles, |x, y, t| at.cast(x, y, t, 8.0));
        bench_casts(&mut g, id("brute_force"), &poses, &angles, |x, y, t| {
            at.cast_brute_force(x, y, t, 8.0)
        });
    }
    g.finish();
}

/// Benchmarks `cast(x, y, heading)` from every pose along every angle (a miss counts 8 m).
fn bench_casts(
    g: &mut BenchmarkGroup<'_, WallTime>,
    id: BenchmarkId,
    poses: &[Pose2],
    angles: &[f64],
    cast: impl Fn(f64, f64, f64) -> Option<f64>,
) {
    g.bench_function(id, |b| {
        b.iter(|| {
            let mut s = 0.0;
            for p in poses {
                for a in angles {
                    s += cast(p.x, p.y, p.yaw + a).unwrap_or(8.0);
                }
            }
            black_box(s)
        })
    });
}

criterion_group!(benches, simulate_60s, scan_181);
criterion_main!(benches);
