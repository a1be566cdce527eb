//! The precomputed casters' memory and builds: the LUT's free-cell layout and the CDDTs' bound
//! on the shared real maps (skipped with a reason when missing, failing when `CI=true`), the
//! bound against what the CDDTs hold, pruning (PCDDT = CDDT from every free cell, and smaller
//! where something is hidden), and the progress callback.

mod raycast_support;

use std::sync::Mutex;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use raycast_support::{
    blocks, lane_rays, process_cpu_seconds, random_cells, reference_range, shared_map,
};
use sievemcl::map::{CellClass, OccupancyGrid};
use sievemcl::raycast::{
    BuildOptions, Caster, CasterKind, CddtCaster, LutCaster, Method, ObstaclePolicy, PcddtCaster,
    RayCastConfig, RayCastMethod, RayCaster,
};
use sievemcl::Pose2;

const GIB: u64 = 1 << 30;

const POLICIES: [ObstaclePolicy; 4] = [
    ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: true },
    ObstaclePolicy { unknown_is_obstacle: false, off_map_is_obstacle: true },
    ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: false },
    ObstaclePolicy { unknown_is_obstacle: false, off_map_is_obstacle: false },
];

fn random_grid(rng: &mut Xoshiro256PlusPlus) -> OccupancyGrid {
    let (w, h) = (rng.random_range(1..60usize), rng.random_range(1..60usize));
    let occ = rng.random_range(0.0..0.4);
    let unk = rng.random_range(0.0..0.3);
    let data = random_cells(rng, w * h, occ, unk);
    let origin = Pose2::new(rng.random_range(-3.0..3.0), 1.0, rng.random_range(-3.0..3.0));
    OccupancyGrid::new(w, h, rng.random_range(0.02..0.3), origin, data).unwrap()
}

#[test]
fn lut_with_free_cells_fits_1gib_on_willow_and_warehouse_at_12m() {
    // The table no longer depends on max_range (only its build time does): 2 bytes per free
    // cell and bin, 4 per cell of index, 1 per padded cell of mask. Before, every cell had a
    // row: willow 754 MB and the warehouse 1.2 GB, both refused at the 512 MiB default.
    for (name, most) in [("willow-full-0.05", 400u64 << 20), ("warehouse", 1000 << 20)] {
        let Some(g) = shared_map(name) else { continue };
        let (free, _, _) = g.class_counts();
        let table = LutCaster::table_bytes(&g, 360).unwrap();
        let held = LutCaster::memory_bytes_for(&g, 360).unwrap();
        let (w, h) = (g.width() as u64, g.height() as u64);
        assert_eq!(table, 2 * free as u64 * 360, "{name}");
        assert_eq!(held, table + 2 + 4 * w * h + (w + 2) * (h + 2), "{name}");
        let mib = held as f64 / (1 << 20) as f64;
        println!("{name}: lut at 360 bins holds {mib:.1} MiB ({free} free cells)");
        assert!(held <= GIB, "{name}: {held} bytes over 1 GiB");
        // Measured: willow 366.7 MiB, warehouse 984.6 MiB; the bound says where the change
        // would be a regression.
        assert!(held <= most, "{name}: {held} bytes");
    }
}

#[test]
fn cddt_bound_is_far_under_the_budget_on_willow_and_warehouse() {
    // The proven bound (what the budget check uses) at the default 360 bins and at the bins
    // auto needs at 12 m (826 for willow at 0.05 m, 1376 for the warehouse at 0.03 m).
    for (name, auto_bins) in [("willow-full-0.05", 826usize), ("warehouse", 1376)] {
        let Some(g) = shared_map(name) else { continue };
        for bins in [360, auto_bins] {
            let bound = CddtCaster::predicted_bytes(&g, ObstaclePolicy::default(), bins).unwrap();
            println!(
                "{name}: cddt bound at {bins} bins {:.1} MiB",
                bound as f64 / (1 << 20) as f64
            );
            assert!(bound <= GIB / 4, "{name} {bins} bins: bound {bound} bytes");
        }
    }
}

#[test]
fn cddt_and_pcddt_hold_at_most_their_bound() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(17052017);
    for trial in 0..40 {
        let g = random_grid(&mut rng);
        let bins = rng.random_range(1..80usize);
        for policy in POLICIES {
            let bound = CddtCaster::predicted_bytes(&g, policy, bins).unwrap();
            let max_range = rng.random_range(0.1..30.0);
            // The constructors do not read the method.
            let config = RayCastConfig::new(RayCastMethod::Cddt, max_range, policy);
            let c = CddtCaster::build(&g, &config.with_table(bins, u64::MAX), None).unwrap();
            let p = PcddtCaster::build(&g, &config.with_table(bins, u64::MAX), None).unwrap();
            let what = format!("trial {trial} {bins} bins {policy:?}");
            assert!(c.memory_bytes() <= bound, "{what}: cddt {} > {bound}", c.memory_bytes());
            let cells = (g.width() * g.height()) as u64;
            assert!(p.memory_bytes() <= bound + cells, "{what}: pcddt {}", p.memory_bytes());
            assert!(p.intervals() <= c.intervals(), "{what}");
            // Refused before allocating one byte under the bound.
            let err = CddtCaster::build(&g, &config.with_table(bins, bound - 1), None).unwrap_err();
            assert!(matches!(err, sievemcl::Error::TableTooLarge { .. }), "{what}: {err}");
        }
    }
}

