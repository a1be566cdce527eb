use super::entry::MotionEntry;
use super::{check_alphas, gaussian, MotionModel, MotionStep, NoiseForm};
use super::{DynMotionModel, OdometryNoise};
use crate::error::Result;
use crate::geometry::{angle_diff, normalize_angle, Pose2};
use rand::Rng;

/// Below this translation [m] the first rotation is taken as 0: a bearing between two almost
/// equal positions is noise (in-place rotation). The same guard as amcl's.
const MIN_TRANSLATION_FOR_BEARING: f64 = 0.01;

/// Differential-drive odometry motion model, Probabilistic Robotics table 5.6
/// (`sample_motion_model_odometry`): the motion is decomposed into a rotation `δrot1`, a
/// translation `δtrans` and a rotation `δrot2`, each perturbed by zero-mean Gaussian noise.
///
/// Two well-known guards of ROS amcl are kept (they leave the zero-noise motion exact):
/// `δrot1 = 0` when `δtrans < 0.01 m`, and the rotation noise uses `min(|δrot|, |δrot − π|)`, so
/// that driving backwards (`δrot1 ≈ π`) is no noisier than driving forwards.
///
/// Noise (`NoiseForm::Corrected`; the legacy form drops the square roots):
/// - `σ_rot1 = sqrt(α1·δrot1² + α2·δtrans²)`
/// - `σ_trans = sqrt(α3·δtrans² + α4·(δrot1² + δrot2²))`
/// - `σ_rot2 = sqrt(α1·δrot2² + α2·δtrans²)`
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentialDrive {
    /// Rotation noise from rotation [rad²/rad²], ≥ 0. Thrun α1; ROS `odom_alpha1`, nav2 `alpha1`.
    pub alpha1: f64,
    /// Rotation noise from translation [rad²/m²], ≥ 0. Thrun α2; `odom_alpha2` / `alpha2`.
    pub alpha2: f64,
    /// Translation noise from translation [m²/m²], ≥ 0. Thrun α3; `odom_alpha3` / `alpha3`.
    pub alpha3: f64,
    /// Translation noise from rotation [m²/rad²], ≥ 0. Thrun α4; `odom_alpha4` / `alpha4`.
    pub alpha4: f64,
    /// How the noise expressions become standard deviations.
    pub noise: NoiseForm,
}

impl DifferentialDrive {
    /// A model with noise parameters `[α1, α2, α3, α4]` (each finite and ≥ 0).
    pub fn new(alphas: [f64; 4], noise: NoiseForm) -> Result<Self> {
        check_alphas(&alphas, &["alpha1", "alpha2", "alpha3", "alpha4"])?;
        let [alpha1, alpha2, alpha3, alpha4] = alphas;
        Ok(DifferentialDrive { alpha1, alpha2, alpha3, alpha4, noise })
    }
}

/// A [`DifferentialDrive`] model conditioned on one odometry delta.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentialStep {
    /// First rotation [rad].
    pub rot1: f64,
    /// Translation [m], ≥ 0.
    pub trans: f64,
    /// Second rotation [rad].
    pub rot2: f64,
    /// Standard deviation of the first rotation [rad].
    pub sd_rot1: f64,
    /// Standard deviation of the translation [m].
    pub sd_trans: f64,
    /// Standard deviation of the second rotation [rad].
    pub sd_rot2: f64,
}

/// `min(|a|, |a − π|)`: the size of a rotation, treating backwards like forwards.
#[inline]
fn symmetric_rotation(a: f64) -> f64 {
    angle_diff(a, 0.0).abs().min(angle_diff(a, std::f64::consts::PI).abs())
}

impl MotionModel for DifferentialDrive {
    type Step = DifferentialStep;

    fn condition(&self, prev: &Pose2, curr: &Pose2) -> DifferentialStep {
        // The delta in the frame of the previous odometry pose.
        let delta = prev.between(curr);
        let trans = delta.x.hypot(delta.y);
        let rot1 = if trans < MIN_TRANSLATION_FOR_BEARING { 0.0 } else { delta.y.atan2(delta.x) };
        let rot2 = angle_diff(delta.yaw, rot1);
        let (r1, r2) = (symmetric_rotation(rot1), symmetric_rotation(rot2));
        let t2 = trans * trans;
        let f = self.noise;
        DifferentialStep {
            rot1,
            trans,
            rot2,
            sd_rot1: f.stddev(self.alpha1 * r1 * r1 + self.alpha2 * t2),
            sd_trans: f.stddev(self.alpha3 * t2 + self.alpha4 * (r1 * r1 + r2 * r2)),
            sd_rot2: f.stddev(self.alpha1 * r2 * r2 + self.alpha2 * t2),
        }
    }
}

