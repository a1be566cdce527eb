//! The pruned CDDT (PCDDT) of Walsh & Karaman (arXiv:1705.01167, section III, "Pruning"): the
//! CDDT ([`super::CddtCaster`]) without the obstacle intervals that no query from a free cell
//! can return within `max_range`.
//!
//! The CDDT already merges the cells a lane crosses in a row into one interval (the paper's
//! first pruning, the morphological edge map, is built in). This build step drops the rest the
//! paper drops by ray casting from every state: for each lane it collects where the origins it
//! serves can lie — the along-axis extents `[c·d − h, c·d + h]` (`h = (|cos φ| + |sin φ|)/2`)
//! of the free cells crossed by the lane's two boundary lines, a superset of the projections of
//! the free points in the strip (a unit square spans at least one lane width across the lanes,
//! so a free cell meeting the strip meets one of its boundary lines) — and keeps interval `i`
//! only if such an origin can find it first: forward from `[max(exit_{i−1}, enter_i − R),
//! exit_i)` or backward from `(enter_i, min(enter_{i+1}, exit_i + R)]`, `R` = `max_range` in
//! cells. Dropping an interval no origin finds first changes no other origin's first interval,
//! and an origin that would now see a farther one saw `i` beyond `R` and still gets `max_range`.
//!
//! So for origins in **free** cells ([`CellClass::Free`]) the PCDDT returns bit for bit what the
//! CDDT returns, with the same definition and error bound (see [`super::CddtCaster`]); origins
//! in obstacle cells return 0, and origins in the other cells (unknown cells when unknown is
//! free) are answered by the same definition computed on the fly (exact traversal from the
//! lane-projected origin along the bin centre: equal to the CDDT's answer up to the f32
//! rounding of its interval ends, and up to rounding where that ray passes exactly through a
//! grid corner — lanes do at headings with rational sines, e.g. 30° with 90 bins — which
//! decides whether it touches a cell beside the corner). What pruning removes depends on the map and policy: with
//! unknown as an obstacle, the unknown outside a building merges with its outer wall into one
//! interval per lane, and every interval borders the free space: with unknown and off-map as
//! obstacles (amcl's policy) nothing can go — the stretch between two intervals of a centre
//! line runs through free cells, whose points on the line find both at distance 0 — and the
//! pass is skipped (the PCDDT is then the CDDT plus the origin classes). With unknown free, the
//! obstacles seen only through unknown space go. The benches print both sizes.
//!
//! Memory: as the CDDT, bounded by the same [`super::CddtCaster::predicted_bytes`], plus one
//! byte per cell (the origin classes).

use super::cddt::{Edges, Finish, Lanes, LanesCaster, Orientation, Run};
use super::mask::{GridRays, BLOCKED};
use super::{Bins, CddtCaster, Method, ObstaclePolicy, Progress, RayCastConfig};
use crate::error::Result;
use crate::map::{CellClass, OccupancyGrid};

/// Origin class: free cell, answered by the lanes.
const BY_LANES: u8 = 0;
/// Origin class: obstacle cell, range 0.
const IN_OBSTACLE: u8 = 1;
/// Origin class: neither (unknown when unknown is free): answered by traversal.
const BY_TRACE: u8 = 2;
/// Slack [cells] on the found-from intervals: keeps an interval whose found-from set misses a
/// valid extent by rounding only.
const EPS: f64 = 1e-6;

/// Pruned CDDT ray casting (see the module docs).
#[derive(Debug, Clone)]
pub struct PcddtCaster {
    lanes: Lanes,
    /// Per grid cell (row-major): [`BY_LANES`], [`IN_OBSTACLE`] or [`BY_TRACE`].
    class: Vec<u8>,
}

impl PcddtCaster {
    /// Bytes held: intervals, lane offsets, the obstacle mask and the origin classes.
    pub fn memory_bytes(&self) -> u64 {
        self.lanes.bytes() + self.class.len() as u64
    }

