//! Ray casting benchmarks: every method on a synthetic 20 m × 20 m room at 0.05 m and on the
//! shared real maps (skipped when missing), in particle-major order (N poses × M beams, the
//! beam model's order) and in random order (the same rays shuffled), on one core; and the
//! parallel batch (`cast_batch`) on every core of the machine (2 here). Throughput is in rays.
//!
//! Before the timings it prints, per scene, the mean number of cells Bresenham visits per ray
//! (the work measure of the "≤ 320 ns per ray at 150 cells" target) and the LUT build time.
//!
//! `cargo bench -p sievemcl --bench raycast` (a few minutes); filter with e.g. `-- room`.

#[path = "../tests/raycast_support/mod.rs"]
mod raycast_support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use sievemcl::map::OccupancyGrid;
use sievemcl::raycast::{
    cast_batch, BresenhamCaster, Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCaster,
};
use sievemcl::sensor::PoseSlice;

/// Particles per query batch.
const N_POSES: usize = 2000;
/// Beams per particle, evenly over 360°.
const N_BEAMS: usize = 100;
/// Ranges are capped here [m] (a typical indoor lidar).
const MAX_RANGE: f64 = 20.0;
/// LUT heading bins (1°) and table budget.
const THETA_BINS: usize = 360;
/// LUT heading bins on maps over 1.5 M cells (the warehouse: 1.7 M cells at 0.03 m), whose
/// 360-bin table takes over a minute to build on this 2-core machine.
const THETA_BINS_LARGE: usize = 120;
const BUDGET_BYTES: u64 = 4 << 30;

struct Scene {
    name: String,
    grid: OccupancyGrid,
    xs: Vec<f64>,
    ys: Vec<f64>,
    yaws: Vec<f64>,
    angles: Vec<f64>,
    /// The same N × M rays as (x, y, heading), shuffled.
    shuffled: Vec<(f64, f64, f64)>,
}

fn scene(name: &str, grid: OccupancyGrid) -> Scene {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(20171);
    let free = grid.free_cells();
    let w = grid.width();
    let (mut xs, mut ys, mut yaws) = (vec![], vec![], vec![]);
    for _ in 0..N_POSES {
        let cell = free[rng.random_range(0..free.len())];
        let (c, r) = ((cell % w) as f64, (cell / w) as f64);
        let (x, y) =
            grid.grid_to_world(c + rng.random_range(0.0..1.0), r + rng.random_range(0.0..1.0));
        xs.push(x);
        ys.push(y);
        yaws.push(rng.random_range(-std::f64::consts::PI..std::f64::consts::PI));
    }
    let angles: Vec<f64> = (0..N_BEAMS)
        .map(|k| -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / N_BEAMS as f64)
        .collect();
    let mut shuffled: Vec<(f64, f64, f64)> = (0..N_POSES)
        .flat_map(|i| angles.iter().map(move |a| (i, *a)))
        .map(|(i, a)| (xs[i], ys[i], yaws[i] + a))
        .collect();
    shuffled.shuffle(&mut rng);
    Scene { name: name.to_string(), grid, xs, ys, yaws, angles, shuffled }
}

fn scenes() -> Vec<Scene> {
    let mut s = vec![scene("room", raycast_support::synthetic_room())];
    for (name, grid) in raycast_support::shared_maps() {
        s.push(scene(&name, grid));
    }
    s
}

fn build(s: &Scene, method: RayCastMethod) -> Option<Caster> {
    let cells = s.grid.width() * s.grid.height();
    let theta_bins = if cells > 1_500_000 { THETA_BINS_LARGE } else { THETA_BINS };
    let cfg = RayCastConfig {
        theta_bins,
        memory_budget_bytes: BUDGET_BYTES,
        ..RayCastConfig::new(method, MAX_RANGE, ObstaclePolicy::default())
    };
    let t0 = Instant::now();
    match Caster::build(&s.grid, &cfg) {
        Ok(c) => {
            if method.is_precomputed() {
                println!(
                    "{}: {method} ({theta_bins} bins) built in {:.2} s on {} threads",
                    s.name,
                    t0.elapsed().as_secs_f64(),
                    rayon::current_num_threads()
                );
            }
            Some(c)
        }
        Err(e) => {
            println!("{}: {method} skipped: {e}", s.name);
            None
        }
    }
}

fn print_work(s: &Scene) {
    let b = BresenhamCaster::new(&s.grid, MAX_RANGE, ObstaclePolicy::default()).expect("caster");
    let (mut cells, mut range) = (0u64, 0f64);
    for &(x, y, t) in &s.shuffled {
        let (r, n) = b.cast_counting(x, y, t);
        cells += n as u64;
        range += r as f64;
    }
    let n = s.shuffled.len() as f64;
    println!(
        "{}: {}×{} cells at {} m; {N_POSES} poses × {N_BEAMS} beams; bresenham visits {:.1} cells \
         per ray on average (mean range {:.2} m, max_range {MAX_RANGE} m)",
        s.name,
        s.grid.width(),
        s.grid.height(),
        s.grid.resolution(),
        cells as f64 / n,
        range / n
    );
}

fn bench_raycast(c: &mut Criterion) {
    let rays = (N_POSES * N_BEAMS) as u64;
    for s in scenes() {
        print_work(&s);
        let casters: Vec<(RayCastMethod, Caster)> =
            RayCastMethod::ALL.iter().filter_map(|&m| build(&s, m).map(|c| (m, c))).collect();
        let mut out = vec![0f32; N_POSES * N_BEAMS];

        let mut g = c.benchmark_group(format!("raycast/{}/particle_major_1core", s.name));
        g.throughput(Throughput::Elements(rays));
        for (m, caster) in &casters {
            g.bench_function(BenchmarkId::from_parameter(m), |b| {
                b.iter(|| {
                    for (i, row) in out.chunks_exact_mut(N_BEAMS).enumerate() {
                        caster.cast_pose(s.xs[i], s.ys[i], s.yaws[i], &s.angles, row);
                    }
                    black_box(&mut out);
                })
            });
        }
        g.finish();

        let mut g = c.benchmark_group(format!("raycast/{}/random_order_1core", s.name));
        g.throughput(Throughput::Elements(rays));
        for (m, caster) in &casters {
            g.bench_function(BenchmarkId::from_parameter(m), |b| {
                b.iter(|| {
                    for (o, &(x, y, t)) in out.iter_mut().zip(&s.shuffled) {
                        *o = caster.cast(x, y, t);
                    }
                    black_box(&mut out);
                })
            });
        }
        g.finish();

        let threads = rayon::current_num_threads();
        let mut g = c.benchmark_group(format!("raycast/{}/batch_{threads}threads", s.name));
        g.throughput(Throughput::Elements(rays));
        let poses = PoseSlice { x: &s.xs, y: &s.ys, yaw: &s.yaws };
        for (m, caster) in &casters {
            g.bench_function(BenchmarkId::from_parameter(m), |b| {
                b.iter(|| {
                    cast_batch(caster, poses, &s.angles, &mut out).expect("valid batch");
                    black_box(&mut out);
                })
            });
        }
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench_raycast
}
criterion_main!(benches);
