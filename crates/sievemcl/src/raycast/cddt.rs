//! The compressed directional distance transform (CDDT) of Walsh & Karaman, "CDDT: Fast
//! Approximate 2D Ray Casting for Accelerated Localization" (ICRA 2018, arXiv:1705.01167),
//! section III.
//!
//! For every heading bin the obstacles are cut along parallel **lanes**, one cell apart, and
//! each lane keeps the sorted points where the directional distance transform along it falls
//! to zero: the `[enter, exit]` intervals of the lane's centre line inside obstacle cells,
//! consecutive obstacle cells merged into one interval (a wall crossed is one interval, however
//! thick). A query projects its origin onto the bin's axes, picks its lane, and finds by binary
//! search the first interval ahead: the range is the distance to its `enter`, or 0 inside it.
//! Bins `k` and `k + theta_bins/2` (opposite headings) share one set of lanes, searched the
//! other way (the paper's rotational symmetry); an odd `theta_bins` keeps one set per bin.
//!
//! # Definition and error bound
//!
//! Let bin `k` contain `θ − yaw₀` (as the LUT: `theta_bins` bins over 2π from the grid's x
//! axis) with centre heading `θ_k`, and orientation `φ = θ_k` (or `θ_k − π` for the second half
//! of an even `theta_bins`), direction `d = (cos φ, sin φ)` and normal `n = (−sin φ, cos φ)` in
//! grid coordinates [cells]. Lane `j` of the orientation is the strip
//! `u_min + j ≤ p·n < u_min + j + 1`, `u_min` the smallest `p·n` over the grid's corners, and
//! its centre line is `p·n = u_min + j + ½`. For an origin `p` on the grid:
//!
//! - in an obstacle cell (occupied; unknown when unknown is an obstacle) the range is 0;
//! - otherwise `cast` returns the exact range (the crate's definition, under the obstacle
//!   policy) of the ray from `p′`, the projection of `p` onto its lane's centre line, along
//!   `θ_k`, up to f32 rounding of the stored interval ends (`2⁻²⁴·|p·d|`, at most 1e-3 cells on
//!   grids up to 16384 cells a side).
//!
//! So the origin moves by at most ½ cell, across the ray only, and the heading by at most
//! `π / theta_bins`: the cast ray stays within `½ + r·sin(π/theta_bins)` cells of the true ray
//! up to range `r` [cells] (the LUT: `√2/2 + r·sin(π/theta_bins)`, as it also moves the origin
//! along the ray). On a surface hit at incidence `α` from its normal that changes the range by
//! about `(½ + r·π/theta_bins)·tan α` cells, and unboundedly where the perturbed ray passes an
//! obstacle edge the true ray hits, or the reverse — including a `p′` inside an obstacle next to
//! a free `p` (range 0 for a ray grazing a wall within ½ cell).
//!
//! Origins off the grid: 0 when off-map is an obstacle, otherwise cast exactly (as the LUT).
//!
//! # Memory
//!
//! 8 bytes per interval (two f32), 4 per lane, and the 1-byte obstacle mask of the padded grid.
//! A lane has at most one interval per two crossings of the boundary between obstacle and free
//! cells, plus one, and a boundary edge (length 1) is crossed by at most one lane of each
//! orientation (lanes are 1 apart and an edge spans less than 1 across them), so with `E` the
//! number of such edges (the off-map ring included), every orientation holds at most
//! `E/2 + lanes` intervals: [`CddtCaster::predicted_bytes`], the bound checked against the
//! memory budget before anything is allocated. It was 1.4–1.6× the real size
//! ([`CddtCaster::memory_bytes`]) on willow and the warehouse; the benches print both.
//!
//! # Build
//!
//! A lane's state changes only where its centre line crosses one of those `E` edges, so each
//! orientation is cut from the edge list, not by walking the grid: every edge gives the one
//! lane (if any) that crosses it and where, visited row by row in the order the lanes run so
//! that each lane's crossings come out sorted — O(E) per orientation, in parallel over
//! orientations (rayon). A line through a grid corner that edges share is counted on one side
//! of it by every edge, consistently; an interval of zero length (a corner touched) is dropped
//! and intervals meeting at a point are merged, so that a centre line through a corner touches
//! neither cell that shares only the corner, as the exact traversal steps diagonally.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::exact::trace;
use super::mask::{GridRays, BLOCKED};
use super::{
    cast_each, heading_displacement_cells, Bins, Method, ObstaclePolicy, Progress, RayCastConfig,
    RayCaster,
};
use crate::error::Result;
use crate::map::OccupancyGrid;
use crate::par;

