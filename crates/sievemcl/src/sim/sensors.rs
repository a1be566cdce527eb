//! The simulated laser scanner and odometry.

use rand::Rng;
use rand_distr::StandardNormal;

use super::at::WorldAt;
use crate::geometry::{angle_diff, Pose2};

/// A simulated planar laser scanner, as the `laser_*` keys of [`SimConfig`](super::SimConfig)
/// set it (where its defaults and checks are: Stage's `sicklaser`, 180°, 181 beams, 0–8 m, with
/// σ = 0.01 m range noise and no dropouts or spurious readings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserConfig {
    /// Field of view [rad], in (0, 2π]; beams span `[−fov/2, +fov/2]` in the laser frame.
    pub fov: f64,
    /// Number of beams, ≥ 1 (with 1 beam it points straight ahead).
    pub beams: usize,
    /// Shortest valid reading [m], ≥ 0.
    pub range_min: f64,
    /// Max-range reading [m], > `range_min`: beams that hit nothing within it report exactly it.
    pub range_max: f64,
    /// The laser's pose in `base_link` (`base_from_laser`).
    pub base_from_laser: Pose2,
    /// Std-dev of the Gaussian range noise [m], ≥ 0 (Stage's sicklaser has none; 0.01 m here).
    pub sigma: f64,
    /// Probability [0, 1] that a beam drops out and reports `range_max`.
    pub p_dropout: f64,
    /// Probability [0, 1] that a beam reports a spurious short reading, drawn from the beam
    /// model's `p_short`: exponential with rate `lambda_short`, truncated to `[0, true range]`.
    pub p_short: f64,
    /// Rate of the spurious short readings [1/m], > 0 (amcl's `laser_lambda_short` default 0.1).
    pub lambda_short: f64,
}

impl LaserConfig {
    /// Most beams a simulated scan may have (2²⁰, 4 MiB a scan): a hundred times a real
    /// scanner's count, and a bound on the memory one scan sizes.
    pub const MAX_BEAMS: usize = 1 << 20;

    /// Angle of beam 0 in the laser frame [rad].
    pub fn angle_min(&self) -> f64 {
        if self.beams == 1 {
            0.0
        } else {
            -self.fov / 2.0
        }
    }

    /// Angle step between beams [rad] (non-zero; for one beam, the field of view).
    pub fn angle_increment(&self) -> f64 {
        if self.beams == 1 {
            self.fov
        } else {
            self.fov / (self.beams - 1) as f64
        }
    }

    /// Writes one scan from the laser at `map_from_laser` into `out` (`out.len() == beams`): the
    /// exact range of each beam, then dropouts, spurious short readings and Gaussian noise,
    /// clamped to `[0, range_max]`; readings at or past `range_max` report exactly `range_max`.
    pub(crate) fn scan<R: Rng>(
        &self,
        world: &WorldAt<'_>,
        map_from_laser: &Pose2,
        rng: &mut R,
        out: &mut [f32],
    ) {
        let (a0, da) = (self.angle_min(), self.angle_increment());
        let zmax = self.range_max;
        for (k, r) in out.iter_mut().enumerate() {
            let theta = map_from_laser.yaw + a0 + k as f64 * da;
            let z_true =
                world.cast(map_from_laser.x, map_from_laser.y, theta, zmax).unwrap_or(zmax);
            // One uniform decides the beam's fate; no extra draws when the effects are off, so a
            // noise-free configuration consumes no randomness for them.
            let mut z = z_true;
            let mut noisy = true;
            if self.p_dropout > 0.0 || self.p_short > 0.0 {
                let u: f64 = rng.random();
                if u < self.p_dropout {
                    z = zmax;
                    noisy = false;
                } else if u < self.p_dropout + self.p_short {
                    let v: f64 = rng.random();
                    let l = self.lambda_short;
                    z = -(1.0 - v * (1.0 - (-l * z_true).exp())).ln() / l;
                    noisy = false;
                }
            }
            if noisy && self.sigma > 0.0 && z_true < zmax {
                let n: f64 = rng.sample(StandardNormal);
                z += self.sigma * n;
            }
            *r = if z >= zmax { zmax as f32 } else { z.max(0.0) as f32 };
        }
    }
}

/// Odometry noise of the differential-drive model (Probabilistic Robotics table 5.6, amcl's
/// `diff-corrected` / nav2's `DifferentialMotionModel`, the same expressions as
/// `motion::DifferentialDrive` with `NoiseForm::Corrected`), so that a localizer configured with
/// these alphas matches the simulator.
///
/// Between two odometry samples the true motion is decomposed into `(δrot1, δtrans, δrot2)` and
/// each part is perturbed by a zero-mean Gaussian of std-dev
/// `sqrt(α1·δrot1² + α2·δtrans²)`, `sqrt(α3·δtrans² + α4·(δrot1² + δrot2²))`,
/// `sqrt(α1·δrot2² + α2·δtrans²)` (rotations measured as `min(|δ|, |δ − π|)`; `δrot1 = 0` below
/// 0.01 m, as in amcl). Because the variance grows with the square of each increment, the alphas
/// are the ground truth for a filter whose motion updates come at the odometry rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdometryNoise {
    /// Rotation noise from rotation [rad²/rad²], ≥ 0. Thrun α1; ROS `odom_alpha1`.
    pub alpha1: f64,
    /// Rotation noise from translation [rad²/m²], ≥ 0. Thrun α2; ROS `odom_alpha2`.
    pub alpha2: f64,
    /// Translation noise from translation [m²/m²], ≥ 0. Thrun α3; ROS `odom_alpha3`.
    pub alpha3: f64,
    /// Translation noise from rotation [m²/rad²], ≥ 0. Thrun α4; ROS `odom_alpha4`.
    pub alpha4: f64,
}

impl OdometryNoise {
    /// The noisy odometry increment (in the frame of the previous pose) for the true motion from
    /// `prev` to `curr` (both map-frame poses).
    pub(crate) fn perturb<R: Rng>(&self, prev: &Pose2, curr: &Pose2, rng: &mut R) -> Pose2 {
        let d = prev.between(curr);
        let trans = d.x.hypot(d.y);
        let rot1 = if trans < 0.01 { 0.0 } else { d.y.atan2(d.x) };
        let rot2 = angle_diff(d.yaw, rot1);
        let sym = |a: f64| angle_diff(a, 0.0).abs().min(angle_diff(a, std::f64::consts::PI).abs());
        let (r1, r2, t2) = (sym(rot1), sym(rot2), trans * trans);
        let mut g = || -> f64 { rng.sample(StandardNormal) };
        let sd1 = (self.alpha1 * r1 * r1 + self.alpha2 * t2).sqrt();
        let sdt = (self.alpha3 * t2 + self.alpha4 * (r1 * r1 + r2 * r2)).sqrt();
        let sd2 = (self.alpha1 * r2 * r2 + self.alpha2 * t2).sqrt();
        // Always three draws per increment, so the stream stays aligned whatever the motion.
        let (n1, nt, n2) = (g(), g(), g());
        let rot1_hat = rot1 - sd1 * n1;
        let trans_hat = trans - sdt * nt;
        let rot2_hat = rot2 - sd2 * n2;
        let (s, c) = rot1_hat.sin_cos();
        Pose2::new(trans_hat * c, trans_hat * s, rot1_hat + rot2_hat)
    }
}
