//! The odometry's centre of rotation, learnt from the scans (`odom_centre_std`, ours).
//!
//! amcl takes the odometry for the motion of `base_link`'s origin. It is the motion of the
//! point the wheels turn the robot about, and where `base_link` is put elsewhere (at the laser,
//! as in logs converted from CARMEN), a turn on the spot moves `base_link` along a circle the
//! odometry does not report. The filter then trails the scans sideways through every turn: on
//! the shared intel log, 0.10 m across the heading while turning in place, the median error
//! over those scans twice the rest's.
//!
//! The centre `c` is the pose of `base_link` in the frame of the point the odometry reports
//! (translation only). With it, `base_link`'s odometry is `odom · c`, so a motion `A` of the
//! odometry is the motion `B = c⁻¹ A c` of `base_link`: `A c = c B`, whose translation is
//! `(R_A − I) c = t_B − t_A` (hand-eye calibration in the plane). Each window of
//! [`WINDOW_UPDATES`] converged updates gives one such equation, `A` from the odometry and `B`
//! from the filter's estimates. Since `(R_A − I)ᵀ(R_A − I) = 2 (1 − cos θ_A) I`, the least-squares
//! answer is a weighted mean, kept as running sums that forget at [`FORGET`] per window. The
//! declared origin is the prior, with standard deviation `odom_centre_std`: `c = S / (W + σ²/s²)`,
//! σ² the residual variance of the windows. A window the estimate lags through (the filter
//! corrects a wrong motion a share per update) under-reports the correction, so each estimate
//! lies between the centre in use and the true one; in use, the centre walks to the fixed
//! point where the estimates' motions agree with the odometry's.

use crate::geometry::Pose2;
use crate::motion::{DynMotionStep, FilterRng};

/// [`OdomCentre::about_centre`]'s step.
struct AboutCentre {
    step: Box<dyn DynMotionStep>,
    centre: Pose2,
}

impl DynMotionStep for AboutCentre {
    fn sample_slice(&self, x: &mut [f64], y: &mut [f64], yaw: &mut [f64], rng: &mut FilterRng) {
        let (cx, cy) = (self.centre.x, self.centre.y);
        // p · c⁻¹ with c = (cx, cy, 0): the position moves by −R(yaw) (cx, cy).
        for ((x, y), &yaw) in x.iter_mut().zip(y.iter_mut()).zip(yaw.iter()) {
            let (s, c) = yaw.sin_cos();
            *x -= c * cx - s * cy;
            *y -= s * cx + c * cy;
        }
        self.step.sample_slice(x, y, yaw, rng);
        for ((x, y), &yaw) in x.iter_mut().zip(y.iter_mut()).zip(yaw.iter()) {
            let (s, c) = yaw.sin_cos();
            *x += c * cx - s * cy;
            *y += s * cx + c * cy;
        }
    }
}

/// Converged updates per window (updates are ~5 cm or ~0.05 rad apart: a window turns by
/// ~0.5 rad when the robot turns).
pub const WINDOW_UPDATES: u32 = 10;
/// Windows whose odometry turns less than this [rad] say little about the centre and are
/// skipped (their weight `2(1 − cos θ)` is below 1 % of a 1 rad turn's).
pub const MIN_WINDOW_TURN: f64 = 0.1;
/// Windows whose odometry travels more than this [m] are skipped: the lever arm shows cleanly
/// only in turns on the spot; in a turn while driving, the odometry's own errors along the way
/// (scale, slip: 2 % of a 0.5 m window is 1 cm) alias into it.
pub const MAX_WINDOW_TRAVEL: f64 = 0.1;
/// The centre stays at the origin until this many windows (forgotten at [`FORGET`]) were
/// added: a few turns do not move it.
pub const MIN_WINDOWS: f64 = 20.0;
/// A window whose estimate turned more than this [rad] from the odometry's turn, or moved more
/// than [`MAX_WINDOW_MISMATCH`] [m] from its motion, is a relocalization, not a lever arm.
pub const MAX_WINDOW_TURN_MISMATCH: f64 = 0.1;
/// See [`MAX_WINDOW_TURN_MISMATCH`].
pub const MAX_WINDOW_MISMATCH: f64 = 0.5;
/// Weight each window's sums keep per later window: about the last 100 windows (1000
/// updates) count, so the centre follows its own changes to the estimates.
pub const FORGET: f64 = 0.99;
/// The centre is at most this many prior standard deviations from the declared origin.
pub const MAX_STDS: f64 = 5.0;
/// Residual variance assumed before any window [m²] (0.05 m per axis).
const PRIOR_RESIDUAL_VAR: f64 = 0.0025;