/// How far the off-map interval before the grid stops short of the grid's edge, relative to
/// `1 + |s|` [cells]: 16 f32 rounding steps (2⁻²⁴ relative each).
const BOX_EPS: f64 = 1e-6;

/// One obstacle interval of a lane's centre line, as along-axis coordinates `p·d` [cells];
/// `enter ≤ exit`, infinite where the off-map obstacle extends the interval. Both ends side by
/// side: the search ends on the exit of the interval whose enter it reads next, in the same
/// cache line.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub(crate) struct Run {
    pub enter: f32,
    pub exit: f32,
}

/// The lanes of one orientation.
#[derive(Debug, Clone)]
pub(crate) struct Orientation {
    /// `cos φ`, `sin φ`: the direction `d` in grid coordinates.
    pub cos: f64,
    pub sin: f64,
    /// Smallest `p·n` over the grid's corners [cells].
    pub u_min: f64,
    /// Lane `j`'s intervals are `runs[lane_start[j]..lane_start[j + 1]]`, ascending and
    /// disjoint.
    pub lane_start: Vec<u32>,
    pub runs: Vec<Run>,
}

impl Orientation {
    pub fn lanes(&self) -> usize {
        self.lane_start.len() - 1
    }

    fn bytes(&self) -> u64 {
        (self.runs.capacity() * std::mem::size_of::<Run>()
            + self.lane_start.capacity() * 4
            + std::mem::size_of::<Orientation>()) as u64
    }

    /// The lane of the grid point `(gx, gy)` and its projection `(u, s)` on `n` and `d`.
    #[inline(always)]
    pub fn locate(&self, gx: f64, gy: f64) -> (usize, f64, f64) {
        let u = -gx * self.sin + gy * self.cos;
        let s = gx * self.cos + gy * self.sin;
        // On the grid, u ∈ [u_min, u_min + lanes]; clamp the rounding at the top edge.
        let j = ((u - self.u_min) as usize).min(self.lanes() - 1);
        (j, u, s)
    }

    /// The hit parameter [cells] from along-axis coordinate `s` on lane `j`, forward (`+d`) or
    /// backward (`−d`): 0 inside an interval, `INFINITY` when nothing is ahead.
    #[inline(always)]
    pub fn query(&self, j: usize, s: f64, backward: bool) -> f64 {
        let runs = &self.runs[self.lane_start[j] as usize..self.lane_start[j + 1] as usize];
        // The first interval that ends beyond s: s is inside it, or it is the one ahead, and
        // the one before it is the one behind. One search serves both directions.
        let i = runs.partition_point(|r| (r.exit as f64) <= s);
        match runs.get(i) {
            Some(r) if (r.enter as f64) <= s => 0.0,
            Some(r) if !backward => r.enter as f64 - s,
            None if !backward => f64::INFINITY,
            _ if i > 0 => s - runs[i - 1].exit as f64,
            _ => f64::INFINITY,
        }
    }
}

/// The lanes of every orientation, and how bins map to them: shared by [`CddtCaster`] and
/// [`super::PcddtCaster`].
#[derive(Debug, Clone)]
pub(crate) struct Lanes {
    pub rays: GridRays,
    pub theta_bins: usize,
    /// Bins per radian, `theta_bins / 2π`.
    bins_per_rad: f64,
    /// Bins `k ≥ half` use orientation `k − half` backward (`half = theta_bins / 2` for an
    /// even count; `theta_bins` otherwise, so no bin does).
    half: usize,
    pub orients: Vec<Orientation>,
}

