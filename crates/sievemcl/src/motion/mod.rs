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
//! | [`Stationary`] | `stationary.rs` | beluga's stationary model | — | `stationary` (ours) |
//!
//! The filter builds its model by name through the [`registry`]; each model's parameters are a
//! section ([`OdometryNoise`], [`StationaryParams`]) that owns its configuration keys.
//!
//! The "corrected" variants of ROS 1 amcl (and everything in nav2) use the square root of the
//! variance expression `α1·δrot² + α2·δtrans²` as the standard deviation of the noise, as the
//! textbook does. ROS 1's original `diff` and `omni` models pass the variance expression itself as
//! the standard deviation ([`NoiseForm::AmclLegacy`]); they are kept for parity with old
//! parameter files, whose alphas were tuned for it.

mod differential;
mod entry;
mod omni;
pub mod registry;
mod stationary;

pub use differential::{DifferentialDrive, DifferentialStep};
pub use entry::MotionEntry;
pub use omni::{OmniAlphaLayout, OmniStep, Omnidirectional};
pub use stationary::{Stationary, StationaryParams, StationaryStep};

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

/// The random number generator of the filter's streams (see `filter::rng`).
pub type FilterRng = rand_xoshiro::Xoshiro256PlusPlus;

/// A motion model behind a pointer, chosen at run time from a configuration (the registry):
/// conditioning is dynamic once per update, sampling is static within a slice of particles.
pub trait DynMotionModel: Send + Sync + std::fmt::Debug {
    /// [`MotionModel::condition`], boxed.
    fn condition_dyn(
        &self,
        odom_from_base_prev: &Pose2,
        odom_from_base: &Pose2,
    ) -> Box<dyn DynMotionStep>;
}

/// A conditioned motion step behind a pointer.
pub trait DynMotionStep: Send + Sync {
    /// [`MotionStep::sample_all`] with the filter's generator.
    fn sample_slice(&self, x: &mut [f64], y: &mut [f64], yaw: &mut [f64], rng: &mut FilterRng);
}

impl<M> DynMotionModel for M
where
    M: MotionModel + std::fmt::Debug,
    M::Step: 'static,
{
    fn condition_dyn(&self, prev: &Pose2, curr: &Pose2) -> Box<dyn DynMotionStep> {
        Box::new(self.condition(prev, curr))
    }
}

impl<S: MotionStep> DynMotionStep for S {
    fn sample_slice(&self, x: &mut [f64], y: &mut [f64], yaw: &mut [f64], rng: &mut FilterRng) {
        self.sample_all(x, y, yaw, rng)
    }
}

crate::params! {
    /// The odometry noise of the differential and omnidirectional models (units per model, see
    /// their docs; nav2 `alpha1..5`, ROS 1 `odom_alpha1..5`).
    #[derive(Copy)]
    pub struct OdometryNoise {
        check = crate::config::no_check;
        /// Rotation noise from rotation.
        alpha1: f64 = 0.2 => alpha_key("alpha1", &["odom_alpha1"], "rad²/rad²"),
        /// Rotation noise from translation.
        alpha2: f64 = 0.2 => alpha_key("alpha2", &["odom_alpha2"], "rad²/m²"),
        /// Translation noise from translation.
        alpha3: f64 = 0.2 => alpha_key("alpha3", &["odom_alpha3"], "m²/m²"),
        /// Translation noise from rotation.
        alpha4: f64 = 0.2 => alpha_key("alpha4", &["odom_alpha4"], "m²/rad²"),
        /// Strafe noise from translation (omnidirectional models only).
        alpha5: f64 = 0.2 => alpha_key("alpha5", &["odom_alpha5"], "m²/m²"),
    }
}

/// The key of one odometry noise parameter `name`: also spelt as its ROS 1 name (`ros1[0]`,
/// default 0.2 there as here), in `unit`, valid in [0, [`MAX_NOISE`]].
const fn alpha_key(
    name: &'static str,
    ros1: &'static [&'static str],
    unit: &'static str,
) -> crate::config::Key {
    crate::config::Key::new(name)
        .aliases(ros1)
        .ros1_named(ros1[0], "0.2")
        .unit(unit)
        .closed(0.0, MAX_NOISE)
        .group(crate::config::Group::Motion)
}

impl OdometryNoise {
    /// `[α1, α2, α3, α4, α5]`.
    pub fn alphas(&self) -> [f64; 5] {
        [self.alpha1, self.alpha2, self.alpha3, self.alpha4, self.alpha5]
    }
}

/// Largest value of any motion noise parameter (the `alpha`s, the stationary model's standard
/// deviations): 10⁶. Far above any robot's (amcl's defaults are 0.2, a badly calibrated robot's
/// about 1), and low enough that a noise draw (standard deviation ≤ 10³ × the odometry step of at
/// most [`crate::filter::MAX_ODOM_STEP`], or 10⁶ m) can neither overflow nor push the particle
/// covariance to infinity. At 10³⁰⁸ the draws overflowed and the estimate became NaN (issue 15).
pub const MAX_NOISE: f64 = 1e6;

/// Checks that every noise parameter is finite, ≥ 0 and ≤ [`MAX_NOISE`]; `names` are the
/// parameter names used in the error (nav2 spelling).
pub(crate) fn check_alphas(alphas: &[f64], names: &[&str]) -> Result<()> {
    for (a, name) in alphas.iter().zip(names) {
        if !(a.is_finite() && (0.0..=MAX_NOISE).contains(a)) {
            return Err(Error::config(*name, format!("must be in [0, 10⁶], got {a}")));
        }
    }
    Ok(())
}

/// A standard-normal draw.
#[inline]
pub(crate) fn gaussian<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}
