//! Objects of a world: a shape, a `modeled` flag (drawn in the localizer's map or not) and an
//! optional motion along a polyline.

use super::shapes::Shape;
use crate::error::{Error, Result};

/// How a moving object runs along its polyline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionMode {
    /// To the last waypoint and back, again and again.
    BackAndForth,
    /// Around the closed polyline (the last waypoint connects back to the first).
    Loop,
}

impl crate::config::NamedEnum for MotionMode {
    const VARIANTS: &'static [(Self, &'static [&'static str])] =
        &[(MotionMode::BackAndForth, &["back-and-forth"]), (MotionMode::Loop, &["loop"])];
}

/// A motion of an object along a polyline at constant speed. The object is translated (never
/// rotated) by `position(t) − waypoints[0]`: its shape is given as placed when its reference
/// point is at the first waypoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Polyline [m] in the map frame, at least 2 points, total length > 0.
    pub waypoints: Vec<(f64, f64)>,
    /// Speed along the polyline [m/s], finite, ≥ 0.
    pub speed: f64,
    /// Back and forth, or around a loop.
    pub mode: MotionMode,
    /// Distance along the motion [m] already travelled at time 0, finite, ≥ 0 (de-synchronises
    /// objects that share a path).
    pub start_offset: f64,
}

impl Motion {
    /// Checks the motion of object `object` (a `kind`, for the messages); errors name the field
    /// as `motion.<field>`.
    pub(super) fn validate(&self, object: usize, kind: Option<&'static str>) -> Result<()> {
        let err = |field: &str, reason: String| Error::World {
            object: Some(object),
            kind,
            field: format!("motion.{field}"),
            reason,
        };
        if self.waypoints.len() < 2 {
            return Err(err(
                "waypoints",
                format!("needs at least 2 points, got {}", self.waypoints.len()),
            ));
        }
        if let Some((i, p)) =
            self.waypoints.iter().enumerate().find(|(_, p)| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(err("waypoints", format!("point {i} is not finite: {p:?}")));
        }
        if self.length() <= 0.0 {
            return Err(err("waypoints", "the polyline has zero length".to_string()));
        }
        if !(self.speed.is_finite() && self.speed >= 0.0) {
            return Err(err("speed", format!("must be finite and >= 0, got {}", self.speed)));
        }
        if !(self.start_offset.is_finite() && self.start_offset >= 0.0) {
            return Err(err(
                "start_offset",
                format!("must be finite and >= 0, got {}", self.start_offset),
            ));
        }
        Ok(())
    }

    fn legs(&self) -> impl Iterator<Item = ((f64, f64), (f64, f64))> + '_ {
        let n = self.waypoints.len();
        let closing =
            (self.mode == MotionMode::Loop).then(|| (self.waypoints[n - 1], self.waypoints[0]));
        self.waypoints.windows(2).map(|w| (w[0], w[1])).chain(closing)
    }

    /// Length [m] of one pass (the closed loop, or the polyline one way).
    pub fn length(&self) -> f64 {
        self.legs().map(|(a, b)| (b.0 - a.0).hypot(b.1 - a.1)).sum()
    }

    /// Position [m] of the reference point at time `t` [s].
    pub fn position(&self, t: f64) -> (f64, f64) {
        let len = self.length();
        let s = self.start_offset + self.speed * t.max(0.0);
        let mut u = match self.mode {
            MotionMode::Loop => s.rem_euclid(len),
            MotionMode::BackAndForth => {
                let v = s.rem_euclid(2.0 * len);
                if v > len {
                    2.0 * len - v
                } else {
                    v
                }
            }
        };
        let mut last = self.waypoints[0];
        for (a, b) in self.legs() {
            let l = (b.0 - a.0).hypot(b.1 - a.1);
            if u <= l && l > 0.0 {
                let f = u / l;
                return (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
            }
            u -= l;
            last = b;
        }
        last
    }

    /// Translation [m] of the object at time `t` [s] relative to its shape as given.
    pub fn offset(&self, t: f64) -> (f64, f64) {
        let p = self.position(t);
        (p.0 - self.waypoints[0].0, p.1 - self.waypoints[0].1)
    }
}

/// One object of a world.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Its geometry at time 0 (map frame).
    pub shape: Shape,
    /// Whether it is drawn in the map the localizer gets.
    pub modeled: bool,
    /// `None` for a stationary object.
    pub motion: Option<Motion>,
}

impl Object {
    /// Checks object `index` of a world: its shape, then its motion; errors name the field.
    pub fn validate(&self, index: usize) -> Result<()> {
        self.shape.validate(index)?;
        match &self.motion {
            Some(m) => m.validate(index, Some(self.shape.kind())),
            None => Ok(()),
        }
    }

    /// A stationary object.
    pub fn fixed(shape: Shape, modeled: bool) -> Object {
        Object { shape, modeled, motion: None }
    }

    /// A stationary rectangle: centre [m], size [m], yaw [rad].
    pub fn rectangle(center: (f64, f64), size: (f64, f64), yaw: f64, modeled: bool) -> Object {
        Object::fixed(Shape::Rectangle { center, size, yaw }, modeled)
    }

    /// A stationary disc: centre [m], radius [m].
    pub fn circle(center: (f64, f64), radius: f64, modeled: bool) -> Object {
        Object::fixed(Shape::Circle { center, radius }, modeled)
    }

    /// A walking person: an unmodeled disc of `radius` [m] (a person seen at laser height, about
    /// 0.2 m) whose centre walks along `waypoints` [m] at `speed` [m/s] (about 1.0–1.4 m/s).
    pub fn person(waypoints: Vec<(f64, f64)>, speed: f64, mode: MotionMode, radius: f64) -> Object {
        let center = waypoints.first().copied().unwrap_or((0.0, 0.0));
        Object {
            shape: Shape::Circle { center, radius },
            modeled: false,
            motion: Some(Motion { waypoints, speed, mode, start_offset: 0.0 }),
        }
    }

    /// The same object moving along `motion`.
    pub fn moving(mut self, motion: Motion) -> Object {
        self.motion = Some(motion);
        self
    }

    /// Translation [m] at time `t` [s].
    #[inline]
    pub fn offset(&self, t: f64) -> (f64, f64) {
        self.motion.as_ref().map_or((0.0, 0.0), |m| m.offset(t))
    }
}