/// What one orientation's build does after its lanes are cut (the PCDDT prunes there).
pub(crate) type Finish<'a> = &'a (dyn Fn(&GridRays, &mut Orientation) + Sync);

impl Lanes {
    /// Orientations of `theta_bins` bins.
    pub fn orientations(theta_bins: usize) -> usize {
        if theta_bins.is_multiple_of(2) {
            theta_bins / 2
        } else {
            theta_bins
        }
    }

    /// The direction angle [rad, grid frame] of orientation `o`.
    pub fn angle(theta_bins: usize, o: usize) -> f64 {
        (o as f64 + 0.5) * (std::f64::consts::TAU / theta_bins as f64)
    }

    /// Validates and builds as `config` says (in parallel over orientations; `progress(done,
    /// total)` once per orientation), refusing before allocating when the bound exceeds the
    /// budget; `method` names the caster in that error.
    pub fn build(
        method: &str,
        grid: &OccupancyGrid,
        config: &RayCastConfig,
        progress: Option<Progress<'_>>,
        finish: Option<Finish<'_>>,
    ) -> Result<Lanes> {
        let theta_bins = config.theta_bins;
        let rays = GridRays::new(grid, config.max_range, config.policy)?;
        config.check_theta_bins()?;
        let edges = obstacle_edges(&rays);
        let needed = bound_bytes(&rays, edges.len() as u64, theta_bins).unwrap_or(u64::MAX);
        config.check_budget(method, needed)?;
        let n = Self::orientations(theta_bins);
        let done = AtomicU64::new(0);
        let orients = par::collect((0..n).into_par_iter().map(|o| {
            let mut or = cut(&rays, &edges, Self::angle(theta_bins, o));
            if let Some(f) = finish {
                f(&rays, &mut or);
            }
            or.runs.shrink_to_fit();
            let now = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(now, n as u64);
            }
            or
        }));
        let half = if theta_bins.is_multiple_of(2) { theta_bins / 2 } else { theta_bins };
        Ok(Lanes {
            rays,
            theta_bins,
            bins_per_rad: theta_bins as f64 / std::f64::consts::TAU,
            half,
            orients,
        })
    }

    /// Bytes held: intervals, lane offsets, orientation records, obstacle mask.
    pub fn bytes(&self) -> u64 {
        self.orients.iter().map(Orientation::bytes).sum::<u64>() + self.rays.mask.len() as u64
    }

    /// Number of intervals stored.
    pub fn intervals(&self) -> usize {
        self.orients.iter().map(|o| o.runs.len()).sum()
    }

    /// The orientation and direction of the map-frame heading `theta` [rad, finite].
    #[inline(always)]
    pub fn bin(&self, theta: f64) -> (usize, bool) {
        // As the LUT's `bin`.
        let k = crate::math::floor_i64(self.rays.grid_angle(theta) * self.bins_per_rad);
        let n = self.theta_bins as i64;
        let k = if k < 0 { k + n } else { k };
        let k = (if (k as u64) < n as u64 { k } else { k.rem_euclid(n) }) as usize;
        if k >= self.half {
            (k - self.half, true)
        } else {
            (k, false)
        }
    }

    /// The hit parameter [cells] from the on-grid point `(gx, gy)` by the lanes.
    #[inline(always)]
    pub fn query(&self, gx: f64, gy: f64, o: usize, backward: bool) -> f64 {
        let or = &self.orients[o];
        let (j, _, s) = or.locate(gx, gy);
        or.query(j, s, backward)
    }

    /// The exact hit parameter [cells] of the ray the lanes answer for (from `p′` along
    /// `θ_k`), by traversal: for origins whose lanes were pruned.
    pub fn trace_projected(&self, gx: f64, gy: f64, o: usize, backward: bool) -> f64 {
        let or = &self.orients[o];
        let (j, u, _) = or.locate(gx, gy);
        let shift = self.orients[o].u_min + j as f64 + 0.5 - u;
        let (px, py) = (gx - shift * or.sin, gy + shift * or.cos);
        let sign = if backward { -1.0 } else { 1.0 };
        trace(&self.rays, px, py, sign * or.cos, sign * or.sin)
    }

    /// Exact cast for origins off the grid.
    #[cold]
    pub fn cast_off_grid(&self, gx: f64, gy: f64, theta: f64) -> f32 {
        if self.rays.policy.off_map_is_obstacle {
            return 0.0;
        }
        let (dx, dy) = self.rays.direction(theta);
        self.rays.to_range(trace(&self.rays, gx, gy, dx, dy))
    }
}

