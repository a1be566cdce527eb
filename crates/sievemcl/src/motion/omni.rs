use super::entry::MotionEntry;
use super::{check_alphas, gaussian, MotionModel, MotionStep, NoiseForm};
use super::{DynMotionModel, OdometryNoise};
use crate::error::Result;
use crate::geometry::{angle_diff, normalize_angle, Pose2};
use rand::Rng;

/// Which noise parameter scales which term of the omnidirectional model. ROS 1 amcl and nav2_amcl
/// differ here; both are kept so that either's parameter files mean what they meant.
///
/// | std-dev of | [`Ros1`](Self::Ros1) | [`Nav2`](Self::Nav2) |
/// |---|---|---|
/// | translation | α3·δtrans² + α1·δrot² | α3·δtrans² + α4·δrot² |
/// | rotation | α4·δrot² + α2·δtrans² | α1·δrot² + α2·δtrans² |
/// | strafe | α1·δrot² + α5·δtrans² | α4·δrot² + α5·δtrans² |
///
/// The nav2 layout matches the documented meaning of the alphas (α1: rotation from rotation,
/// α4: translation from rotation), the ROS 1 layout swaps α1 and α4 in places.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OmniAlphaLayout {
    /// ROS 1 amcl's `omni` and `omni-corrected`.
    Ros1,
    /// nav2_amcl's `nav2_amcl::OmniMotionModel`.
    Nav2,
}

/// Omnidirectional (holonomic) odometry motion model, as amcl's: the translation is applied along
/// the odometry bearing rotated into each particle's heading, with Gaussian noise along that
/// bearing (translation), across it (strafe) and on the rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Omnidirectional {
    /// Noise parameters `[α1 … α5]`, each ≥ 0; see [`OmniAlphaLayout`] for which term each
    /// scales. ROS `odom_alpha1..5`, nav2 `alpha1..5`. Units: rad²/rad², rad²/m², m²/m², m²/rad²,
    /// m²/m² in the nav2 layout.
    pub alphas: [f64; 5],
    /// How the noise expressions become standard deviations.
    pub noise: NoiseForm,
    /// Which alpha scales which term.
    pub layout: OmniAlphaLayout,
}

impl Omnidirectional {
    /// A model with noise parameters `[α1, …, α5]` (each finite, in [0, [`super::MAX_NOISE`]]).
    pub fn new(alphas: [f64; 5], noise: NoiseForm, layout: OmniAlphaLayout) -> Result<Self> {
        check_alphas(&alphas, &["alpha1", "alpha2", "alpha3", "alpha4", "alpha5"])?;
        Ok(Omnidirectional { alphas, noise, layout })
    }
}

/// An [`Omnidirectional`] model conditioned on one odometry delta.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OmniStep {
    /// Bearing of the translation relative to the robot heading at the previous pose [rad].
    pub bearing: f64,
    /// Translation [m], ≥ 0.
    pub trans: f64,
    /// Rotation [rad].
    pub rot: f64,
    /// Standard deviation along the bearing [m].
    pub sd_trans: f64,
    /// Standard deviation across the bearing [m].
    pub sd_strafe: f64,
    /// Standard deviation of the rotation [rad].
    pub sd_rot: f64,
}

impl MotionModel for Omnidirectional {
    type Step = OmniStep;

    fn condition(&self, prev: &Pose2, curr: &Pose2) -> OmniStep {
        let delta = prev.between(curr);
        let trans = delta.x.hypot(delta.y);
        let rot = angle_diff(curr.yaw, prev.yaw);
        let bearing = if trans > 0.0 { delta.y.atan2(delta.x) } else { 0.0 };
        let (t2, r2) = (trans * trans, rot * rot);
        let [a1, a2, a3, a4, a5] = self.alphas;
        let (vt, vr, vs) = match self.layout {
            OmniAlphaLayout::Ros1 => (a3 * t2 + a1 * r2, a4 * r2 + a2 * t2, a1 * r2 + a5 * t2),
            OmniAlphaLayout::Nav2 => (a3 * t2 + a4 * r2, a1 * r2 + a2 * t2, a4 * r2 + a5 * t2),
        };
        let f = self.noise;
        OmniStep {
            bearing,
            trans,
            rot,
            sd_trans: f.stddev(vt),
            sd_strafe: f.stddev(vs),
            sd_rot: f.stddev(vr),
        }
    }
}

