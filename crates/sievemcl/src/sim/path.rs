//! Paths the robot follows, and the controller that follows them (pure pursuit).

use std::f64::consts::PI;

use super::world::World;
use crate::error::{Error, Result};
use crate::geometry::Pose2;

/// What the robot does at the end of an open path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PathMode {
    /// Stop at the last waypoint and stand still.
    Once,
    /// The path is closed (the last waypoint connects back to the first): drive around forever.
    Loop,
    /// Turn in place at each end and drive the path back, forever.
    BackAndForth,
}

impl crate::config::NamedEnum for PathMode {
    const VARIANTS: &'static [(Self, &'static [&'static str])] = &[
        (PathMode::Once, &["once"]),
        (PathMode::Loop, &["loop"]),
        (PathMode::BackAndForth, &["back-and-forth"]),
    ];
}

/// A path: a polyline in the map frame, or a fixed pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    kind: PathKind,
}

#[derive(Debug, Clone, PartialEq)]
enum PathKind {
    Stationary(Pose2),
    Polyline { points: Vec<(f64, f64)>, cum: Vec<f64>, mode: PathMode },
}

/// Number of polyline points the analytic built-in paths are sampled at (≈ 1 cm spacing).
const BUILTIN_SAMPLES: usize = 2000;

impl Path {
    /// Names of the built-in paths.
    pub const BUILTIN: [&'static str; 3] = ["figure8", "c-shape", "static"];

    /// A path through `waypoints` [m] (at least 2, consecutive points distinct). With
    /// [`PathMode::Loop`] the last point connects back to the first (do not repeat it).
    pub fn waypoints(waypoints: Vec<(f64, f64)>, mode: PathMode) -> Result<Path> {
        if waypoints.len() < 2 {
            return Err(Error::config(
                "path.waypoints",
                format!("at least 2 waypoints needed, got {}", waypoints.len()),
            ));
        }
        if let Some((i, p)) =
            waypoints.iter().enumerate().find(|(_, p)| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(Error::config(
                "path.waypoints",
                format!("waypoint {i} is not finite: {p:?}"),
            ));
        }
        let mut points = waypoints;
        if mode == PathMode::Loop {
            points.push(points[0]);
        }
        if let Some(i) = points.windows(2).position(|w| w[0] == w[1]) {
            return Err(Error::config(
                "path.waypoints",
                format!("waypoints {i} and {} coincide at {:?}", i + 1, points[i]),
            ));
        }
        let mut cum = vec![0.0];
        for w in points.windows(2) {
            let l = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            cum.push(cum[cum.len() - 1] + l);
        }
        Ok(Path { kind: PathKind::Polyline { points, cum, mode } })
    }

    /// Standing still at `pose` (for the paper's peak analysis: a fixed robot, people walking).
    pub fn stationary(pose: Pose2) -> Result<Path> {
        if !pose.is_finite() {
            return Err(Error::config("path.pose", format!("must be finite, got {pose:?}")));
        }
        Ok(Path { kind: PathKind::Stationary(pose) })
    }

    /// A built-in path for `world`:
    /// - `figure8` (paper rooms only): the lemniscate of Gerono `x = 5 + 3.2·sin u`,
    ///   `y = 3.5 + 1.3·sin 2u` [m] around the two modeled obstacles, crossing itself at the room
    ///   centre (5, 3.5), driven in a loop (≈ 17.8 m per lap; smallest radius of curvature ≈ 0.75 m, at the lobes' shoulders);
    /// - `c-shape` (paper rooms only): from (8.5, 5.8) left to (2.5, 5.8), a quarter circle of
    ///   radius 1 m down to (1.5, 4.8), down to (1.5, 2.2), a quarter circle to (2.5, 1.2), right to
    ///   (8.5, 1.2) (≈ 17.7 m), driven back and forth;
    /// - `static`: standing still at the world's home pose (see [`World::with_home`]).
    pub fn builtin(name: &str, world: &World) -> Result<Path> {
        let paper_only = |p: &str| -> Result<()> {
            if world.is_paper_room() {
                Ok(())
            } else {
                Err(Error::config(
                    "path",
                    format!(
                        "the built-in path `{p}` is defined for the paper's room only, not for \
                         world `{}`; give waypoints instead",
                        world.name()
                    ),
                ))
            }
        };
        match name {
            "figure8" => {
                paper_only(name)?;
                let pts = (0..BUILTIN_SAMPLES)
                    .map(|i| {
                        let u = 2.0 * PI * i as f64 / BUILTIN_SAMPLES as f64;
                        (5.0 + 3.2 * u.sin(), 3.5 + 1.3 * (2.0 * u).sin())
                    })
                    .collect();
                Path::waypoints(pts, PathMode::Loop)
            }
            "c-shape" => {
                paper_only(name)?;
                let mut pts = Vec::new();
                let line = |pts: &mut Vec<(f64, f64)>, a: (f64, f64), b: (f64, f64), n: usize| {
                    for i in 0..n {
                        let f = i as f64 / n as f64;
                        pts.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                    }
                };
                let arc = |pts: &mut Vec<(f64, f64)>, c: (f64, f64), a0: f64, a1: f64, n: usize| {
                    for i in 0..n {
                        let a = a0 + (a1 - a0) * i as f64 / n as f64;
                        pts.push((c.0 + a.cos(), c.1 + a.sin()));
                    }
                };
                line(&mut pts, (8.5, 5.8), (2.5, 5.8), 600);
                arc(&mut pts, (2.5, 4.8), PI / 2.0, PI, 160);
                line(&mut pts, (1.5, 4.8), (1.5, 2.2), 260);
                arc(&mut pts, (2.5, 2.2), PI, 1.5 * PI, 160);
                line(&mut pts, (2.5, 1.2), (8.5, 1.2), 600);
                pts.push((8.5, 1.2));
                Path::waypoints(pts, PathMode::BackAndForth)
            }
            "static" => {
                let home = world.home().ok_or_else(|| {
                    Error::config(
                        "path",
                        format!("world `{}` has no home pose for the `static` path", world.name()),
                    )
                })?;
                Path::stationary(home)
            }
            _ => Err(Error::config(
                "path",
                format!("unknown built-in path `{name}`; expected one of {:?}", Path::BUILTIN),
            )),
        }
    }

    /// The pose the robot starts at: the first waypoint, facing along the first segment.
    pub fn start_pose(&self) -> Pose2 {
        match &self.kind {
            PathKind::Stationary(p) => *p,
            PathKind::Polyline { points, .. } => {
                let (a, b) = (points[0], points[1]);
                Pose2::new(a.0, a.1, (b.1 - a.1).atan2(b.0 - a.0))
            }
        }
    }

    /// The polyline points [m] (a loop repeats its first point at the end); empty when stationary.
    pub fn points(&self) -> &[(f64, f64)] {
        match &self.kind {
            PathKind::Stationary(_) => &[],
            PathKind::Polyline { points, .. } => points,
        }
    }

    /// The end behaviour (`None` when stationary).
    pub fn mode(&self) -> Option<PathMode> {
        match &self.kind {
            PathKind::Stationary(_) => None,
            PathKind::Polyline { mode, .. } => Some(*mode),
        }
    }

    /// Length [m] of the polyline (0 when stationary).
    pub fn length(&self) -> f64 {
        match &self.kind {
            PathKind::Stationary(_) => 0.0,
            PathKind::Polyline { cum, .. } => cum[cum.len() - 1],
        }
    }

    /// The point [m] at arc length `s` [m] (clamped to the path).
    fn point_at(&self, s: f64) -> (f64, f64) {
        match &self.kind {
            PathKind::Stationary(p) => (p.x, p.y),
            PathKind::Polyline { points, cum, .. } => {
                let s = s.clamp(0.0, cum[cum.len() - 1]);
                let i = cum.partition_point(|&c| c <= s).clamp(1, cum.len() - 1) - 1;
                let l = cum[i + 1] - cum[i];
                let f = if l > 0.0 { (s - cum[i]) / l } else { 0.0 };
                let (a, b) = (points[i], points[i + 1]);
                (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
            }
        }
    }

    /// The closest point of the path to `(x, y)` searching arc lengths in `[lo, hi]` [m]: its arc
    /// length and distance [m].
    fn closest_in(&self, x: f64, y: f64, lo: f64, hi: f64) -> (f64, f64) {
        let PathKind::Polyline { points, cum, .. } = &self.kind else {
            return (0.0, 0.0);
        };
        let n = cum.len();
        let i0 = cum.partition_point(|&c| c < lo).saturating_sub(1);
        let i1 = cum.partition_point(|&c| c <= hi).min(n - 1);
        let mut best = (0.0, f64::INFINITY);
        for i in i0..i1.max(i0 + 1).min(n - 1) {
            let (a, b) = (points[i], points[i + 1]);
            let (ex, ey) = (b.0 - a.0, b.1 - a.1);
            let l2 = ex * ex + ey * ey;
            let u = (((x - a.0) * ex + (y - a.1) * ey) / l2).clamp(0.0, 1.0);
            let d = (x - a.0 - u * ex).hypot(y - a.1 - u * ey);
            if d < best.1 {
                best = (cum[i] + u * l2.sqrt(), d);
            }
        }
        best
    }

    /// Distance [m] from a point to the path (the whole polyline; the pose for a stationary path).
    pub fn distance_to(&self, x: f64, y: f64) -> f64 {
        match &self.kind {
            PathKind::Stationary(p) => (x - p.x).hypot(y - p.y),
            PathKind::Polyline { .. } => self.closest_in(x, y, 0.0, f64::INFINITY).1,
        }
    }
}

/// Settings of the path-following controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ControllerConfig {
    pub speed: f64,
    pub max_angular_speed: f64,
    pub lookahead: f64,
}

/// Pure pursuit (Coulter 1992) along the path: the robot steers on the circular arc through the
/// path point one lookahead distance further along the path than its closest point. On a circular
/// path driven from on the path this arc *is* the path, so the steady tracking error on curves is
/// zero up to the integration step. The closest point is searched only in a window just around the
/// previous one, so the robot does not jump branches where a path crosses itself.
#[derive(Debug, Clone)]
pub(crate) struct Controller {
    cfg: ControllerConfig,
    /// Arc length of the closest point [m].
    s: f64,
    /// +1 forwards along the polyline, −1 backwards.
    dir: f64,
    /// Turning in place towards the new direction (back-and-forth ends).
    turning: bool,
    done: bool,
}

/// Heading error [rad] under which an in-place turn ends.
const TURN_DONE: f64 = 0.02;

impl Controller {
    pub(crate) fn new(cfg: ControllerConfig) -> Controller {
        Controller { cfg, s: 0.0, dir: 1.0, turning: false, done: false }
    }

