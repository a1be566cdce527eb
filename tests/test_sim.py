"""The simulator from Python: runs, logs, worlds, world files, paths, errors, determinism."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from sievemcl import ConfigError, WorldError, sim


def test_simulate_returns_a_complete_log() -> None:
    log = sim.simulate("paper-static", path="figure8", duration=5.0, seed=1)
    assert len(log) == 51
    assert log.times[0] == 0.0 and log.times[-1] == 5.0
    assert log.ranges.shape == (51, 181) and log.ranges.dtype == np.float32
    assert log.true_poses.shape == (51, 3) and log.odom_poses.shape == (51, 3)
    np.testing.assert_allclose(log.odom_poses[0], [0.0, 0.0, 0.0])
    assert log.object_positions.shape == (51, 12, 2)
    assert isinstance(log.map, sievemcl.OccupancyGrid) and log.map.resolution == 0.05
    scan = log.scan(10)
    assert isinstance(scan, sievemcl.LaserScan)
    np.testing.assert_array_equal(scan.ranges, log.ranges[10])
    assert scan.base_from_laser == (0.1, 0.0, 0.0)
    assert scan.range_max == 8.0 and math.isclose(scan.angle_min, -math.pi / 2)
    assert math.isclose(log.angles[-1], math.pi / 2)
    assert len(list(log.scans())) == 51
    assert log.scan(-1).ranges.tolist() == log.ranges[-1].tolist()
    with pytest.raises(IndexError):
        log.scan(51)
    # Arrays are read-only: a log is a record.
    with pytest.raises(ValueError):
        log.ranges[0, 0] = 1.0


def test_same_seed_same_log_bit_for_bit() -> None:
    kw = dict(duration=10.0, laser_p_dropout=0.05, laser_p_short=0.05)
    a = sim.simulate("paper-moving", "c-shape", seed=7, **kw)
    b = sim.simulate("paper-moving", "c-shape", seed=7, **kw)
    c = sim.simulate("paper-moving", "c-shape", seed=8, **kw)
    assert a.ranges.tobytes() == b.ranges.tobytes()
    assert a.odom_stream.tobytes() == b.odom_stream.tobytes()
    assert a.ranges.tobytes() != c.ranges.tobytes()
    np.testing.assert_array_equal(a.true_poses, c.true_poses)


def test_figure8_tracked_within_2cm_without_noise() -> None:
    # Pure pursuit has no steady error on arcs; the lemniscate's radius of curvature is >= 0.75 m.
    log = sim.simulate("paper-empty", "figure8", 30.0, odom_alphas=(0, 0, 0, 0), laser_sigma=0.0)
    d = log.path.distance_to(log.true_stream[:, :2])
    assert d.max() < 0.02
    speed = np.linalg.norm(np.diff(log.true_stream[:, :2], axis=0), axis=1) * 10.0
    np.testing.assert_allclose(speed[5:], 1.0, atol=0.01)


def test_moving_obstacles_move() -> None:
    log = sim.simulate("paper-moving", "figure8", 10.0)
    pos = log.object_positions
    moved = np.linalg.norm(pos - pos[0], axis=2).max(axis=0)
    assert (moved[:4] == 0).all()  # walls and the modeled obstacles
    assert (moved[4:] > 0.3).all()


def test_config_errors_name_the_key() -> None:
    with pytest.raises(ConfigError, match="lasr_sigma"):
        sim.simulate("paper-empty", duration=1.0, lasr_sigma=0.1)
    with pytest.raises(ConfigError, match="laser.sigma"):
        sim.simulate("paper-empty", duration=1.0, laser_sigma=-0.1)
    with pytest.raises(ConfigError, match="scan_rate"):
        sim.simulate("paper-empty", duration=1.0, scan_rate=3.0)
    with pytest.raises(ConfigError, match="figure9"):
        sim.simulate("paper-empty", path="figure9", duration=1.0)
    with pytest.raises(WorldError, match="no-such-world"):
        sim.simulate("no-such-world", duration=1.0)


def test_kidnap_moves_the_robot_but_not_the_odometry() -> None:
    plain = sim.simulate("paper-static", "figure8", 12.0, seed=4)
    to = (3.249, 4.686, 2.777)  # on the left lobe, 5 m on, heading along the path
    log = sim.simulate("paper-static", "figure8", 12.0, seed=4, kidnap_time=5.0, kidnap_pose=to)
    k = 50  # the scan at 5.0 s is taken where the robot was put down
    np.testing.assert_array_equal(log.true_poses[:k], plain.true_poses[:k])
    np.testing.assert_array_equal(log.odom_poses[:k], plain.odom_poses[:k])
    np.testing.assert_allclose(log.true_poses[k], to, atol=1e-12)
    assert np.hypot(*(log.true_poses[k, :2] - log.true_poses[k - 1, :2])) > 4.0
    # The odometry goes on smoothly (one 0.1 s increment at 1 m/s), and measures the motion
    # after the jump as before it: the same driven distance per step.
    step = np.hypot(*np.diff(log.odom_poses[:, :2], axis=0).T)
    assert step.max() < 0.12
    true_step = np.hypot(*np.diff(log.true_poses[k:, :2], axis=0).T)
    np.testing.assert_allclose(step[k:].sum(), true_step.sum(), rtol=0.05)
    # The robot picks the path up again and follows it.
    path = sim.load_path("figure8", sim.World.builtin("paper-static"))
    assert path.distance_to(log.true_poses[k + 20 :, :2]).max() < 0.05
    with pytest.raises(ConfigError, match="kidnap"):
        sim.simulate("paper-static", duration=1.0, kidnap_time=0.5)
    with pytest.raises(ConfigError, match="kidnap_time"):
        sim.simulate("paper-static", duration=1.0, kidnap_time=-1.0, kidnap_pose=to)
    with pytest.raises(ConfigError, match="kidnap_pose"):
        sim.simulate("paper-static", duration=1.0, kidnap_time=0.5, kidnap_pose=(np.nan, 0, 0))


def test_collision_is_a_world_error_naming_object_and_time() -> None:
    with pytest.raises(WorldError, match=r"object 1.*t = ") as e:
        sim.simulate("paper-empty", path=[[5.0, 3.5], [9.0, 3.5]], duration=5.0)
    assert isinstance(e.value, ValueError)


def test_builtin_worlds_round_trip_through_yaml(tmp_path: Path) -> None:
    for name in sim.BUILTIN_WORLDS:
        w = sim.World.builtin(name)
        f = w.to_yaml(tmp_path / f"{name}.yaml")
        back = sim.World.from_yaml(f)
        assert back.name == name and back.objects == w.objects
        assert back.home == w.home and back.interior_point == w.interior_point
        path = "static" if name == "paper-person" else "figure8"
        a = sim.simulate(w, path, 3.0, seed=2)
        b = sim.simulate(back, path, 3.0, seed=2)
        assert a.ranges.tobytes() == b.ranges.tobytes()
        np.testing.assert_array_equal(a.map.data, b.map.data)


WORLD_OK = """
name: corridor
interior_point: [1.0, 1.0]
home: [1.0, 1.0, 0.0]
objects:
  - type: wall
    points: [[0, 0], [6, 0], [6, 2], [0, 2], [0, 0]]
    thickness: 0.2
  - type: circle
    radius: 0.3
    modeled: false
    motion: {waypoints: [[4, 1], [5, 1]], speed: 0.5}
  - type: person
    waypoints: [[3, 0.5], [3, 1.5]]
    speed: 1.2
  - type: polygon
    points: [[5.5, 0.2], [5.8, 0.2], [5.8, 0.5]]
