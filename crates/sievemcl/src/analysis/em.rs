//! Learning the beam-model parameters from scans with known poses: expectation maximisation,
//! Probabilistic Robotics section 6.3.3, table 6.2.

use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::raycast::RayCaster;
use crate::sensor::{hit_normaliser, short_density, BeamModelParams, BeamStatus, LaserScan};

/// Options of [`learn_beam_model`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmOptions {
    /// Starting parameters (must be valid).
    pub initial: BeamModelParams,
    /// Iteration cap [-], >= 1.
    pub max_iterations: usize,
    /// Stop when no parameter changes by more than this (absolute) between iterations, > 0.
    pub tolerance: f64,
}

impl Default for EmOptions {
    fn default() -> Self {
        EmOptions {
            initial: BeamModelParams {
                z_hit: 0.4,
                z_short: 0.2,
                z_max: 0.2,
                z_rand: 0.2,
                sigma_hit: 0.5,
                lambda_short: 0.5,
                exact_normaliser: false,
            },
            max_iterations: 500,
            tolerance: 1e-7,
        }
    }
}

impl EmOptions {
    /// The default options with the iteration cap and the tolerance given in place of theirs.
    pub fn with_limits(max_iterations: Option<usize>, tolerance: Option<f64>) -> Self {
        let d = EmOptions::default();
        EmOptions {
            max_iterations: max_iterations.unwrap_or(d.max_iterations),
            tolerance: tolerance.unwrap_or(d.tolerance),
            ..d
        }
    }
}

/// What [`learn_beam_model`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmResult {
    /// The learned parameters (weights sum to 1).
    pub params: BeamModelParams,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the tolerance was reached before `max_iterations`.
    pub converged: bool,
    /// `Σ ln p(z | z*)` of the data under `params`.
    pub log_likelihood: f64,
    /// Number of beam readings used (valid and max-range beams).
    pub readings: usize,
    /// Ray casts made (one per reading).
    pub rays_cast: u64,
}

/// One reading: measured range, max-range flag, expected range, sensor range [m].
struct Reading {
    z: f64,
    is_max: bool,
    z_star: f64,
    z_max: f64,
}

/// Learns the intrinsic parameters of the beam model from `scans` taken at the known base poses
/// `poses` (`map_from_base`, one per scan), with expected ranges from `caster` (clamped to each
/// scan's `range_max`).
///
/// EM as in Probabilistic Robotics table 6.2: the E-step computes, per reading, the
/// responsibilities `e_c ∝ z_c · p_c(z | z*)` of the four components (hit, short, max, rand),
/// weighted by the current mixture weights and with the η normalisers of NOTES §2; the M-step
/// sets `z_c = Σ e_c / |Z|`, `σ_hit² = Σ e_hit (z − z*)² / Σ e_hit`, and `λ_short` to the
/// maximiser of the responsibility-weighted log-likelihood of the *truncated* exponential
/// (the root in λ of `Σ e_short (z − m(λ, z*)) = 0`, `m(λ, z*) = 1/λ − z*/(e^{λz*} − 1)` the
/// mean of the exponential truncated to [0, z*], found by bisection). Table 6.2's closed form
/// `Σ e_short / Σ e_short z` ignores the truncation and overestimates λ when `λ z*` is small.
/// The σ update ignores the truncation of the Gaussian to [0, z_max], exact when z* lies a few σ
/// inside it. Invalid readings are skipped.
pub fn learn_beam_model<C: RayCaster + ?Sized>(
    caster: &C,
    scans: &[LaserScan],
    poses: &[Pose2],
    options: &EmOptions,
) -> Result<EmResult> {
    if scans.len() != poses.len() {
        return Err(Error::arg(
            "poses",
            format!("expected one pose per scan ({}), got {}", scans.len(), poses.len()),
        ));
    }
    options.initial.validate()?;
    if options.max_iterations == 0 {
        return Err(Error::config("max_iterations", "must be >= 1"));
    }
    if !(options.tolerance.is_finite() && options.tolerance > 0.0) {
        return Err(Error::config("tolerance", format!("must be > 0, got {}", options.tolerance)));
    }
    let mut data = Vec::new();
    for (s, (scan, pose)) in scans.iter().zip(poses).enumerate() {
        if !pose.is_finite() {
            return Err(Error::arg("poses", format!("pose {s} is not finite: {pose:?}")));
        }
        let laser = *pose * scan.base_from_laser();
        let z_max = scan.range_max();
        for k in 0..scan.len() {
            let is_max = match scan.status()[k] {
                BeamStatus::Invalid => continue,
                BeamStatus::MaxRange => true,
                BeamStatus::Valid => false,
            };
            let z_star =
                (caster.cast(laser.x, laser.y, laser.yaw + scan.beam_angle(k)) as f64).min(z_max);
            let z = if is_max { z_max } else { scan.ranges()[k] as f64 };
            data.push(Reading { z, is_max, z_star, z_max });
        }
    }
    if data.is_empty() {
        return Err(Error::arg("scans", "no valid or max-range reading to learn from"));
    }
    let rays_cast = data.len() as u64;
    let mut p = options.initial;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < options.max_iterations {
        iterations += 1;
        let mut sum = [0.0f64; 4];
        let mut hit_sq = 0.0;
        let mut short_w: Vec<(f64, f64, f64)> = Vec::new(); // (e_short, z, z*)
        for r in &data {
            let c = components(&p, r);
            let a = [p.z_hit * c[0], p.z_short * c[1], p.z_max * c[2], p.z_rand * c[3]];
            let total: f64 = a.iter().sum();
            if total.is_nan() || total <= 0.0 {
                continue;
            }
            let e = a.map(|v| v / total);
            for (s, v) in sum.iter_mut().zip(e) {
                *s += v;
            }
            hit_sq += e[0] * (r.z - r.z_star).powi(2);
            if e[1] > 0.0 {
                short_w.push((e[1], r.z, r.z_star));
            }
        }
        let n: f64 = sum.iter().sum();
        if n <= 0.0 {
            return Err(Error::arg("scans", "no reading has a positive likelihood"));
        }
        let mut next = p;
        next.z_hit = sum[0] / n;
        next.z_short = sum[1] / n;
        next.z_max = sum[2] / n;
        next.z_rand = sum[3] / n;
        if sum[0] > 0.0 && hit_sq > 0.0 {
            next.sigma_hit = (hit_sq / sum[0]).sqrt();
        }
        if sum[1] > 0.0 {
            next.lambda_short = truncated_exp_rate(&short_w, p.lambda_short);
        }
        let change = [
            next.z_hit - p.z_hit,
            next.z_short - p.z_short,
            next.z_max - p.z_max,
            next.z_rand - p.z_rand,
            next.sigma_hit - p.sigma_hit,
            next.lambda_short - p.lambda_short,
        ]
        .iter()
        .fold(0.0f64, |m, d| m.max(d.abs()));
        p = next;
        if change <= options.tolerance {
            converged = true;
            break;
        }
    }
    let log_likelihood =
        data.iter().map(|r| p.likelihood(r.z, r.is_max, r.z_star, r.z_max).ln()).sum();
    p.validate()?;
    Ok(EmResult {
        params: p,
        iterations,
        converged,
        log_likelihood,
        readings: data.len(),
        rays_cast,
    })
}

