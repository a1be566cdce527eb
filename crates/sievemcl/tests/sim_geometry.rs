//! Exact ray intersection against hand-computed cases, clearance and inside checks, and the
//! rasterised map against the geometry.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::sync::Arc;

use sievemcl::map::CellClass;
use sievemcl::sim::{Motion, MotionMode, Object, Occupant, Shape, World};
use sievemcl::{Error, OccupancyGrid, Pose2};

fn world(objects: Vec<Object>) -> World {
    World::new("test", objects).unwrap()
}

fn close(a: Option<f64>, b: f64) {
    let a = a.expect("expected a hit");
    assert!((a - b).abs() < 1e-12, "got {a}, expected {b}");
}

#[test]
fn walls_by_hand() {
    // A wall along x = 5 from y = −2 to 2, 0.2 thick: faces at x = 4.9 and 5.1, caps to ±2.1.
    let w = world(vec![Object::fixed(
        Shape::Wall { points: vec![(5.0, -2.0), (5.0, 2.0)], thickness: 0.2 },
        true,
    )]);
    let at = w.at(0.0);
    close(at.cast(0.0, 0.0, 0.0, 10.0), 4.9);
    // At 45° from (0, 0) the ray reaches x = 4.9 at y = 4.9: above the cap (2.1), a miss.
    assert_eq!(at.cast(0.0, 0.0, FRAC_PI_4, 10.0), None);
    // From (4.9 − 3, 0) at atan(2/3)... a ray to the face point (4.9, 1.5): distance 3.354….
    let (dx, dy) = (3.0f64, 1.5f64);
    close(at.cast(1.9, 0.0, dy.atan2(dx), 10.0), dx.hypot(dy));
    // From behind (x = 8), facing −x: the far face x = 5.1.
    close(at.cast(8.0, 0.0, PI, 10.0), 2.9);
    // Range limit: nothing within 4 m.
    assert_eq!(at.cast(0.0, 0.0, 0.0, 4.0), None);
    close(at.cast(0.0, 0.0, 0.0, 4.9), 4.9);
}

#[test]
fn circles_by_hand() {
    let w = world(vec![Object::circle((3.0, 4.0), 1.0, false)]);
    let at = w.at(0.0);
    // Towards the centre (distance 5): hit at 4.
    close(at.cast(0.0, 0.0, 4.0f64.atan2(3.0), 10.0), 4.0);
    // Tangent: from (0, 5) along +x touches (3, 5) at distance 3.
    close(at.cast(0.0, 5.0, 0.0, 10.0), 3.0);
    assert_eq!(at.cast(0.0, 5.0 + 1e-9, 0.0, 10.0), None);
    // Off-centre chord: from (0, 4.6) along +x enters at x = 3 − sqrt(1 − 0.36) = 2.2.
    close(at.cast(0.0, 4.6, 0.0, 10.0), 2.2);
}

