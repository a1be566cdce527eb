//! A world at one time: exact ray casting against the vector geometry and clearance checks.

use super::world::World;
use crate::error::{Error, Result};

impl World {
    /// The world at time `t` [s]: moving objects placed, ready for ray casting.
    pub fn at(&self, t: f64) -> WorldAt<'_> {
        let offsets = self.moving.iter().map(|m| self.objects[m.object].offset(t)).collect();
        WorldAt { world: self, offsets }
    }
}

/// A world at one instant: what the laser sees and what the robot would collide with.
#[derive(Debug, Clone)]
pub struct WorldAt<'w> {
    pub(super) world: &'w World,
    pub(super) offsets: Vec<(f64, f64)>,
}

/// What a point lies inside of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Occupant {
    /// Object number `i` of [`World::objects`].
    Object(usize),
    /// An occupied cell of the base grid.
    BaseGrid,
}

impl WorldAt<'_> {
    /// Range [m] from the map-frame point `(x, y)` along heading `theta` [rad] to the first
    /// contact with any object, or `None` if nothing is within `max_range` [m]. Exact (vector
    /// geometry at continuous positions). Meaningless from inside an object: check
    /// [`occupant`](Self::occupant) or use [`ray`](Self::ray).
    pub fn cast(&self, x: f64, y: f64, theta: f64, max_range: f64) -> Option<f64> {
        let (dy, dx) = theta.sin_cos();
        let mut best = self.world.static_index.ray(x, y, dx, dy, max_range);
        for (m, &(ox, oy)) in self.world.moving.iter().zip(&self.offsets) {
            // In the body's own placement the ray starts at (x, y) − offset.
            let (lx, ly) = (x - ox, y - oy);
            let (bx, by, br) = m.bound;
            let (mx, my) = (lx - bx, ly - by);
            let along = mx * dx + my * dy;
            let limit = best.unwrap_or(max_range);
            // Prune: the bounding circle is behind, off the ray, or beyond the best hit.
            if (along > br && mx * mx + my * my > br * br)
                || (mx * dy - my * dx).abs() > br
                || -along - br > limit
            {
                continue;
            }
            for s in &m.solids {
                if let Some(t) = s.ray(lx, ly, dx, dy) {
                    if t <= limit && best.is_none_or(|b| t < b) {
                        best = Some(t);
                    }
                }
            }
        }
        best
    }

    /// Like [`cast`](Self::cast), but an origin inside (or on) an object is an error naming it.
    pub fn ray(&self, x: f64, y: f64, theta: f64, max_range: f64) -> Result<Option<f64>> {
        if let Some(o) = self.occupant(x, y) {
            return Err(inside_error(o, x, y));
        }
        Ok(self.cast(x, y, theta, max_range))
    }

    /// [`ray`](Self::ray) from every point `(x[k], y[k])` along `theta[k]` [rad]: the range
    /// [m], NaN where nothing is hit within `max_range` (finite, > 0). Errors: slices of unequal
    /// length or a bad `max_range` ([`Error::InvalidArgument`]), an origin inside an object.
    pub fn rays(&self, x: &[f64], y: &[f64], theta: &[f64], max_range: f64) -> Result<Vec<f64>> {
        if x.len() != y.len() || x.len() != theta.len() {
            return Err(Error::arg("x, y, theta", "must have the same length"));
        }
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(Error::arg(
                "max_range",
                format!("must be finite and > 0, got {max_range}"),
            ));
        }
        (0..x.len())
            .map(|k| Ok(self.ray(x[k], y[k], theta[k], max_range)?.unwrap_or(f64::NAN)))
            .collect()
    }

    /// The object the point lies inside, if any.
    pub fn occupant(&self, x: f64, y: f64) -> Option<Occupant> {
        for (i, s) in &self.world.static_solids {
            if s.contains(x, y) {
                return Some(Occupant::Object(*i));
            }
        }
        for (m, &(ox, oy)) in self.world.moving.iter().zip(&self.offsets) {
            if m.solids.iter().any(|s| s.contains(x - ox, y - oy)) {
                return Some(Occupant::Object(m.object));
            }
        }
        if self.world.base.as_ref().is_some_and(|b| b.contains(x, y)) {
            return Some(Occupant::BaseGrid);
        }
        None
    }

    /// The nearest object closer than `radius` [m] (≥ 0) to the point, with its distance [m];
    /// `None` when the disc of that radius is clear.
    pub fn intrusion(&self, x: f64, y: f64, radius: f64) -> Option<(Occupant, f64)> {
        if let Some(o) = self.occupant(x, y) {
            return Some((o, 0.0));
        }
        let mut best: Option<(Occupant, f64)> = None;
        let mut consider = |o: Occupant, d: f64| {
            if d < radius && best.is_none_or(|b| d < b.1) {
                best = Some((o, d));
            }
        };
        for (i, s) in &self.world.static_solids {
            let b = s.bbox();
            if x + radius < b.0 || x - radius > b.2 || y + radius < b.1 || y - radius > b.3 {
                continue;
            }
            consider(Occupant::Object(*i), s.distance(x, y));
        }
        for (m, &(ox, oy)) in self.world.moving.iter().zip(&self.offsets) {
            for s in &m.solids {
                consider(Occupant::Object(m.object), s.distance(x - ox, y - oy));
            }
        }
        if let Some(b) = &self.world.base {
            if let Some(d) = b.distance_within(x, y, radius) {
                consider(Occupant::BaseGrid, d);
            }
        }
        best
    }

    /// Reference point [m] of every object at this time (index order of [`World::objects`]).
    pub fn object_positions(&self) -> Vec<(f64, f64)> {
        let mut k = 0;
        self.world
            .objects
            .iter()
            .map(|o| {
                let (x, y) = o.shape.reference_point();
                if o.motion.is_some() {
                    let (ox, oy) = self.offsets[k];
                    k += 1;
                    (x + ox, y + oy)
                } else {
                    (x, y)
                }
            })
            .collect()
    }

    /// Brute-force cast over every primitive (no bin index): the reference the index is checked
    /// against in the tests.
    #[doc(hidden)]
    pub fn cast_brute_force(&self, x: f64, y: f64, theta: f64, max_range: f64) -> Option<f64> {
        let (dy, dx) = theta.sin_cos();
        let mut best: Option<f64> = None;
        let mut take = |t: Option<f64>| {
            if let Some(t) = t {
                if t <= max_range && best.is_none_or(|b| t < b) {
                    best = Some(t);
                }
            }
        };
        for p in self.world.static_index.primitives() {
            take(p.ray(x, y, dx, dy));
        }
        for (m, &(ox, oy)) in self.world.moving.iter().zip(&self.offsets) {
            for s in &m.solids {
                take(s.ray(x - ox, y - oy, dx, dy));
            }
        }
        best
    }
}

pub(crate) fn inside_error(o: Occupant, x: f64, y: f64) -> Error {
    match o {
        Occupant::Object(i) => Error::world(
            Some(i),
            "shape",
            format!("the point ({x:.3}, {y:.3}) lies inside this object"),
        ),
        Occupant::BaseGrid => Error::world(
            None,
            "base_map",
            format!("the point ({x:.3}, {y:.3}) lies inside an occupied cell"),
        ),
    }
}
