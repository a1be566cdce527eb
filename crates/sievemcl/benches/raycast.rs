//! Ray casting benchmarks.
//!
//! **Per ray** (`raycast/<scene>/…`): every method on the synthetic 20 m × 20 m room at 0.05 m
//! and on `willow-full-0.05` (skipped when the shared data is missing; more shared maps with
//! `SIEVEMCL_BENCH_MAPS=name,name` or `=all`), in particle-major order (N poses × M beams, the
//! beam model's order) and in random order (the same rays shuffled), on one core; and the
//! parallel batch (`cast_batch`) on every core of the machine (2 here). Throughput is in rays;
//! `max_range` 20 m, 360 heading bins for the precomputed methods.
//!
//! **Build** (`raycast_build/<scene>/…`): the build time of every method, and of `auto`, at
//! `max_range` 12 m with 360 bins, on willow, on the warehouse (1006 × 1674 at 0.03 m) and on
//! a 604 × 307 window of willow (the size of the slow LUT build), all threads. On the
//! window the LUT's earlier build — one sphere-tracing cast per table entry, in parallel —
//! runs beside it as `lut_traced` (the baseline of the build-time ratio).
//!
//! Before the timings it prints, per scene, the mean number of cells Bresenham visits per ray
//! (its work measure), and for every method its memory, build time and what `auto` picks.
//!
//! `cargo bench -p sievemcl --bench raycast` (about 10 minutes); filter with e.g. `-- room` or
//! `-- raycast_build`.

#[path = "../tests/raycast_support/mod.rs"]
mod raycast_support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use raycast_support::{crop_around_median_free, process_cpu_seconds, shared_map};
use rayon::prelude::*;
use sievemcl::map::{CellClass, OccupancyGrid};
use sievemcl::raycast::{
    cast_batch, BresenhamCaster, Caster, CddtCaster, ObstaclePolicy, RayCastConfig, RayCastMethod,
    RayCaster, RaymarchCaster,
};
use sievemcl::sensor::PoseSlice;

/// Particles per query batch.
const N_POSES: usize = 2000;
/// Beams per particle, evenly over 360°.
const N_BEAMS: usize = 100;
/// Ranges are capped here [m] in the per-ray benches (a typical indoor lidar).
const MAX_RANGE: f64 = 20.0;
/// The laser range for the build benches [m].
const BUILD_RANGE: f64 = 12.0;
/// Heading bins of the precomputed methods (1°).
const THETA_BINS: usize = 360;
/// Table budget of the explicit methods in the benches (the library default is 1 GiB, which
/// `auto` is given).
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

/// The per-ray scenes: the room, willow, and the maps `SIEVEMCL_BENCH_MAPS` names.
fn scenes() -> Vec<Scene> {
    let mut s = vec![scene("room", raycast_support::synthetic_room())];
    let extra = std::env::var("SIEVEMCL_BENCH_MAPS").unwrap_or_default();
    if extra == "all" {
        for (name, grid) in raycast_support::shared_maps() {
            s.push(scene(&name, grid));
        }
        return s;
    }
    let mut names = vec!["willow-full-0.05".to_string()];
    names.extend(extra.split(',').filter(|n| !n.is_empty()).map(str::to_string));
    for name in names {
        if let Some(grid) = shared_map(&name) {
            s.push(scene(&name, grid));
        }
    }
    s
}

fn config(method: RayCastMethod, max_range: f64) -> RayCastConfig {
    let budget = if method == RayCastMethod::Auto {
        RayCastConfig::DEFAULT_MEMORY_BUDGET_BYTES
    } else {
        BUDGET_BYTES
    };
    RayCastConfig {
        theta_bins: THETA_BINS,
        memory_budget_bytes: budget,
        ..RayCastConfig::new(method, max_range, ObstaclePolicy::default())
    }
}