#[test]
fn corners_and_grazing_rays() {
    // Unit square [2, 3] × [0, 1].
    let w = world(vec![Object::rectangle((2.5, 0.5), (1.0, 1.0), 0.0, true)]);
    let at = w.at(0.0);
    // Straight at the corner (2, 1) at 45° from (1, 0): distance √2.
    close(at.cast(1.0, 0.0, FRAC_PI_4, 10.0), 2f64.sqrt());
    // Through the far corner only: from (0, −2) towards (2, 0)… along the diagonal it first
    // touches the corner (2, 0): distance 2√2.
    close(at.cast(0.0, -2.0, FRAC_PI_4, 10.0), 2.0 * 2f64.sqrt());
    // Grazing along the top edge y = 1: first contact at the near corner (2, 1).
    close(at.cast(0.0, 1.0, 0.0, 10.0), 2.0);
    // Just above the top edge: a miss; just below: a hit on the left face. (Edges are closed
    // with a tolerance of 1e-9 of their length, so "just" is 1e-6 m here.)
    assert_eq!(at.cast(0.0, 1.0 + 1e-6, 0.0, 10.0), None);
    close(at.cast(0.0, 1.0 - 1e-6, 0.0, 10.0), 2.0);
    // Grazing along the left face x = 2 upwards from (2, −1): contact at (2, 0).
    close(at.cast(2.0, -1.0, FRAC_PI_2, 10.0), 1.0);
    // A rotated square (diamond) with a vertex at (6, 0): a ray along y = 0 hits the vertex.
    let d = world(vec![Object::rectangle((7.0, 0.0), (2f64.sqrt(), 2f64.sqrt()), FRAC_PI_4, true)]);
    close(d.at(0.0).cast(0.0, 0.0, 0.0, 10.0), 6.0);
    // Rays at 200 angles through the shared corner of two touching squares never slip through.
    let two = world(vec![
        Object::rectangle((0.5, 0.5), (1.0, 1.0), 0.0, true),
        Object::rectangle((1.5, -0.5), (1.0, 1.0), 0.0, true),
    ]);
    for i in 1..200 {
        // From below-left of the corner (1, 0), towards it.
        let a = FRAC_PI_2 * i as f64 / 200.0;
        let (ox, oy) = (1.0 - 3.0 * a.cos(), -3.0 * a.sin());
        if two.at(0.0).occupant(ox, oy).is_some() {
            continue;
        }
        let t = two.at(0.0).cast(ox, oy, a, 10.0).unwrap();
        assert!(t <= 3.0 + 1e-9, "angle {a}: {t}");
    }
}

#[test]
fn polygons_and_brute_force_agree() {
    // An L-shaped room: the bin index must agree with testing every primitive.
    let room = Object::fixed(
        Shape::Wall {
            points: vec![
                (0.0, 0.0),
                (8.0, 0.0),
                (8.0, 3.0),
                (3.0, 3.0),
                (3.0, 6.0),
                (0.0, 6.0),
                (0.0, 0.0),
            ],
            thickness: 0.1,
        },
        true,
    );
    let tri =
        Object::fixed(Shape::Polygon { points: vec![(5.0, 1.0), (6.0, 1.0), (5.5, 2.0)] }, true);
    let moving = Object::circle((1.5, 4.0), 0.3, false).moving(Motion {
        waypoints: vec![(1.5, 4.0), (1.5, 1.0)],
        speed: 0.5,
        mode: MotionMode::BackAndForth,
        start_offset: 0.0,
    });
    let w = world(vec![room, tri, moving]);
    for t in [0.0, 2.0, 4.5] {
        let at = w.at(t);
        for i in 0..720 {
            let th = i as f64 * PI / 360.0;
            for &(x, y) in &[(1.0, 1.0), (2.0, 5.0), (7.0, 2.0), (4.5, 1.5)] {
                assert_eq!(at.cast(x, y, th, 20.0), at.cast_brute_force(x, y, th, 20.0));
            }
        }
    }
    // The triangle's apex (5.5, 2) seen straight from below, from (5.5, 0.5): its base at y = 1.
    close(w.at(0.0).cast(5.5, 0.5, FRAC_PI_2, 10.0), 0.5);
}

#[test]
fn moving_objects_are_cast_where_they_are() {
    let person = Object::person(vec![(5.0, 2.0), (5.0, -2.0)], 1.0, MotionMode::BackAndForth, 0.25);
    let w = world(vec![person]);
    // t = 0: at (5, 2), off the x axis: a ray along +x misses.
    assert_eq!(w.at(0.0).cast(0.0, 0.0, 0.0, 10.0), None);
    // t = 2: at (5, 0): hit at 4.75.
    close(w.at(2.0).cast(0.0, 0.0, 0.0, 10.0), 4.75);
    // t = 6: back at (5, 0) after the turn at (5, −2).
    close(w.at(6.0).cast(0.0, 0.0, 0.0, 10.0), 4.75);
    assert_eq!(w.at(2.0).object_positions(), vec![(5.0, 0.0)]);
}