/// The upper bound on the bytes of the lanes of `theta_bins` bins given the number of obstacle
/// edges (module docs), or `None` on overflow.
fn bound_bytes(rays: &GridRays, edges: u64, theta_bins: usize) -> Option<u64> {
    let mut total = rays.mask.len() as u64;
    for o in 0..Lanes::orientations(theta_bins) {
        let (_, lanes) = lane_span(rays, Lanes::angle(theta_bins, o));
        let runs = (edges / 2).checked_add(lanes as u64)?;
        let bytes = runs
            .checked_mul(std::mem::size_of::<Run>() as u64)?
            .checked_add((lanes as u64 + 1) * 4 + std::mem::size_of::<Orientation>() as u64)?;
        total = total.checked_add(bytes)?;
    }
    Some(total)
}

/// `u_min` and the lane count of the orientation at angle `phi` [rad, grid frame].
fn lane_span(rays: &GridRays, phi: f64) -> (f64, usize) {
    let (sin, cos) = phi.sin_cos();
    let (w, h) = (rays.width as f64, rays.height as f64);
    let us = [0.0, -w * sin, h * cos, -w * sin + h * cos];
    let lo = us.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = us.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, ((hi - lo).ceil() as usize).max(1))
}

/// The unit edges of the padded grid (the off-map ring included) between two cells that
/// differ in a state (obstacle or not, free or not), grouped for the raster order of
/// [`Edges::crossings`]. Beyond the ring every cell has the ring's state: no edges there.
pub(crate) struct Edges {
    h: i64,
    /// Horizontal edges on the grid line `y` (0..=h), from `(x, y)` to `(x + 1, y)`:
    /// `h_x[h_start[y]..h_start[y + 1]]`, ascending.
    h_start: Vec<u32>,
    h_x: Vec<i32>,
    /// Vertical edges in row `r` (−1..=h, index r + 1), from `(x, r)` to `(x, r + 1)`:
    /// `v_x[v_start[r + 1]..v_start[r + 2]]`, ascending.
    v_start: Vec<u32>,
    v_x: Vec<i32>,
}

impl Edges {
    /// The edges of `state` over the padded cells `(col, row)`, `col` in `−1..=w`, `row` in
    /// `−1..=h`.
    pub fn new(w: usize, h: usize, state: impl Fn(i64, i64) -> bool) -> Edges {
        let (w, h) = (w as i64, h as i64);
        let mut e =
            Edges { h, h_start: vec![0], h_x: Vec::new(), v_start: vec![0], v_x: Vec::new() };
        for y in 0..=h {
            for x in -1..=w {
                if state(x, y - 1) != state(x, y) {
                    e.h_x.push(x as i32);
                }
            }
            e.h_start.push(e.h_x.len() as u32);
        }
        for r in -1..=h {
            for x in 0..=w {
                if state(x - 1, r) != state(x, r) {
                    e.v_x.push(x as i32);
                }
            }
            e.v_start.push(e.v_x.len() as u32);
        }
        e
    }

    /// Number of edges.
    pub fn len(&self) -> usize {
        self.h_x.len() + self.v_x.len()
    }

