//! The settings of a simulation run: one table of keys (`params!`), the keyword arguments of
//! Python's `sievemcl.sim.simulate`; and the kidnapping a run may include.

use std::f64::consts::{PI, TAU};

use super::sensors::{LaserConfig, OdometryNoise};
use crate::config::{ConfigType, ConfigValue, Key};
use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::motion::MAX_NOISE;

impl ConfigType for Pose2 {
    /// `[x, y, yaw]`, finite ([m, m, rad]).
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        let [x, y, yaw] = <[f64; 3]>::from_value(key, v)?;
        Ok(Pose2::new(x, y, yaw))
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Floats(vec![self.x, self.y, self.yaw])
    }
}

fn check_sim(c: &SimConfig) -> Result<()> {
    if c.laser_range_max <= c.laser_range_min {
        return Err(Error::config(
            "laser_range_max",
            format!("must be > laser_range_min ({}), got {}", c.laser_range_min, c.laser_range_max),
        ));
    }
    if c.laser_p_dropout + c.laser_p_short > 1.0 {
        return Err(Error::config("laser_p_short", "laser_p_dropout + laser_p_short must be <= 1"));
    }
    if c.kidnap_time.is_some() != c.kidnap_pose.is_some() {
        return Err(Error::config("kidnap_pose", "kidnap_time and kidnap_pose go together"));
    }
    c.steps().map(|_| ())
}

crate::params! {
    /// Settings of a simulation run (the world and the path are given separately). The
    /// defaults: 1 m/s, control at 100 Hz, odometry and scans at 10 Hz (as Stage's default
    /// 100 ms step), the laser of Stage's `sicklaser` (180°, 181 beams, 0–8 m) with σ = 0.01 m,
    /// a 0.2 m footprint, a 0.05 m map, no kidnapping.
    pub struct SimConfig {
        check = check_sim;
        /// Forward speed along the path (the paper: 1 m/s).
        speed: f64 = 1.0 => Key::new("speed").unit("m/s").above(0.0),
        /// Largest turn rate (in-place turns use it).
        max_angular_speed: f64 = 1.5
            => Key::new("max_angular_speed").unit("rad/s").above(0.0),
        /// Pure-pursuit lookahead.
        lookahead: f64 = 0.4 => Key::new("lookahead").unit("m").above(0.0),
        /// Integration and control rate.
        control_rate: f64 = 100.0 => Key::new("control_rate").unit("Hz").above(0.0),
        /// Odometry rate; `control_rate / odom_rate` must be a whole number.
        odom_rate: f64 = 10.0 => Key::new("odom_rate").unit("Hz").above(0.0),
        /// Scan rate; `odom_rate / scan_rate` must be a whole number.
        scan_rate: f64 = 10.0 => Key::new("scan_rate").unit("Hz").above(0.0),
        /// α1..α4 of the odometry's error, the diff motion model's (about 0.6 m drift over
        /// 20 m on the figure-8 by default).
        odom_alphas: [f64; 4] = [0.005, 0.001, 0.005, 0.001]
            => Key::new("odom_alphas").closed(0.0, MAX_NOISE),
        /// Radius of the robot's footprint disc: no object may come closer to `base_link`.
        robot_radius: f64 = 0.2 => Key::new("robot_radius").unit("m").at_least(0.0),
        /// Cell side of the localizer's map (the paper: 0.05 m).
        map_resolution: f64 = 0.05 => Key::new("map_resolution").unit("m").above(0.0),
        /// The laser's field of view; its beams span `[−fov/2, +fov/2]`.
        laser_fov: f64 = PI => Key::new("laser_fov").unit("rad").above(0.0).at_most(TAU + 1e-12),
        /// Beams per scan (one beam points straight ahead).
        laser_beams: usize = 181
            => Key::new("laser_beams").unit("beams").closed(1.0, LaserConfig::MAX_BEAMS as f64),
        /// Shortest valid reading.
        laser_range_min: f64 = 0.0 => Key::new("laser_range_min").unit("m").at_least(0.0),
        /// The max-range reading, above `laser_range_min`: beams that hit nothing within it
        /// report exactly it.
        laser_range_max: f64 = 8.0 => Key::new("laser_range_max").unit("m").above(0.0),
        /// The laser's pose `[x, y, yaw]` in `base_link`.
        base_from_laser: Pose2 = Pose2::new(0.1, 0.0, 0.0)
            => Key::new("base_from_laser").unit("m, m, rad"),
        /// Std-dev of the Gaussian range noise (Stage's sicklaser has none).
        laser_sigma: f64 = 0.01 => Key::new("laser_sigma").unit("m").at_least(0.0),
        /// Probability that a beam drops out and reports the max range.
        laser_p_dropout: f64 = 0.0 => Key::new("laser_p_dropout").closed(0.0, 1.0),
        /// Probability that a beam reports a spurious short reading (the beam model's `p_short`:
        /// exponential with rate `laser_lambda_short`, truncated to the true range);
        /// `laser_p_dropout + laser_p_short <= 1`.
        laser_p_short: f64 = 0.0 => Key::new("laser_p_short").closed(0.0, 1.0),
        /// Rate of the spurious short readings (amcl's `laser_lambda_short` default 0.1).
        laser_lambda_short: f64 = 0.1 => Key::new("laser_lambda_short").unit("1/m").above(0.0),
        /// The time of a kidnapping ([`Kidnap`]), given with `kidnap_pose`; none by default.
        kidnap_time: Option<f64> = None => Key::new("kidnap_time").unit("s").above(0.0),
        /// Where the kidnapped robot is put down, `[x, y, yaw]` in the map frame.
        kidnap_pose: Option<Pose2> = None => Key::new("kidnap_pose").unit("m, m, rad"),
    }
}

