//! The fit score: how well one scan agrees with the map at one pose, with no ground truth.
//!
//! The score is the share of the scan's valid end points (readings in `[range_min, range_max)`,
//! max-range and invalid readings left out) that lie within [`FIT_TOLERANCE`] of an occupied
//! cell's surface when the scan is placed at the pose. End points off the map or in free or
//! unknown space farther than that from every obstacle count as misses. It does not depend on
//! the observation model or its parameters, so it reads the same for `beam`,
//! `likelihood_field` and `likelihood_field_prob`, and it is cheap: one table look-up per beam.

use rayon::prelude::*;

use crate::geometry::Pose2;
use crate::map::{CellClass, DistanceField, OccupancyGrid};
use crate::par;
use crate::sensor::{BeamStatus, LaserScan};

/// Distance [m] from an occupied cell's surface within which an end point counts as fitting the
/// map (at least one map cell, see [`FitScorer::tolerance`]). 0.2 m is the sum of what separates a
/// well-localized end point from the surface it hit: the position error of a converged filter
/// (about 0.1 m), half a cell of map quantisation (0.025–0.05 m on 0.05–0.1 m maps) and the range
/// noise of a laser scanner (a few cm). It is the likelihood field's default `sigma_hit`, and the
/// same scale as the 0.15 m the Wean Hall reference used to score its own fit.
pub const FIT_TOLERANCE: f64 = 0.2;

/// Scores scans against one map: per cell, whether an end point in it fits, computed once (1 byte
/// a cell: 0.6 MiB for Wean Hall's 800 × 800 cells, 73 MB for a 73 M-cell campus).
#[derive(Debug, Clone)]
pub struct FitScorer {
    width: usize,
    height: usize,
    resolution: f64,
    origin: Pose2,
    /// Per cell: whether an end point in it fits (centre within tolerance + half a cell of an
    /// occupied cell's centre), row-major.
    hit: Vec<bool>,
    tolerance: f64,
}

impl FitScorer {
    /// A scorer for `grid` (occupied cells are the surfaces; unknown cells are not).
    pub fn new(grid: &OccupancyGrid) -> Self {
        let tolerance = FIT_TOLERANCE.max(grid.resolution());
        // The centre-to-centre distance overstates the distance to the occupied cell's surface
        // by up to half a cell, and the end point lies anywhere in its cell: half a cell more.
        let limit = (tolerance + 0.5 * grid.resolution()) as f32;
        let hit = near_occupied(grid, limit);
        FitScorer {
            width: grid.width(),
            height: grid.height(),
            resolution: grid.resolution(),
            origin: grid.origin(),
            hit,
            tolerance,
        }
    }

    /// The tolerance in use [m]: [`FIT_TOLERANCE`], or one map cell if the map is coarser.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// The fit of `scan` at `map_from_base`: the share of its valid end points within the
    /// tolerance of the map's surfaces, in [0, 1]; `None` when the scan has no valid reading.
    pub fn fit(&self, scan: &LaserScan, map_from_base: Pose2) -> Option<f64> {
        let laser = map_from_base * scan.base_from_laser();
        let (so, co) = self.origin.yaw.sin_cos();
        let (dx, dy) = (laser.x - self.origin.x, laser.y - self.origin.y);
        let inv = 1.0 / self.resolution;
        let gx = (co * dx + so * dy) * inv;
        let gy = (-so * dx + co * dy) * inv;
        let (s, c) = (laser.yaw - self.origin.yaw).sin_cos();
        let (mut valid, mut hits) = (0usize, 0usize);
        let (ex, ey) = scan.endpoints_in_laser();
        for ((st, &lx), &ly) in scan.status().iter().zip(ex).zip(ey) {
            if *st != BeamStatus::Valid {
                continue;
            }
            valid += 1;
            let px = gx + (c * lx - s * ly) * inv;
            let py = gy + (s * lx + c * ly) * inv;
            if px >= 0.0 && py >= 0.0 {
                let (col, row) = (px as usize, py as usize);
                if col < self.width && row < self.height {
                    // Added, not branched on: the beams' look-ups overlap.
                    hits += usize::from(self.hit[row * self.width + col]);
                }
            }
        }
        (valid > 0).then(|| hits as f64 / valid as f64)
    }
}

