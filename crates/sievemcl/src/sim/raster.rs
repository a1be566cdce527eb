//! Rasterising a world's modeled objects (and its base map) into the localizer's occupancy grid.

use super::shapes::Solid;
use super::world::World;
use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::map::{CellClass, OccupancyGrid};

impl World {
    /// Bounding box `(xmin, ymin, xmax, ymax)` [m] of the modeled geometry (at time 0).
    fn modeled_bbox(&self) -> Option<(f64, f64, f64, f64)> {
        let mut bb: Option<(f64, f64, f64, f64)> = None;
        let mut add = |b: (f64, f64, f64, f64)| {
            bb = Some(bb.map_or(b, |a| (a.0.min(b.0), a.1.min(b.1), a.2.max(b.2), a.3.max(b.3))));
        };
        for o in self.objects.iter().filter(|o| o.modeled) {
            for s in o.shape.solids() {
                add(s.bbox());
            }
        }
        bb
    }

    /// Rasterises the **modeled** geometry into the localizer's map at `resolution` [m] (> 0).
    ///
    /// A cell is occupied (100) when its centre lies inside a modeled object (at its time-0
    /// placement), free (0) otherwise; so the occupied region's boundary is within half a cell
    /// of the true boundary, without bias (objects thinner than a cell may vanish). With an
    /// interior point set, free cells not 4-connected to it become unknown (−1). For a world from
    /// a grid, the raster has the base grid's origin, yaw and extent, cells whose centre falls in
    /// an unknown base cell stay unknown, and at the base resolution it reproduces the base
    /// grid's classes exactly. Otherwise the raster covers the modeled geometry plus 0.25 m, its
    /// origin a multiple of `resolution`.
    pub fn rasterize(&self, resolution: f64) -> Result<OccupancyGrid> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::config(
                "map_resolution",
                format!("must be finite and > 0, got {resolution}"),
            ));
        }
        let (origin, width, height) = match &self.base {
            Some(b) => {
                let g = &b.grid;
                let w = (g.width() as f64 * g.resolution() / resolution - 1e-9).ceil() as usize;
                let h = (g.height() as f64 * g.resolution() / resolution - 1e-9).ceil() as usize;
                (g.origin(), w.max(1), h.max(1))
            }
            None => {
                let bb = self.modeled_bbox().ok_or_else(|| {
                    Error::world(None, "objects", "no modeled object to draw a map from")
                })?;
                let margin = 0.25;
                let x0 = ((bb.0 - margin) / resolution).floor() * resolution;
                let y0 = ((bb.1 - margin) / resolution).floor() * resolution;
                let w = ((bb.2 + margin - x0) / resolution).ceil() as usize;
                let h = ((bb.3 + margin - y0) / resolution).ceil() as usize;
                (Pose2::new(x0, y0, 0.0), w.max(1), h.max(1))
            }
        };
        let cells = width
            .checked_mul(height)
            .filter(|&n| n <= OccupancyGrid::MAX_FILLED_CELLS)
            .ok_or_else(|| {
                Error::config_value(
                    "map_resolution",
                    format!(
                        "a {width}×{height}-cell map at {resolution} m would need {} bytes; at \
                             most {} cells (raise map_resolution)",
                        width as u128 * height as u128,
                        OccupancyGrid::MAX_FILLED_CELLS
                    ),
                    resolution.to_string(),
                )
            })?;
        let mut grid = OccupancyGrid::filled(width, height, resolution, origin, 0)?;
        let mut data = vec![0i8; cells];
        let modeled_solids: Vec<Solid> =
            self.objects.iter().filter(|o| o.modeled).flat_map(|o| o.shape.solids()).collect();
        for (row, chunk) in data.chunks_mut(width).enumerate() {
            for (col, v) in chunk.iter_mut().enumerate() {
                let (x, y) = grid.cell_center(col as i64, row as i64);
                if let Some(b) = &self.base {
                    let (c, r) = b.grid.world_to_cell(x, y);
                    match b.grid.class_at(c, r) {
                        CellClass::Occupied if b.modeled => *v = 100,
                        CellClass::Unknown => *v = -1,
                        _ => {}
                    }
                }
                if *v != 100 && modeled_solids.iter().any(|s| s.contains(x, y)) {
                    *v = 100;
                }
            }
        }
        if let Some(p) = self.interior_point {
            flood_unknown(&grid, &mut data, width, height, p);
        }
        grid = OccupancyGrid::new(width, height, resolution, origin, data)?;
        Ok(grid)
    }
}

/// Marks free cells not 4-connected to the cell of `p` as unknown.
fn flood_unknown(grid: &OccupancyGrid, data: &mut [i8], w: usize, h: usize, p: (f64, f64)) {
    let (c, r) = grid.world_to_cell(p.0, p.1);
    if !grid.contains(c, r) || data[r as usize * w + c as usize] != 0 {
        return; // no free seed: leave the map as drawn
    }
    let mut seen = vec![false; w * h];
    let mut stack = vec![(c as usize, r as usize)];
    seen[r as usize * w + c as usize] = true;
    while let Some((c, r)) = stack.pop() {
        let mut visit = |c: usize, r: usize| {
            let k = r * w + c;
            if !seen[k] && data[k] == 0 {
                seen[k] = true;
                stack.push((c, r));
            }
        };
        if c > 0 {
            visit(c - 1, r);
        }
        if c + 1 < w {
            visit(c + 1, r);
        }
        if r > 0 {
            visit(c, r - 1);
        }
        if r + 1 < h {
            visit(c, r + 1);
        }
    }
    for (k, v) in data.iter_mut().enumerate() {
        if *v == 0 && !seen[k] {
            *v = -1;
        }
    }
}