#[test]
fn inside_an_obstacle_is_an_error() {
    let w = world(vec![
        Object::rectangle((0.0, 0.0), (2.0, 2.0), 0.0, true),
        Object::circle((5.0, 0.0), 1.0, false),
    ]);
    let at = w.at(0.0);
    let e = at.ray(0.2, 0.3, 0.0, 8.0).unwrap_err();
    assert!(matches!(e, Error::World { object: Some(0), .. }), "{e}");
    let e = at.ray(5.1, 0.0, 0.0, 8.0).unwrap_err();
    assert!(matches!(e, Error::World { object: Some(1), .. }), "{e}");
    assert!(e.to_string().contains("inside"), "{e}");
    assert_eq!(at.ray(2.5, 0.0, 0.0, 8.0).unwrap(), Some(1.5));
    assert_eq!(at.occupant(3.0, 3.0), None);
    // Footprint clearance: 0.4 m from the square's right face.
    let (o, d) = at.intrusion(1.4, 0.0, 0.5).unwrap();
    assert_eq!(o, Occupant::Object(0));
    assert!((d - 0.4).abs() < 1e-12);
    assert!(at.intrusion(2.5, 2.5, 0.5).is_none());
}

#[test]
fn bad_worlds_name_object_and_field() {
    let e = World::new(
        "w",
        vec![Object::circle((0.0, 0.0), 1.0, true), Object::circle((0.0, f64::NAN), 1.0, true)],
    )
    .unwrap_err();
    assert!(
        matches!(e, Error::World { object: Some(1), ref field, .. } if field == "center"),
        "{e}"
    );
    let e = World::new(
        "w",
        vec![Object::fixed(
            Shape::Wall { points: vec![(0.0, 0.0), (0.0, 0.0)], thickness: 0.1 },
            true,
        )],
    )
    .unwrap_err();
    assert!(
        matches!(e, Error::World { object: Some(0), ref field, .. } if field == "points"),
        "{e}"
    );
    let e = World::builtin("paper-busy").unwrap_err();
    assert!(e.to_string().contains("paper-busy"));
}

