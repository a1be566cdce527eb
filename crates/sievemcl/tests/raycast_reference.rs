//! Every ray casting method against an independent exact geometric reference
//! (`raycast_support::reference_range`: the minimum slab-method entry distance over all obstacle
//! squares, brute force), on random maps with random origins and yaws, random rays, all four
//! obstacle policies, grazing rays, the eight octants and the shared real maps.
//!
//! What each method must satisfy (see each method's docs):
//! - `exact`, `raymarch`: equal to the reference within 1e-3 cells (f32 output rounding).
//! - `lut`: equal to the reference for the ray from the centre of the origin's cell along the
//!   centre of the heading bin (the method's documented discretisation), within half a range
//!   quantum plus 1e-3 cells.
//! - `cddt`, `pcddt`: 0 from an obstacle cell, else equal to the reference for the ray from the
//!   origin projected onto its lane's centre line along the centre of the heading bin (the
//!   documented discretisation), within 1e-3 cells.
//! - `bresenham`: never shorter than the reference from the origin cell's centre minus √2/2
//!   cells (it visits only cells the continuous line touches), exact +0.5 cell on axis-aligned
//!   rays from cell centres, and within √2 cells of the exact range on most random rays.

mod raycast_support;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use raycast_support::{blocks, lane_rays, random_cells, reference_range, shared_maps, window};
use sievemcl::map::OccupancyGrid;
use sievemcl::raycast::{
    cast_batch, Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCaster,
};
use sievemcl::sensor::PoseSlice;
use sievemcl::Pose2;

const POLICIES: [ObstaclePolicy; 4] = [
    ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: true },
    ObstaclePolicy { unknown_is_obstacle: false, off_map_is_obstacle: true },
    ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: false },
    ObstaclePolicy { unknown_is_obstacle: false, off_map_is_obstacle: false },
];

/// How a method is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Exact,
    Bresenham,
    Lut,
    Lanes,
}

fn kind(m: RayCastMethod) -> Kind {
    match m {
        RayCastMethod::Exact | RayCastMethod::Raymarch => Kind::Exact,
        RayCastMethod::Bresenham => Kind::Bresenham,
        RayCastMethod::Lut => Kind::Lut,
        RayCastMethod::Cddt | RayCastMethod::Pcddt => Kind::Lanes,
        #[allow(unreachable_patterns)]
        other => panic!("method {other} has no test classification"),
    }
}

fn config(method: RayCastMethod, max_range: f64, policy: ObstaclePolicy) -> RayCastConfig {
    RayCastConfig { theta_bins: 90, ..RayCastConfig::new(method, max_range, policy) }
}

fn random_grid(rng: &mut Xoshiro256PlusPlus, rotated: bool) -> OccupancyGrid {
    let w = rng.random_range(1..40usize);
    let h = rng.random_range(1..40usize);
    let res = rng.random_range(0.03..0.5);
    let yaw = if rotated { rng.random_range(-PI..PI) } else { 0.0 };
    let origin = Pose2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), yaw);
    let occ = rng.random_range(0.0..0.3);
    let unk = rng.random_range(0.0..0.1);
    OccupancyGrid::new(w, h, res, origin, random_cells(rng, w * h, occ, unk)).unwrap()
}

/// A random map point in the grid's box widened by 20 % on every side.
fn random_point(rng: &mut Xoshiro256PlusPlus, g: &OccupancyGrid) -> (f64, f64) {
    let (w, h) = (g.width() as f64, g.height() as f64);
    let gx = rng.random_range(-0.2 * w..1.2 * w);
    let gy = rng.random_range(-0.2 * h..1.2 * h);
    let p = g.grid_to_world(gx, gy);
    (p.0, p.1)
}