    /// Picks the path up again from `pose` after a teleport: the closest point over the whole
    /// path, forwards, no turn in progress.
    pub(crate) fn reacquire(&mut self, path: &Path, pose: &Pose2) {
        self.s = path.closest_in(pose.x, pose.y, 0.0, path.length()).0;
        self.dir = 1.0;
        self.turning = false;
        self.done = false;
    }

    /// The command `(v [m/s], ω [rad/s])` for the robot at `pose`.
    pub(crate) fn command(&mut self, path: &Path, pose: &Pose2) -> (f64, f64) {
        let PathKind::Polyline { mode, .. } = &path.kind else {
            return (0.0, 0.0);
        };
        if self.done {
            return (0.0, 0.0);
        }
        let len = path.length();
        let la = self.cfg.lookahead;
        // Track the closest point in a window around the previous one.
        let (lo, hi) = (self.s - 0.5 * la, self.s + 2.0 * la);
        let (s, _) = path.closest_in(pose.x, pose.y, lo.max(0.0), hi.min(len));
        self.s = s;
        if *mode == PathMode::Loop && self.s >= len - 1e-9 {
            self.s -= len;
        }
        let end = if self.dir > 0.0 { len } else { 0.0 };
        let (ex, ey) = path.point_at(end);
        let at_end = *mode != PathMode::Loop
            && ((self.dir > 0.0 && self.s >= len - 1e-6)
                || (self.dir < 0.0 && self.s <= 1e-6)
                || (ex - pose.x).hypot(ey - pose.y) < 0.5 * self.cfg.speed * 0.02);
        if at_end && !self.turning {
            match mode {
                PathMode::Once => {
                    self.done = true;
                    return (0.0, 0.0);
                }
                PathMode::BackAndForth => {
                    self.dir = -self.dir;
                    self.turning = true;
                }
                PathMode::Loop => {}
            }
        }
        let target_s = self.s + self.dir * la;
        let (tx, ty) = match mode {
            PathMode::Loop => path.point_at(target_s.rem_euclid(len)),
            _ => path.point_at(target_s),
        };
        let (s_, c_) = pose.yaw.sin_cos();
        let (dx, dy) = (tx - pose.x, ty - pose.y);
        let (lx, ly) = (c_ * dx + s_ * dy, -s_ * dx + c_ * dy);
        let alpha = ly.atan2(lx);
        let w_max = self.cfg.max_angular_speed;
        if self.turning {
            if alpha.abs() < TURN_DONE {
                self.turning = false;
            } else {
                return (0.0, (4.0 * alpha).clamp(-w_max, w_max));
            }
        }
        if alpha.abs() > PI / 2.0 {
            // Target behind: turn in place first.
            return (0.0, w_max.copysign(alpha));
        }
        let d2 = lx * lx + ly * ly;
        if d2 < 1e-12 {
            return (0.0, 0.0);
        }
        let kappa = 2.0 * ly / d2;
        let mut v = self.cfg.speed;
        // Near the end of an open path slow down so as to stop on the last point.
        if *mode != PathMode::Loop {
            let remaining = if self.dir > 0.0 { len - self.s } else { self.s };
            v = v.min(remaining.max(0.0) / 0.2 + 0.05).min(self.cfg.speed);
        }
        let mut w = v * kappa;
        if w.abs() > w_max {
            w = w_max.copysign(w);
            v = w_max / kappa.abs();
        }
        (v, w)
    }
}
