//! The simulator: a whole 60 s run of the paper's room, and one scan's exact ray casting (bin
//! index against brute force over every primitive).
//!
//! `simulate_60s`: 60 s on the `figure8` path with the default configuration (1 m/s, control at
//! 100 Hz, odometry and scans at 10 Hz, 181 beams, σ = 0.01 m, map rasterised at 0.05 m once per
//! run): 601 scans. `Throughput::Elements(601 · 181)`: "elem/s" is simulated beams per second.
//! `scan_181`: the 181 exact casts of one scan at fixed poses along the path, in `paper-moving`
//! (vector geometry, 11 objects) and in a world built from the rasterised `paper-static` map
//! (every occupied 0.05 m cell an exact square: thousands of merged boundary edges).
//! `simulate` is single-threaded, so every figure is for one core.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sievemcl::sim::{simulate, Path, SimConfig, World};

fn simulate_60s(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim/simulate_60s");
    let cfg = SimConfig::default();
    for name in World::BUILTIN {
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
    let edges = World::from_grid("paper-map", Arc::new(map), vec![]).expect("grid world");
    let path = Path::builtin("figure8", &paper).expect("path");
    // 20 laser poses along the driven figure-8.
    let log = simulate(&paper, &path, &SimConfig::default(), 19.0, 0).expect("simulate");
    let poses: Vec<_> = log.true_poses.iter().step_by(10).copied().collect();
    let angles: Vec<f64> = (0..181)
        .map(|k| -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 180.0)
        .collect();
    g.throughput(Throughput::Elements((poses.len() * angles.len()) as u64));
    for (label, world) in [("paper-moving", &paper), ("grid-squares", &edges)] {
        let at = world.at(3.0);
        g.bench_function(BenchmarkId::new("bin_index", label), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for p in &poses {
                    for a in &angles {
                        s += at.cast(p.x, p.y, p.yaw + a, 8.0).unwrap_or(8.0);
                    }
                }
                black_box(s)
            })
        });
        g.bench_function(BenchmarkId::new("brute_force", label), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for p in &poses {
                    for a in &angles {
                        s += at.cast_brute_force(p.x, p.y, p.yaw + a, 8.0).unwrap_or(8.0);
                    }
                }
                black_box(s)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, simulate_60s, scan_181);
criterion_main!(benches);