/// Centre of the heading bin of `theta` [rad, map frame], with `bins` bins starting at the
/// grid's x axis (the LUT's documented discretisation).
fn bin_centre(g: &OccupancyGrid, theta: f64, bins: usize) -> f64 {
    let k = ((theta - g.origin().yaw) * (bins as f64 / TAU)).floor() as i64;
    let k = k.rem_euclid(bins as i64);
    g.origin().yaw + (k as f64 + 0.5) * (TAU / bins as f64)
}

/// Checks `caster` on one ray against the reference; returns whether Bresenham was within
/// √2 cells of the exact range (always true for the other kinds, which assert instead).
#[allow(clippy::too_many_arguments)]
fn check_ray(
    g: &OccupancyGrid,
    cfg: &RayCastConfig,
    caster: &Caster,
    x: f64,
    y: f64,
    theta: f64,
    what: &str,
) -> bool {
    let res = g.resolution();
    let got = caster.cast(x, y, theta) as f64;
    let exact = reference_range(g, cfg.policy, cfg.max_range, x, y, theta);
    let max_f32 = cfg.max_range as f32 as f64;
    assert!((0.0..=max_f32).contains(&got), "{what}: {got} outside [0, max_range]");
    let tol = 1e-3 * res + 2e-6 * cfg.max_range;
    match kind(cfg.method) {
        Kind::Exact => {
            assert!((got - exact).abs() <= tol, "{what}: got {got}, reference {exact}");
            true
        }
        Kind::Lut => {
            let (gx, gy) = g.world_to_grid(x, y);
            let inside = gx >= 0.0 && gy >= 0.0 && gx < g.width() as f64 && gy < g.height() as f64;
            let want = if inside {
                let (cx, cy) = g.cell_center(gx.floor() as i64, gy.floor() as i64);
                let t = bin_centre(g, theta, cfg.theta_bins);
                reference_range(g, cfg.policy, cfg.max_range, cx, cy, t)
            } else {
                exact // off-grid origins fall back to exact traversal
            };
            let quantum = cfg.max_range / 65534.0;
            assert!(
                (got - want).abs() <= tol + 0.5 * quantum,
                "{what}: got {got}, reference from the cell centre and bin centre {want}"
            );
            true
        }
        Kind::Lanes => {
            let (gx, gy) = g.world_to_grid(x, y);
            let inside = gx >= 0.0 && gy >= 0.0 && gx < g.width() as f64 && gy < g.height() as f64;
            let wants = if !inside {
                vec![exact] // off-grid origins are cast exactly
            } else if blocks(g.class_at(gx.floor() as i64, gy.floor() as i64), cfg.policy) {
                vec![0.0]
            } else {
                lane_rays(g, x, y, theta, cfg.theta_bins)
                    .into_iter()
                    .map(|(px, py, t)| reference_range(g, cfg.policy, cfg.max_range, px, py, t))
                    .collect()
            };
            assert!(
                wants.iter().any(|want| (got - want).abs() <= tol),
                "{what}: got {got}, reference from the lane centre and bin centre {wants:?}"
            );
            true
        }
        Kind::Bresenham => {
            let (gx, gy) = g.world_to_grid(x, y);
            let (c0, r0) = (gx.floor(), gy.floor());
            let mt = cfg.max_range / res;
            let a = theta - g.origin().yaw;
            let (c1, r1) = ((gx + mt * a.cos()).floor(), (gy + mt * a.sin()).floor());
            let inside = c0 >= 0.0 && r0 >= 0.0 && c0 < g.width() as f64 && r0 < g.height() as f64;
            // Off-grid origins (off-map free) are clipped first: no such bound for them.
            if inside && (c1, r1) != (c0, r0) {
                let (sx, sy) = g.cell_center(c0 as i64, r0 as i64);
                let line = g.origin().yaw + (r1 - r0).atan2(c1 - c0);
                let from_centre = reference_range(g, cfg.policy, cfg.max_range, sx, sy, line);
                assert!(
                    got >= from_centre - std::f64::consts::FRAC_1_SQRT_2 * res - tol,
                    "{what}: bresenham {got} shorter than the centre-line reference {from_centre}"
                );
            }
            (got - exact).abs() <= std::f64::consts::SQRT_2 * res + tol
        }
    }
}