    /// The crossings of the lines `p·n = u_min + offset + j`, `j` in `0..lines`, with the
    /// edges: `(start, s)` with line `j`'s crossings at `s[start[j]..start[j + 1]]`, the
    /// along-axis coordinates [cells] ascending (equal where the line passes through a corner
    /// several edges share). An edge `[u₀, u₁]` across the lines counts a line at
    /// `u₀ ≤ u < u₁` (ends ordered), as if every line were moved an infinitesimal step up `n`:
    /// consistent at shared corners, so that the state changes at every crossing.
    ///
    /// The edges are visited row by row in the order the lines run (rows by the sign of
    /// `sin`, each row's entry line first, columns by the sign of `cos`): a line's crossings
    /// come out in order and need no sort.
    pub fn crossings(
        &self,
        cos: f64,
        sin: f64,
        u_min: f64,
        offset: f64,
        lines: usize,
    ) -> (Vec<u32>, Vec<f64>) {
        let mut hits: Vec<(u32, f64)> = Vec::new();
        let base = u_min + offset;
        // The line crossing the edge from u0 to u1, if any: its index and u. Only the order of
        // u0, u1 and the line's u decides, and every corner's u is computed by one expression
        // (`corner`), so that edges sharing a corner agree on its side of every line.
        let line = |u0: f64, u1: f64| -> Option<(u32, f64)> {
            let (lo, hi) = if u0 <= u1 { (u0, u1) } else { (u1, u0) };
            let j0 = -floor(base - lo);
            [j0 - 1.0, j0, j0 + 1.0].into_iter().find_map(|j| {
                let u = base + j;
                (j >= 0.0 && j < lines as f64 && lo <= u && u < hi).then_some((j as u32, u))
            })
        };
        let corner = |x: f64, y: f64| -x * sin + y * cos;
        let up = sin > 0.0;
        let n_rows = (self.h + 2) as usize;
        for i in 0..n_rows {
            let r = if up { i as i64 - 1 } else { self.h - i as i64 };
            // The grid line the lines cross into row r, then the row's vertical edges.
            let y = if up { r } else { r + 1 };
            if (0..=self.h).contains(&y) {
                let xs = &self.h_x
                    [self.h_start[y as usize] as usize..self.h_start[y as usize + 1] as usize];
                let yf = y as f64;
                for k in 0..xs.len() {
                    let x = xs[if cos > 0.0 { k } else { xs.len() - 1 - k }] as f64;
                    let u0 = corner(x, yf);
                    // Along the edge u = u0 − t·sin.
                    if let Some((j, u)) = line(u0, corner(x + 1.0, yf)) {
                        hits.push((j, (x + (u0 - u) / sin) * cos + yf * sin));
                    }
                }
            }
            let row = (r + 1) as usize;
            let xs = &self.v_x[self.v_start[row] as usize..self.v_start[row + 1] as usize];
            let rf = r as f64;
            for k in 0..xs.len() {
                let x = xs[if cos > 0.0 { k } else { xs.len() - 1 - k }] as f64;
                let u0 = corner(x, rf);
                // Along the edge u = u0 + t·cos.
                if let Some((j, u)) = line(u0, corner(x, rf + 1.0)) {
                    hits.push((j, x * cos + (rf + (u - u0) / cos) * sin));
                }
            }
        }
        // Bucket by line, keeping the visiting order (a counting sort).
        let mut start = vec![0u32; lines + 1];
        for &(j, _) in &hits {
            start[j as usize + 1] += 1;
        }
        for j in 0..lines {
            start[j + 1] += start[j];
        }
        let mut fill = start.clone();
        let mut s = vec![0.0; hits.len()];
        for &(j, v) in &hits {
            s[fill[j as usize] as usize] = v;
            fill[j as usize] += 1;
        }
        // Rounding can only swap crossings a rounding error apart (at a shared corner); keep
        // the order exact anyway.
        for j in 0..lines {
            let line = &mut s[start[j] as usize..start[j + 1] as usize];
            if !line.is_sorted() {
                line.sort_unstable_by(f64::total_cmp);
            }
        }
        (start, s)
    }
}

