//! Vector geometry of the simulator: shapes as the user describes them, the primitives they compile
//! to (segments and circles), exact ray intersection and point queries.
//!
//! Every shape is a closed solid: a ray hits it at its **first contact** with the closed set, so a
//! ray that grazes a corner or runs along an edge hits at the first point it touches, and a ray
//! tangent to a circle hits at the tangent point.

use crate::error::{Error, Result};

/// Relative tolerance on the segment parameter `s ∈ [0, 1]`, so that a ray through a vertex shared
/// by two edges cannot slip between them by rounding.
const SEGMENT_PARAM_EPS: f64 = 1e-9;

/// A shape of a world object, in the map frame [m], as placed at time 0.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A rectangle of `size = (length along its own x, width along its own y)` [m], both > 0,
    /// centred at `center` and rotated by `yaw` [rad] counter-clockwise.
    Rectangle {
        /// Centre [m].
        center: (f64, f64),
        /// Side lengths [m], > 0.
        size: (f64, f64),
        /// Rotation [rad].
        yaw: f64,
    },
    /// A simple polygon (no self-intersection), at least 3 vertices, either orientation.
    Polygon {
        /// Vertices [m], in order; the last connects back to the first.
        points: Vec<(f64, f64)>,
    },
    /// A disc.
    Circle {
        /// Centre [m].
        center: (f64, f64),
        /// Radius [m], > 0.
        radius: f64,
    },
    /// A polyline of thick walls: each segment becomes a rectangle of `thickness` [m] (> 0)
    /// centred on it, with square caps (extended by `thickness / 2` at both ends) so that the
    /// joints of a polyline are closed.
    Wall {
        /// The wall's centre line [m], at least 2 points, consecutive points distinct.
        points: Vec<(f64, f64)>,
        /// Wall thickness [m], > 0.
        thickness: f64,
    },
}

/// Why `x`, not finite and > 0, is refused.
fn positive(x: f64) -> String {
    if x.is_finite() {
        format!("must be > 0, got {x}")
    } else {
        format!("must be finite, got {x}")
    }
}

impl Shape {
    /// The shape's `type` in a world file: `rectangle`, `circle`, `polygon` or `wall`.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Rectangle { .. } => "rectangle",
            Shape::Circle { .. } => "circle",
            Shape::Polygon { .. } => "polygon",
            Shape::Wall { .. } => "wall",
        }
    }

    /// The shape's reference point [m]: the centre of a rectangle or circle, the vertex mean of a
    /// polygon or wall. Object positions in a [`super::SimLog`] are this point.
    pub fn reference_point(&self) -> (f64, f64) {
        match self {
            Shape::Rectangle { center, .. } | Shape::Circle { center, .. } => *center,
            Shape::Polygon { points } | Shape::Wall { points, .. } => {
                let n = points.len().max(1) as f64;
                let (sx, sy) = points.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
                (sx / n, sy / n)
            }
        }
    }

    /// Validates the shape; errors name the field (`object` is the object index for the message).
    pub(crate) fn validate(&self, object: usize) -> Result<()> {
        let err = |field: &str, reason: String| Error::World {
            object: Some(object),
            kind: Some(self.kind()),
            field: field.to_string(),
            reason,
        };
        let finite_pt = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
        // At least `min` points, all finite.
        let check_points = |points: &[(f64, f64)], min: usize| {
            if points.len() < min {
                let got = points.len();
                return Err(err("points", format!("needs at least {min} points, got {got}")));
            }
            match points.iter().enumerate().find(|(_, p)| !finite_pt(p)) {
                Some((i, p)) => Err(err("points", format!("point {i} is not finite: {p:?}"))),
                None => Ok(()),
            }
        };
        match self {
            Shape::Rectangle { center, size, yaw } => {
                if !finite_pt(center) {
                    return Err(err("center", format!("must be finite, got {center:?}")));
                }
                if !(size.0.is_finite() && size.1.is_finite()) {
                    return Err(err("size", format!("must be finite, got {size:?}")));
                }
                if !(size.0 > 0.0 && size.1 > 0.0) {
                    return Err(err("size", format!("both sides must be > 0, got {size:?}")));
                }
                if !yaw.is_finite() {
                    return Err(err("yaw", format!("must be finite, got {yaw}")));
                }
            }
            Shape::Circle { center, radius } => {
                if !finite_pt(center) {
                    return Err(err("center", format!("must be finite, got {center:?}")));
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(err("radius", positive(*radius)));
                }
            }
            Shape::Polygon { points } => {
                check_points(points, 3)?;
                if polygon_area(points).abs() < 1e-12 {
                    return Err(err("points", "the polygon has zero area".to_string()));
                }
                if let Some((i, j)) = first_self_intersection(points) {
                    return Err(err(
                        "points",
                        format!("the polygon is not simple: edge {i} crosses edge {j}"),
                    ));
                }
            }
            Shape::Wall { points, thickness } => {
                check_points(points, 2)?;
                if let Some(i) = points.windows(2).position(|w| w[0] == w[1]) {
                    return Err(err(
                        "points",
                        format!("points {i} and {} coincide: {:?}", i + 1, points[i]),
                    ));
                }
                if !(thickness.is_finite() && *thickness > 0.0) {
                    return Err(err("thickness", positive(*thickness)));
                }
            }
        }
        Ok(())
    }

    /// The solids the shape is made of (a wall gives one rectangle per segment).
    pub(crate) fn solids(&self) -> Vec<Solid> {
        match self {
            Shape::Rectangle { center, size, yaw } => {
                vec![Solid::polygon(rectangle_corners(*center, *size, *yaw))]
            }
            Shape::Polygon { points } => vec![Solid::polygon(points.clone())],
            Shape::Circle { center, radius } => {
                vec![Solid::Circle { cx: center.0, cy: center.1, r: *radius }]
            }
            Shape::Wall { points, thickness } => points
                .windows(2)
                .map(|w| {
                    let (a, b) = (w[0], w[1]);
                    let len = (b.0 - a.0).hypot(b.1 - a.1);
                    let center = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
                    let yaw = (b.1 - a.1).atan2(b.0 - a.0);
                    Solid::polygon(rectangle_corners(center, (len + thickness, *thickness), yaw))
                })
                .collect(),
        }
    }
}

