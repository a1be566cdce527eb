use super::grid::{CellClass, OccupancyGrid};

/// Exact Euclidean distance transform of an occupancy grid.
///
/// For every cell, the distance [m] from its centre to the centre of the nearest obstacle cell
/// (0 on obstacle cells), computed exactly with the separable algorithm of Felzenszwalb and
/// Huttenlocher, "Distance Transforms of Sampled Functions" (2012), in O(cells).
/// Which cells are obstacles is explicit: occupied cells always, unknown cells when
/// `unknown_is_obstacle`. A grid without any obstacle gives `f32::INFINITY` everywhere.
///
/// Used by the likelihood field (Probabilistic Robotics table 6.3) and by sphere-tracing ray
/// casting.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    width: usize,
    height: usize,
    resolution: f64,
    distances: Vec<f32>,
}

impl DistanceField {
    /// The distance field of `grid`.
    pub fn new(grid: &OccupancyGrid, unknown_is_obstacle: bool) -> Self {
        let (w, h) = (grid.width(), grid.height());
        let is_obstacle = |v: i8| match OccupancyGrid::classify(v) {
            CellClass::Occupied => true,
            CellClass::Unknown => unknown_is_obstacle,
            CellClass::Free => false,
        };
        // Squared distances in cells², f64: exact for grids up to ~10^7 cells a side.
        let mut f: Vec<f64> =
            grid.data().iter().map(|&v| if is_obstacle(v) { 0.0 } else { f64::INFINITY }).collect();
        let n = w.max(h);
        let mut line = vec![0.0; n];
        let mut out = vec![0.0; n];
        let mut v = vec![0usize; n];
        let mut z = vec![0.0; n + 1];
        // Columns first (along rows index), then rows.
        for col in 0..w {
            for row in 0..h {
                line[row] = f[row * w + col];
            }
            dt_1d(&line[..h], &mut out[..h], &mut v, &mut z);
            for row in 0..h {
                f[row * w + col] = out[row];
            }
        }
        for row in 0..h {
            line[..w].copy_from_slice(&f[row * w..(row + 1) * w]);
            dt_1d(&line[..w], &mut out[..w], &mut v, &mut z);
            f[row * w..(row + 1) * w].copy_from_slice(&out[..w]);
        }
        let res = grid.resolution();
        let distances = f.iter().map(|&d2| (d2.sqrt() * res) as f32).collect();
        DistanceField { width: w, height: h, resolution: res, distances }
    }

    /// Number of columns (as the grid).
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of rows (as the grid).
    pub fn height(&self) -> usize {
        self.height
    }
    /// Cell side [m] (as the grid).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// Row-major distances [m], row 0 at the bottom.
    pub fn distances(&self) -> &[f32] {
        &self.distances
    }
    /// Distance [m] at an on-grid cell, or `None` off the grid.
    #[inline]
    pub fn get(&self, col: i64, row: i64) -> Option<f32> {
        if col >= 0 && row >= 0 && (col as usize) < self.width && (row as usize) < self.height {
            Some(self.distances[row as usize * self.width + col as usize])
        } else {
            None
        }
    }
}

/// 1D squared distance transform of sampled function `f` (lower envelope of parabolas).
/// `v` and `z` are scratch buffers of at least `f.len()` and `f.len() + 1` elements.
fn dt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    // Find the first finite sample; all-infinite lines stay infinite.
    let Some(first) = f.iter().position(|x| x.is_finite()) else {
        d.iter_mut().for_each(|x| *x = f64::INFINITY);
        return;
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in first + 1..n {
        if !f[q].is_finite() {
            continue;
        }
        loop {
            let p = v[k];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the new parabola dominates everywhere.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
            }
            break;
        }
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dx = q as f64 - p as f64;
        *dq = dx * dx + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    fn brute(grid: &OccupancyGrid, unknown: bool) -> Vec<f32> {
        let (w, h) = (grid.width() as i64, grid.height() as i64);
        let obstacles: Vec<(i64, i64)> = (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .filter(|&(c, r)| match grid.class_at(c, r) {
                CellClass::Occupied => true,
                CellClass::Unknown => unknown,
                CellClass::Free => false,
            })
            .collect();
        (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| {
                obstacles
                    .iter()
                    .map(|&(oc, or)| (((oc - c).pow(2) + (or - r).pow(2)) as f64).sqrt())
                    .fold(f64::INFINITY, f64::min)
                    * grid.resolution()
            })
            .map(|d| d as f32)
            .collect()
    }

    #[test]
    fn matches_brute_force_on_random_grids() {
        // Tiny LCG: the test must not depend on the rand crate's stream.
        let mut s: u64 = 12345;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) as u32
        };
        for trial in 0..40 {
            let w = 1 + (next() % 23) as usize;
            let h = 1 + (next() % 19) as usize;
            let density = next() % 30;
            let data: Vec<i8> = (0..w * h)
                .map(|_| match next() % 100 {
                    x if x < density => 100,
                    x if x < density + 5 => -1,
                    _ => 0,
                })
                .collect();
            let g = OccupancyGrid::new(w, h, 0.05, Pose2::IDENTITY, data).unwrap();
            for unknown in [false, true] {
                let df = DistanceField::new(&g, unknown);
                let bf = brute(&g, unknown);
                for (i, (a, b)) in df.distances().iter().zip(&bf).enumerate() {
                    assert!((a == b) || (a - b).abs() < 1e-6, "trial {trial} cell {i}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn empty_grid_is_infinite() {
        let g = OccupancyGrid::filled(4, 3, 0.1, Pose2::IDENTITY, 0).unwrap();
        let df = DistanceField::new(&g, true);
        assert!(df.distances().iter().all(|d| d.is_infinite()));
        assert_eq!(df.get(4, 0), None);
    }
}
