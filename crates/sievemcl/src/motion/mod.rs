//! Odometry motion models p(x_t | u_t, x_{t−1}) (Probabilistic Robotics ch. 5).
//!
//! Every model is two-phase: [`MotionModel::condition`] looks at the odometry delta once per
//! update and precomputes the deterministic motion and the noise standard deviations; the
//! returned [`MotionStep`] then samples one particle at a time, cheaply and without allocating.
//! The odometry delta is taken between two poses of `base_link` in the `odom` frame
//! (`odom_from_base` at the previous and the current filter update), so it is independent of
//! where the particles are in the map.
//!
//! | model | file | source | ROS 1 `odom_model_type` | nav2 `robot_model_type` |
//! |---|---|---|---|---|
//! | [`DifferentialDrive`] | `differential.rs` | Thrun table 5.6 | `diff`, `diff-corrected` | `nav2_amcl::DifferentialMotionModel` |
//! | [`Omnidirectional`] | `omni.rs` | amcl's omni model | `omni`, `omni-corrected` | `nav2_amcl::OmniMotionModel` |
//! | [`Stationary`] | `stationary.rs` | beluga's stationary model | — | — |
//!
//! The "corrected" variants of ROS 1 amcl (and everything in nav2) use the square root of the
//! variance expression `α1·δrot² + α2·δtrans²` as the standard deviation of the noise, as the
//! textbook does. ROS 1's original `diff` and `omni` models pass the variance expression itself as
//! the standard deviation ([`NoiseForm::AmclLegacy`]); they are kept for parity with old
//! parameter files, whose alphas were tuned for it.

mod differential;
mod omni;
mod stationary;

pub use differential::{DifferentialDrive, DifferentialStep};
pub use omni::{OmniAlphaLayout, OmniStep, Omnidirectional};
pub use stationary::{Stationary, StationaryStep};

use crate::error::{Error, Result};
use crate::geometry::Pose2;
use rand::Rng;

/// How a noise expression `Σ αᵢ·δᵢ²` becomes the standard deviation of a Gaussian.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoiseForm {
    /// Standard deviation `sqrt(Σ αᵢ·δᵢ²)`: the expression is a variance, as in Probabilistic
    /// Robotics table 5.6, amcl's `*-corrected` models and nav2_amcl.
    Corrected,
    /// Standard deviation `Σ αᵢ·δᵢ²` (the variance used as a standard deviation), as ROS 1 amcl's
    /// original `diff` and `omni` models do. Kept on purpose for parity with their parameter files.
    AmclLegacy,
}

impl NoiseForm {
    /// The standard deviation for a variance expression `v` ≥ 0.
    #[inline]
    pub fn stddev(self, v: f64) -> f64 {
        match self {
            NoiseForm::Corrected => v.sqrt(),
            NoiseForm::AmclLegacy => v,
        }
    }
}

/// An odometry motion model, conditioned once per update on the odometry delta.
pub trait MotionModel: Send + Sync {
    /// The per-update, per-particle sampler.
    type Step: MotionStep;

    /// Conditions on the motion from `odom_from_base_prev` to `odom_from_base` (both the pose of
    /// `base_link` in the `odom` frame) and returns the sampler for this update.
    fn condition(&self, odom_from_base_prev: &Pose2, odom_from_base: &Pose2) -> Self::Step;
}

/// One update's motion, sampled per particle: draws `x_t ~ p(x_t | u_t, x_{t−1})`.
pub trait MotionStep: Send + Sync {
    /// A sample of the new pose of a particle at `map_from_base` (yaw normalised).
    fn sample<R: Rng + ?Sized>(&self, map_from_base: Pose2, rng: &mut R) -> Pose2;

    /// Samples every particle of a structure-of-arrays pose set in place, in index order.
    fn sample_all<R: Rng + ?Sized>(
        &self,
        x: &mut [f64],
        y: &mut [f64],
        yaw: &mut [f64],
        rng: &mut R,
    ) {
        for ((x, y), yaw) in x.iter_mut().zip(y.iter_mut()).zip(yaw.iter_mut()) {
            let p = self.sample(Pose2 { x: *x, y: *y, yaw: *yaw }, rng);
            *x = p.x;
            *y = p.y;
            *yaw = p.yaw;
        }
    }
}

/// A motion model chosen at run time (from a configuration), dispatching to the concrete models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyMotionModel {
    /// [`DifferentialDrive`].
    Differential(DifferentialDrive),
    /// [`Omnidirectional`].
    Omni(Omnidirectional),
    /// [`Stationary`].
    Stationary(Stationary),
}

/// The conditioned step of an [`AnyMotionModel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyStep {
    /// [`DifferentialStep`].
    Differential(DifferentialStep),
    /// [`OmniStep`].
    Omni(OmniStep),
    /// [`StationaryStep`].
    Stationary(StationaryStep),
}

impl MotionModel for AnyMotionModel {
    type Step = AnyStep;
    fn condition(&self, prev: &Pose2, curr: &Pose2) -> AnyStep {
        match self {
            AnyMotionModel::Differential(m) => AnyStep::Differential(m.condition(prev, curr)),
            AnyMotionModel::Omni(m) => AnyStep::Omni(m.condition(prev, curr)),
            AnyMotionModel::Stationary(m) => AnyStep::Stationary(m.condition(prev, curr)),
        }
    }
}

impl MotionStep for AnyStep {
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, pose: Pose2, rng: &mut R) -> Pose2 {
        match self {
            AnyStep::Differential(s) => s.sample(pose, rng),
            AnyStep::Omni(s) => s.sample(pose, rng),
            AnyStep::Stationary(s) => s.sample(pose, rng),
        }
    }
    // Dispatch once per slice, not once per particle.
    fn sample_all<R: Rng + ?Sized>(
        &self,
        x: &mut [f64],
        y: &mut [f64],
        yaw: &mut [f64],
        rng: &mut R,
    ) {
        match self {
            AnyStep::Differential(s) => s.sample_all(x, y, yaw, rng),
            AnyStep::Omni(s) => s.sample_all(x, y, yaw, rng),
            AnyStep::Stationary(s) => s.sample_all(x, y, yaw, rng),
        }
    }
}

/// Checks that every noise parameter is finite and ≥ 0; `names` are the parameter names used in
/// the error (nav2 spelling).
pub(crate) fn check_alphas(alphas: &[f64], names: &[&str]) -> Result<()> {
    for (a, name) in alphas.iter().zip(names) {
        if !(a.is_finite() && *a >= 0.0) {
            return Err(Error::config(*name, format!("must be finite and >= 0, got {a}")));
        }
    }
    Ok(())
}

/// A standard-normal draw.
#[inline]
pub(crate) fn gaussian<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}
