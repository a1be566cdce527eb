//! Support shared by the ray casting tests and benches: an independent geometric reference,
//! a reader for the shared ROS maps (binary P5 PGM + map_server YAML), and the synthetic room.
#![allow(dead_code)]

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use sievemcl::map::{CellClass, OccupancyGrid};
use sievemcl::raycast::ObstaclePolicy;
use sievemcl::Pose2;

/// The fixed sequences of the unit tests (`xorshift` for the benches' inputs).
#[path = "../../src/testing/rng.rs"]
pub mod rng;

/// Whether a cell class stops a ray under `policy`.
pub fn blocks(class: CellClass, policy: ObstaclePolicy) -> bool {
    match class {
        CellClass::Occupied => true,
        CellClass::Unknown => policy.unknown_is_obstacle,
        CellClass::Free => false,
    }
}

/// Parameter [cells] at which the grid ray `p + t·d`, `t ≥ 0`, enters the half-open square
/// `[c, c + 1) × [r, r + 1)`, by the slab method; `None` if it misses it or only touches it.
pub fn square_entry(px: f64, py: f64, dx: f64, dy: f64, c: f64, r: f64) -> Option<f64> {
    let mut t0 = 0.0_f64;
    let mut t1 = f64::INFINITY;
    for (p, d, lo) in [(px, dx, c), (py, dy, r)] {
        let hi = lo + 1.0;
        if d == 0.0 {
            if !(lo <= p && p < hi) {
                return None;
            }
        } else {
            let a = (lo - p) / d;
            let b = (hi - p) / d;
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 < t1).then_some(t0)
}

/// The exact range [m] by brute force: the minimum entry parameter over every obstacle square
/// near the ray (those in the bounding box of the segment of length `max_range`), and the grid
/// boundary when off-map counts as an obstacle. Independent of the traversal code under test.
pub fn reference_range(
    grid: &OccupancyGrid,
    policy: ObstaclePolicy,
    max_range: f64,
    x: f64,
    y: f64,
    theta: f64,
) -> f64 {
    let (gx, gy) = grid.world_to_grid(x, y);
    let a = theta - grid.origin().yaw;
    let (dx, dy) = (a.cos(), a.sin());
    let res = grid.resolution();
    let max_t = max_range / res;
    let (w, h) = (grid.width() as f64, grid.height() as f64);
    let inside = gx >= 0.0 && gy >= 0.0 && gx < w && gy < h;
    let mut best = f64::INFINITY;
    if policy.off_map_is_obstacle {
        if !inside {
            return 0.0;
        }
        // Leaving the box [0, w] × [0, h].
        for (p, d, hi) in [(gx, dx, w), (gy, dy, h)] {
            if d > 0.0 {
                best = best.min((hi - p) / d);
            } else if d < 0.0 {
                best = best.min(-p / d);
            }
        }
    }
    let (ex, ey) = (gx + max_t * dx, gy + max_t * dy);
    let c0 = (gx.min(ex).floor() - 1.0).max(0.0) as i64;
    let c1 = (gx.max(ex).floor() + 1.0).min(w - 1.0) as i64;
    let r0 = (gy.min(ey).floor() - 1.0).max(0.0) as i64;
    let r1 = (gy.max(ey).floor() + 1.0).min(h - 1.0) as i64;
    for r in r0..=r1 {
        for c in c0..=c1 {
            if blocks(grid.class_at(c, r), policy) {
                if let Some(t) = square_entry(gx, gy, dx, dy, c as f64, r as f64) {
                    best = best.min(t);
                }
            }
        }
    }
    (best * res).min(max_range)
}

/// The ray the CDDTs answer for (their documented discretisation, restated here from the
/// module docs): the origin `(x, y)` [m] projected onto the centre line of its lane, and the
/// centre heading of the bin of `theta`, both in the map frame. Bins `k ≥ bins/2` of an even
/// count use the lanes of orientation `k − bins/2`.
///
/// Where rounding decides, every candidate is returned: an origin within 1e-9 cells of a lane
/// boundary (grazing rays start there) gets both lanes; a projected origin within 1e-9 cells
/// outside the grid also gets its nearest point inside; and each projected origin also comes
/// moved 1e-9 cells to either side, because at headings with rational sines or cosines (30°,
/// 90° with 90 bins) the lane centre lines pass exactly through grid corners, where a ray
/// touches the cells beside the corner or not by rounding.
pub fn lane_rays(
    g: &OccupancyGrid,
    x: f64,
    y: f64,
    theta: f64,
    bins: usize,
) -> Vec<(f64, f64, f64)> {
    let yaw0 = g.origin().yaw;
    let k = ((theta - yaw0) * (bins as f64 / TAU)).floor() as i64;
    let k = k.rem_euclid(bins as i64) as usize;
    let (o, back) =
        if bins.is_multiple_of(2) && k >= bins / 2 { (k - bins / 2, true) } else { (k, false) };
    let phi = (o as f64 + 0.5) * (TAU / bins as f64);
    let (sn, cs) = phi.sin_cos();
    let (w, h) = (g.width() as f64, g.height() as f64);
    let us = [0.0, -w * sn, h * cs, -w * sn + h * cs];
    let u_min = us.iter().copied().fold(f64::INFINITY, f64::min);
    let u_max = us.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lanes = ((u_max - u_min).ceil() as usize).max(1);
    let (gx, gy) = g.world_to_grid(x, y);
    let u = -gx * sn + gy * cs;
    let heading = yaw0 + phi + if back { PI } else { 0.0 };
    let near = (u - u_min).round();
    let lanes_of = if (u - u_min - near).abs() < 1e-9 {
        vec![near - 1.0, near]
    } else {
        vec![(u - u_min).floor()]
    };
    let mut rays = Vec::new();
    for j in lanes_of.into_iter().filter(|&j| j >= 0.0) {
        let j = (j as usize).min(lanes - 1);
        let shift = u_min + j as f64 + 0.5 - u;
        let (px, py) = (gx - shift * sn, gy + shift * cs);
        let inner = (px.clamp(1e-9, w - 1e-9), py.clamp(1e-9, h - 1e-9));
        let e = 1e-9;
        for (qx, qy) in [(px, py), inner, (px - e * sn, py + e * cs), (px + e * sn, py - e * cs)] {
            if (qx - px).abs() < 2e-9 && (qy - py).abs() < 2e-9 {
                let (x, y) = g.grid_to_world(qx, qy);
                rays.push((x, y, heading));
            }
        }
    }
    rays
}

/// A 20 m × 20 m room at 0.05 m (400 × 400 cells): 2-cell walls and nine pillars or shelves on
/// a jittered 3 × 3 lattice, so that Bresenham rays (max range 20 m) from free cells visit about
/// 150 cells on average (the bench prints the figure it measured: 150.5 at the time of writing).
pub fn synthetic_room() -> OccupancyGrid {
    let n = 400usize;
    let mut data = vec![0i8; n * n];
    let mut fill = |c0: usize, r0: usize, c1: usize, r1: usize| {
        for r in r0..r1.min(n) {
            for c in c0..c1.min(n) {
                data[r * n + c] = 100;
            }
        }
    };
    fill(0, 0, n, 2);
    fill(0, n - 2, n, n);
    fill(0, 0, 2, n);
    fill(n - 2, 0, n, n);
    // Pillars and shelves on a jittered lattice (a tiny LCG: no dependency on rand's stream).
    let mut s: u64 = 0x5eed;
    let mut next = |m: u64| {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 33) % m) as usize
    };
    for i in 0..3 {
        for j in 0..3 {
            let c = 70 + i * 120 + next(30);
            let r = 70 + j * 120 + next(30);
            if next(2) == 0 {
                fill(c, r, c + 6 + next(8), r + 6 + next(8));
            } else if next(2) == 0 {
                fill(c, r, c + 12 + next(10), r + 3);
            } else {
                fill(c, r, c + 3, r + 12 + next(10));
            }
        }
    }
    OccupancyGrid::new(n, n, 0.05, Pose2::IDENTITY, data).expect("valid room")
}

