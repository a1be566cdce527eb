//! The fit score: how well one scan agrees with the map at one pose, with no ground truth.
//!
//! The score is the share of the scan's valid end points (readings in `[range_min, range_max)`,
//! max-range and invalid readings left out) that lie within [`FIT_TOLERANCE`] of an occupied
//! cell's surface when the scan is placed at the pose. End points off the map or in free or
//! unknown space farther than that from every obstacle count as misses. It does not depend on
//! the observation model or its parameters, so it reads the same for `beam`,
//! `likelihood_field` and `likelihood_field_prob`, and it is cheap: one table look-up per beam.

use crate::geometry::Pose2;
use crate::map::{DistanceField, OccupancyGrid};
use crate::sensor::{BeamStatus, LaserScan};

/// Distance [m] from an occupied cell's surface within which an end point counts as fitting the
/// map (at least one map cell, see [`FitScorer::tolerance`]). 0.2 m is the sum of what separates a
/// well-localized end point from the surface it hit: the position error of a converged filter
/// (about 0.1 m), half a cell of map quantisation (0.025–0.05 m on 0.05–0.1 m maps) and the range
/// noise of a laser scanner (a few cm). It is the likelihood field's default `sigma_hit`, and the
/// same scale as the 0.15 m the Wean Hall reference used to score its own fit.
pub const FIT_TOLERANCE: f64 = 0.2;

/// Scores scans against one map: a distance transform of the map's occupied cells, computed once
/// (4 bytes a cell: 2.4 MiB for Wean Hall's 800 × 800 cells).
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
        let df = DistanceField::new(grid, false);
        // The centre-to-centre distance overstates the distance to the occupied cell's surface
        // by up to half a cell, and the end point lies anywhere in its cell: half a cell more.
        let limit = (tolerance + 0.5 * grid.resolution()) as f32;
        let hit = df.distances().iter().map(|&d| d <= limit).collect();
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
        let mut r: Vec<f32> = (0..m)
            .map(|k| {
                let a = pose.yaw + k as f64 * inc;
                let (c, s) = (a.cos(), a.sin());
                // Wall surfaces at 0.1 and 9.9 (the inner faces of the border cells).
                let tx = if c > 1e-9 {
                    (9.9 - pose.x) / c
                } else if c < -1e-9 {
                    (0.1 - pose.x) / c
                } else {
                    f64::INFINITY
                };
                let ty = if s > 1e-9 {
                    (9.9 - pose.y) / s
                } else if s < -1e-9 {
                    (0.1 - pose.y) / s
                } else {
                    f64::INFINITY
                };
                tx.min(ty) as f32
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