/// `x.floor()` for |x| < 2⁶³ without the libm call `f64::floor` is on baseline x86-64 (no
/// SSE4.1 `roundsd`): truncation and a correction.
#[inline(always)]
fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// The obstacle intervals of a line from its sorted crossings of the obstacle edges, starting
/// in the ring's state `start_blocked`; zero-length intervals (a corner touched) dropped and
/// intervals meeting at a point (a diagonal step between obstacles) merged, as the traversal
/// of [`super::ExactCaster`] steps diagonally through a corner.
pub(crate) fn intervals(crossings: &[f64], start_blocked: bool, mut push: impl FnMut(f64, f64)) {
    let mut open = start_blocked.then_some(f64::NEG_INFINITY);
    let mut last: Option<(f64, f64)> = None;
    for &s in crossings {
        match open {
            Some(a) => {
                open = None;
                if s > a {
                    last = match last {
                        Some((la, lb)) if a <= lb => Some((la, s.max(lb))),
                        Some(prev) => {
                            push(prev.0, prev.1);
                            Some((a, s))
                        }
                        None => Some((a, s)),
                    };
                }
            }
            None => open = Some(s),
        }
    }
    if let Some(a) = open {
        last = match last {
            Some((la, lb)) if a <= lb => Some((la, f64::INFINITY)),
            Some(prev) => {
                push(prev.0, prev.1);
                Some((a, f64::INFINITY))
            }
            None => Some((a, f64::INFINITY)),
        };
    }
    if let Some((a, b)) = last {
        push(a, b);
    }
}

/// Cuts the lanes of the orientation at angle `phi` [rad, grid frame] from the obstacle edges.
fn cut(rays: &GridRays, edges: &Edges, phi: f64) -> Orientation {
    let (sin, cos) = phi.sin_cos();
    let (u_min, lanes) = lane_span(rays, phi);
    let (start, s) = edges.crossings(cos, sin, u_min, 0.5, lanes);
    let mut lane_start = Vec::with_capacity(lanes + 1);
    let mut runs = Vec::with_capacity(s.len() / 2 + lanes);
    for j in 0..lanes {
        lane_start.push(runs.len() as u32);
        let line = &s[start[j] as usize..start[j + 1] as usize];
        intervals(line, rays.policy.off_map_is_obstacle, |a, b| {
            // The off-map interval ends where the grid begins, moved out by more than the f32
            // rounding of the stored end: an origin on the grid's edge is on the grid.
            let b = if a == f64::NEG_INFINITY && b.is_finite() {
                b - BOX_EPS * (1.0 + b.abs())
            } else {
                b
            };
            runs.push(Run { enter: a as f32, exit: b as f32 });
        });
    }
    lane_start.push(runs.len() as u32);
    Orientation { cos, sin, u_min, lane_start, runs }
}

/// The obstacle edges of `rays`' mask.
pub(crate) fn obstacle_edges(rays: &GridRays) -> Edges {
    let (w, h) = (rays.width as i64, rays.height as i64);
    Edges::new(rays.width, rays.height, |c, r| {
        let (c, r) = (c.clamp(-1, w), r.clamp(-1, h));
        rays.mask[((r + 1) as usize) * rays.stride + (c + 1) as usize] == BLOCKED
    })
}

/// CDDT ray casting (see the module docs for the definition and the bound).
#[derive(Debug, Clone)]
pub struct CddtCaster {
    lanes: Lanes,
}

impl CddtCaster {
    /// The upper bound on [`CddtCaster::memory_bytes`] for `grid`, `policy` and `theta_bins`
    /// (module docs), checked against the budget; `None` on overflow. The PCDDT holds at most
    /// as much.
    pub fn predicted_bytes(
        grid: &OccupancyGrid,
        policy: ObstaclePolicy,
        theta_bins: usize,
    ) -> Option<u64> {
        let rays = GridRays::new(grid, 1.0, policy).ok()?;
        bound_bytes(&rays, obstacle_edges(&rays).len() as u64, theta_bins)
    }

    /// Bytes held: intervals, lane offsets and the obstacle mask.
    pub fn memory_bytes(&self) -> u64 {
        self.lanes.bytes()
    }

    /// Number of heading bins over 2π.
    pub fn theta_bins(&self) -> usize {
        self.lanes.theta_bins
    }

    /// Number of obstacle intervals stored, over all lanes.
    pub fn intervals(&self) -> usize {
        self.lanes.intervals()
    }
}

impl Method for CddtCaster {
    const NAME: &'static str = "cddt";
    const BINS: Bins = Bins::Even;