/// Builds `method` on `grid`, printing its choice line (memory, build time, reason) and the
/// process CPU time of the build (the wall clock counts other processes on a shared machine).
fn build(
    name: &str,
    grid: &OccupancyGrid,
    method: RayCastMethod,
    max_range: f64,
) -> Option<Caster> {
    let cpu0 = process_cpu_seconds();
    match Caster::build(grid, &config(method, max_range)) {
        Ok(c) => {
            let cpu = process_cpu_seconds().zip(cpu0).map_or(f64::NAN, |(a, b)| a - b);
            println!("{name} @ {max_range} m: {method:>9} → {} [cpu {cpu:.2} s]", c.choice());
            if matches!(method, RayCastMethod::Cddt | RayCastMethod::Pcddt) {
                let bins = c.choice().theta_bins;
                let bound = CddtCaster::predicted_bytes(grid, ObstaclePolicy::default(), bins);
                println!(
                    "    {method} memory {:.1} MiB, bound {:.1} MiB",
                    c.memory_bytes() as f64 / (1 << 20) as f64,
                    bound.unwrap_or(u64::MAX) as f64 / (1 << 20) as f64
                );
            }
            Some(c)
        }
        Err(e) => {
            println!("{name} @ {max_range} m: {method:>9} skipped: {e}");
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
        let casters: Vec<(RayCastMethod, Caster)> = RayCastMethod::ALL
            .iter()
            .filter_map(|&m| build(&s.name, &s.grid, m, MAX_RANGE).map(|c| (m, c)))
            .collect();
        build(&s.name, &s.grid, RayCastMethod::Auto, MAX_RANGE);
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

/// The LUT's earlier build: one exact sphere-tracing cast per free cell and bin, from the
/// cell centre along the bin centre, in parallel over rows (what the LUT's `build` did before
/// the pattern walk); the ranges are kept as f32 (the table's values before quantisation).
#[allow(clippy::disallowed_methods)] // A bench's reference table, not a filter's loop.
fn lut_traced(grid: &OccupancyGrid, max_range: f64, bins: usize) -> Vec<f32> {
    let marcher =
        RaymarchCaster::new(grid, max_range, ObstaclePolicy::default()).expect("raymarch caster");
    let w = grid.width();
    let yaw0 = grid.origin().yaw;
    let headings: Vec<f64> =
        (0..bins).map(|k| yaw0 + (k as f64 + 0.5) * std::f64::consts::TAU / bins as f64).collect();
    (0..grid.height())
        .into_par_iter()
        .flat_map_iter(|row| {
            let mut line = Vec::new();
            for col in 0..w {
                if OccupancyGrid::classify(grid.data()[row * w + col]) != CellClass::Free {
                    continue;
                }
                let (x, y) = grid.cell_center(col as i64, row as i64);
                line.extend(headings.iter().map(|&t| marcher.cast(x, y, t)));
            }
            line
        })
        .collect()
}

fn bench_build(c: &mut Criterion) {
    let mut scenes: Vec<(String, OccupancyGrid)> = Vec::new();
    if let Some(willow) = shared_map("willow-full-0.05") {
        scenes.push(("willow-604x307".into(), crop_around_median_free(&willow, 604, 307)));
        scenes.push(("willow-full-0.05".into(), willow));
    }
    if let Some(warehouse) = shared_map("warehouse") {
        scenes.push(("warehouse".into(), warehouse));
    }
    let methods: Vec<RayCastMethod> =
        RayCastMethod::ALL.iter().copied().chain([RayCastMethod::Auto]).collect();
    for (name, grid) in &scenes {
        let (free, occ, unk) = grid.class_counts();
        println!(
            "{name}: {}×{} at {} m, {free} free / {occ} occupied / {unk} unknown cells, {} threads",
            grid.width(),
            grid.height(),
            grid.resolution(),
            rayon::current_num_threads()
        );
        let built: Vec<RayCastMethod> = methods
            .iter()
            .copied()
            .filter(|&m| build(name, grid, m, BUILD_RANGE).is_some())
            .collect();
        let mut g = c.benchmark_group(format!("raycast_build/{name}"));
        g.sample_size(10);
        for &m in &built {
            g.bench_function(BenchmarkId::from_parameter(m), |b| {
                b.iter(|| black_box(Caster::build(grid, &config(m, BUILD_RANGE)).expect("built")))
            });
        }
        if name == "willow-604x307" {
            let t0 = Instant::now();
            let n = lut_traced(grid, BUILD_RANGE, THETA_BINS).len();
            println!("{name}: lut_traced {n} entries in {:.2} s", t0.elapsed().as_secs_f64());
            g.bench_function(BenchmarkId::from_parameter("lut_traced"), |b| {
                b.iter(|| black_box(lut_traced(grid, BUILD_RANGE, THETA_BINS)))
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
    targets = bench_raycast, bench_build
}
criterion_main!(benches);