/// The shared data folder (`SIEVEMCL_SHARED_DATA`, else `../shared/data` beside the clone).
pub fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("SIEVEMCL_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    dir.is_dir().then_some(dir)
}

/// CPU time [s] of this process so far, all threads, user + system (`/proc/self/stat`, in
/// USER_HZ = 100 ticks per second); `None` where it cannot be read. On a shared machine the
/// wall clock counts the time other processes held the cores; this does not.
pub fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name.
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// The shared map `maps/<name>.yaml`, or `None` with the reason on stderr when the shared data
/// (or that map) is missing — a failure instead when the environment variable `CI` is `true`,
/// where the data must be there.
pub fn shared_map(name: &str) -> Option<OccupancyGrid> {
    let path = shared_data().map(|d| d.join("maps").join(format!("{name}.yaml")));
    match path {
        Some(p) if p.is_file() => {
            Some(load_yaml_map(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        }
        _ => {
            let why = format!("shared map {name} not found (set SIEVEMCL_SHARED_DATA)");
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("{why}; CI=true requires it");
            }
            eprintln!("SKIP: {why}");
            None
        }
    }
}

/// The `w × h` window of `g` centred on the median free cell (clamped to the grid), origin
/// moved so that its cells keep their map positions.
pub fn crop_around_median_free(g: &OccupancyGrid, w: usize, h: usize) -> OccupancyGrid {
    let free = g.free_cells();
    let mid = free.get(free.len() / 2).copied().unwrap_or(0);
    window(g, mid % g.width(), mid / g.width(), w, h)
}

/// The `w × h` window of `g` centred on cell `(col, row)` (clamped to the grid), with the
/// origin moved so that its cells keep their map positions.
pub fn window(g: &OccupancyGrid, col: usize, row: usize, w: usize, h: usize) -> OccupancyGrid {
    let (w, h) = (w.min(g.width()), h.min(g.height()));
    let c0 = col.saturating_sub(w / 2).min(g.width() - w);
    let r0 = row.saturating_sub(h / 2).min(g.height() - h);
    let data: Vec<i8> = (r0..r0 + h)
        .flat_map(|r| g.data()[r * g.width() + c0..r * g.width() + c0 + w].to_vec())
        .collect();
    let (x, y) = g.grid_to_world(c0 as f64, r0 as f64);
    OccupancyGrid::new(w, h, g.resolution(), Pose2::new(x, y, g.origin().yaw), data)
        .expect("valid window")
}

/// `n` random cell values: occupied (100) with probability `occupied`, unknown (−1) with
/// probability `unknown`, else free (0); one draw from `rng` per cell.
pub fn random_cells(rng: &mut impl rand::Rng, n: usize, occupied: f64, unknown: f64) -> Vec<i8> {
    (0..n)
        .map(|_| {
            let u: f64 = rng.random();
            if u < occupied {
                100
            } else if u < occupied + unknown {
                -1
            } else {
                0
            }
        })
        .collect()
}

/// The map_server maps of the shared data folder, `(name, grid)`, loaded in trinary mode; empty
/// (with a note on stderr) when the folder is missing.
pub fn shared_maps() -> Vec<(String, OccupancyGrid)> {
    let Some(dir) = shared_data() else {
        eprintln!("SKIP: shared data folder not found (set SIEVEMCL_SHARED_DATA)");
        return Vec::new();
    };
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join("maps"))
        .map(|it| it.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    names.retain(|p| p.extension().is_some_and(|e| e == "yaml"));
    names.sort();
    names
        .iter()
        .map(|p| {
            let name = p.file_stem().unwrap_or_default().to_string_lossy().into_owned();
            let grid = load_yaml_map(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (name, grid)
        })
        .collect()
}

/// Loads a trinary-mode map_server map (the subset the shared maps use: `image`, `resolution`,
/// `origin`, `negate`, `occupied_thresh`, `free_thresh`; `mode` absent or `trinary`).
pub fn load_yaml_map(path: &std::path::Path) -> Result<OccupancyGrid, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let get = |key: &str| -> Option<String> {
        text.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == key).then(|| v.trim().to_string())
        })
    };
    let num = |key: &str| -> Result<f64, String> {
        get(key).ok_or(format!("missing {key}"))?.parse().map_err(|e| format!("{key}: {e}"))
    };
    if let Some(mode) = get("mode") {
        if mode != "trinary" {
            return Err(format!("mode {mode} not supported by this test reader"));
        }
    }
    let image = path.with_file_name(get("image").ok_or("missing image")?);
    let resolution = num("resolution")?;
    let negate = num("negate")? != 0.0;
    let (occ_t, free_t) = (num("occupied_thresh")?, num("free_thresh")?);
    let origin: Vec<f64> = get("origin")
        .ok_or("missing origin")?
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|e| format!("origin: {e}")))
        .collect::<Result<_, _>>()?;
    let (w, h, pixels) = read_pgm(&std::fs::read(&image).map_err(|e| e.to_string())?)?;
    let mut data = vec![0i8; w * h];
    for row in 0..h {
        for col in 0..w {
            // Image rows are top-down; grid row 0 is the bottom.
            let shade = pixels[(h - 1 - row) * w + col] as f64 / 255.0;
            let occ = if negate { shade } else { 1.0 - shade };
            data[row * w + col] = if occ > occ_t {
                100
            } else if occ < free_t {
                0
            } else {
                -1
            };
        }
    }
    OccupancyGrid::new(w, h, resolution, Pose2::new(origin[0], origin[1], origin[2]), data)
        .map_err(|e| e.to_string())
}

/// Parses a binary 8-bit PGM (P5): `(width, height, pixels)`, rows top-down.
pub fn read_pgm(bytes: &[u8]) -> Result<(usize, usize, Vec<u8>), String> {
    let mut pos = 0usize;
    let mut token = || -> Result<String, String> {
        loop {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if pos < bytes.len() && bytes[pos] == b'#' {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
                continue;
            }
            break;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err("truncated PGM header".into());
        }
        Ok(String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    if token()? != "P5" {
        return Err("not a binary PGM (P5)".into());
    }
    let w: usize = token()?.parse().map_err(|e| format!("width: {e}"))?;
    let h: usize = token()?.parse().map_err(|e| format!("height: {e}"))?;
    let maxval: usize = token()?.parse().map_err(|e| format!("maxval: {e}"))?;
    if maxval > 255 {
        return Err("16-bit PGM not supported".into());
    }
    let start = pos + 1; // one whitespace byte after maxval
    let pixels = bytes.get(start..start + w * h).ok_or("truncated PGM data")?.to_vec();
    Ok((w, h, pixels))
}