    /// Number of heading bins over 2π.
    pub fn theta_bins(&self) -> usize {
        self.lanes.theta_bins
    }

    /// Number of obstacle intervals kept, over all lanes.
    pub fn intervals(&self) -> usize {
        self.lanes.intervals()
    }
}

impl Method for PcddtCaster {
    const NAME: &'static str = "pcddt";
    const BINS: Bins = Bins::Even;

    /// The CDDT's: the same queries on at most the same intervals.
    fn error_bound_cells(theta_bins: usize, range_cells: f64) -> f64 {
        <CddtCaster as Method>::error_bound_cells(theta_bins, range_cells)
    }
    /// The CDDT bound plus one origin class byte per cell.
    fn predicted_bytes(grid: &OccupancyGrid, policy: ObstaclePolicy, bins: usize) -> Option<u64> {
        CddtCaster::predicted_bytes(grid, policy, bins)?
            .checked_add(grid.width() as u64 * grid.height() as u64)
    }
    /// Builds the PCDDT on `grid` as the CDDT's [`build`](Method::build) builds the CDDT: the
    /// same configuration and progress calls, refused over the same bound (the CDDT's
    /// [`predicted_bytes`](super::CddtCaster::predicted_bytes)).
    fn build(
        grid: &OccupancyGrid,
        config: &RayCastConfig,
        progress: Option<Progress<'_>>,
    ) -> Result<Self> {
        let policy = config.policy;
        let free: Vec<bool> =
            grid.data().iter().map(|&v| OccupancyGrid::classify(v) == CellClass::Free).collect();
        let (w, h) = (grid.width(), grid.height());
        let free_edges = Edges::new(w, h, |c, r| {
            c >= 0
                && r >= 0
                && (c as usize) < w
                && (r as usize) < h
                && free[r as usize * w + c as usize]
        });
        let finish = |rays: &GridRays, or: &mut Orientation| prune(rays, &free_edges, or);
        // With unknown and off-map as obstacles every stretch between two intervals of a centre
        // line runs through free cells, whose points on the line are origins that find the
        // intervals on both sides at distance 0: nothing can be pruned, and the pass is skipped.
        let nothing_to_prune = policy.unknown_is_obstacle && policy.off_map_is_obstacle;
        let prune = (!nothing_to_prune).then_some(&finish as Finish<'_>);
        let lanes = Lanes::build("pcddt", grid, config, progress, prune)?;
        let mut class = vec![BY_TRACE; w * h];
        for row in 0..h {
            for col in 0..w {
                let i = row * w + col;
                class[i] = if free[i] {
                    BY_LANES
                } else if lanes.rays.mask[lanes.rays.padded_index(col, row)] == BLOCKED {
                    IN_OBSTACLE
                } else {
                    BY_TRACE
                };
            }
        }
        Ok(PcddtCaster { lanes, class })
    }
}

impl LanesCaster for PcddtCaster {
    /// The origin's class: [`BY_LANES`], [`IN_OBSTACLE`] or [`BY_TRACE`].
    type Cell = u8;

    #[inline(always)]
    fn lanes(&self) -> &Lanes {
        &self.lanes
    }

    #[inline(always)]
    fn cell(&self, gx: f64, gy: f64) -> u8 {
        self.class[gy as usize * self.lanes.rays.width + gx as usize]
    }