#[test]
fn rasterised_map_matches_the_geometry() {
    let w = World::builtin("paper-static").unwrap();
    let g = w.rasterize(0.05).unwrap();
    assert_eq!(g.resolution(), 0.05);
    let at = w.at(0.0);
    let modeled: Vec<usize> =
        w.objects().iter().enumerate().filter(|(_, o)| o.modeled).map(|(i, _)| i).collect();
    assert_eq!(modeled, vec![0, 1, 2, 3]);
    let mut checked = 0;
    for row in 0..g.height() as i64 {
        for col in 0..g.width() as i64 {
            let (x, y) = g.cell_center(col, row);
            let class = g.class_at(col, row);
            let occupant = at.occupant(x, y);
            let in_modeled = matches!(occupant, Some(Occupant::Object(i)) if i <= 3);
            // Cell centre inside a modeled object ⇔ occupied. Unmodeled objects are not drawn.
            assert_eq!(
                class == CellClass::Occupied,
                in_modeled,
                "cell ({col}, {row}) at ({x}, {y})"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, g.width() * g.height());
    // The room's interior is free, the outside unknown (not 4-connected to the interior point).
    let (c, r) = g.world_to_cell(5.0, 6.0);
    assert_eq!(g.class_at(c, r), CellClass::Free);
    let (c, r) = g.world_to_cell(10.3, 3.0);
    assert_eq!(g.class_at(c, r), CellClass::Unknown);
    // Obstacle 1 spans x ∈ [6.5, 7.5], y ∈ [3.1, 3.9]: exactly 20 × 16 cells at 0.05 m.
    let cells = (0..g.height() as i64)
        .flat_map(|r| (0..g.width() as i64).map(move |c| (c, r)))
        .filter(|&(c, r)| {
            let (x, y) = g.cell_center(c, r);
            g.class_at(c, r) == CellClass::Occupied
                && (6.0..8.0).contains(&x)
                && (2.8..4.2).contains(&y)
        })
        .count();
    assert_eq!(cells, 20 * 16);
    // The free interior is 9.6 m × 6.6 m minus both obstacles (0.8 + 0.6 m²) and the cut
    // corner (a right triangle with legs √2 m: 1 m²), within the cells the cut's 2 m diagonal
    // passes through (40 cells at 0.05 m, each counted by its centre).
    let (free, _, _) = g.class_counts();
    let expect = ((9.6 * 6.6 - 0.8 - 0.6 - 1.0) / 0.0025f64).round() as usize;
    assert!(free.abs_diff(expect) <= 40, "{free} vs {expect}");
    // The map has no rotational symmetry: rotating it by 180° about the room centre does not
    // reproduce it (global localization cannot be fooled by a symmetric pose).
    let occ = |x: f64, y: f64| {
        let (c, r) = g.world_to_cell(x, y);
        g.class_at(c, r) == CellClass::Occupied
    };
    let mismatches = (0..g.height() as i64)
        .flat_map(|r| (0..g.width() as i64).map(move |c| (c, r)))
        .filter(|&(c, r)| {
            let (x, y) = g.cell_center(c, r);
            occ(x, y) != occ(10.0 - x, 7.0 - y)
        })
        .count();
    assert!(mismatches > 100, "{mismatches}");
}

#[test]
fn worlds_from_grids_use_exact_squares() {
    // A 10 × 8 grid of 0.5 m cells at origin (−1, −1): a wall column at col 6 (x ∈ [2, 2.5]),
    // rows 1..=5, one isolated cell at (2, 6), unknown cells in row 7.
    let (w, h, res) = (10usize, 8usize, 0.5);
    let mut data = vec![0i8; w * h];
    for r in 1..=5 {
        data[r * w + 6] = 100;
    }
    data[6 * w + 2] = 100;
    for c in 0..w {
        data[7 * w + c] = -1;
    }
    let grid = Arc::new(OccupancyGrid::new(w, h, res, Pose2::new(-1.0, -1.0, 0.0), data).unwrap());
    let world = World::from_grid("grid", grid.clone(), vec![]).unwrap();
    let at = world.at(0.0);
    // Row 3 spans y ∈ [0.5, 1.0]; from (0, 0.75) along +x the wall's face is at x = 2.
    close(at.cast(0.0, 0.75, 0.0, 10.0), 2.0);
    // Grazing the wall column's bottom edge y = −0.5 from the left: contact at its corner (2, −0.5).
    close(at.cast(0.0, -0.5, 0.0, 10.0), 2.0);
    // Below it: nothing (the grid's edge is not a wall).
    assert_eq!(at.cast(0.0, -0.6, 0.0, 10.0), None);
    // The isolated cell (2, 6): x ∈ [0, 0.5], y ∈ [2, 2.5]; from (0.25, 0) up: 2.0.
    close(at.cast(0.25, 0.0, FRAC_PI_2, 10.0), 2.0);
    // Inside an occupied cell is an error naming the base map.
    let e = at.ray(2.2, 1.0, 0.0, 8.0).unwrap_err();
    assert!(
        matches!(e, Error::World { object: None, ref field, .. } if field == "base_map"),
        "{e}"
    );
    // Rasterising at the grid's own resolution reproduces its classes exactly.
    let r = world.rasterize(res).unwrap();
    assert_eq!((r.width(), r.height(), r.origin()), (w, h, grid.origin()));
    for (a, b) in r.data().iter().zip(grid.data()) {
        assert_eq!(OccupancyGrid::classify(*a), OccupancyGrid::classify(*b));
    }
    // At a finer resolution each 0.5 m cell becomes 2 × 2 cells of 0.25 m.
    let fine = world.rasterize(0.25).unwrap();
    assert_eq!((fine.width(), fine.height()), (20, 16));
    let occupied = fine.class_counts().1;
    assert_eq!(occupied, 4 * 6);
    // Unmodeled people added on top are seen but not drawn.
    let person = Object::person(vec![(3.5, 0.75), (3.5, 2.0)], 1.0, MotionMode::BackAndForth, 0.2);
    let world = World::from_grid("grid", grid.clone(), vec![person]).unwrap();
    close(world.at(0.0).cast(4.5, 0.75, PI, 10.0), 0.8);
    assert_eq!(world.rasterize(res).unwrap().data(), r.data());
}