impl MotionStep for DifferentialStep {
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, pose: Pose2, rng: &mut R) -> Pose2 {
        let rot1 = self.rot1 - self.sd_rot1 * gaussian(rng);
        let trans = self.trans - self.sd_trans * gaussian(rng);
        let rot2 = self.rot2 - self.sd_rot2 * gaussian(rng);
        let (s, c) = crate::math::sin_cos(pose.yaw + rot1);
        Pose2 {
            x: pose.x + trans * c,
            y: pose.y + trans * s,
            yaw: normalize_angle(pose.yaw + rot1 + rot2),
        }
    }
}

fn build_diff(v: &crate::config::Values, noise: NoiseForm) -> Result<Box<dyn DynMotionModel>> {
    let a = <OdometryNoise as crate::config::Section>::from_values(v)?.alphas();
    Ok(Box::new(DifferentialDrive::new([a[0], a[1], a[2], a[3]], noise)?))
}

/// ROS 1 amcl's original `diff` model (variance used as std-dev).
pub(crate) const DIFF: MotionEntry = MotionEntry {
    name: "diff",
    aliases: &[],
    summary: "ROS 1's original differential model: Thrun table 5.6 with the variance expression \
              used as the standard deviation (amcl's bug, kept for its tuned files)",
    sections: &[crate::config::keys_of::<OdometryNoise>],
    build: |v| build_diff(v, NoiseForm::AmclLegacy),
};

/// Thrun table 5.6 = ROS 1 `diff-corrected` = nav2's differential model.
pub(crate) const DIFF_CORRECTED: MotionEntry = MotionEntry {
    name: "diff-corrected",
    aliases: &["nav2_amcl::DifferentialMotionModel", "differential"],
    summary: "Thrun table 5.6, σ = sqrt(α1·δrot² + α2·δtrans²) etc.",
    sections: &[crate::config::keys_of::<OdometryNoise>],
    build: |v| build_diff(v, NoiseForm::Corrected),
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_negative_alpha() {
        let e = DifferentialDrive::new([0.1, -0.1, 0.1, 0.1], NoiseForm::Corrected).unwrap_err();
        assert!(e.to_string().contains("alpha2"), "{e}");
        assert!(DifferentialDrive::new([0.1, 0.1, f64::NAN, 0.1], NoiseForm::Corrected).is_err());
    }

    #[test]
    fn decomposition_by_hand() {
        // From (0, 0, 0) to (1, 1, π/2): bearing 45°, translation √2, then +45°.
        let m = DifferentialDrive::new([0.0; 4], NoiseForm::Corrected).unwrap();
        let s = m.condition(&Pose2::IDENTITY, &Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2));
        assert!((s.rot1 - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!((s.trans - 2f64.sqrt()).abs() < 1e-12);
        assert!((s.rot2 - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }

    #[test]
    fn legacy_uses_variance_as_stddev() {
        // Pure translation of 2 m, α3 = 0.1: variance 0.4, legacy σ 0.4, corrected σ √0.4.
        let prev = Pose2::IDENTITY;
        let curr = Pose2::new(2.0, 0.0, 0.0);
        let a = [0.0, 0.0, 0.1, 0.0];
        let c = DifferentialDrive::new(a, NoiseForm::Corrected).unwrap().condition(&prev, &curr);
        let l = DifferentialDrive::new(a, NoiseForm::AmclLegacy).unwrap().condition(&prev, &curr);
        assert!((c.sd_trans - 0.4f64.sqrt()).abs() < 1e-12);
        assert!((l.sd_trans - 0.4).abs() < 1e-12);
    }

    #[test]
    fn backwards_noise_is_symmetric() {
        let m = DifferentialDrive::new([0.2, 0.0, 0.0, 0.0], NoiseForm::Corrected).unwrap();
        let fwd = m.condition(&Pose2::IDENTITY, &Pose2::new(1.0, 0.0, 0.0));
        let back = m.condition(&Pose2::IDENTITY, &Pose2::new(-1.0, 0.0, 0.0));
        assert!((back.rot1.abs() - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(fwd.sd_rot1, 0.0);
        assert!(back.sd_rot1 < 1e-12, "{}", back.sd_rot1);
    }
}
