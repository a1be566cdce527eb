//! The occupied cells of a base map as exact squares, for worlds built from an occupancy grid.

use std::sync::Arc;

use super::shapes::Segment;
use crate::map::{CellClass, OccupancyGrid};

/// The occupied cells of an occupancy grid as exact squares.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct GridSquares {
    pub(super) grid: Arc<OccupancyGrid>,
    pub(super) modeled: bool,
}

impl GridSquares {
    pub(super) fn occupied(&self, col: i64, row: i64) -> bool {
        self.grid.class_at(col, row) == CellClass::Occupied
    }

    /// Boundary edges between occupied and non-occupied cells, merged into maximal straight runs.
    pub(super) fn boundary(&self) -> Vec<Segment> {
        let g = &self.grid;
        let (w, h) = (g.width() as i64, g.height() as i64);
        let mut out = Vec::new();
        let mut push = |(gx0, gy0): (f64, f64), (gx1, gy1): (f64, f64)| {
            let (ax, ay) = g.grid_to_world(gx0, gy0);
            let (bx, by) = g.grid_to_world(gx1, gy1);
            out.push(Segment { ax, ay, bx, by });
        };
        // Horizontal edges on the line between rows r-1 and r, for r in 0..=h.
        for r in 0..=h {
            let edge = |c| self.occupied(c, r) != self.occupied(c, r - 1);
            for_each_run(w, edge, |c0, c| push((c0 as f64, r as f64), (c as f64, r as f64)));
        }
        // Vertical edges on the line between columns c-1 and c, for c in 0..=w.
        for c in 0..=w {
            let edge = |r| self.occupied(c, r) != self.occupied(c - 1, r);
            for_each_run(h, edge, |r0, r| push((c as f64, r0 as f64), (c as f64, r as f64)));
        }
        out
    }

    pub(super) fn contains(&self, x: f64, y: f64) -> bool {
        let (c, r) = self.grid.world_to_cell(x, y);
        self.occupied(c, r)
    }

    /// Distance [m] from a point to the nearest occupied square, if one is within `radius`.
    pub(super) fn distance_within(&self, x: f64, y: f64, radius: f64) -> Option<f64> {
        let g = &self.grid;
        let (gx, gy) = g.world_to_grid(x, y);
        let rc = radius / g.resolution();
        let (c0, c1) = ((gx - rc).floor() as i64, (gx + rc).floor() as i64);
        let (r0, r1) = ((gy - rc).floor() as i64, (gy + rc).floor() as i64);
        let mut best: Option<f64> = None;
        for r in r0..=r1 {
            for c in c0..=c1 {
                if !self.occupied(c, r) {
                    continue;
                }
                let dx = (c as f64 - gx).max(gx - (c + 1) as f64).max(0.0);
                let dy = (r as f64 - gy).max(gy - (r + 1) as f64).max(0.0);
                let d = dx.hypot(dy) * g.resolution();
                if d <= radius && best.is_none_or(|b| d < b) {
                    best = Some(d);
                }
            }
        }
        best
    }
}

/// `emit(start, end)` for each maximal run `start..end` of `0..n` where `edge` holds.
fn for_each_run(n: i64, edge: impl Fn(i64) -> bool, mut emit: impl FnMut(i64, i64)) {
    let mut run: Option<i64> = None;
    for i in 0..=n {
        match (i < n && edge(i), run) {
            (true, None) => run = Some(i),
            (false, Some(i0)) => {
                emit(i0, i);
                run = None;
            }
            _ => {}
        }
    }
}