/// The kidnapped-robot problem (Engelson and McDermott 1992): at `time` the robot is lifted and
/// put down at `pose`, and the odometry does not show it (its increments go on from the new pose
/// as if nothing had happened; `odom_poses` stay continuous while `true_poses` jump). The
/// controller then picks up the path at its closest point to `pose` (searched over the whole
/// path), so put the robot down on or near the path, heading along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kidnap {
    /// Time of the teleport [s], finite, > 0: the first odometry sample at or after it is taken
    /// at `pose`.
    pub time: f64,
    /// Where the robot is put down, `map_from_base`, finite.
    pub pose: Pose2,
}

/// A whole number ratio `a / b`, or an error naming `key`.
fn whole_ratio(a: f64, b: f64, key: &str, what: &str) -> Result<usize> {
    let r = a / b;
    let n = r.round();
    if n < 1.0 || (r - n).abs() > 1e-9 * r.max(1.0) {
        return Err(Error::config(
            key,
            format!("{what} must be a whole multiple of it, got ratio {r}"),
        ));
    }
    Ok(n as usize)
}

impl SimConfig {
    /// (control steps per odometry sample, odometry samples per scan); an error naming
    /// `odom_rate` or `scan_rate` when they are not whole numbers.
    pub fn steps(&self) -> Result<(usize, usize)> {
        let per_odom = whole_ratio(self.control_rate, self.odom_rate, "odom_rate", "control_rate")?;
        let per_scan = whole_ratio(self.odom_rate, self.scan_rate, "scan_rate", "odom_rate")?;
        Ok((per_odom, per_scan))
    }

    /// The laser.
    pub fn laser(&self) -> LaserConfig {
        LaserConfig {
            fov: self.laser_fov,
            beams: self.laser_beams,
            range_min: self.laser_range_min,
            range_max: self.laser_range_max,
            base_from_laser: self.base_from_laser,
            sigma: self.laser_sigma,
            p_dropout: self.laser_p_dropout,
            p_short: self.laser_p_short,
            lambda_short: self.laser_lambda_short,
        }
    }

    /// The odometry's error model.
    pub fn odometry(&self) -> OdometryNoise {
        let [alpha1, alpha2, alpha3, alpha4] = self.odom_alphas;
        OdometryNoise { alpha1, alpha2, alpha3, alpha4 }
    }

    /// The kidnapping, if any.
    pub fn kidnap(&self) -> Option<Kidnap> {
        Some(Kidnap { time: self.kidnap_time?, pose: self.kidnap_pose? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{section_from_pairs, Section};

    #[test]
    fn rate_ratios_are_checked() {
        let cfg = SimConfig { odom_rate: 30.0, ..SimConfig::default() };
        let e = cfg.validate().unwrap_err();
        assert!(matches!(e, Error::Config { ref key, .. } if key == "odom_rate"), "{e}");
        let cfg = SimConfig { scan_rate: 4.0, ..SimConfig::default() };
        assert!(matches!(cfg.validate(), Err(Error::Config { ref key, .. }) if key == "scan_rate"));
        assert_eq!(SimConfig::default().steps().unwrap(), (10, 1));
    }

    #[test]
    fn settings_come_from_keyword_pairs_and_errors_name_the_key() {
        let pairs = [
            ("laser_beams", ConfigValue::Int(361)),
            ("odom_alphas", ConfigValue::Floats(vec![0.0; 4])),
            ("kidnap_time", ConfigValue::Float(5.0)),
            ("kidnap_pose", ConfigValue::Floats(vec![1.0, 2.0, 0.5])),
        ];
        let c: SimConfig = section_from_pairs(pairs, "the simulator").unwrap();
        assert_eq!((c.laser().beams, c.odometry().alpha3), (361, 0.0));
        assert_eq!(c.kidnap(), Some(Kidnap { time: 5.0, pose: Pose2::new(1.0, 2.0, 0.5) }));
        let bad = |k: &str, v: ConfigValue| match section_from_pairs::<SimConfig, _, _>(
            [(k, v)],
            "the simulator",
        ) {
            Err(Error::Config { key, reason, .. }) => (key, reason),
            other => panic!("{k}: {other:?}"),
        };
        let (key, reason) = bad("lasr_sigma", ConfigValue::Float(0.1));
        assert!(key == "lasr_sigma" && reason.contains("`laser_sigma`"), "{reason}");
        assert_eq!(bad("laser_sigma", ConfigValue::Float(-0.1)).0, "laser_sigma");
        assert_eq!(bad("odom_alphas", ConfigValue::Floats(vec![0.1; 3])).0, "odom_alphas");
        assert_eq!(bad("kidnap_time", ConfigValue::Float(1.0)).0, "kidnap_pose");
        let nan = ConfigValue::Floats(vec![f64::NAN, 0.0, 0.0]);
        assert_eq!(bad("base_from_laser", nan).0, "base_from_laser");
        assert_eq!(bad("laser_range_min", ConfigValue::Float(9.0)).0, "laser_range_max");
        let defaults: Vec<&str> = SimConfig::keys().iter().map(|r| r.key.name).collect();
        assert_eq!(defaults.len(), 20);
        assert_eq!(SimConfig::default().values()[19], ("kidnap_pose", ConfigValue::Null));
    }
}
