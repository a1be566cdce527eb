use crate::error::{Error, Result};
use crate::geometry::Pose2;

/// Validity of one beam of a [`LaserScan`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BeamStatus {
    /// A finite reading in `[range_min, range_max)`.
    Valid,
    /// A max-range reading (`range >= range_max`, or +inf as REP-117 reports "no return").
    MaxRange,
    /// NaN, −inf, or a reading below `range_min`.
    Invalid,
}

/// One planar laser scan, as `sensor_msgs/LaserScan`, with the laser's mounting pose.
///
/// Beam `k` points along `angle_min + k·angle_increment` [rad] in the laser frame. Invalid
/// readings are kept (the ranges are the sensor's) but flagged in [`status`](Self::status).
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    ranges: Vec<f32>,
    angle_min: f64,
    angle_increment: f64,
    range_min: f64,
    range_max: f64,
    base_from_laser: Pose2,
    status: Vec<BeamStatus>,
    endpoints: EndpointCache,
}

/// Every beam's end point in the laser frame, computed on first use: an update reads each valid
/// beam's several times (the beam selection, the model, the fit, the band). 16 bytes a beam
/// once used. A cache of the ranges, so it takes no part in comparisons.
#[derive(Clone, Default)]
struct EndpointCache(std::sync::OnceLock<Endpoints>);

/// x and y [m] of every beam's end point in the laser frame.
type Endpoints = (Box<[f64]>, Box<[f64]>);

impl PartialEq for EndpointCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for EndpointCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("..")
    }
}

/// The shortest `range_max` a scan may have [m]: 1 mm. Below it the beam model's hit normaliser
/// `1 / (Φ((z_max − z*)/σ) − Φ(−z*/σ))` cancels to 1/0 for any realistic σ, and no laser scanner
/// has so short a range.
pub const MIN_RANGE_MAX: f64 = 1e-3;

impl std::fmt::Display for LaserScan {
    /// `LaserScan(beams=…, angle_min=…, angle_increment=…, range_min=…, range_max=…)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "LaserScan(beams={}, angle_min={}, angle_increment={}, range_min={}, range_max={})",
            self.len(),
            self.angle_min,
            self.angle_increment,
            self.range_min,
            self.range_max
        )
    }
}

impl LaserScan {
    /// Validates and builds a scan.
    ///
    /// - `ranges` [m]: at least one reading;
    /// - `angle_min` [rad] finite; `angle_increment` [rad] finite and non-zero (negative for
    ///   clockwise scans);
    /// - `0 <= range_min < range_max`, both finite, and `range_max >= MIN_RANGE_MAX` (1 mm:
    ///   below it the beam model's normalisers lose all precision, and no scanner is that short);
    /// - `base_from_laser`: the laser's pose in `base_link`, finite.
    pub fn new(
        ranges: Vec<f32>,
        angle_min: f64,
        angle_increment: f64,
        range_min: f64,
        range_max: f64,
        base_from_laser: Pose2,
    ) -> Result<Self> {
        if ranges.is_empty() {
            return Err(Error::scan("ranges", "scan has no beams"));
        }
        if !angle_min.is_finite() {
            return Err(Error::scan("angle_min", format!("must be finite, got {angle_min}")));
        }
        if !angle_increment.is_finite() || angle_increment == 0.0 {
            return Err(Error::scan(
                "angle_increment",
                format!("must be finite and non-zero, got {angle_increment}"),
            ));
        }
        if !(range_min.is_finite() && range_min >= 0.0) {
            return Err(Error::scan(
                "range_min",
                format!("must be finite and >= 0, got {range_min}"),
            ));
        }
        if !(range_max.is_finite() && range_max > range_min && range_max >= MIN_RANGE_MAX) {
            return Err(Error::scan(
                "range_max",
                format!(
                    "must be finite, > range_min ({range_min}) and >= {MIN_RANGE_MAX} [m], got \
                     {range_max}"
                ),
            ));
        }
        if !base_from_laser.is_finite() {
            return Err(Error::scan(
                "base_from_laser",
                format!("must be finite, got {base_from_laser:?}"),
            ));
        }
        let status = ranges
            .iter()
            .map(|&r| {
                let r = r as f64;
                if r.is_nan() || r == f64::NEG_INFINITY || r < range_min {
                    BeamStatus::Invalid
                } else if r >= range_max {
                    BeamStatus::MaxRange
                } else {
                    BeamStatus::Valid
                }
            })
            .collect();
        let base_from_laser = Pose2::new(base_from_laser.x, base_from_laser.y, base_from_laser.yaw);
        Ok(LaserScan {
            ranges,
            angle_min,
            angle_increment,
            range_min,
            range_max,
            base_from_laser,
            status,
            endpoints: EndpointCache::default(),
        })
    }

