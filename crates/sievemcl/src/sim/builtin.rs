//! The built-in worlds: the paper's room (figure 4 as we read it, with the top right corner cut
//! so that no half turn maps it onto itself) with its 2 modeled and 8 unmodeled obstacles.

use super::object::MotionMode;
use super::object::{Motion, Object};
use super::shapes::Shape;
use super::world::World;
use crate::error::{Error, Result};
use crate::geometry::Pose2;

/// Half-width [m] of the paper room's walls.
const PAPER_WALL: f64 = 0.2;

impl World {
    /// A built-in world (see [`World::BUILTIN`]).
    ///
    /// The paper's room (its section 6 and figure 4; the paper gives no dimensions, these are
    /// ours): a 10 m × 7 m room (free interior x ∈ [0.2, 9.8], y ∈ [0.2, 6.8] inside 0.4 m
    /// walls centred on x = 0, 10 and y = 0, 7), two modeled rectangular obstacles of different
    /// size inside the two lobes of the figure-8 path — 1.0 × 0.8 m at (7.0, 3.5) and
    /// 0.5 × 1.2 m at (2.9, 3.5) — and the top right corner cut on the diagonal (a third
    /// modeled object, a 2 m square turned 45° about the interior's corner (9.8, 6.8): the
    /// interior loses the triangle with legs √2 m along the top and right walls). Without the
    /// cut the room is nearly symmetric under a half turn about its centre and global
    /// localization settled on the mirrored pose in about half the runs; with it, a 180° view
    /// from the room's centre sees either the cut corner or the plain corner opposite, which the
    /// mirrored pose would see cut. And, in
    /// `paper-static` and `paper-moving`, 8 unmodeled boxes and cylinders placed clear of both
    /// paths (in `paper-moving` they move back and forth at 0.3–0.6 m/s, always keeping ≥ 0.3 m
    /// from the robot's footprint on either path). `paper-person` is `paper-empty` with one
    /// unmodeled person (a disc of radius 0.2 m) walking a loop at 1 m/s — along y = 2.2 from
    /// x = 1 to 9 (in front of the home pose, in the laser's view), then back along y = 0.6
    /// (behind the laser, out of its 180° view) — for the paper's peak analysis (its figure 3)
    /// with the `static` path.
    pub fn builtin(name: &str) -> Result<World> {
        let mut objects = vec![
            Object::fixed(
                Shape::Wall {
                    points: vec![(0.0, 0.0), (10.0, 0.0), (10.0, 7.0), (0.0, 7.0), (0.0, 0.0)],
                    thickness: 2.0 * PAPER_WALL,
                },
                true,
            ),
            Object::rectangle((7.0, 3.5), (1.0, 0.8), 0.0, true),
            Object::rectangle((2.9, 3.5), (0.5, 1.2), 0.0, true),
            // Cuts the top right corner on the diagonal (a 2 m square turned 45° about the
            // interior's corner): the room is no longer symmetric under a half turn.
            Object::rectangle((9.8, 6.8), (2.0, 2.0), std::f64::consts::FRAC_PI_4, true),
        ];
        let extra = paper_extra_obstacles();
        match name {
            "paper-empty" => {}
            "paper-static" => objects.extend(extra.into_iter().map(|(o, _)| o)),
            "paper-moving" => objects.extend(extra.into_iter().map(|(o, m)| o.moving(m))),
            "paper-person" => objects.push(Object::person(
                vec![(1.0, 2.2), (9.0, 2.2), (9.0, 0.6), (1.0, 0.6)],
                1.0,
                MotionMode::Loop,
                0.2,
            )),
            _ => {
                return Err(Error::world(
                    None,
                    "name",
                    format!(
                        "unknown built-in world `{name}`; expected one of {:?}",
                        World::BUILTIN
                    ),
                ))
            }
        }
        World::new(name, objects)?.with_interior_point((5.0, 3.5))?.with_home(Pose2::new(
            5.0,
            1.2,
            std::f64::consts::FRAC_PI_2,
        ))
    }
}

/// The 8 unmodeled obstacles of the paper's room with their motions in `paper-moving`.
fn paper_extra_obstacles() -> Vec<(Object, Motion)> {
    let bf = |waypoints: Vec<(f64, f64)>, speed: f64, start_offset: f64| Motion {
        waypoints,
        speed,
        mode: MotionMode::BackAndForth,
        start_offset,
    };
    vec![
        // Below the figure-8 crossing.
        (
            Object::rectangle((4.6, 2.1), (0.4, 0.4), 0.0, false),
            bf(vec![(4.6, 2.1), (5.4, 2.1)], 0.3, 0.0),
        ),
        // Above the figure-8 crossing.
        (Object::circle((5.5, 4.9), 0.2, false), bf(vec![(5.5, 4.9), (4.5, 4.9)], 0.3, 0.3)),
        // Right of the room, upper.
        (
            Object::rectangle((9.3, 4.5), (0.5, 0.3), 0.0, false),
            bf(vec![(9.3, 4.5), (9.3, 5.2)], 0.4, 0.0),
        ),
        // Right of the room, lower.
        (Object::circle((9.3, 0.7), 0.25, false), bf(vec![(9.3, 0.7), (9.3, 2.5)], 0.4, 0.9)),
        // Left band.
        (
            Object::rectangle((0.6, 2.0), (0.6, 0.3), 0.0, false),
            bf(vec![(0.6, 2.0), (0.6, 5.0)], 0.5, 1.0),
        ),
        // Top band.
        (Object::circle((2.0, 6.5), 0.15, false), bf(vec![(2.0, 6.5), (8.0, 6.5)], 0.6, 2.0)),
        // Bottom band.
        (
            Object::rectangle((8.0, 0.5), (0.8, 0.3), 0.0, false),
            bf(vec![(8.0, 0.5), (2.5, 0.5)], 0.6, 1.0),
        ),
        // Beyond the figure-8's right tip.
        (Object::circle((8.9, 3.0), 0.15, false), bf(vec![(8.9, 3.0), (8.9, 4.0)], 0.3, 0.5)),
    ]
}
