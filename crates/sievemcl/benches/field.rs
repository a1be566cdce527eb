//! Likelihood field build time on a big map: the surface distance field against amcl's
//! cell-centre distance transform, in one group so that their ratio comes from one run.
//!
//! Map: a synthetic 200 m × 600 m floor plan at 0.05 m (4000 × 12000 = 48 M cells): outer walls
//! 0.3 m thick with 2 m of unknown space around them, rooms of 10 m × 8 m behind 0.15 m walls
//! with 1.2 m doors, and three boxes per room at fixed pseudo-random places. Both fields are
//! built the way `LikelihoodField::with_distance` builds them (truncated at nav2's
//! `laser_likelihood_max_dist`, 2 m), on all cores (rayon's global pool). `first_scan_table`
//! times the term table that the first scan builds (one `log_likelihoods` call with one
//! particle on a fresh model; the field build is set-up, not timed): per cell for cell_centre,
//! per code for the surface field on a map this size (above `PER_SAMPLE_TERMS_MAX_BYTES`).
//!
//! Memory: the grid (48 MB), one field at a time (surface: 2 bytes × 4 samples per cell,
//! 384 MB; cell-centre: 4 bytes per cell plus the transform's f64 scratch, 576 MB), and for
//! `first_scan_table` the term table (cell_centre: 4 bytes per cell, 192 MB; surface: 256 KiB).

#[path = "../tests/raycast_support/mod.rs"]
mod raycast_support;

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, SamplingMode};
use raycast_support::process_cpu_seconds;
use sievemcl::config::NamedEnum;
use sievemcl::sensor::{
    Combine, FieldDistance, LaserScan, LikelihoodField, LikelihoodFieldParams, ObservationModel,
    PoseSlice,
};
use sievemcl::{OccupancyGrid, Pose2};

const RES: f64 = 0.05;

/// The floor plan described in the module docs.
fn floor_plan() -> OccupancyGrid {
    let (w, h) = (4000usize, 12000usize);
    let cells = |m: f64| (m / RES).round() as usize;
    let mut data = vec![-1i8; w * h];
    let (margin, outer, inner) = (cells(2.0), cells(0.3), cells(0.15));
    let mut fill = |c0: usize, r0: usize, c1: usize, r1: usize, v: i8| {
        for r in r0..r1.min(h) {
            data[r * w + c0..r * w + c1.min(w)].fill(v);
        }
    };
    // Building: outer wall ring, free inside.
    fill(margin, margin, w - margin, h - margin, 100);
    let (i0, i1) = (margin + outer, w - margin - outer);
    let (j0, j1) = (margin + outer, h - margin - outer);
    fill(i0, j0, i1, j1, 0);
    // Rooms 10 m × 8 m: walls every 200 columns and 160 rows, a door in each wall segment.
    let (room_w, room_h, door) = (cells(10.0), cells(8.0), cells(1.2));
    let mut c = i0 + room_w;
    while c + inner < i1 {
        let mut r = j0;
        while r < j1 {
            fill(c, r, c + inner, (r + room_h).min(j1), 100);
            fill(c, r + room_h / 2, c + inner, r + room_h / 2 + door, 0);
            r += room_h;
        }
        c += room_w;
    }
    let mut r = j0 + room_h;
    while r + inner < j1 {
        let mut c = i0;
        while c < i1 {
            fill(c, r, (c + room_w).min(i1), r + inner, 100);
            fill(c + room_w / 3, r, c + room_w / 3 + door, r + inner, 0);
            c += room_w;
        }
        r += room_h;
    }
    // Three boxes per room, 0.4-1.6 m a side, by a fixed hash of the room's index.
    let mut next = raycast_support::rng::xorshift(0x5eed);
    let mut r = j0;
    while r + room_h <= j1 {
        let mut c = i0;
        while c + room_w <= i1 {
            for _ in 0..3 {
                let (bw, bh) = (cells(0.4 + 1.2 * next()), cells(0.4 + 1.2 * next()));
                let bc = c + cells(1.0) + (next() * (room_w - cells(2.0) - bw) as f64) as usize;
                let br = r + cells(1.0) + (next() * (room_h - cells(2.0) - bh) as f64) as usize;
                fill(bc, br, bc + bw, br + bh, 100);
            }
            c += room_w;
        }
        r += room_h;
    }
    OccupancyGrid::new(w, h, RES, Pose2::IDENTITY, data).unwrap_or_else(|e| panic!("{e}"))
}