/// The learner: the centre in use, the running sums, and the window being gathered.
#[derive(Debug, Clone)]
pub struct OdomCentre {
    /// Prior variance of each coordinate [m²]; 0: learning off, the centre is the origin.
    prior_var: f64,
    centre: Pose2,
    /// Σ 2(1 − cos θ_A), forgotten at [`FORGET`].
    w: f64,
    /// Σ (R_A − I)ᵀ (t_B − t_A).
    s: [f64; 2],
    /// Σ |t_B − t_A|² and the (forgotten) count of windows, for the residual variance.
    rr: f64,
    n: f64,
    /// The window's start (raw odometry, estimate) and the updates since.
    anchor: Option<(Pose2, Pose2)>,
    count: u32,
    windows: u64,
}

impl OdomCentre {
    /// A learner with prior standard deviation `std` [m] (0: off).
    pub fn new(std: f64) -> Self {
        OdomCentre {
            prior_var: std * std,
            centre: Pose2::new(0.0, 0.0, 0.0),
            w: 0.0,
            s: [0.0; 2],
            rr: 0.0,
            n: 0.0,
            anchor: None,
            count: 0,
            windows: 0,
        }
    }

    /// The centre in use: `base_link`'s pose in the odometry's frame (yaw 0).
    pub fn centre(&self) -> Pose2 {
        self.centre
    }

    /// Windows used so far.
    pub fn windows(&self) -> u64 {
        self.windows
    }

    /// `base_link`'s motion for the odometry's motion `a`: `c⁻¹ a c`.
    pub fn base_motion(&self, a: Pose2) -> Pose2 {
        if self.is_origin() {
            return a;
        }
        self.centre.inverse() * a * self.centre
    }

    /// A motion step of the odometry's point applied to poses of `base_link`: each pose is
    /// taken to the centre (`p c⁻¹`), moved, and back (`· c`), so the motion model's noise is
    /// that of the wheels' motion; `step` itself while the centre is the origin (the same
    /// bits as without learning).
    pub fn about_centre(&self, step: Box<dyn DynMotionStep>) -> Box<dyn DynMotionStep> {
        if self.is_origin() {
            return step;
        }
        Box::new(AboutCentre { step, centre: self.centre })
    }

    fn is_origin(&self) -> bool {
        self.centre.x == 0.0 && self.centre.y == 0.0
    }

    /// Ends the window being gathered (an initialisation, a reset, an unconverged update).
    pub fn interrupt(&mut self) {
        self.anchor = None;
        self.count = 0;
    }

    /// One converged update: the raw odometry and the estimate of `base_link` after it.
    /// Returns the new centre when a window completed and moved it.
    pub fn observe(&mut self, odom: Pose2, estimate: Pose2) -> Option<Pose2> {
        if self.prior_var == 0.0 {
            return None;
        }
        let Some((o0, e0)) = self.anchor else {
            self.anchor = Some((odom, estimate));
            self.count = 0;
            return None;
        };
        self.count += 1;
        let travel = o0.between(&odom);
        if travel.x.hypot(travel.y) > MAX_WINDOW_TRAVEL {
            // Driving: the next window starts here, so windows line up with turns on the spot.
            self.anchor = Some((odom, estimate));
            self.count = 0;
            return None;
        }
        if self.count < WINDOW_UPDATES {
            return None;
        }
        self.anchor = Some((odom, estimate));
        self.count = 0;
        self.add_window(o0.between(&odom), e0.between(&estimate))
    }

