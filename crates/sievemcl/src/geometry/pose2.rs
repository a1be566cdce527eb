use super::normalize_angle;
use std::ops::Mul;

/// A rigid transform in SE(2), equivalently a planar pose: translation `(x, y)` [m] and rotation
/// `yaw` [rad], counter-clockwise, kept in (−π, π] by the constructors and by composition.
///
/// As a transform `a_from_b`, it maps points given in frame `b` into frame `a`:
/// `p_a = R(yaw)·p_b + (x, y)`. Composition reads right to left like matrices:
/// `a_from_c = a_from_b * b_from_c`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// Translation along x [m].
    pub x: f64,
    /// Translation along y [m].
    pub y: f64,
    /// Rotation [rad], in (−π, π].
    pub yaw: f64,
}

impl Pose2 {
    /// The identity transform.
    pub const IDENTITY: Pose2 = Pose2 { x: 0.0, y: 0.0, yaw: 0.0 };

    /// A pose from translation [m] and yaw [rad]; yaw is normalised to (−π, π].
    #[inline]
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Pose2 { x, y, yaw: normalize_angle(yaw) }
    }

    /// Whether all three components are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// The composition `self * other` (`a_from_c = a_from_b * b_from_c`).
    #[inline]
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2::new(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.yaw + other.yaw,
        )
    }

    /// The inverse transform (`b_from_a` for `self = a_from_b`).
    #[inline]
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2::new(-c * self.x - s * self.y, s * self.x - c * self.y, -self.yaw)
    }

    /// Maps a point given in the source frame into the target frame.
    #[inline]
    pub fn transform_point(&self, px: f64, py: f64) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (self.x + c * px - s * py, self.y + s * px + c * py)
    }

    /// The relative motion `self⁻¹ * other`: `other` expressed in the frame of `self`.
    ///
    /// For two odometry poses this is the motion between them in the robot frame.
    #[inline]
    pub fn between(&self, other: &Pose2) -> Pose2 {
        self.inverse().compose(other)
    }

    /// Euclidean distance between the translations [m].
    #[inline]
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }
}

impl From<(f64, f64, f64)> for Pose2 {
    /// `(x [m], y [m], yaw [rad])`, as [`Pose2::new`] (the yaw normalised).
    fn from((x, y, yaw): (f64, f64, f64)) -> Self {
        Pose2::new(x, y, yaw)
    }
}

impl Mul for Pose2 {
    type Output = Pose2;
    #[inline]
    fn mul(self, rhs: Pose2) -> Pose2 {
        self.compose(&rhs)
    }
}

impl Mul<&Pose2> for &Pose2 {
    type Output = Pose2;
    #[inline]
    fn mul(self, rhs: &Pose2) -> Pose2 {
        self.compose(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: &Pose2, b: &Pose2) -> bool {
        (a.x - b.x).abs() < 1e-12
            && (a.y - b.y).abs() < 1e-12
            && crate::geometry::angle_diff(a.yaw, b.yaw).abs() < 1e-12
    }

    #[test]
    fn compose_by_hand() {
        // Rotate 90° then translate (1, 0) in the rotated frame: ends at (1, 1) facing +y... worked:
        // a = (1, 0, π/2); b = (1, 0, 0): R(π/2)·(1,0) = (0,1); (1,0)+(0,1) = (1,1); yaw π/2.
        let a = Pose2::new(1.0, 0.0, FRAC_PI_2);
        let b = Pose2::new(1.0, 0.0, 0.0);
        assert!(close(&(a * b), &Pose2::new(1.0, 1.0, FRAC_PI_2)));
        let (px, py) = a.transform_point(0.0, 2.0);
        assert!((px + 1.0).abs() < 1e-12 && py.abs() < 1e-12);
    }

    #[test]
    fn inverse_and_between() {
        let a = Pose2::new(2.0, -1.0, 2.5);
        let b = Pose2::new(-0.3, 4.0, -3.0);
        assert!(close(&(a * a.inverse()), &Pose2::IDENTITY));
        assert!(close(&(a.inverse() * a), &Pose2::IDENTITY));
        assert!(close(&(a * a.between(&b)), &b));
        // Associativity.
        let c = Pose2::new(0.7, 0.2, PI);
        assert!(close(&((a * b) * c), &(a * (b * c))));
    }

    #[test]
    fn yaw_stays_normalised() {
        let a = Pose2::new(0.0, 0.0, 3.0);
        let b = a * a;
        assert!(b.yaw > -PI && b.yaw <= PI);
        assert!((b.yaw - (6.0 - 2.0 * PI)).abs() < 1e-12);
    }
}