#[test]
fn random_maps_and_rays_match_the_reference() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2017);
    for &method in RayCastMethod::ALL {
        let (mut near, mut total) = (0usize, 0usize);
        for trial in 0..60 {
            let g = random_grid(&mut rng, trial % 2 == 1);
            let diag = (g.width().pow(2) + g.height().pow(2)) as f64;
            for policy in POLICIES {
                let max_range = rng.random_range(0.3..1.3) * diag.sqrt() * g.resolution();
                let cfg = config(method, max_range, policy);
                let caster = Caster::build(&g, &cfg).unwrap();
                assert_eq!(caster.method(), method);
                for ray in 0..150 {
                    let (x, y) = random_point(&mut rng, &g);
                    let theta = rng.random_range(-TAU..TAU);
                    let what = format!("{method} trial {trial} {policy:?} ray {ray}");
                    near += check_ray(&g, &cfg, &caster, x, y, theta, &what) as usize;
                    total += 1;
                }
            }
        }
        if kind(method) == Kind::Bresenham {
            eprintln!("{method}: {near}/{total} random rays within √2 cells of exact");
            // Measured: 90.4 % of random rays (32547 / 36000); the rest cross a corner the discrete line
            // avoids (or vice versa) or start far from their cell centre.
            assert!(near as f64 >= 0.85 * total as f64, "{method}: only {near}/{total} near");
        }
    }
}

/// A 24 × 24 grid of 0.25 m (exact binary fractions) with a few hand-placed cells.
fn hand_grid(origin: Pose2) -> OccupancyGrid {
    let mut g = OccupancyGrid::filled(24, 24, 0.25, origin, 0).unwrap();
    for (c, r, v) in [(8, 10, 100), (5, 9, 100), (12, 3, -1), (18, 3, 100), (10, 20, 100)] {
        g.set(c, r, v).unwrap();
    }
    g
}

#[test]
fn grazing_rays_along_cell_edges() {
    // y = 2.5 m is the line between rows 9 and 10: the ray belongs to row 10 (half-open cells),
    // so it passes the obstacle at (5, 9) and hits (8, 10) at x = 2.0 m.
    for origin in [Pose2::IDENTITY, Pose2::new(1.0, -2.0, 0.0)] {
        let g = hand_grid(origin);
        for &method in RayCastMethod::ALL {
            let cfg = config(method, 30.0, ObstaclePolicy::default());
            let caster = Caster::build(&g, &cfg).unwrap();
            let (x, y) = g.grid_to_world(1.0, 10.0);
            let got = caster.cast(x, y, 0.0) as f64;
            match kind(method) {
                Kind::Exact => assert!((got - 1.75).abs() < 1e-6, "{method}: {got}"),
                Kind::Bresenham => assert!((got - 1.75).abs() <= 0.25 + 1e-6, "{method}: {got}"),
                Kind::Lut | Kind::Lanes => {}
            }
            // Along every grid line through the hand cells, both directions, both axes.
            for k in 0..=24 {
                for (gx, gy, theta) in [
                    // The direction's other component is ±1e-16 (sin π > 0 > sin −π, ...):
                    // the ray then leaves the line to one side, and the reference agrees.
                    (0.0, k as f64, 0.0),
                    (24.0 - 1e-9, k as f64, PI),
                    (24.0 - 1e-9, k as f64, -PI),
                    (k as f64, 0.0, FRAC_PI_2),
                    (k as f64, 24.0 - 1e-9, -FRAC_PI_2),
                    (k as f64, 24.0 - 1e-9, 3.0 * FRAC_PI_2),
                ] {
                    if gy >= 24.0 || gx >= 24.0 {
                        continue;
                    }
                    let (x, y) = g.grid_to_world(gx, gy);
                    let what = format!("{method} grazing line {k} theta {theta}");
                    check_ray(&g, &cfg, &caster, x, y, theta, &what);
                }
            }
        }
    }
}