/// A room of free cells in unknown space, unknown beyond its walls, with obstacles out in the
/// unknown that nothing in the room can see.
fn room_with_hidden_clutter() -> OccupancyGrid {
    let (w, h) = (80, 60);
    let mut g = OccupancyGrid::filled(w, h, 0.1, Pose2::new(-2.0, 1.0, 0.4), -1).unwrap();
    for row in 20..40 {
        for col in 20..60 {
            let wall = row == 20 || row == 39 || col == 20 || col == 59;
            g.set(col, row, if wall { 100 } else { 0 }).unwrap();
        }
    }
    for (c, r) in [(5, 5), (70, 10), (10, 50), (75, 55), (40, 5), (40, 52)] {
        g.set(c, r, 100).unwrap();
    }
    g
}

#[test]
fn pcddt_answers_as_cddt_from_free_cells_and_prunes_what_they_cannot_see() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1705);
    let mut grids = vec![room_with_hidden_clutter()];
    grids.extend((0..30).map(|_| random_grid(&mut rng)));
    for (grid_no, g) in grids.iter().enumerate() {
        for policy in POLICIES {
            let bins = [90, 37, 2][grid_no % 3];
            let max_range = [50.0, 0.4, 2.0][grid_no % 3];
            let c = CddtCaster::build(
                g,
                &RayCastConfig::new(RayCastMethod::Cddt, max_range, policy)
                    .with_table(bins, u64::MAX),
                None,
            )
            .unwrap();
            let p = PcddtCaster::build(
                g,
                &RayCastConfig::new(RayCastMethod::Pcddt, max_range, policy)
                    .with_table(bins, u64::MAX),
                None,
            )
            .unwrap();
            let w = g.width();
            for (i, &v) in g.data().iter().enumerate() {
                let free = OccupancyGrid::classify(v) == CellClass::Free;
                for _ in 0..6 {
                    let (gx, gy) = (
                        (i % w) as f64 + rng.random::<f64>(),
                        (i / w) as f64 + rng.random::<f64>(),
                    );
                    let (x, y) = g.grid_to_world(gx, gy);
                    let t = rng.random_range(-7.0..7.0);
                    let (a, b) = (c.cast(x, y, t), p.cast(x, y, t));
                    if free {
                        assert_eq!(
                            a.to_bits(),
                            b.to_bits(),
                            "grid {grid_no} {policy:?}: {a} vs {b}"
                        );
                    } else if !blocks(g.class_at((i % w) as i64, (i / w) as i64), policy) {
                        // Answered by traversal from the same projected origin: the exact range
                        // of the same ray (with the candidates where rounding decides, as in
                        // the reference test).
                        let tol = 1e-3 * g.resolution() + 2e-6 * max_range;
                        let near = |got: f32| {
                            lane_rays(g, x, y, t, bins).iter().any(|&(px, py, tk)| {
                                let want = reference_range(g, policy, max_range, px, py, tk);
                                (got as f64 - want).abs() <= tol
                            })
                        };
                        assert!(near(a) && near(b), "grid {grid_no} {policy:?}: {a} vs {b}");
                    } else {
                        assert_eq!((a, b), (0.0, 0.0), "grid {grid_no} {policy:?}: obstacle");
                    }
                }
            }
            if grid_no == 0 && !policy.unknown_is_obstacle {
                // The clutter out in the unknown is seen from no free cell.
                assert!(
                    p.intervals() < c.intervals(),
                    "{policy:?}: {} vs {}",
                    p.intervals(),
                    c.intervals()
                );
            }
        }
    }
}

