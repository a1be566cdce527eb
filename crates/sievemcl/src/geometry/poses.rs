//! Sets of poses as structure-of-arrays slices: what the filter, the models and the batch ray
//! caster exchange.

use super::Pose2;

/// Particle poses (`map_from_base`), structure-of-arrays, all three slices of equal length.
#[derive(Debug, Clone, Copy)]
pub struct PoseSlice<'a> {
    /// x [m] in the map frame.
    pub x: &'a [f64],
    /// y [m] in the map frame.
    pub y: &'a [f64],
    /// yaw [rad] in the map frame.
    pub yaw: &'a [f64],
}

impl<'a> PoseSlice<'a> {
    /// Number of poses.
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are no poses.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Whether the three slices have the same length.
    pub fn is_consistent(&self) -> bool {
        self.x.len() == self.y.len() && self.x.len() == self.yaw.len()
    }
    /// The poses `start .. start + len` (clamped to the slice).
    #[inline]
    pub fn sub(&self, start: usize, len: usize) -> PoseSlice<'a> {
        let n = self.len();
        let a = start.min(n);
        let b = start.saturating_add(len).min(n);
        PoseSlice { x: &self.x[a..b], y: &self.y[a..b], yaw: &self.yaw[a..b] }
    }
    /// Pose `i`.
    #[inline]
    pub fn get(&self, i: usize) -> Pose2 {
        Pose2 { x: self.x[i], y: self.y[i], yaw: self.yaw[i] }
    }

    /// The poses, one by one.
    pub fn to_poses(&self) -> Vec<Pose2> {
        (0..self.len()).map(|i| self.get(i)).collect()
    }

    /// The pose `map_from_base * base_from_laser` of pose `i` (yaw left unnormalised: only its
    /// sine and cosine are used downstream).
    #[inline(always)]
    pub fn laser_pose(&self, i: usize, base_from_laser: Pose2) -> Pose2 {
        let (s, c) = crate::math::sin_cos(self.yaw[i]);
        self.laser_pose_with(i, s, c, base_from_laser)
    }

    /// As [`Self::laser_pose`], given the sine `s` and cosine `c` of pose `i`'s yaw (computed a
    /// block at a time by the models).
    #[inline(always)]
    pub fn laser_pose_with(&self, i: usize, s: f64, c: f64, base_from_laser: Pose2) -> Pose2 {
        let (x, y) = (self.x[i], self.y[i]);
        Pose2 {
            x: x + c * base_from_laser.x - s * base_from_laser.y,
            y: y + s * base_from_laser.x + c * base_from_laser.y,
            yaw: self.yaw[i] + base_from_laser.yaw,
        }
    }
}