    /// Adds the window with odometry motion `a` and estimated motion `b`; the new centre if it
    /// moved.
    fn add_window(&mut self, a: Pose2, b: Pose2) -> Option<Pose2> {
        let turn = a.yaw;
        let mismatch = crate::geometry::angle_diff(b.yaw, turn);
        let (rx, ry) = (b.x - a.x, b.y - a.y);
        if turn.abs() < MIN_WINDOW_TURN
            || a.x.hypot(a.y) > MAX_WINDOW_TRAVEL
            || mismatch.abs() > MAX_WINDOW_TURN_MISMATCH
            || rx.hypot(ry) > MAX_WINDOW_MISMATCH
        {
            return None;
        }
        let (s, c) = turn.sin_cos();
        // (R_A − I)ᵀ r with R_A = [[c, −s], [s, c]].
        let (mx, my) = ((c - 1.0) * rx + s * ry, -s * rx + (c - 1.0) * ry);
        self.w = FORGET * self.w + 2.0 * (1.0 - c);
        self.s = [FORGET * self.s[0] + mx, FORGET * self.s[1] + my];
        self.rr = FORGET * self.rr + rx * rx + ry * ry;
        self.n = FORGET * self.n + 1.0;
        self.windows += 1;
        let new = self.solve();
        (new != self.centre).then(|| {
            self.centre = new;
            new
        })
    }

    /// The prior-weighted least-squares centre of the sums, clamped to [`MAX_STDS`].
    fn solve(&self) -> Pose2 {
        if self.n < MIN_WINDOWS {
            return Pose2::new(0.0, 0.0, 0.0);
        }
        let (w, [sx, sy]) = (self.w, self.s);
        // The residual variance per coordinate at the least-squares answer S / W:
        // Σ|r − M c|² = Σ|r|² − 2 c·S + W |c|².
        let var = if self.n >= 2.0 && w > 0.0 {
            let ss = (sx * sx + sy * sy) / w;
            ((self.rr - ss).max(0.0) / (2.0 * self.n)).max(1e-6)
        } else {
            PRIOR_RESIDUAL_VAR
        };
        let k = 1.0 / (w + var / self.prior_var);
        let (x, y) = (sx * k, sy * k);
        let r = x.hypot(y);
        let cap = MAX_STDS * self.prior_var.sqrt();
        let f = if r > cap { cap / r } else { 1.0 };
        Pose2::new(x * f, y * f, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Windows of a robot whose odometry reports the point `c⁻¹` from `base_link`, turning by
    /// `turns`, with the estimates following `base_link` exactly.
    fn feed(l: &mut OdomCentre, c: Pose2, turns: &[f64], step: f64) -> Option<Pose2> {
        let mut odom = Pose2::new(1.0, 2.0, 0.3);
        let mut last = None;
        for (i, &turn) in turns.iter().enumerate() {
            let a = Pose2::new(step * (i % 3) as f64, 0.0, turn);
            for _ in 0..=WINDOW_UPDATES {
                let est = odom * c;
                if let Some(n) = l.observe(odom, est) {
                    last = Some(n);
                }
                odom = odom * Pose2::new(a.x / 10.0, a.y / 10.0, a.yaw / 10.0);
            }
            l.interrupt();
        }
        last
    }

    #[test]
    fn recovers_a_lever_arm_and_keeps_the_origin_without_one() {
        let turns: Vec<f64> = (0..60).map(|i| if i % 2 == 0 { 0.5 } else { -0.4 }).collect();
        let c = Pose2::new(0.15, -0.03, 0.0);
        let mut l = OdomCentre::new(0.1);
        feed(&mut l, c, &turns, 0.05);
        let got = l.centre();
        assert!((got.x - 0.15).abs() < 0.01 && (got.y + 0.03).abs() < 0.01, "{got:?}");
        let mut l = OdomCentre::new(0.1);
        feed(&mut l, Pose2::new(0.0, 0.0, 0.0), &turns, 0.05);
        assert!(l.centre().x.hypot(l.centre().y) < 1e-3, "{:?}", l.centre());
    }

    #[test]
    fn learns_nothing_when_off_or_without_turns_and_stays_within_its_cap() {
        let c = Pose2::new(0.15, 0.0, 0.0);
        let mut off = OdomCentre::new(0.0);
        assert_eq!(feed(&mut off, c, &[0.5; 20], 0.05), None);
        assert_eq!(off.centre(), Pose2::new(0.0, 0.0, 0.0));
        let mut straight = OdomCentre::new(0.1);
        assert_eq!(feed(&mut straight, c, &[0.0; 20], 0.2), None);
        assert_eq!(straight.windows(), 0);
        // A centre 2 m away is clamped to 5 prior standard deviations.
        let mut far = OdomCentre::new(0.1);
        feed(&mut far, Pose2::new(2.0, 0.0, 0.0), &[0.2; 40], 0.0);
        assert!(far.centre().x <= 0.5 + 1e-12, "{:?}", far.centre());
    }
}