#[test]
fn progress_reports_every_unit_once_and_changes_nothing() {
    let g = room_with_hidden_clutter();
    let policy = ObstaclePolicy::default();
    for method in [RayCastMethod::Lut, RayCastMethod::Cddt, RayCastMethod::Pcddt] {
        let cfg = RayCastConfig { theta_bins: 30, ..RayCastConfig::new(method, 5.0, policy) };
        let calls = Mutex::new(Vec::new());
        let report = |done: u64, total: u64| calls.lock().unwrap().push((done, total));
        let with = Caster::build_with(
            &g,
            &cfg,
            &BuildOptions { progress: Some(&report), ..Default::default() },
        )
        .unwrap();
        let without = Caster::build(&g, &cfg).unwrap();
        let mut calls = calls.into_inner().unwrap();
        // LUT: one call per band of 64 rows (60 rows: one band, total 60 rows); CDDTs: one per
        // orientation (30 bins: 15).
        let (units, total) = if method == RayCastMethod::Lut { (1, 60) } else { (15, 15) };
        assert_eq!(calls.len(), units, "{method}: {calls:?}");
        calls.sort();
        assert!(calls.iter().all(|&(_, t)| t == total), "{method}: {calls:?}");
        assert_eq!(calls.last().unwrap().0, total, "{method}");
        assert!(calls.windows(2).all(|p| p[0].0 < p[1].0), "{method}: a value twice: {calls:?}");
        for k in 0..200 {
            let (x, y) = g.grid_to_world(20.0 + (k % 40) as f64, 20.0 + (k / 10) as f64 * 0.9);
            let t = k as f64 * 0.37;
            assert_eq!(with.cast(x, y, t).to_bits(), without.cast(x, y, t).to_bits(), "{method}");
        }
    }
}

#[test]
fn choice_reports_the_caster_built() {
    let g = room_with_hidden_clutter();
    for &method in RayCastMethod::ALL {
        let c =
            Caster::build(&g, &RayCastConfig::new(method, 5.0, ObstaclePolicy::default())).unwrap();
        let ch = c.choice();
        assert_eq!((ch.method, ch.requested), (method, method));
        assert_eq!(ch.reason, "configured");
        assert_eq!(ch.theta_bins, if method.is_precomputed() { 360 } else { 0 });
        assert!(ch.build_seconds >= 0.0 && ch.build_seconds < 60.0, "{ch:?}");
        let held = match c.kind() {
            CasterKind::Exact(k) => k.memory_bytes(),
            CasterKind::Bresenham(k) => k.memory_bytes(),
            CasterKind::Raymarch(k) => k.memory_bytes(),
            CasterKind::Lut(k) => k.memory_bytes(),
            CasterKind::Cddt(k) => k.memory_bytes(),
            CasterKind::Pcddt(k) => k.memory_bytes(),
            other => panic!("unexpected caster {other:?}"),
        };
        assert_eq!(ch.table_bytes, held);
        // The mask is one byte per padded cell; the precomputed methods hold more.
        assert!(held >= 82 * 62, "{method}: {held}");
        let line = ch.to_string();
        assert!(line.starts_with(method.name()) && line.contains("MiB"), "{line}");
    }
}

#[test]
#[ignore = "release build: cargo test --release -p sievemcl --test raycast_tables -- --ignored --nocapture"]
fn build_every_method_on_the_real_maps() {
    // Prints build time (wall and process CPU), memory and auto's pick for every method on
    // willow and the warehouse at 12 m; RAYCAST_METHODS=cddt,lut keeps only those.
    for name in ["willow-full-0.05", "warehouse"] {
        let Some(g) = shared_map(name) else { return };
        let (f, o, u) = g.class_counts();
        println!(
            "{name}: {}×{} at {} m, free {f} occ {o} unknown {u}",
            g.width(),
            g.height(),
            g.resolution()
        );
        let only = std::env::var("RAYCAST_METHODS").unwrap_or_default();
        for &m in RayCastMethod::ALL.iter().chain([&RayCastMethod::Auto]) {
            if !only.is_empty() && !only.split(',').any(|n| n == m.name()) {
                continue;
            }
            let cfg = RayCastConfig {
                memory_budget_bytes: if m == RayCastMethod::Auto { GIB } else { 4 * GIB },
                ..RayCastConfig::new(m, 12.0, ObstaclePolicy::default())
            };
            let t0 = Instant::now();
            let cpu0 = process_cpu_seconds().unwrap_or(0.0);
            match Caster::build(&g, &cfg) {
                Ok(c) => {
                    println!(
                        "  {m:>9}: wall {:.3} s cpu {:.2} s, {}",
                        t0.elapsed().as_secs_f64(),
                        process_cpu_seconds().unwrap_or(0.0) - cpu0,
                        c.choice()
                    );
                    if c.method() == RayCastMethod::Cddt || c.method() == RayCastMethod::Pcddt {
                        let bound =
                            CddtCaster::predicted_bytes(&g, cfg.policy, c.choice().theta_bins)
                                .unwrap();
                        assert!(c.memory_bytes() <= bound + (g.width() * g.height()) as u64);
                        assert!(c.memory_bytes() <= GIB / 4, "{name} {m}: far under the budget");
                    }
                }
                Err(e) => println!("  {m:>9}: {e}"),
            }
        }
    }
}