#[test]
fn all_eight_octants_and_the_axes() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    for rotated in [false, true] {
        let g = random_grid(&mut rng, rotated);
        for &method in RayCastMethod::ALL {
            let cfg = config(method, 50.0, ObstaclePolicy::default());
            let caster = Caster::build(&g, &cfg).unwrap();
            for octant in 0..8 {
                for frac in [0.0, 0.01, 0.5, 0.99] {
                    let theta = g.origin().yaw + (octant as f64 + frac) * FRAC_PI_4;
                    for _ in 0..40 {
                        let (x, y) = random_point(&mut rng, &g);
                        let what = format!("{method} octant {octant} + {frac}");
                        check_ray(&g, &cfg, &caster, x, y, theta, &what);
                    }
                }
            }
        }
    }
}

#[test]
fn starts_inside_an_obstacle_or_off_the_map() {
    let g = hand_grid(Pose2::new(-3.0, 2.0, 0.7));
    for &method in RayCastMethod::ALL {
        for policy in POLICIES {
            let cfg = config(method, 30.0, policy);
            let caster = Caster::build(&g, &cfg).unwrap();
            // Inside the occupied cell (8, 10): 0 whatever the heading.
            for t in [0.0, 1.0, 2.0, -2.5] {
                let (x, y) = g.cell_center(8, 10);
                assert_eq!(caster.cast(x, y, t), 0.0, "{method} {policy:?}");
                let (x, y) = g.grid_to_world(8.9, 10.1);
                assert_eq!(caster.cast(x, y, t), 0.0, "{method} {policy:?}");
            }
            // Inside the unknown cell (12, 3): 0 only when unknown is an obstacle.
            let (x, y) = g.cell_center(12, 3);
            let r = caster.cast(x, y, g.origin().yaw);
            if policy.unknown_is_obstacle {
                assert_eq!(r, 0.0, "{method} {policy:?}");
            } else {
                // Free until the occupied (18, 3), 5.5 cells ahead (Bresenham: 6 centre to centre).
                assert!((r as f64 - 1.375).abs() <= 0.125 + 1e-5, "{method} {policy:?}: {r}");
            }
            // Off the map, pointing away or into it.
            let (x, y) = g.grid_to_world(-3.0, 3.5);
            let away = caster.cast(x, y, g.origin().yaw + PI);
            let into = caster.cast(x, y, g.origin().yaw);
            if policy.off_map_is_obstacle {
                assert_eq!((away, into), (0.0, 0.0), "{method} {policy:?}");
            } else {
                assert_eq!(away, 30.0, "{method} {policy:?}");
                // Enters at gx = 0, hits the unknown (12, 3) or the occupied (18, 3).
                let want = if policy.unknown_is_obstacle { 15.0 } else { 21.0 } * 0.25;
                assert!((into as f64 - want).abs() <= 0.25 + 1e-5, "{method} {policy:?}: {into}");
            }
        }
    }
}

#[test]
fn nothing_hit_returns_max_range() {
    let g = OccupancyGrid::filled(50, 50, 0.1, Pose2::new(2.0, 3.0, -1.0), 0).unwrap();
    let policy = ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: false };
    for &method in RayCastMethod::ALL {
        let caster = Caster::build(&g, &config(method, 7.5, policy)).unwrap();
        let (x, y) = g.cell_center(25, 25);
        for k in 0..16 {
            assert_eq!(caster.cast(x, y, k as f64 * 0.4), 7.5, "{method}");
        }
        assert!(caster.cast(f64::NAN, y, 0.0).is_nan(), "{method}");
    }
}