/// Per cell (row-major), whether its centre lies within `limit` [m] of an occupied cell's
/// centre: exactly `DistanceField::new(grid, false)`'s distance `<= limit`, computed within the
/// limit only. A cell is near when some occupied cell lies `dx`, `dy` cells away with
/// `dx² + dy² <= k2`, `k2` the largest integer squared distance that the transform turns into a
/// distance within the limit (the same f64 square root and f32 rounding). Per band of rows: the
/// nearest occupied row in every column within `√k2` rows (a sweep down and one up), then per
/// row whether a column within reach of the cell has one near enough (a sweep each way). Exact
/// integers, linear in the cells, bands in parallel: the transform itself took 1.6 s of a
/// 73 M-cell map's build and 0.9 GB of scratch.
fn near_occupied(grid: &OccupancyGrid, limit: f32) -> Vec<bool> {
    let res = grid.resolution();
    let within = |k2: u64| ((k2 as f64).sqrt() * res) as f32 <= limit;
    if !within(0) {
        return vec![false; grid.width() * grid.height()];
    }
    let mut k2 = 0u64;
    while k2 < 1 << 24 && within(k2 + 1) {
        k2 += 1;
    }
    // √k2 rows and columns: the reach; beyond a few hundred cells (a limit of hundreds of
    // cells: a map finer than a millimetre) the transform is cheaper.
    let reach = (k2 as f64).sqrt() as usize;
    if reach > 250 {
        let df = DistanceField::new(grid, false);
        return df.distances().iter().map(|&d| d <= limit).collect();
    }
    let (w, h) = (grid.width(), grid.height());
    let occupied: Vec<bool> = par::collect(
        grid.data().par_iter().map(|&v| OccupancyGrid::classify(v) == CellClass::Occupied),
    );
    // Half-width of the run of columns a column's nearest occupied row `dy` away reaches:
    // the largest dx with dx² + dy² <= k2, for dy in 0..=reach.
    let half: Vec<i64> = (0..=reach as u64)
        .map(|dy| {
            let mut dx = 0u64;
            while (dx + 1) * (dx + 1) + dy * dy <= k2 {
                dx += 1;
            }
            dx as i64
        })
        .collect();
    let far = reach + 1;
    let band_rows = 256usize;
    let mut hit = vec![false; w * h];
    par::for_each(hit.par_chunks_mut(band_rows * w).enumerate(), |(bi, out)| {
        let (r0, r1) = (bi * band_rows, (bi * band_rows + band_rows).min(h));
        // dy[(r - r0) * w + c]: rows from r to the nearest occupied row of column c, or `far`.
        let mut dy = vec![far as u16; (r1 - r0) * w];
        let mut last = vec![far as u16; w];
        // Up the rows from `reach` below the band, counting rows since the last occupied one;
        // then down from `reach` above it.
        for r in r0.saturating_sub(reach)..r1 {
            let row = &occupied[r * w..(r + 1) * w];
            for (l, &o) in last.iter_mut().zip(row) {
                *l = if o { 0 } else { (*l + 1).min(far as u16) };
            }
            if r >= r0 {
                dy[(r - r0) * w..(r - r0 + 1) * w].copy_from_slice(&last);
            }
        }
        last.fill(far as u16);
        for r in (r0..(r1 + reach).min(h)).rev() {
            let row = &occupied[r * w..(r + 1) * w];
            for (l, &o) in last.iter_mut().zip(row) {
                *l = if o { 0 } else { (*l + 1).min(far as u16) };
            }
            if r < r1 {
                let d = &mut dy[(r - r0) * w..(r - r0 + 1) * w];
                for (d, &l) in d.iter_mut().zip(&last) {
                    *d = (*d).min(l);
                }
            }
        }
        for (d, o) in dy.chunks_exact(w).zip(out.chunks_exact_mut(w)) {
            // Left to right: the farthest column a column at or left of c reaches; then right
            // to left.
            let mut ahead = -1i64;
            for (c, (&d, o)) in d.iter().zip(o.iter_mut()).enumerate() {
                let own = if (d as usize) <= reach { c as i64 + half[d as usize] } else { -1 };
                ahead = ahead.max(own);
                *o = ahead >= c as i64;
            }
            let mut behind = i64::MAX;
            for (c, (&d, o)) in d.iter().zip(o.iter_mut()).enumerate().rev() {
                let own =
                    if (d as usize) <= reach { c as i64 - half[d as usize] } else { i64::MAX };
                behind = behind.min(own);
                *o |= behind <= c as i64;
            }
        }
    });
    hit
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 m × 10 m room at 0.1 m with walls one cell thick on its border.
    fn room() -> OccupancyGrid {
        let n = 100;
        let mut data = vec![0i8; n * n];
        for i in 0..n {
            for j in [0, n - 1] {
                data[i * n + j] = 100;
                data[j * n + i] = 100;
            }
        }
        OccupancyGrid::new(n, n, 0.1, Pose2::IDENTITY, data).unwrap()
    }

    /// The exact scan of `room()` from `pose` (laser at base), `m` beams over a full turn, plus
    /// `extra` max-range readings.
    fn exact_scan(pose: Pose2, m: usize, extra: usize) -> LaserScan {
        let inc = 2.0 * std::f64::consts::PI / m as f64;
        // Distance along one axis, from `p` moving at `d` per metre, to the wall surfaces at 0.1
        // and 9.9 (the inner faces of the border cells).
        let to_wall = |p: f64, d: f64| {
            if d > 1e-9 {
                (9.9 - p) / d
            } else if d < -1e-9 {
                (0.1 - p) / d
            } else {
                f64::INFINITY
            }
        };
        let mut r: Vec<f32> = (0..m)
            .map(|k| {
                let a = pose.yaw + k as f64 * inc;
                let (c, s) = (a.cos(), a.sin());
                to_wall(pose.x, c).min(to_wall(pose.y, s)) as f32
            })
            .collect();
        r.extend(std::iter::repeat_n(30.0, extra));
        LaserScan::new(r, 0.0, inc, 0.0, 30.0, Pose2::IDENTITY).unwrap()
    }

    #[test]
    fn right_pose_fits_wrong_pose_does_not() {
        let g = room();
        let f = FitScorer::new(&g);
        assert_eq!(f.tolerance(), FIT_TOLERANCE);
        let truth = Pose2::new(3.0, 4.0, 0.3);
        let scan = exact_scan(truth, 90, 10);
        // Every valid end point lies on a wall surface; the 10 max-range readings do not count.
        assert_eq!(f.fit(&scan, truth), Some(1.0));
        // 1 m off along x: the end points on the two walls across x miss by 1 m, the others
        // slide along their walls and still fit.
        let off = f.fit(&scan, Pose2::new(4.0, 4.0, 0.3)).unwrap();
        assert!(off > 0.2 && off < 0.8, "{off}");
        // Turned by 0.3 rad: most end points miss.
        let turned = f.fit(&scan, Pose2::new(3.0, 4.0, 0.6)).unwrap();
        assert!(turned < 0.4, "{turned}");
        // A scan of max-range readings only has no fit.
        let empty = LaserScan::new(vec![30.0; 5], 0.0, 0.1, 0.0, 30.0, Pose2::IDENTITY).unwrap();
        assert_eq!(f.fit(&empty, truth), None);
    }

    #[test]
    fn near_occupied_equals_the_distance_transform_within_the_limit() {
        let mut r = crate::testing::lcg(99);
        for trial in 0..60 {
            let (w, h) = (1 + (r() * 70.0) as usize, 1 + (r() * 300.0) as usize);
            let density = r() * 0.08;
            let data: Vec<i8> = (0..w * h)
                .map(|_| match r() {
                    u if u < density => 100,
                    u if u < density + 0.1 => -1,
                    _ => 0,
                })
                .collect();
            let res = [0.05, 0.1, 0.013, 1.0][trial % 4];
            let g = OccupancyGrid::new(w, h, res, Pose2::IDENTITY, data).unwrap();
            let df = DistanceField::new(&g, false);
            for limit in [0.0f32, 0.02, 0.225, 0.25, 0.3, 1.5] {
                let want: Vec<bool> = df.distances().iter().map(|&d| d <= limit).collect();
                assert_eq!(near_occupied(&g, limit), want, "trial {trial}, {w}×{h}, {limit}");
            }
        }
    }

    #[test]
    fn tolerance_is_the_distance_to_the_surface() {
        let g = room();
        let f = FitScorer::new(&g);
        // One beam straight along +x from (5, 5): the wall's surface is at x = 9.9.
        let at = |r: f32| {
            let s = LaserScan::new(vec![r], 0.0, 0.1, 0.0, 30.0, Pose2::IDENTITY).unwrap();
            f.fit(&s, Pose2::new(5.0, 5.05, 0.0)).unwrap()
        };
        assert_eq!(at(4.9), 1.0); // on the surface
        assert_eq!(at(4.75), 1.0); // 0.15 m short
        assert_eq!(at(4.55), 0.0); // 0.35 m short
        assert_eq!(at(4.3), 0.0);
        // A coarse map widens the tolerance to one cell.
        let coarse = OccupancyGrid::filled(4, 4, 0.5, Pose2::IDENTITY, 0).unwrap();
        assert_eq!(FitScorer::new(&coarse).tolerance(), 0.5);
    }
}