    /// The lanes' query from a free cell, 0 in an obstacle, else the traversal.
    #[inline(always)]
    fn on_grid(&self, class: u8, gx: f64, gy: f64, theta: f64) -> f32 {
        let l = &self.lanes;
        let (o, backward) = l.bin(theta);
        match class {
            BY_LANES => l.rays.to_range(l.query(gx, gy, o, backward)),
            IN_OBSTACLE => 0.0,
            _ => l.rays.to_range(l.trace_projected(gx, gy, o, backward)),
        }
    }
}

/// Drops the intervals of `or` that no origin in a free cell finds first within max range
/// (module docs); `free_edges` are the edges between free and other cells.
fn prune(rays: &GridRays, free_edges: &Edges, or: &mut Orientation) {
    let (cos, sin) = (or.cos, or.sin);
    // A cell spans 2h along d; a free cell the line crosses over [a, b] spans at most
    // [a − 2h, b + 2h].
    let span = cos.abs() + sin.abs();
    let reach = rays.max_range_cells;
    let lanes = or.lanes();
    // The free stretches of the lanes' boundary lines p·n = u_min + j, widened by a cell's span:
    // where the origins of lane j (between boundaries j and j + 1) project.
    let (start, s) = free_edges.crossings(cos, sin, or.u_min, 0.0, lanes + 1);
    let extents = |j: usize| {
        let mut v: Vec<(f64, f64)> = Vec::new();
        // The ring is not free: a boundary line starts outside the free cells.
        let line = &s[start[j] as usize..start[j + 1] as usize];
        for pair in line.chunks_exact(2) {
            let (lo, hi) = (pair[0] - span, pair[1] + span);
            match v.last_mut() {
                Some(last) if lo <= last.1 => last.1 = last.1.max(hi),
                _ => v.push((lo, hi)),
            }
        }
        v
    };
    let mut runs: Vec<Run> = Vec::with_capacity(or.runs.len());
    let mut lane_start = Vec::with_capacity(lanes + 1);
    let mut below = extents(0);
    for j in 0..lanes {
        let above = extents(j + 1);
        let valid = union(&below, &above);
        lane_start.push(runs.len() as u32);
        let lane = &or.runs[or.lane_start[j] as usize..or.lane_start[j + 1] as usize];
        for (i, r) in lane.iter().enumerate() {
            let (a, b) = (r.enter as f64, r.exit as f64);
            let prev_exit = if i > 0 { lane[i - 1].exit as f64 } else { f64::NEG_INFINITY };
            let next_enter = lane.get(i + 1).map_or(f64::INFINITY, |n| n.enter as f64);
            let forward = (prev_exit.max(a - reach) - EPS, b + EPS);
            let backward = (a - EPS, next_enter.min(b + reach) + EPS);
            if meets(&valid, forward) || meets(&valid, backward) {
                runs.push(*r);
            }
        }
        below = above;
    }
    lane_start.push(runs.len() as u32);
    or.runs = runs;
    or.lane_start = lane_start;
}

/// The union of two ascending lists of disjoint closed intervals, ascending and disjoint.
fn union(a: &[(f64, f64)], b: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let next = if j >= b.len() || (i < a.len() && a[i].0 <= b[j].0) {
            i += 1;
            a[i - 1]
        } else {
            j += 1;
            b[j - 1]
        };
        match out.last_mut() {
            Some(last) if next.0 <= last.1 => last.1 = last.1.max(next.1),
            _ => out.push(next),
        }
    }
    out
}

/// Whether the closed interval `(lo, hi)` meets one of the ascending disjoint `intervals`.
fn meets(intervals: &[(f64, f64)], (lo, hi): (f64, f64)) -> bool {
    let i = intervals.partition_point(|v| v.1 < lo);
    intervals.get(i).is_some_and(|v| v.0 <= hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_and_meets() {
        let u = union(&[(0.0, 1.0), (5.0, 6.0)], &[(0.5, 2.0), (3.0, 4.0), (6.0, 7.0)]);
        assert_eq!(u, vec![(0.0, 2.0), (3.0, 4.0), (5.0, 7.0)]);
        assert!(meets(&u, (2.0, 2.5)));
        assert!(!meets(&u, (2.1, 2.9)));
        assert!(meets(&u, (-5.0, 0.0)));
        assert!(!meets(&u, (7.5, f64::INFINITY)));
        assert!(meets(&u, (f64::NEG_INFINITY, f64::INFINITY)));
        assert!(!meets(&[], (0.0, 1.0)));
    }
}