#[test]
fn batch_is_row_major_deterministic_and_validated() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let g = random_grid(&mut rng, true);
    let n = 300;
    let pts: Vec<(f64, f64)> = (0..n).map(|_| random_point(&mut rng, &g)).collect();
    let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let yaws: Vec<f64> = (0..n).map(|_| rng.random_range(-PI..PI)).collect();
    let angles: Vec<f64> = (0..37).map(|k| -PI + k as f64 * PI / 18.0).collect();
    let poses = PoseSlice { x: &xs, y: &ys, yaw: &yaws };
    for &method in RayCastMethod::ALL {
        let caster = Caster::build(&g, &config(method, 20.0, ObstaclePolicy::default())).unwrap();
        let mut out = vec![0f32; n * angles.len()];
        assert_eq!(cast_batch(&caster, poses, &angles, &mut out).unwrap(), out.len() as u64);
        for i in 0..n {
            for (k, a) in angles.iter().enumerate() {
                let one = caster.cast(xs[i], ys[i], yaws[i] + a);
                assert_eq!(out[i * angles.len() + k].to_bits(), one.to_bits(), "{method}");
            }
        }
        // Same result on a single thread.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let mut again = vec![0f32; out.len()];
        pool.install(|| cast_batch(&caster, poses, &angles, &mut again).unwrap());
        assert_eq!(out, again);
        // Through a trait object too.
        let dynamic: &dyn RayCaster = &caster;
        cast_batch(dynamic, poses, &angles, &mut again).unwrap();
        assert_eq!(out, again);
    }
    let caster =
        Caster::build(&g, &config(RayCastMethod::Exact, 20.0, ObstaclePolicy::default())).unwrap();
    let mut out = vec![0f32; n * angles.len()];
    let err = cast_batch(&caster, poses, &angles, &mut out[1..]).unwrap_err();
    assert!(err.to_string().contains("`out`"), "{err}");
    let mut bad = xs.clone();
    bad[7] = f64::NAN;
    let err = cast_batch(&caster, PoseSlice { x: &bad, ..poses }, &angles, &mut out).unwrap_err();
    assert!(err.to_string().contains("poses.x") && err.to_string().contains("pose 7"), "{err}");
    let err =
        cast_batch(&caster, PoseSlice { y: &ys[1..], ..poses }, &angles, &mut out).unwrap_err();
    assert!(err.to_string().contains("`poses`"), "{err}");
    let err = cast_batch(&caster, poses, &[0.0, f64::INFINITY], &mut out[..2 * n]).unwrap_err();
    assert!(err.to_string().contains("`angles`"), "{err}");
}

#[test]
fn method_names_round_trip_and_unknown_names_are_config_errors() {
    for &m in RayCastMethod::ALL {
        assert_eq!(m.name().parse::<RayCastMethod>().unwrap(), m);
        assert_eq!(m.to_string(), m.name());
    }
    let err = "bresenhem".parse::<RayCastMethod>().unwrap_err();
    assert!(matches!(err, sievemcl::Error::Config { ref key, .. } if key == "method"), "{err}");
    assert!(err.to_string().contains("exact"), "{err}");
}

