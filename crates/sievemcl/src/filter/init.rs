//! Initial particle sets: a Gaussian around a pose, and uniform over the free cells.

use crate::error::{Error, Result};
use crate::geometry::{normalize_angle, Pose2};
use crate::map::{CellClass, OccupancyGrid};
use rand::Rng;
use std::sync::Arc;

/// Lower-triangular `L` with `L·Lᵀ = cov` for a symmetric positive semi-definite 3×3 covariance
/// (Cholesky; a zero pivot — a degenerate direction, such as a known yaw — gives a zero column).
///
/// Errors name `cov` when it is not finite, not symmetric (relative tolerance 1e-9) or not
/// positive semi-definite (a pivot below −1e-12 relative to the trace).
#[allow(clippy::needless_range_loop)] // Cholesky on a 3×3: indices read as the maths does.
pub fn covariance_factor(cov: &[[f64; 3]; 3]) -> Result<[[f64; 3]; 3]> {
    if cov.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::arg("cov", format!("must be finite, got {cov:?}")));
    }
    let scale = (cov[0][0].abs() + cov[1][1].abs() + cov[2][2].abs()).max(f64::MIN_POSITIVE);
    for a in 0..3 {
        for b in 0..a {
            if (cov[a][b] - cov[b][a]).abs() > 1e-9 * scale {
                return Err(Error::arg("cov", format!("must be symmetric, got {cov:?}")));
            }
        }
    }
    let tol = 1e-12 * scale;
    let mut l = [[0.0; 3]; 3];
    for j in 0..3 {
        let mut d = cov[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if d < -tol {
            return Err(Error::arg("cov", format!("must be positive semi-definite, got {cov:?}")));
        }
        let d = d.max(0.0).sqrt();
        l[j][j] = d;
        for i in j + 1..3 {
            let mut s = cov[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = if d > tol.sqrt() { s / d } else { 0.0 };
        }
    }
    Ok(l)
}

/// Writes Gaussian samples `mean ⊕ L·n`, `n ~ N(0, I₃)` (yaw normalised) into the slices.
pub fn sample_gaussian<R: Rng + ?Sized>(
    mean: &Pose2,
    factor: &[[f64; 3]; 3],
    x: &mut [f64],
    y: &mut [f64],
    yaw: &mut [f64],
    rng: &mut R,
) {
    let l = factor;
    for ((x, y), yaw) in x.iter_mut().zip(y.iter_mut()).zip(yaw.iter_mut()) {
        let n0: f64 = rng.sample(rand_distr::StandardNormal);
        let n1: f64 = rng.sample(rand_distr::StandardNormal);
        let n2: f64 = rng.sample(rand_distr::StandardNormal);
        *x = mean.x + l[0][0] * n0;
        *y = mean.y + l[1][0] * n0 + l[1][1] * n1;
        *yaw = normalize_angle(mean.yaw + l[2][0] * n0 + l[2][1] * n1 + l[2][2] * n2);
    }
}

/// Draws poses uniformly over the free cells of a grid (global localization, recovery): a free
/// cell chosen uniformly, a position uniform inside it, a yaw uniform in (−π, π]. amcl places
/// its random poses at cell centres; spreading them over the cell avoids a lattice of duplicates.
#[derive(Debug, Clone)]
pub struct FreeSpaceSampler {
    grid: Arc<OccupancyGrid>,
    free: FreeCells,
}

/// The linear indices of a grid's free cells, ascending: 4 bytes each where every cell's index
/// fits a u32 (240 MB instead of 480 for a 73 M-cell campus), 8 above.
#[derive(Debug, Clone)]
enum FreeCells {
    Narrow(Vec<u32>),
    Wide(Vec<usize>),
}

impl FreeCells {
    fn of(grid: &OccupancyGrid) -> Self {
        if grid.data().len() <= u32::MAX as usize {
            let free = grid.data().iter().enumerate();
            FreeCells::Narrow(
                free.filter(|(_, &v)| OccupancyGrid::classify(v) == CellClass::Free)
                    .map(|(i, _)| i as u32)
                    .collect(),
            )
        } else {
            FreeCells::Wide(grid.free_cells())
        }
    }

    fn len(&self) -> usize {
        match self {
            FreeCells::Narrow(v) => v.len(),
            FreeCells::Wide(v) => v.len(),
        }
    }

    #[inline]
    fn get(&self, i: usize) -> usize {
        match self {
            FreeCells::Narrow(v) => v[i] as usize,
            FreeCells::Wide(v) => v[i],
        }
    }
}

impl FreeSpaceSampler {
    /// A sampler over the free cells of `grid`; an error naming `map` when it has none.
    pub fn new(grid: Arc<OccupancyGrid>) -> Result<Self> {
        let free = FreeCells::of(&grid);
        if free.len() == 0 {
            return Err(Error::map("data", "the map has no free cell to place particles in"));
        }
        Ok(FreeSpaceSampler { grid, free })
    }

    /// Number of free cells.
    pub fn len(&self) -> usize {
        self.free.len()
    }
    /// Always false (construction requires a free cell).
    pub fn is_empty(&self) -> bool {
        self.free.len() == 0
    }

    /// One random pose in free space.
    #[inline]
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        let cell = self.free.get(rng.random_range(0..self.free.len()));
        let w = self.grid.width();
        let (col, row) = ((cell % w) as f64, (cell / w) as f64);
        let (gx, gy) = (col + rng.random::<f64>(), row + rng.random::<f64>());
        let (x, y) = self.grid.grid_to_world(gx, gy);
        // random() is in [0, 1): yaw in [−π, π), normalised to (−π, π].
        let yaw = normalize_angle((rng.random::<f64>() * 2.0 - 1.0) * std::f64::consts::PI);
        Pose2 { x, y, yaw }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn factor_reproduces_covariance() {
        let c = [[0.25, 0.05, 0.01], [0.05, 0.16, -0.02], [0.01, -0.02, 0.09]];
        let l = covariance_factor(&c).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3).map(|k| l[i][k] * l[j][k]).sum();
                assert!((v - c[i][j]).abs() < 1e-12);
            }
        }
        // Semi-definite: a known yaw.
        let l = covariance_factor(&[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]]).unwrap();
        assert_eq!(l[2][2], 0.0);
        assert!(covariance_factor(&[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
        assert!(covariance_factor(&[[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
        let e = covariance_factor(&[[f64::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3]]).unwrap_err();
        assert!(e.to_string().contains("cov"));
    }

    #[test]
    fn free_space_samples_land_on_free_cells() {
        let mut data = vec![100i8; 5 * 4];
        data[6] = 0; // (col 1, row 1)
        data[13] = 0; // (col 3, row 2)
        let g = Arc::new(OccupancyGrid::new(5, 4, 0.5, Pose2::new(1.0, -1.0, 0.3), data).unwrap());
        let s = FreeSpaceSampler::new(g.clone()).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut hits = [0; 2];
        for _ in 0..2000 {
            let p = s.sample(&mut rng);
            let (c, r) = g.world_to_cell(p.x, p.y);
            match (c, r) {
                (1, 1) => hits[0] += 1,
                (3, 2) => hits[1] += 1,
                other => panic!("sample in non-free cell {other:?}"),
            }
            assert!(p.yaw > -std::f64::consts::PI && p.yaw <= std::f64::consts::PI);
        }
        // Binomial(2000, 1/2): std-dev 22; 5σ = 112.
        assert!((hits[0] - 1000i32).abs() < 112, "{hits:?}");
        let none = Arc::new(OccupancyGrid::filled(2, 2, 1.0, Pose2::IDENTITY, 100).unwrap());
        assert!(FreeSpaceSampler::new(none).is_err());
    }
}
