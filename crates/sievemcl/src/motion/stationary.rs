use super::entry::MotionEntry;
use super::{gaussian, MotionModel, MotionStep};
use crate::error::{Error, Result};
use crate::geometry::{normalize_angle, Pose2};
use rand::Rng;

/// A motion model for a robot assumed not to move (beluga's `StationaryModel`): the odometry is
/// ignored and every particle is diffused by a fixed zero-mean Gaussian, so that a filter left
/// running keeps exploring around its estimate. With both standard deviations 0 the particles do
/// not move at all.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stationary {
    /// Standard deviation of the diffusion along x and y of the map [m], ≥ 0.
    pub translation_stddev: f64,
    /// Standard deviation of the diffusion of the yaw [rad], ≥ 0.
    pub rotation_stddev: f64,
}

impl Stationary {
    /// A model with the given diffusion standard deviations (finite, in [0, [`super::MAX_NOISE`]]).
    pub fn new(translation_stddev: f64, rotation_stddev: f64) -> Result<Self> {
        for (v, key) in [
            (translation_stddev, "stationary_translation_stddev"),
            (rotation_stddev, "stationary_rotation_stddev"),
        ] {
            if !(v.is_finite() && (0.0..=super::MAX_NOISE).contains(&v)) {
                return Err(Error::config(key, format!("must be in [0, 10⁶], got {v}")));
            }
        }
        Ok(Stationary { translation_stddev, rotation_stddev })
    }
}

/// A [`Stationary`] model conditioned on (that is, ignoring) one odometry delta.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationaryStep {
    /// Standard deviation along x and y [m].
    pub translation_stddev: f64,
    /// Standard deviation of the yaw [rad].
    pub rotation_stddev: f64,
}

impl MotionModel for Stationary {
    type Step = StationaryStep;
    fn condition(&self, _prev: &Pose2, _curr: &Pose2) -> StationaryStep {
        StationaryStep {
            translation_stddev: self.translation_stddev,
            rotation_stddev: self.rotation_stddev,
        }
    }
}

impl MotionStep for StationaryStep {
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, pose: Pose2, rng: &mut R) -> Pose2 {
        Pose2 {
            x: pose.x + self.translation_stddev * gaussian(rng),
            y: pose.y + self.translation_stddev * gaussian(rng),
            yaw: normalize_angle(pose.yaw + self.rotation_stddev * gaussian(rng)),
        }
    }
}

crate::params! {
    /// Parameters of the [`Stationary`] model (ours).
    #[derive(Copy)]
    pub struct StationaryParams {
        check = crate::config::no_check;
        /// Diffusion of the `stationary` model in x and y.
        stationary_translation_stddev: f64 = 0.02
            => crate::config::Key::new("stationary_translation_stddev").unit("m").closed(0.0, super::MAX_NOISE)
                .group(crate::config::Group::Motion),
        /// Diffusion of the `stationary` model in yaw.
        stationary_rotation_stddev: f64 = 0.02
            => crate::config::Key::new("stationary_rotation_stddev").unit("rad").closed(0.0, super::MAX_NOISE)
                .group(crate::config::Group::Motion),
    }
}

/// The stationary model (beluga's).
pub(crate) const MODEL: MotionEntry = MotionEntry {
    name: "stationary",
    aliases: &[],
    summary: "odometry ignored, Gaussian diffusion (beluga's stationary model)",
    sections: &[crate::config::keys_of::<StationaryParams>],
    build: |v| {
        let p = <StationaryParams as crate::config::Section>::from_values(v)?;
        Ok(Box::new(Stationary::new(
            p.stationary_translation_stddev,
            p.stationary_rotation_stddev,
        )?))
    },
};