impl MotionStep for OmniStep {
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, pose: Pose2, rng: &mut R) -> Pose2 {
        let trans = self.trans + self.sd_trans * gaussian(rng);
        let rot = self.rot + self.sd_rot * gaussian(rng);
        let strafe = self.sd_strafe * gaussian(rng);
        // Strafe is positive to the right of the bearing, as amcl's.
        let (s, c) = crate::math::sin_cos(pose.yaw + self.bearing);
        Pose2 {
            x: pose.x + trans * c + strafe * s,
            y: pose.y + trans * s - strafe * c,
            yaw: normalize_angle(pose.yaw + rot),
        }
    }
}

fn build_omni(
    v: &crate::config::Values,
    noise: NoiseForm,
    layout: OmniAlphaLayout,
) -> Result<Box<dyn DynMotionModel>> {
    let a = <OdometryNoise as crate::config::Section>::from_values(v)?.alphas();
    Ok(Box::new(Omnidirectional::new(a, noise, layout)?))
}

/// ROS 1 amcl's original `omni` model.
pub(crate) const OMNI: MotionEntry = MotionEntry {
    name: "omni",
    aliases: &[],
    summary: "ROS 1's original omnidirectional model (ROS 1 alpha layout, variance as std-dev)",
    sections: &[crate::config::keys_of::<OdometryNoise>],
    build: |v| build_omni(v, NoiseForm::AmclLegacy, OmniAlphaLayout::Ros1),
};

/// ROS 1 amcl's `omni-corrected` model.
pub(crate) const OMNI_CORRECTED: MotionEntry = MotionEntry {
    name: "omni-corrected",
    aliases: &[],
    summary: "ROS 1's corrected omnidirectional model (ROS 1 alpha layout)",
    sections: &[crate::config::keys_of::<OdometryNoise>],
    build: |v| build_omni(v, NoiseForm::Corrected, OmniAlphaLayout::Ros1),
};

/// nav2's omnidirectional model.
pub(crate) const OMNI_NAV2: MotionEntry = MotionEntry {
    name: "nav2_amcl::OmniMotionModel",
    aliases: &["omnidirectional"],
    summary: "nav2's omnidirectional model (α1 rotation←rotation, α4 translation/strafe←rotation)",
    sections: &[crate::config::keys_of::<OdometryNoise>],
    build: |v| build_omni(v, NoiseForm::Corrected, OmniAlphaLayout::Nav2),
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_differ_as_documented() {
        // Pure rotation of 1 rad with only α1 = 0.25: ROS 1 puts α1 on translation and strafe,
        // nav2 on the rotation.
        let prev = Pose2::IDENTITY;
        let curr = Pose2::new(0.0, 0.0, 1.0);
        let a = [0.25, 0.0, 0.0, 0.0, 0.0];
        let r = Omnidirectional::new(a, NoiseForm::Corrected, OmniAlphaLayout::Ros1).unwrap();
        let n = Omnidirectional::new(a, NoiseForm::Corrected, OmniAlphaLayout::Nav2).unwrap();
        let (r, n) = (r.condition(&prev, &curr), n.condition(&prev, &curr));
        assert!((r.sd_trans - 0.5).abs() < 1e-12 && (r.sd_strafe - 0.5).abs() < 1e-12);
        assert_eq!(r.sd_rot, 0.0);
        assert!((n.sd_rot - 0.5).abs() < 1e-12);
        assert_eq!(n.sd_trans, 0.0);
        assert_eq!(n.sd_strafe, 0.0);
    }

    #[test]
    fn rejects_bad_alpha5() {
        let e = Omnidirectional::new(
            [0.0, 0.0, 0.0, 0.0, f64::INFINITY],
            NoiseForm::Corrected,
            OmniAlphaLayout::Nav2,
        )
        .unwrap_err();
        assert!(e.to_string().contains("alpha5"), "{e}");
    }
}
