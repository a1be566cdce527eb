//! The beam model's normalisers η_hit(z*) and η_short(z*) (NOTES §2), exactly and tabulated
//! per scan: what both the model (`beam.rs`) and its kernel (`beam_kernel.rs`) evaluate.

#[cfg(doc)]
use super::BeamModelParams;
use crate::math::std_normal_cdf;

/// N(d; 0, σ²), the normal density [1/m].
#[inline]
pub(crate) fn gauss(d: f64, sigma: f64) -> f64 {
    const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;
    INV_SQRT_2PI / sigma * (-0.5 * (d / sigma) * (d / sigma)).exp()
}

/// η_hit = 1 / ∫_0^{z_max} N(z; z*, σ²) dz for expected range `z_star` [m], sensor range
/// `z_max` [m] and std-dev `sigma` [m] (exact to rounding: two `erfc`).
#[inline]
pub fn hit_normaliser(z_star: f64, z_max: f64, sigma: f64) -> f64 {
    let mass = std_normal_cdf((z_max - z_star) / sigma) - std_normal_cdf(-z_star / sigma);
    1.0 / mass
}

/// η_short · λ · exp(−λ z) for 0 <= z <= z*, else 0; η_short = 1 / (1 − exp(−λ z*)).
/// For z* = 0 the truncated exponential is degenerate and the density is taken as 0.
#[inline]
pub(crate) fn short_density(z: f64, z_star: f64, lambda: f64) -> f64 {
    if z >= 0.0 && z <= z_star && z_star > 0.0 {
        lambda * (-lambda * z).exp() / -(-lambda * z_star).exp_m1()
    } else {
        0.0
    }
}

/// η_short = 1 / (1 − exp(−λ z*)) for expected range `z_star` [m] > 0 and rate `lambda`
/// [1/m] (exact to rounding); infinite at z* = 0, where [`BeamModelParams::likelihood`] takes
/// the short density as 0.
#[inline]
pub fn short_normaliser(z_star: f64, lambda: f64) -> f64 {
    1.0 / -(-lambda * z_star).exp_m1()
}

/// How the per-(beam, particle) loop evaluates p(z | z*): the normalisers η_hit(z*) and
/// η_short(z*), and the Gaussian's `exp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Normaliser {
    /// [`BeamModelParams::likelihood`] per (beam, particle): `erfc` twice, `exp_m1` and `exp`,
    /// exact to rounding. The reference.
    Exact,
    /// Linear interpolation in a per-scan [`NormaliserTable`] (built once per scan) and an
    /// inlined, branch-free `exp` (relative error < 3e-13): relative error of each
    /// normaliser, hence of p(z | x, m), below 2e-4 (`tests/sensor_models.rs` measures it).
    /// The default, and the fast one.
    Tabulated,
}

/// η_hit(z*) and η_short(z*) over z* in [0, z_max], linearly interpolated with a step
/// `h = min(σ_hit, 1/λ_short)/32`.
///
/// Error bound: linear interpolation errs by at most `h²/8 · max|f''|`. For η_hit,
/// `|η''| / η <= 4/σ²` (η = 1/mass, mass ∈ [1/2, 1]), so the relative error is below
/// `(1/32)²/2 ≈ 5e-4` in the worst case and about 1e-4 in practice (measured in
/// `tests/sensor_models.rs`). For η_short, `|η''| / η <= 2.1/z*²` and `<= 2.1 λ²`, so for
/// `z* >= 64 h` the relative error is below `2.1/(8·64²) = 6.4e-5`; below `64 h` the table is
/// not used and η_short is computed exactly (one `exp_m1`).
#[derive(Debug, Clone)]
pub struct NormaliserTable {
    inv_step: f64,
    exact_below: f64,
    lambda: f64,
    /// Per node `i` (z* = i·h, i = 0..=bins): `[η_hit, Δη_hit, η_short, Δη_short]`, the deltas
    /// to node `i + 1`, so that one lookup reads one 32-byte row (η_short of node 0 unused).
    rows: Vec<[f64; 4]>,
}

impl NormaliserTable {
    /// The table for sensor range `z_max` [m] (> 0), hit std-dev `sigma` [m] (> 0) and short
    /// rate `lambda` [1/m] (> 0).
    pub fn new(z_max: f64, sigma: f64, lambda: f64) -> Self {
        let step = sigma.min(1.0 / lambda) / 32.0;
        let bins = ((z_max / step).ceil() as usize).max(1);
        let step = z_max / bins as f64;
        let node = |i: usize| {
            let z = (i as f64 * step).min(z_max);
            let short = if i == 0 { 0.0 } else { short_normaliser(z, lambda) };
            (hit_normaliser(z, z_max, sigma), short)
        };
        let rows = (0..=bins)
            .map(|i| {
                let ((h0, s0), (h1, s1)) = (node(i), node(i + 1));
                [h0, h1 - h0, s0, s1 - s0]
            })
            .collect();
        NormaliserTable { inv_step: 1.0 / step, exact_below: 64.0 * step, lambda, rows }
    }

    /// (η_hit, η_short) at the expected range `z_star` [m] in [0, z_max] (clamped); η_short is
    /// only meaningful for `z_star > 0`.
    #[inline]
    pub fn eval(&self, z_star: f64) -> (f64, f64) {
        let (hit, short) = self.interpolate(z_star);
        if z_star < self.exact_below {
            (hit, short_normaliser(z_star.max(0.0), self.lambda))
        } else {
            (hit, short)
        }
    }

    /// Expected ranges below this [m] need η_short computed exactly (see the type's docs).
    #[inline(always)]
    pub(super) fn exact_below(&self) -> f64 {
        self.exact_below
    }

    /// Both interpolants, branch-free; η_short is only within the bound from `exact_below` on.
    #[inline(always)]
    pub(super) fn interpolate(&self, z_star: f64) -> (f64, f64) {
        // `max` also maps NaN to 0; the cast saturates, `min` keeps the index in range.
        let t = z_star.max(0.0) * self.inv_step;
        let i = (t as usize).min(self.rows.len() - 1);
        let f = t - i as f64;
        let [h, dh, s, ds] = self.rows[i];
        (h + f * dh, s + f * ds)
    }

    /// The rows, the last row's index and `1/h`, for the vectorised kernel.
    pub(super) fn raw(&self) -> (&[[f64; 4]], usize, f64) {
        (&self.rows, self.rows.len() - 1, self.inv_step)
    }

    /// Whether the table for these parameters stays within [`Self::MAX_ROWS`] rows (else the
    /// beam model evaluates its normalisers exactly).
    pub fn fits(z_max: f64, sigma: f64, lambda: f64) -> bool {
        let step = sigma.min(1.0 / lambda) / 32.0;
        z_max / step < Self::MAX_ROWS as f64
    }

    /// The most rows a table may have (32 MiB): above it, [`NormaliserTable::fits`] is false.
    pub const MAX_ROWS: usize = 1 << 20;
}