fn components(p: &BeamModelParams, r: &Reading) -> [f64; 4] {
    let s = p.sigma_hit;
    let d = (r.z - r.z_star) / s;
    let p_hit =
        hit_normaliser(r.z_star, r.z_max, s) * (-0.5 * d * d).exp() * (0.398_942_280_401_432_7 / s);
    let p_short = short_density(r.z, r.z_star, p.lambda_short);
    let (p_max, p_rand) = if r.is_max { (1.0, 0.0) } else { (0.0, 1.0 / r.z_max) };
    [p_hit, p_short, p_max, p_rand]
}

/// Mean of the exponential of rate `lambda` truncated to [0, z_star].
fn truncated_mean(lambda: f64, z_star: f64) -> f64 {
    let x = lambda * z_star;
    if x < 1e-6 {
        // Series: z*/2 − λz*²/12, avoiding 1/λ − 1/λ cancellation.
        z_star / 2.0 - lambda * z_star * z_star / 12.0
    } else {
        1.0 / lambda - z_star / x.exp_m1()
    }
}

/// The λ that zeroes `Σ e (z − m(λ, z*))`: `Σ e m(λ, z*)` decreases in λ, so bisect on ln λ.
fn truncated_exp_rate(samples: &[(f64, f64, f64)], fallback: f64) -> f64 {
    let target: f64 = samples.iter().map(|(e, z, _)| e * z).sum();
    let f = |lambda: f64| {
        samples.iter().map(|(e, _, zs)| e * truncated_mean(lambda, *zs)).sum::<f64>() - target
    };
    let (mut lo, mut hi) = (1e-6f64.ln(), 1e4f64.ln());
    if f(lo.exp()) <= 0.0 {
        return lo.exp(); // the short readings are as long as a uniform: λ → 0
    }
    if f(hi.exp()) >= 0.0 {
        return hi.exp();
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid.exp()) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    let l = (0.5 * (lo + hi)).exp();
    if l.is_finite() {
        l
    } else {
        fallback
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_mean_limits() {
        // λ → 0: uniform on [0, z*], mean z*/2; large λ z*: mean 1/λ.
        assert!((truncated_mean(1e-9, 4.0) - 2.0).abs() < 1e-6);
        assert!((truncated_mean(10.0, 100.0) - 0.1).abs() < 1e-12);
        // Continuity across the series switch.
        let a = truncated_mean(0.999e-6, 1.0);
        let b = truncated_mean(1.001e-6, 1.0);
        assert!((a - b).abs() < 1e-9);
    }
}