    /// ½ + r·sin(π/bins): the origin moved across the ray to the lane centre, the heading to
    /// the bin centre.
    fn error_bound_cells(theta_bins: usize, range_cells: f64) -> f64 {
        0.5 + heading_displacement_cells(theta_bins, range_cells)
    }
    /// The proven upper bound, [`CddtCaster::predicted_bytes`].
    fn predicted_bytes(grid: &OccupancyGrid, policy: ObstaclePolicy, bins: usize) -> Option<u64> {
        CddtCaster::predicted_bytes(grid, policy, bins)
    }
    /// Builds the CDDT on `grid` (in parallel) as `c` says (its `method` is not read):
    /// returning at most `max_range` [m] (finite and positive), with `theta_bins` ≥ 1 heading
    /// bins over 2π. Refused with [`Error::TableTooLarge`](crate::Error::TableTooLarge) before
    /// allocating when [`CddtCaster::predicted_bytes`] exceeds `memory_budget_bytes`.
    /// `p(done, total)` is called once per orientation (`total` orientations:
    /// `theta_bins / 2`, or `theta_bins` when odd), from the rayon workers (possibly several
    /// threads at once, out of order; the last call has `done == total`).
    fn build(grid: &OccupancyGrid, c: &RayCastConfig, p: Option<Progress<'_>>) -> Result<Self> {
        Ok(CddtCaster { lanes: Lanes::build("cddt", grid, c, p, None)? })
    }
}

impl LanesCaster for CddtCaster {
    /// Whether the origin's cell is an obstacle.
    type Cell = bool;

    #[inline(always)]
    fn lanes(&self) -> &Lanes {
        &self.lanes
    }

    #[inline(always)]
    fn cell(&self, gx: f64, gy: f64) -> bool {
        let rays = &self.lanes.rays;
        rays.mask[rays.padded_index(gx as usize, gy as usize)] == BLOCKED
    }

    /// 0 in an obstacle, else the lanes' query.
    #[inline(always)]
    fn on_grid(&self, blocked: bool, gx: f64, gy: f64, theta: f64) -> f32 {
        if blocked {
            return 0.0;
        }
        let l = &self.lanes;
        let (o, backward) = l.bin(theta);
        l.rays.to_range(l.query(gx, gy, o, backward))
    }
}

/// A caster that answers from [`Lanes`]: the CDDT and the PCDDT, which differ only in what
/// they read of the origin's cell and how they answer from it. One [`RayCaster`] serves both.
pub(crate) trait LanesCaster: Send + Sync {
    /// What a cast reads of the origin's cell (once for all the beams of a pose).
    type Cell: Copy;
    /// The lanes.
    fn lanes(&self) -> &Lanes;
    /// What the cell of the on-grid point `(gx, gy)` [cells] holds.
    fn cell(&self, gx: f64, gy: f64) -> Self::Cell;
    /// The range [m] from the on-grid point `(gx, gy)` [cells], in `cell`, along the finite
    /// map-frame heading `theta` [rad].
    fn on_grid(&self, cell: Self::Cell, gx: f64, gy: f64, theta: f64) -> f32;
}

impl<C: LanesCaster> RayCaster for C {
    #[inline]
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
        let l = self.lanes();
        let (gx, gy) = l.rays.to_grid(x, y);
        if !l.rays.inside(gx, gy) {
            return l.cast_off_grid(gx, gy, theta);
        }
        self.on_grid(self.cell(gx, gy), gx, gy, theta)
    }

    fn max_range(&self) -> f64 {
        self.lanes().rays.max_range
    }

    /// Locates the origin and reads its cell once for all beams.
    fn cast_pose(&self, x: f64, y: f64, yaw: f64, angles: &[f64], out: &mut [f32]) {
        let Some((gx, gy)) = self.lanes().rays.locate(x, y, yaw) else {
            return cast_each(self, x, y, yaw, angles, out);
        };
        let cell = self.cell(gx, gy);
        for (o, &a) in out.iter_mut().zip(angles) {
            *o = if a.is_finite() { self.on_grid(cell, gx, gy, yaw + a) } else { f32::NAN };
        }
    }
}