"""


def test_world_file_parses_with_defaults(tmp_path: Path) -> None:
    f = tmp_path / "corridor.yaml"
    f.write_text(WORLD_OK)
    w = sim.World.from_yaml(f)
    objs = w.objects
    assert [o["type"] for o in objs] == ["wall", "circle", "circle", "polygon"]
    assert [o["modeled"] for o in objs] == [True, False, False, True]
    assert objs[1]["center"] == [4.0, 1.0]  # a moving circle without center starts at waypoint 0
    assert objs[2]["radius"] == 0.2 and objs[2]["motion"]["speed"] == 1.2
    # The static robot at home looks along +x down the corridor; the moving circle at (4, 1)
    # blocks the centre beam at t = 0: range 4 − 0.3 − (1 + 0.1) = 2.6.
    log = sim.simulate(w, "static", 0.0, laser_sigma=0.0)
    assert math.isclose(float(log.ranges[0, 90]), 2.6, abs_tol=1e-5)
    # The map: walls and the modeled triangle only.
    g = w.rasterize(0.05)
    col, row = g.world_to_cell(4.0, 1.0)
    assert g.data[row, col] == 0
    col, row = g.world_to_cell(5.75, 0.3)
    assert g.data[row, col] == 100


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("objects: [{type: box, center: [0, 0]}]", r"object 0: field `type`"),
        (
            "objects: [{type: circle, center: [0, 0], radius: 1}, {type: circle, center: [0, 0]}]",
            r"object 1 \(circle\): field `radius`: is required",
        ),
        ("objects: [{type: circle, center: [0, 0], radius: -1}]", r"field `radius`: must be > 0"),
        ("objects: [{type: rectangle, center: [0], size: [1, 1]}]", r"field `center`"),
        ("objects: [{type: rectangle, center: [0, 0], size: [1, 1], colour: red}]", "`colour`"),
        ("objects: [{type: polygon, points: [[0, 0], [1, 1]]}]", r"`points`: needs at least 3"),
        (
            "objects: [{type: polygon, points: [[0, 0], [2, 2], [2, 0], [0, 1]]}]",
            r"object 0.*`points`.*not simple",
        ),
        (
            "objects: [{type: circle, center: [0, 0], radius: 1, modeled: yes-please}]",
            "`modeled`",
        ),
        (
            "objects: [{type: circle, radius: 1, motion: {waypoints: [[0, 0]], speed: 1}}]",
            r"`motion.waypoints`: needs at least 2",
        ),
        (
            "objects: [{type: circle, radius: 1, motion: {waypoints: [[0, 0], [1, 0]], "
            "speed: 1, mode: zigzag}}]",
            "`motion.mode`",
        ),
        ("objets: []", "`objets`: unknown key"),
        ("objects: [[1, 2]]", "object 0: field `type`"),
        ("- just\n- a list", "expected a mapping"),
        ("objects: [{type: circle", "not valid YAML"),
    ],
)
def test_bad_world_files_name_file_object_and_field(
    tmp_path: Path, text: str, pattern: str
) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(WorldError, match=pattern) as e:
        sim.World.from_yaml(f)
    assert str(f) in str(e.value)


def test_world_from_grid_with_people() -> None:
    # A 6 × 4 m room drawn as a grid (0.1 m cells, 1-cell walls), a person walking across.
    data = np.zeros((40, 60), dtype=np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    grid = sievemcl.OccupancyGrid(data, 0.1, (0.0, 0.0, 0.0))
    person = {"type": "person", "waypoints": [[4.0, 0.5], [4.0, 3.5]], "speed": 1.0}
    w = sim.World.from_grid(grid, [person], name="room", home=(1.0, 2.0, 0.0))
    # Exact squares: from (1, 2) along +x the right wall's inner face is at x = 5.9.
    r = w.cast(1.0, 2.0, 0.0, t=0.0)
    assert math.isclose(float(r[0]), 4.9, abs_tol=1e-12)
    # At t = 1.5 the person (r = 0.2) is at (4, 2): hit at 2.8.
    r = w.cast(1.0, 2.0, 0.0, t=1.5)
    assert math.isclose(float(r[0]), 2.8, abs_tol=1e-12)
    with pytest.raises(WorldError, match="base_map"):
        w.cast(0.05, 2.0, 0.0)
    # The map is the grid itself (the person is unmodeled).
    np.testing.assert_array_equal(w.rasterize(0.1).data, data)
    log = sim.simulate(w, "static", 3.0, laser_sigma=0.0)
    centre = log.ranges[:, 90]
    assert centre.min() < 2.8 and math.isclose(float(centre[0]), 4.9 - 0.1, abs_tol=1e-5)
    with pytest.raises(ConfigError, match="paper"):
        sim.simulate(w, "figure8", 1.0)


def test_waypoint_files(tmp_path: Path) -> None:
    txt = tmp_path / "wp.txt"
    txt.write_text("# x y\n1 1\n8, 1\n8 6\n")
    log = sim.simulate("paper-empty", txt, 15.0, odom_alphas=(0, 0, 0, 0))
    assert np.hypot(*(log.true_poses[-1, :2] - [8.0, 6.0])) < 0.05
    yml = tmp_path / "wp.yaml"
    yml.write_text("waypoints: [[1, 1], [8, 1], [8, 6], [1, 6]]\nmode: loop\n")
    p = sim.load_path(yml, sim.World.builtin("paper-empty"))
    assert p.mode == "loop" and math.isclose(p.length, 24.0)
    bad = tmp_path / "bad.txt"
    bad.write_text("1 1\n2 x\n")
    with pytest.raises(ConfigError, match=r"bad.txt: line 2"):
        sim.simulate("paper-empty", bad, 1.0)
    arr = np.array([[1.0, 1.0], [2.0, 1.0]])
    log = sim.simulate("paper-empty", arr, 1.0)
    assert len(log) == 11


def test_laser_configuration() -> None:
    log = sim.simulate(
        "paper-empty",
        "static",
        1.0,
        laser_beams=361,
        laser_fov=2 * math.pi,
        laser_range_max=5.0,
        base_from_laser=(0.0, 0.0, 0.0),
        laser_sigma=0.0,
    )
    assert log.ranges.shape == (11, 361)
    assert log.ranges.max() <= 5.0 and (log.ranges == 5.0).any()
    # Behind the robot (at (5, 1.2) facing +y) is the bottom wall's face y = 0.2: range 1.0.
    back = int(np.argmin(np.abs(log.angles - math.pi)))
    assert math.isclose(float(log.ranges[0, back]), 1.0, abs_tol=1e-5)


def test_exact_cast_against_hand_computed_ranges() -> None:
    w = sim.World(
        "box",
        [
            {"type": "rectangle", "center": [2.5, 0.5], "size": [1.0, 1.0]},
            {"type": "circle", "center": [0.0, 5.0], "radius": 1.0, "modeled": False},
        ],
    )
    r = w.cast([0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 6.5], [0.0, 0.0, math.pi / 2, 0.0], 10.0)
    np.testing.assert_allclose(r[:3], [2.0, 2.0, 4.0], atol=1e-12)  # face, grazing corner, circle
    assert np.isnan(r[3])  # above everything: no hit within 10 m
    with pytest.raises(WorldError, match="object 0"):
        w.cast(2.5, 0.5, 0.0)