#[test]
fn real_maps_match_the_reference() {
    let maps = shared_maps();
    if maps.is_empty() {
        eprintln!("SKIP real_maps_match_the_reference: no shared maps");
        return;
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1988);
    for (name, g) in &maps {
        let free = g.free_cells();
        assert!(!free.is_empty(), "{name}: no free cells");
        // The precomputed methods are checked on a 160 × 160 window around the median free
        // cell: their builds on the whole map are too slow for a debug-build test (the bench
        // builds them whole).
        let mid = free[free.len() / 2];
        let window = window(g, mid % g.width(), mid / g.width(), 160, 160);
        for &method in RayCastMethod::ALL {
            let g = if method.is_precomputed() { &window } else { g };
            let free = g.free_cells();
            for policy in [POLICIES[0], POLICIES[3]] {
                let cfg = config(method, 6.0, policy);
                let caster = match Caster::build(g, &cfg) {
                    Ok(c) => c,
                    Err(e) => panic!("{name} {method}: {e}"),
                };
                let mut near = 0;
                for ray in 0..150 {
                    let cell = free[rng.random_range(0..free.len())];
                    let (c, r) = ((cell % g.width()) as f64, (cell / g.width()) as f64);
                    let (x, y) = g.grid_to_world(
                        c + rng.random_range(0.0..1.0),
                        r + rng.random_range(0.0..1.0),
                    );
                    let theta = rng.random_range(-PI..PI);
                    let what = format!("{name} {method} {policy:?} ray {ray}");
                    near += check_ray(g, &cfg, &caster, x, y, theta, &what) as usize;
                }
                if kind(method) == Kind::Bresenham {
                    assert!(near >= 120, "{name} {method}: only {near}/150 near the exact range");
                }
            }
        }
    }
}

#[test]
fn lut_table_over_budget_is_refused_before_allocating() {
    // 100 × 50 cells, of which the 10 × 50 on the left are occupied and 5 unknown: only the
    // 4495 free cells have table rows.
    let mut g = OccupancyGrid::filled(100, 50, 0.05, Pose2::IDENTITY, 0).unwrap();
    for row in 0..50 {
        for col in 0..10 {
            g.set(col, row, 100).unwrap();
        }
    }
    for col in 20..25 {
        g.set(col, 7, -1).unwrap();
    }
    // The budget bounds the table, 2 bytes per free cell and bin; the caster also holds one
    // spare entry, the index (4 bytes per cell) and the mask (1 per padded cell).
    let needed = 2 * 4495 * 36;
    let held = needed + 2 + 4 * 100 * 50 + 102 * 52;
    assert_eq!(sievemcl::raycast::LutCaster::table_bytes(&g, 36), Some(needed));
    assert_eq!(sievemcl::raycast::LutCaster::memory_bytes_for(&g, 36), Some(held));
    let cfg = RayCastConfig {
        memory_budget_bytes: needed - 1,
        theta_bins: 36,
        ..RayCastConfig::new(RayCastMethod::Lut, 10.0, ObstaclePolicy::default())
    };
    match Caster::build(&g, &cfg) {
        Err(sievemcl::Error::TableTooLarge { method, needed_bytes, budget_bytes }) => {
            assert_eq!((method.as_str(), needed_bytes, budget_bytes), ("lut", needed, needed - 1));
        }
        other => panic!("expected TableTooLarge, got {other:?}"),
    }
    let c = Caster::build(&g, &RayCastConfig { memory_budget_bytes: needed, ..cfg }).unwrap();
    assert_eq!(c.memory_bytes(), held);
    assert_eq!(c.choice().table_bytes, held);
    // A table of ~10^19 bytes: refused from its size alone (allocating it would abort).
    let huge =
        RayCastConfig { theta_bins: usize::MAX / 4, memory_budget_bytes: u64::MAX - 1, ..cfg };
    assert!(matches!(Caster::build(&g, &huge), Err(sievemcl::Error::TableTooLarge { .. })));
    let err = Caster::build(&g, &RayCastConfig { theta_bins: 0, ..cfg }).unwrap_err();
    assert!(matches!(err, sievemcl::Error::Config { ref key, .. } if key == "theta_bins"), "{err}");
    let err = Caster::build(&g, &RayCastConfig { max_range: -1.0, ..cfg }).unwrap_err();
    assert!(matches!(err, sievemcl::Error::Config { ref key, .. } if key == "max_range"), "{err}");
}