    /// Number of beams.
    #[inline]
    pub fn len(&self) -> usize {
        self.ranges.len()
    }
    /// Always false: a scan has at least one beam.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
    /// Measured ranges [m], as given (invalid readings included).
    #[inline]
    pub fn ranges(&self) -> &[f32] {
        &self.ranges
    }
    /// Angle of beam 0 in the laser frame [rad].
    #[inline]
    pub fn angle_min(&self) -> f64 {
        self.angle_min
    }
    /// Angle step between beams [rad], non-zero.
    #[inline]
    pub fn angle_increment(&self) -> f64 {
        self.angle_increment
    }
    /// Shortest valid reading [m].
    #[inline]
    pub fn range_min(&self) -> f64 {
        self.range_min
    }
    /// Max-range reading [m]: readings at or above it mean "no return".
    #[inline]
    pub fn range_max(&self) -> f64 {
        self.range_max
    }
    /// The laser's pose in `base_link`.
    #[inline]
    pub fn base_from_laser(&self) -> Pose2 {
        self.base_from_laser
    }
    /// Per-beam validity flags.
    #[inline]
    pub fn status(&self) -> &[BeamStatus] {
        &self.status
    }
    /// Whether beam `k` is a beam of the scan with a valid reading.
    #[inline]
    pub fn is_valid(&self, k: usize) -> bool {
        self.status.get(k) == Some(&BeamStatus::Valid)
    }
    /// The beams of `beams` with a valid reading, in their order (indices past the scan left
    /// out).
    pub fn valid_beams(&self, beams: &[usize]) -> Vec<usize> {
        beams.iter().copied().filter(|&k| self.is_valid(k)).collect()
    }
    /// Angle of beam `k` in the laser frame [rad] (not normalised).
    #[inline]
    pub fn beam_angle(&self, k: usize) -> f64 {
        self.angle_min + k as f64 * self.angle_increment
    }
    /// End point of beam `k` in the laser frame [m] (meaningful for valid beams).
    #[inline]
    pub fn endpoint_in_laser(&self, k: usize) -> (f64, f64) {
        let (x, y) = self.endpoints_in_laser();
        (x[k], y[k])
    }

    /// Every beam's [`endpoint_in_laser`](Self::endpoint_in_laser): x and y [m], computed once
    /// per scan.
    pub fn endpoints_in_laser(&self) -> (&[f64], &[f64]) {
        let (x, y) = self.endpoints.0.get_or_init(|| {
            // `math::sin_cos_slice`: the bits of `math::sin_cos` on each angle.
            let angles: Vec<f64> = (0..self.len()).map(|k| self.beam_angle(k)).collect();
            let (mut s, mut c) = (vec![0.0; angles.len()], vec![0.0; angles.len()]);
            crate::math::sin_cos_slice(&angles, &mut s, &mut c);
            let r = |k: usize| self.ranges[k] as f64;
            let x = c.iter().enumerate().map(|(k, c)| r(k) * c).collect();
            let y = s.iter().enumerate().map(|(k, s)| r(k) * s).collect();
            (x, y)
        });
        (x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_points_are_computed_once_with_the_scalar_bits() {
        let ranges: Vec<f32> = (0..37).map(|k| 0.5 + k as f32 * 0.21).collect();
        let s = LaserScan::new(ranges.clone(), -2.9, 0.157, 0.05, 30.0, Pose2::IDENTITY).unwrap();
        let fresh = s.clone();
        for (k, &r) in ranges.iter().enumerate() {
            let (sn, cs) = crate::math::sin_cos(s.beam_angle(k));
            let r = r as f64;
            let (x, y) = s.endpoint_in_laser(k);
            assert_eq!((x.to_bits(), y.to_bits()), ((r * cs).to_bits(), (r * sn).to_bits()));
        }
        // The cache takes no part in comparisons, and a clone keeps it.
        assert_eq!(s, fresh);
        assert_eq!(s.clone().endpoint_in_laser(5), s.endpoint_in_laser(5));
    }

    #[test]
    fn flags_invalid_and_max_range() {
        let s = LaserScan::new(
            vec![1.0, f32::NAN, f32::INFINITY, 8.0, 0.01, f32::NEG_INFINITY, 7.99],
            -1.0,
            0.1,
            0.05,
            8.0,
            Pose2::IDENTITY,
        )
        .unwrap();
        use BeamStatus::*;
        assert_eq!(s.status(), &[Valid, Invalid, MaxRange, MaxRange, Invalid, Invalid, Valid]);
    }

    #[test]
    fn rejects_bad_metadata() {
        let e = LaserScan::new(vec![], 0.0, 0.1, 0.0, 1.0, Pose2::IDENTITY).unwrap_err();
        assert!(matches!(e, Error::Scan { ref field, .. } if field == "ranges"));
        let e = LaserScan::new(vec![1.0], 0.0, 0.0, 0.0, 1.0, Pose2::IDENTITY).unwrap_err();
        assert!(matches!(e, Error::Scan { ref field, .. } if field == "angle_increment"));
        let e = LaserScan::new(vec![1.0], 0.0, 0.1, 2.0, 1.0, Pose2::IDENTITY).unwrap_err();
        assert!(matches!(e, Error::Scan { ref field, .. } if field == "range_max"));
        // A sub-millimetre range made the beam model's normaliser 1/0 (NaN log-likelihoods).
        let e = LaserScan::new(vec![1e-21], 0.0, 0.1, 0.0, 1e-20, Pose2::IDENTITY).unwrap_err();
        assert!(matches!(e, Error::Scan { ref field, .. } if field == "range_max"));
        assert!(LaserScan::new(vec![5e-4], 0.0, 0.1, 0.0, MIN_RANGE_MAX, Pose2::IDENTITY).is_ok());
    }
}