/// The corners of a rotated rectangle, counter-clockwise.
pub(crate) fn rectangle_corners(center: (f64, f64), size: (f64, f64), yaw: f64) -> Vec<(f64, f64)> {
    let (s, c) = yaw.sin_cos();
    let (hx, hy) = (size.0 / 2.0, size.1 / 2.0);
    [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        .iter()
        .map(|&(x, y)| (center.0 + c * x - s * y, center.1 + s * x + c * y))
        .collect()
}

/// Signed area [m²] (positive for counter-clockwise vertices).
pub(crate) fn polygon_area(points: &[(f64, f64)]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
        / 2.0
}

/// The first pair of non-adjacent polygon edges that intersect, if any (O(n²), construction only).
fn first_self_intersection(points: &[(f64, f64)]) -> Option<(usize, usize)> {
    let n = points.len();
    for i in 0..n {
        for j in (i + 1)..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                continue;
            }
            let (a, b) = (points[i], points[(i + 1) % n]);
            let (c, d) = (points[j], points[(j + 1) % n]);
            if segments_intersect(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

fn cross(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

/// Whether closed segments `ab` and `cd` share a point.
fn segments_intersect(a: (f64, f64), b: (f64, f64), c: (f64, f64), d: (f64, f64)) -> bool {
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: (f64, f64), q: (f64, f64), r: (f64, f64)| {
        r.0 >= p.0.min(q.0) && r.0 <= p.0.max(q.0) && r.1 >= p.1.min(q.1) && r.1 <= p.1.max(q.1)
    };
    (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// A segment primitive [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Segment {
    pub ax: f64,
    pub ay: f64,
    pub bx: f64,
    pub by: f64,
}

/// A circle primitive [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Circle {
    pub cx: f64,
    pub cy: f64,
    pub r: f64,
}

/// Distance `t ≥ 0` [m] along the ray `o + t·(dx, dy)` (unit direction) to the closed segment, or
/// `None` if it misses. A ray parallel to the segment never hits it: a collinear graze is caught
/// by the neighbouring edges of the solid at the shared vertex.
#[inline]
pub(crate) fn ray_segment(ox: f64, oy: f64, dx: f64, dy: f64, s: &Segment) -> Option<f64> {
    let ex = s.bx - s.ax;
    let ey = s.by - s.ay;
    let denom = dx * ey - dy * ex;
    if denom == 0.0 {
        return None;
    }
    let wx = s.ax - ox;
    let wy = s.ay - oy;
    let t = (wx * ey - wy * ex) / denom;
    let u = (wx * dy - wy * dx) / denom;
    if t >= 0.0 && (-SEGMENT_PARAM_EPS..=1.0 + SEGMENT_PARAM_EPS).contains(&u) {
        Some(t)
    } else {
        None
    }
}

/// Distance `t ≥ 0` [m] along the ray to the first contact with the closed disc, or `None`.
/// From inside the disc it returns 0 (the origin is in contact).
#[inline]
pub(crate) fn ray_circle(ox: f64, oy: f64, dx: f64, dy: f64, c: &Circle) -> Option<f64> {
    let mx = ox - c.cx;
    let my = oy - c.cy;
    let cc = mx * mx + my * my - c.r * c.r;
    if cc <= 0.0 {
        return Some(0.0);
    }
    let b = mx * dx + my * dy;
    if b > 0.0 {
        return None; // outside and pointing away
    }
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    Some((-b - disc.sqrt()).max(0.0))
}

/// Distance [m] from a point to a segment.
pub(crate) fn point_segment_distance(px: f64, py: f64, s: &Segment) -> f64 {
    let ex = s.bx - s.ax;
    let ey = s.by - s.ay;
    let len2 = ex * ex + ey * ey;
    let u = if len2 > 0.0 {
        (((px - s.ax) * ex + (py - s.ay) * ey) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - s.ax - u * ex).hypot(py - s.ay - u * ey)
}

/// A compiled closed solid.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Solid {
    /// A simple polygon with its axis-aligned bounding box `(xmin, ymin, xmax, ymax)`.
    Polygon { points: Vec<(f64, f64)>, bbox: (f64, f64, f64, f64) },
    /// A disc.
    Circle { cx: f64, cy: f64, r: f64 },
}

impl Solid {
    pub(crate) fn polygon(points: Vec<(f64, f64)>) -> Solid {
        let bbox = points
            .iter()
            .fold((f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY), |b, p| {
                (b.0.min(p.0), b.1.min(p.1), b.2.max(p.0), b.3.max(p.1))
            });
        Solid::Polygon { points, bbox }
    }

    /// Axis-aligned bounding box `(xmin, ymin, xmax, ymax)` [m].
    pub(crate) fn bbox(&self) -> (f64, f64, f64, f64) {
        match self {
            Solid::Polygon { bbox, .. } => *bbox,
            Solid::Circle { cx, cy, r } => (cx - r, cy - r, cx + r, cy + r),
        }
    }

    /// The edges of a polygon (none for a circle).
    pub(crate) fn segments(&self) -> Vec<Segment> {
        match self {
            Solid::Polygon { points, .. } => {
                let n = points.len();
                (0..n)
                    .map(|i| {
                        let (a, b) = (points[i], points[(i + 1) % n]);
                        Segment { ax: a.0, ay: a.1, bx: b.0, by: b.1 }
                    })
                    .collect()
            }
            Solid::Circle { .. } => Vec::new(),
        }
    }

    /// Whether the point is strictly inside (crossing-number test for polygons; boundary points
    /// may go either way, which is why clearance checks use [`Self::distance`] as well).
    pub(crate) fn contains(&self, px: f64, py: f64) -> bool {
        match self {
            Solid::Circle { cx, cy, r } => (px - cx).hypot(py - cy) < *r,
            Solid::Polygon { points, bbox } => {
                if px < bbox.0 || px > bbox.2 || py < bbox.1 || py > bbox.3 {
                    return false;
                }
                let n = points.len();
                let mut inside = false;
                let mut j = n - 1;
                for i in 0..n {
                    let (xi, yi) = points[i];
                    let (xj, yj) = points[j];
                    if (yi > py) != (yj > py) && px < (xj - xi) * (py - yi) / (yj - yi) + xi {
                        inside = !inside;
                    }
                    j = i;
                }
                inside
            }
        }
    }

    /// Distance [m] from the point to the solid, 0 inside.
    pub(crate) fn distance(&self, px: f64, py: f64) -> f64 {
        match self {
            Solid::Circle { cx, cy, r } => ((px - cx).hypot(py - cy) - r).max(0.0),
            Solid::Polygon { .. } => {
                if self.contains(px, py) {
                    return 0.0;
                }
                self.segments()
                    .iter()
                    .map(|s| point_segment_distance(px, py, s))
                    .fold(f64::INFINITY, f64::min)
            }
        }
    }

    /// First contact distance along a ray (see [`ray_segment`], [`ray_circle`]).
    pub(crate) fn ray(&self, ox: f64, oy: f64, dx: f64, dy: f64) -> Option<f64> {
        match self {
            Solid::Circle { cx, cy, r } => {
                ray_circle(ox, oy, dx, dy, &Circle { cx: *cx, cy: *cy, r: *r })
            }
            Solid::Polygon { points, .. } => {
                // Edges walked in place: this runs per beam for moving objects (no allocation).
                let n = points.len();
                let mut best: Option<f64> = None;
                for i in 0..n {
                    let (a, b) = (points[i], points[(i + 1) % n]);
                    let seg = Segment { ax: a.0, ay: a.1, bx: b.0, by: b.1 };
                    if let Some(t) = ray_segment(ox, oy, dx, dy, &seg) {
                        best = Some(best.map_or(t, |b| b.min(t)));
                    }
                }
                best
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_hits_by_hand() {
        // Vertical segment x = 2, y ∈ [-1, 1]; ray from origin along +x hits at t = 2.
        let s = Segment { ax: 2.0, ay: -1.0, bx: 2.0, by: 1.0 };
        assert_eq!(ray_segment(0.0, 0.0, 1.0, 0.0, &s), Some(2.0));
        // Away from it: no hit.
        assert_eq!(ray_segment(0.0, 0.0, -1.0, 0.0, &s), None);
        // Through the end point (2, 1) at 45°: t = 2·√2.
        let d = std::f64::consts::FRAC_1_SQRT_2;
        let t = ray_segment(0.0, -1.0, d, d, &s).unwrap();
        assert!((t - 2.0 * 2f64.sqrt()).abs() < 1e-12);
        // Parallel: no hit.
        assert_eq!(ray_segment(0.0, 0.0, 0.0, 1.0, &s), None);
    }

    #[test]
    fn circle_hits_by_hand() {
        let c = Circle { cx: 5.0, cy: 0.0, r: 1.0 };
        assert_eq!(ray_circle(0.0, 0.0, 1.0, 0.0, &c), Some(4.0));
        // Tangent ray y = 1 touches at (5, 1): t = 5.
        assert_eq!(ray_circle(0.0, 1.0, 1.0, 0.0, &c), Some(5.0));
        assert_eq!(ray_circle(0.0, 1.0 + 1e-9, 1.0, 0.0, &c), None);
        assert_eq!(ray_circle(0.0, 0.0, -1.0, 0.0, &c), None);
    }

    #[test]
    fn polygon_validation() {
        let bowtie =
            Shape::Polygon { points: vec![(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 1.0)] };
        let e = bowtie.validate(3).unwrap_err();
        assert!(e.to_string().contains("object 3") && e.to_string().contains("not simple"), "{e}");
        let flat = Shape::Polygon { points: vec![(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)] };
        assert!(flat.validate(0).is_err());
        let r = Shape::Rectangle { center: (0.0, 0.0), size: (1.0, -1.0), yaw: 0.0 };
        assert!(matches!(r.validate(1), Err(Error::World { ref field, .. }) if field == "size"));
    }

    #[test]
    fn contains_and_distance() {
        let sq = Solid::polygon(rectangle_corners((0.0, 0.0), (2.0, 2.0), 0.0));
        assert!(sq.contains(0.5, 0.5) && !sq.contains(1.5, 0.0));
        assert_eq!(sq.distance(0.0, 0.0), 0.0);
        assert!((sq.distance(3.0, 0.0) - 2.0).abs() < 1e-12);
        assert!((sq.distance(2.0, 2.0) - 2f64.sqrt()).abs() < 1e-12);
    }
}