#[test]
fn lut_range_quantum_is_capped_by_the_grid_diagonal() {
    // At max_range 1e9 m the u16 quantum is the grid diagonal / 65534, not 1e9 / 65534: the
    // table still matches the reference (within half a quantum), and misses read max_range.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1_000_000_000);
    for trial in 0..6 {
        let g = random_grid(&mut rng, trial % 2 == 0);
        for policy in POLICIES {
            let cfg = config(RayCastMethod::Lut, 1e9, policy);
            let caster = Caster::build(&g, &cfg).unwrap();
            let (w, h) = (g.width() as f64, g.height() as f64);
            let quantum = (w * w + h * h).sqrt() * g.resolution() / 65534.0;
            for ray in 0..200 {
                let (x, y) = random_point(&mut rng, &g);
                let theta = rng.random_range(-PI..PI);
                let got = caster.cast(x, y, theta) as f64;
                let (gx, gy) = g.world_to_grid(x, y);
                if gx < 0.0 || gy < 0.0 || gx >= w || gy >= h {
                    continue;
                }
                let (cx, cy) = g.cell_center(gx.floor() as i64, gy.floor() as i64);
                let t = bin_centre(&g, theta, cfg.theta_bins);
                let want = reference_range(&g, policy, 1e9, cx, cy, t);
                let tol = if want >= 1e9 { 0.0 } else { 0.5 * quantum + 1e-3 * g.resolution() };
                assert!(
                    (got - want).abs() <= tol.max(want * 1e-7),
                    "trial {trial} {policy:?} ray {ray}: got {got}, want {want}"
                );
            }
        }
    }
    // Refused (naming max_range) only when the quantum would exceed half a cell: a grid whose
    // diagonal is over 32767 cells, at a max_range as long.
    let g = OccupancyGrid::filled(1, 40_000, 0.05, Pose2::IDENTITY, 0).unwrap();
    let cfg = RayCastConfig {
        theta_bins: 1,
        ..RayCastConfig::new(RayCastMethod::Lut, 1e9, ObstaclePolicy::default())
    };
    let err = Caster::build(&g, &cfg).unwrap_err();
    assert!(matches!(err, sievemcl::Error::Config { ref key, .. } if key == "max_range"), "{err}");
    assert!(Caster::build(&g, &RayCastConfig { max_range: 1600.0, ..cfg }).is_ok());
}

#[test]
fn lut_cast_pose_equals_cast_bit_for_bit() {
    // `cast_pose` (four beams at a time where the CPU has AVX2) against `cast`, beam by beam:
    // headings within a turn, several turns away, and non-finite beam angles (NaN out), on
    // rotated maps, for scan lengths that leave every remainder of four.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    for _ in 0..20 {
        let g = random_grid(&mut rng, true);
        let bins = rng.random_range(1..400usize);
        let config = RayCastConfig {
            theta_bins: bins,
            ..RayCastConfig::new(RayCastMethod::Lut, 15.0, ObstaclePolicy::default())
        };
        let caster = Caster::build(&g, &config).unwrap();
        for m in [1usize, 4, 7, 361] {
            let mut angles: Vec<f64> =
                (0..m).map(|_| rng.random_range(-2.0 * PI..2.0 * PI)).collect();
            if m == 361 {
                angles[5] = f64::NAN;
                angles[100] = f64::INFINITY;
                angles[200] = 1e9;
            }
            for _ in 0..30 {
                let (x, y) = random_point(&mut rng, &g);
                let yaw = if rng.random_bool(0.2) {
                    rng.random_range(-200.0..200.0)
                } else {
                    rng.random_range(-PI..PI)
                };
                let mut out = vec![0f32; m];
                caster.cast_pose(x, y, yaw, &angles, &mut out);
                for (k, &a) in angles.iter().enumerate() {
                    let one = caster.cast(x, y, yaw + a);
                    assert!(
                        out[k].to_bits() == one.to_bits() || (out[k].is_nan() && one.is_nan()),
                        "bins {bins} beam {k} angle {a} yaw {yaw}: {} vs {one}",
                        out[k]
                    );
                }
            }
        }
    }
}