fn bench_build(c: &mut Criterion) {
    let grid = floor_plan();
    let (free, occupied, unknown) = grid.class_counts();
    eprintln!(
        "map: {}×{} cells at {RES} m: {free} free, {occupied} occupied, {unknown} unknown; {} \
         rayon threads",
        grid.width(),
        grid.height(),
        rayon::current_num_threads()
    );
    let params = LikelihoodFieldParams::default();
    // Flat sampling: ten samples of one build each (criterion's linear mode would make 55).
    let mut g = c.benchmark_group("field_build_200x600m");
    g.sample_size(10).sampling_mode(SamplingMode::Flat);
    for distance in [FieldDistance::CellCentre, FieldDistance::Surface] {
        g.bench_function(distance.name(), |b| {
            b.iter(|| {
                LikelihoodField::with_distance(
                    black_box(&grid),
                    params,
                    distance,
                    Combine::AmclCubicSum,
                )
                .unwrap_or_else(|e| panic!("{e}"))
            })
        });
    }
    g.finish();
    // CPU time per build (all threads), which waiting for a loaded machine's cores does not
    // inflate: divided by the thread count it is the build's wall time on idle cores when the
    // build is parallel (the surface field), and equal to it when not (the cell-centre EDT).
    // A criterion name filter, if any: the one argument that is neither a flag nor a number.
    let filter =
        std::env::args().skip(1).find(|a| !a.starts_with('-') && a.parse::<f64>().is_err());
    for distance in [FieldDistance::CellCentre, FieldDistance::Surface] {
        let name = format!("field_build_200x600m/{}", distance.name());
        if filter.as_ref().is_some_and(|f| !name.contains(f.as_str())) {
            continue;
        }
        let (Some(cpu0), t0) = (process_cpu_seconds(), std::time::Instant::now()) else {
            continue;
        };
        let reps = 3;
        for _ in 0..reps {
            black_box(
                LikelihoodField::with_distance(&grid, params, distance, Combine::AmclCubicSum)
                    .unwrap_or_else(|e| panic!("{e}")),
            );
        }
        let wall = t0.elapsed().as_secs_f64() / reps as f64;
        if let Some(cpu1) = process_cpu_seconds() {
            let cpu = (cpu1 - cpu0) / reps as f64;
            eprintln!("cpu-time: {name}: {cpu:.2} s CPU, {wall:.2} s wall per build");
        }
    }

    // One beam, one particle: the call is the term table's build.
    let scan = LaserScan::new(vec![1.0], 0.0, PI, 0.0, 8.0, Pose2::IDENTITY)
        .unwrap_or_else(|e| panic!("{e}"));
    let (x, y, yaw) = ([100.0], [300.0], [0.0]);
    let mut g = c.benchmark_group("first_scan_table_200x600m");
    g.sample_size(10).sampling_mode(SamplingMode::Flat);
    for distance in [FieldDistance::CellCentre, FieldDistance::Surface] {
        g.bench_function(distance.name(), |b| {
            b.iter_batched(
                || {
                    LikelihoodField::with_distance(&grid, params, distance, Combine::AmclCubicSum)
                        .unwrap_or_else(|e| panic!("{e}"))
                },
                |lf| {
                    let mut out = [0.0];
                    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
                    lf.log_likelihoods(&scan, &[0], poses, &mut out);
                    out[0]
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench_build);
criterion_main!(benches);
