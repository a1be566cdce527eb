//! A world: its objects and base map compiled for ray casting (a bin index of the static
//! primitives and the moving bodies). The built-in worlds are in `builtin.rs`, rasterising into
//! the localizer's map in `raster.rs`, the state at a time (ray casting, clearance) in `at.rs`.

use std::sync::Arc;

use super::index::{BinIndex, Primitive};
use super::object::Object;
use super::shapes::{Circle, Solid};
use super::squares::GridSquares;
use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::map::OccupancyGrid;

/// A moving object compiled for casting in its own (time-0) placement.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct MovingBody {
    pub(super) object: usize,
    pub(super) solids: Vec<Solid>,
    /// Bounding circle of the solids at time 0: centre and radius [m].
    pub(super) bound: (f64, f64, f64),
}

/// A simulated world: objects and, optionally, the occupied cells of a base map as exact squares.
///
/// Built once (validated, compiled into a bin index of static primitives); then
/// [`at`](World::at) gives its state at a time for ray casting and clearance checks.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    pub(super) name: String,
    pub(super) objects: Vec<Object>,
    pub(super) base: Option<GridSquares>,
    pub(super) interior_point: Option<(f64, f64)>,
    pub(super) home: Option<Pose2>,
    // Compiled.
    pub(super) static_index: BinIndex,
    pub(super) static_solids: Vec<(usize, Solid)>,
    pub(super) moving: Vec<MovingBody>,
}

impl World {
    /// Names of the built-in worlds.
    pub const BUILTIN: [&'static str; 4] =
        ["paper-empty", "paper-static", "paper-moving", "paper-person"];

    /// A world of `objects`, validated (errors name the object index and the field).
    pub fn new(name: impl Into<String>, objects: Vec<Object>) -> Result<World> {
        Self::build(name.into(), objects, None)
    }

    /// A world whose base geometry is an occupancy grid: every occupied cell (value ≥ 65) is an
    /// exact square, `modeled` in the map; free and unknown cells are empty space. `objects`
    /// (unmodeled obstacles, walking people) are added on top.
    pub fn from_grid(
        name: impl Into<String>,
        grid: Arc<OccupancyGrid>,
        objects: Vec<Object>,
    ) -> Result<World> {
        Self::build(name.into(), objects, Some(GridSquares { grid, modeled: true }))
    }

    /// A world from its objects as documents ([`Object::from_doc`], errors naming each
    /// object's index), on the occupancy grid `base` when given ([`from_grid`](Self::from_grid)),
    /// with its places ([`with_places`](Self::with_places)).
    pub fn from_docs(
        name: impl Into<String>,
        base: Option<Arc<OccupancyGrid>>,
        objects: &[super::Doc],
        interior_point: Option<(f64, f64)>,
        home: Option<Pose2>,
    ) -> Result<World> {
        let objects = objects.iter().enumerate().map(|(i, d)| Object::from_doc(i, d));
        let objects = objects.collect::<Result<Vec<_>>>()?;
        let world = match base {
            Some(grid) => World::from_grid(name, grid, objects),
            None => World::new(name, objects),
        };
        world?.with_places(interior_point, home)
    }

    pub(super) fn build(
        name: String,
        objects: Vec<Object>,
        base: Option<GridSquares>,
    ) -> Result<World> {
        let mut static_prims = Vec::new();
        let mut static_solids = Vec::new();
        let mut moving = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            o.validate(i)?;
            let solids = o.shape.solids();
            match &o.motion {
                None => {
                    for s in solids {
                        push_primitives(&s, &mut static_prims);
                        static_solids.push((i, s));
                    }
                }
                Some(_) => {
                    let (cx, cy) = o.shape.reference_point();
                    let r = solids
                        .iter()
                        .map(|s| {
                            let b = s.bbox();
                            [(b.0, b.1), (b.2, b.1), (b.0, b.3), (b.2, b.3)]
                                .iter()
                                .map(|p| (p.0 - cx).hypot(p.1 - cy))
                                .fold(0.0, f64::max)
                        })
                        .fold(0.0, f64::max);
                    moving.push(MovingBody { object: i, solids, bound: (cx, cy, r) });
                }
            }
        }
        if let Some(b) = &base {
            static_prims.extend(b.boundary().into_iter().map(Primitive::Segment));
        }
        Ok(World {
            name,
            objects,
            base,
            interior_point: None,
            home: None,
            static_index: BinIndex::new(static_prims),
            static_solids,
            moving,
        })
    }

    /// Sets a free point [m] inside the part of the world the robot drives in: rasterisation marks
    /// free cells not 4-connected to it as unknown (−1), as a SLAM map would leave them.
    pub fn with_interior_point(mut self, point: (f64, f64)) -> Result<World> {
        check_interior_point(Some(point))?;
        self.interior_point = Some(point);
        Ok(self)
    }

    /// Sets the pose where the `static` path stands.
    pub fn with_home(mut self, home: Pose2) -> Result<World> {
        check_home(Some(home))?;
        self.home = Some(home);
        Ok(self)
    }

    /// [`with_interior_point`](Self::with_interior_point) and [`with_home`](Self::with_home),
    /// each where given.
    pub fn with_places(
        self,
        interior_point: Option<(f64, f64)>,
        home: Option<Pose2>,
    ) -> Result<World> {
        let w = match interior_point {
            Some(p) => self.with_interior_point(p)?,
            None => self,
        };
        match home {
            Some(h) => w.with_home(h),
            None => Ok(w),
        }
    }

    /// The world's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The objects, in index order.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }
    /// The base occupancy grid of a world built with [`World::from_grid`].
    pub fn base_grid(&self) -> Option<&Arc<OccupancyGrid>> {
        self.base.as_ref().map(|b| &b.grid)
    }
    /// The interior point used by [`rasterize`](Self::rasterize), if set.
    pub fn interior_point(&self) -> Option<(f64, f64)> {
        self.interior_point
    }
    /// The pose of the `static` path, if set.
    pub fn home(&self) -> Option<Pose2> {
        self.home
    }
    /// Number of static ray-casting primitives (segments and circles) after compilation: merged
    /// grid-square edges included. For benchmarks and diagnostics.
    pub fn static_primitive_count(&self) -> usize {
        self.static_index.primitives().len()
    }

    /// Whether this is one of the paper's rooms (the `figure8` and `c-shape` paths are defined
    /// for them only).
    pub fn is_paper_room(&self) -> bool {
        self.name.starts_with("paper-")
    }
}

/// Checks a world's interior point: finite.
pub(super) fn check_interior_point(point: Option<(f64, f64)>) -> Result<()> {
    match point {
        Some(p) if !(p.0.is_finite() && p.1.is_finite()) => {
            Err(Error::world(None, "interior_point", format!("must be finite, got {p:?}")))
        }
        _ => Ok(()),
    }
}

/// Checks a world's home pose: finite.
pub(super) fn check_home(home: Option<Pose2>) -> Result<()> {
    match home {
        Some(h) if !h.is_finite() => {
            Err(Error::world(None, "home", format!("must be finite, got {h:?}")))
        }
        _ => Ok(()),
    }
}

fn push_primitives(s: &Solid, out: &mut Vec<Primitive>) {
    match s {
        Solid::Circle { cx, cy, r } => {
            out.push(Primitive::Circle(Circle { cx: *cx, cy: *cy, r: *r }))
        }
        Solid::Polygon { .. } => out.extend(s.segments().into_iter().map(Primitive::Segment)),
    }
}
