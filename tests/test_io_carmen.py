"""CARMEN logs (sievemcl.io.carmen) and the RecordedLog they become (sievemcl.io.log).

Tiny hand-written logs with hand-checked values (angles, poses, frames, times), every error
path, and the shared real log laserazosSM3.log (csm's FLASER log, SOURCES.md).
"""

from __future__ import annotations

import gzip
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from sievemcl import ConfigError, LogError
from sievemcl.io import RecordedLog, read_carmen
from sievemcl.io.carmen import guess_laser_geometry


def write(tmp_path: Path, text: str, name: str = "tiny.log") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# A raw (uncorrected) CARMEN log: the laser pose is the odometry moved 0.1 m along the heading.
TINY = """\
# CARMEN Logfile
# file format is one message per line
PARAM robot_frontlaser_offset 0.1 nohost 0.0
PARAM robot_rearlaser_offset 0.3 nohost 0.0
SYNC start
ODOM 0.0 0.0 0.0 0.0 0.0 0.0 100.00 host 0.00
FLASER 3 1.0 2.0 3.0 0.1 0.0 0.0 0.0 0.0 0.0 100.05 host 0.05
ODOM 1.0 0.0 1.5707963 0.5 0.0 0.0 100.10 host 0.10
TRUEPOS 1 2 3 4 5 6 100.1 host 0.1
FLASER 3 4.0 NaN 6.0 1.0 0.1 1.5707963 1.0 0.0 1.5707963 100.15 host 0.15
RLASER 2 7.0 8.0 -0.3 0.0 3.14159265 0.0 0.0 0.0 100.2 host 0.2
"""


# --- FLASER -----------------------------------------------------------------------------------


def test_flaser_fields_by_hand(tmp_path: Path) -> None:
    log = read_carmen(write(tmp_path, TINY))
    assert isinstance(log, RecordedLog)
    assert log.meta["laser_message"] == "FLASER"  # auto: no ROBOTLASER1 lines
    assert len(log) == 2 and log.beams == 3
    # 3 beams: CARMEN's guess is a 180° scan from −90° in π/(n − 1) steps.
    assert log.angle_min == -math.pi / 2
    assert log.angle_increment == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(log.angles, [-math.pi / 2, 0.0, math.pi / 2])
    assert log.range_min == 0.0 and log.range_max == 80.0
    assert log.ranges.dtype == np.float32
    np.testing.assert_array_equal(log.ranges[0], [1.0, 2.0, 3.0])
    assert log.ranges[1, 0] == 4.0 and math.isnan(log.ranges[1, 1])  # NaN kept: invalid beam
    # Odometry is the line's odom_x odom_y odom_theta, not the ODOM lines.
    np.testing.assert_allclose(log.odom_poses, [[0, 0, 0], [1.0, 0.0, 1.5707963]])
    assert np.isnan(log.true_poses).all()
    np.testing.assert_allclose(log.times, [100.05, 100.15])
    assert not log.times_synthesized
    assert log.base_from_laser == (0.1, 0.0, 0.0)  # PARAM robot_frontlaser_offset
    # The ODOM lines are the odometry stream, with their ipc time stamps.
    np.testing.assert_allclose(log.odom_times, [100.0, 100.1])
    np.testing.assert_allclose(log.odom_stream, [[0, 0, 0], [1.0, 0.0, 1.5707963]])
    assert log.meta["params"]["robot_frontlaser_offset"] == "0.1"
    np.testing.assert_array_equal(log.meta["lines"], [7, 10])
    assert log.name == "tiny" and log.source.endswith("tiny.log") and log.map is None


def test_flaser_scan_is_a_laser_scan(tmp_path: Path) -> None:
    log = read_carmen(write(tmp_path, TINY))
    scan = log.scan(1)
    assert isinstance(scan, sievemcl.LaserScan)
    assert len(scan) == 3
    assert scan.base_from_laser == (0.1, 0.0, 0.0)
    np.testing.assert_array_equal(scan.valid, [True, False, True])
    assert log.scan(-1).ranges[0] == 4.0
    assert [len(s) for s in log.scans()] == [3, 3]


def test_truth_from_the_laser_pose(tmp_path: Path) -> None:
    # The first pose is the laser's: map_from_base = laser_pose ∘ base_from_laser⁻¹. In this raw
    # log the laser sits 0.1 m ahead of the odometry pose, so the "truth" is the odometry.
    log = read_carmen(write(tmp_path, TINY), truth="laser_pose")
    np.testing.assert_allclose(log.true_poses, log.odom_poses, atol=1e-7)
    assert any("true_poses" in n for n in log.notes)


def test_rlaser_faces_backwards(tmp_path: Path) -> None:
    log = read_carmen(write(tmp_path, TINY), laser="RLASER")
    # CARMEN's robot module: rear laser turned by π, `rearlaser_offset` along its own heading.
    assert log.base_from_laser == pytest.approx((-0.3, 0.0, math.pi))
    assert log.beams == 2 and log.angle_increment == pytest.approx(math.pi)
    truth = read_carmen(write(tmp_path, TINY), laser="RLASER", truth="laser_pose").true_poses
    np.testing.assert_allclose(truth, [[0.0, 0.0, 0.0]], atol=1e-7)


@pytest.mark.parametrize(
    ("n", "increment_deg", "last_deg"),
    [(181, 1.0, 90.0), (180, 1.0, 89.0), (361, 0.5, 90.0), (360, 0.5, 89.5), (401, 0.25, 10.0)],
)
def test_carmen_guessed_geometry(n: int, increment_deg: float, last_deg: float) -> None:
    angle_min, inc = guess_laser_geometry(n)
    assert angle_min == -math.pi / 2
    assert math.degrees(inc) == pytest.approx(increment_deg)
    assert math.degrees(angle_min + (n - 1) * inc) == pytest.approx(last_deg)


def test_geometry_and_range_overrides(tmp_path: Path) -> None:
    log = read_carmen(
        write(tmp_path, TINY),
        angle_min=-1.0,
        angle_increment=0.5,
        range_min=0.5,
        range_max=5.0,
        base_from_laser=(0.2, 0.0, 0.1),
        name="mine",
    )
    np.testing.assert_allclose(log.angles, [-1.0, -0.5, 0.0])
    assert (log.range_min, log.range_max, log.name) == (0.5, 5.0, "mine")
    assert log.base_from_laser == (0.2, 0.0, 0.1)


def test_zero_or_missing_time_stamps_are_synthesised(tmp_path: Path) -> None:
    zero = "FLASER 2 1 2 0 0 0 0 0 0 0.0 host 0.0\nFLASER 2 1 2 0 0 0 0 0 0 0.0 host 0.0\n"
    log = read_carmen(write(tmp_path, zero), period=0.5)
    np.testing.assert_allclose(log.times, [0.0, 0.5])
    assert log.times_synthesized
    assert any("synthesised" in n and "0.5 s" in n for n in log.notes)
    # csm's logs end after odom_theta (no time stamps, host or logger time at all).
    bare = "FLASER 2 1 2 0 0 0 0 0 0\nFLASER 2 1 2 0 0 0 0 0 0\nFLASER 2 1 2 0 0 0 0 0 0\n"
    log = read_carmen(write(tmp_path, bare))
    np.testing.assert_allclose(log.times, [0.0, 0.1, 0.2])
    assert log.times_synthesized


def test_gzip_is_detected_from_the_bytes(tmp_path: Path) -> None:
    p = tmp_path / "tiny.log.gz"
    p.write_bytes(gzip.compress(TINY.encode()))
    log = read_carmen(p)
    assert len(log) == 2 and log.name == "tiny"
    np.testing.assert_array_equal(log.ranges[0], [1.0, 2.0, 3.0])


def test_angles_are_wrapped(tmp_path: Path) -> None:
    log = read_carmen(write(tmp_path, "FLASER 2 1 2 0 0 4.0 0 0 4.0\n"))
    assert log.odom_poses[0, 2] == pytest.approx(4.0 - 2 * math.pi)


# --- ROBOTLASER1 ------------------------------------------------------------------------------


def robotlaser(
    robot: tuple[float, float, float],
    bfl: tuple[float, float, float],
    t: float,
    start: float = -1.0,
    res: float = 1.0,
    fov: float = 2.0,
) -> str:
    x, y, th = robot
    bx, by, byaw = bfl
    lx = x + math.cos(th) * bx - math.sin(th) * by
    ly = y + math.sin(th) * bx + math.cos(th) * by
    return (
        f"ROBOTLASER1 0 {start} {fov} {res} 5.0 0.01 0 3 1.5 2.5 5.0 2 0.1 0.2 "
        f"{lx!r} {ly!r} {th + byaw!r} {x!r} {y!r} {th!r} 0.3 0.0 0.5 0.3 1000000 {t} host {t}\n"
    )


def test_robotlaser1_geometry_and_mounting(tmp_path: Path) -> None:
    bfl = (0.2, 0.1, 0.05)
    text = robotlaser((1.0, 2.0, math.pi / 2), bfl, 10.0) + robotlaser((1.5, 2.0, 0.3), bfl, 10.2)
    # A FLASER line too: auto prefers ROBOTLASER1.
    text += "FLASER 2 1 2 0 0 0 0 0 0 10.1 host 0.1\n"
    log = read_carmen(write(tmp_path, text))
    assert log.meta["laser_message"] == "ROBOTLASER1"
    np.testing.assert_allclose(log.angles, [-1.0, 0.0, 1.0])
    assert log.range_max == 5.0  # the line's maximum_range
    np.testing.assert_array_equal(log.ranges[0], [1.5, 2.5, 5.0])
    np.testing.assert_allclose(log.odom_poses, [[1.0, 2.0, math.pi / 2], [1.5, 2.0, 0.3]])
    # robot⁻¹ ∘ laser: by hand the laser of the first line is at (0.9, 2.2, π/2 + 0.05).
    np.testing.assert_allclose(log.base_from_laser, bfl, atol=1e-12)
    assert log.scan(0).max_range.tolist() == [False, False, True]  # 5.0 >= range_max
    flaser = read_carmen(write(tmp_path, text), laser="FLASER")
    assert len(flaser) == 1


def test_robotlaser1_varying_offset_needs_base_from_laser(tmp_path: Path) -> None:
    # A corrected log: the third line's laser pose is not where the mounting puts it.
    text = (
        robotlaser((1.0, 2.0, 0.0), (0.2, 0.0, 0.0), 1.0)
        + robotlaser((1.0, 2.0, 0.0), (0.2, 0.0, 0.0), 2.0)
        + robotlaser((1.0, 2.0, 0.0), (0.5, 0.0, 0.0), 3.0)
    )
    p = write(tmp_path, text)
    with pytest.raises(LogError, match=r"line 3: field `laser_x`.*base_from_laser"):
        read_carmen(p)
    log = read_carmen(p, base_from_laser=(0.2, 0.0, 0.0), truth="laser_pose")
    np.testing.assert_allclose(log.true_poses[2], [1.3, 2.0, 0.0], atol=1e-12)


def test_robotlaser1_lines_keep_their_own_geometry(tmp_path: Path) -> None:
    text = (
        robotlaser((0, 0, 0), (0, 0, 0), 1.0)
        + robotlaser((0, 0, 0), (0, 0, 0), 2.0, res=0.5, start=-0.5, fov=1.0)
        + robotlaser((0, 0, 0), (0, 0, 0), 3.0)
    )
    log = read_carmen(write(tmp_path, text))
    assert log.geometry_index.tolist() == [0, 1, 0]
    np.testing.assert_allclose(log.scan(0).angles, [-1.0, 0.0, 1.0])
    np.testing.assert_allclose(log.scan(1).angles, [-0.5, 0.0, 0.5])
    assert any("2 scan geometries" in n for n in log.notes)
    with pytest.raises(ConfigError, match=r"override one geometry, and the ROBOTLASER1 lines"):
        read_carmen(write(tmp_path, text), angle_increment=0.5)
    # Old-format lines have no geometry but the count, guessed from it: it must not change.
    flaser = "FLASER 2 1 2 0 0 0 0 0 0 1.0 host 1.0\nFLASER 3 1 2 3 0 0 0 0 0 0 2.0 host 2.0\n"
    with pytest.raises(LogError, match=r"line 2: field `num_readings`: 3, but line 1 has 2"):
        read_carmen(write(tmp_path, flaser))


def test_robotlaser1_angles_must_agree_with_the_field_of_view(tmp_path: Path) -> None:
    """A neighbour of issue 28, 9 (a bag's angle_max): 3 readings 0.5 rad apart span 1 rad, not
    the lines' field of view of 2 rad. Refused, naming the line and the field, unless the
    caller gives the increment; one step less is a driver's end beam counted apart, and is
    read. A later line of another field of view is checked as the first."""
    zero = (0.0, 0.0, 0.0)
    p = write(tmp_path, robotlaser(zero, zero, 1.0, res=0.5) + robotlaser(zero, zero, 2.0, res=0.5))
    with pytest.raises(LogError, match=r"line 1: field `field_of_view` is 2 rad, but .* = 1 rad"):
        read_carmen(p)
    np.testing.assert_allclose(read_carmen(p, angle_increment=0.5).angles, [-1.0, -0.5, 0.0])
    for res in (2.0 / 3.0, 1.0):  # 2 steps span 4/3 rad (one step short of 2 rad), 2 rad
        assert len(read_carmen(write(tmp_path, robotlaser(zero, zero, 1.0, res=res)))) == 1
    # A later line of another geometry is read as its own (issue 24, point 5), and checked as
    # the first: one step more (the end beam counted apart) is read, more is refused.
    wider = robotlaser(zero, zero, 2.0, fov=3.0)
    assert len(read_carmen(write(tmp_path, robotlaser(zero, zero, 1.0) + wider))) == 2
    widest = robotlaser(zero, zero, 2.0, fov=5.0)
    with pytest.raises(LogError, match=r"line 2: field `field_of_view` is 5 rad"):
        read_carmen(write(tmp_path, robotlaser(zero, zero, 1.0) + widest))


def test_robotlaser1_truncated(tmp_path: Path) -> None:
    line = robotlaser((0, 0, 0), (0, 0, 0), 1.0).split()
    with pytest.raises(LogError, match=r"line 1: truncated line: ROBOTLASER1"):
        read_carmen(write(tmp_path, " ".join(line[:20]) + "\n"))
    with pytest.raises(LogError, match=r"line 1: field `num_remissions`"):
        read_carmen(write(tmp_path, " ".join(line[:12] + ["x"] + line[13:]) + "\n"))


# --- errors -----------------------------------------------------------------------------------

GOOD = "FLASER 3 1 2 3 0 0 0 0 0 0 1.0 host 1.0\n"


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        # A cut line: the poses are missing.
        (GOOD + "FLASER 3 1 2 3 0 0\n", r"line 2: truncated line: FLASER needs at least 11"),
        (GOOD + "FLASER\n", r"line 2: truncated line"),
        (GOOD + "FLASER 3 1 x 3 0 0 0 0 0 0 2.0 host 2.0\n", r"line 2: field `range\[1\]`.*'x'"),
        (GOOD + "FLASER 3 1 2 3 0 0 0 nan 0 0 2.0 host 2.0\n", r"line 2: field `odom_x`"),
        (GOOD + "FLASER 3 1 2 3 0 0 0 0 0 inf 2.0 host 2.0\n", r"line 2: field `odom_theta`"),
        (GOOD + "FLASER 3 1 -2 3 0 0 0 0 0 0 2.0 host 2.0\n", r"field `range\[1\]`: .*negative"),
        (GOOD + "FLASER 3.5 1 2 3 0 0 0 0 0 0 2.0 host 2.0\n", r"field `num_readings`"),
        (GOOD + "FLASER 0 0 0 0 0 0 0 2.0 host 2.0\n", r"field `num_readings`"),
        # num_readings says 4 but there are 3 ranges: the trailer looks one field short.
        (GOOD + "FLASER 4 1 2 3 0 0 0 0 0 0 2.0 host 2.0\n", r"line 2: 2 fields after.*line 1"),
        # num_readings says 2 but there are 3 ranges: one field too many after the poses.
        (GOOD + "FLASER 2 1 2 3 0 0 0 0 0 0 2.0 host 2.0\n", r"line 2: 4 fields after"),
        # A consistent line with another beam count.
        (GOOD + "FLASER 2 1 2 0 0 0 0 0 0 2.0 host 2.0\n", r"line 2: field `num_readings`: 2"),
        (GOOD + "FLASER 3 1 2 3 0 0 0 0 0 0 x host 2.0\n", r"line 2: field `ipc_timestamp`"),
        (GOOD + "FLASER 3 1 2 3 0 0 0 0 0 0 2.0 host y\n", r"line 2: field `logger_timestamp`"),
        (GOOD + "FLASER 3 1 2 3 0 0 0 0 0 0 0.5 host 2.0\n", r"line 2: field `ipc_timestamp`: 0.5"),
        ("ODOM 0 0 0 0 0\n" + GOOD, r"line 1: truncated line: ODOM"),
        ("ODOM 0 0 x 0 0 0\n" + GOOD, r"line 1: field `theta`"),
        ("PARAM robot_frontlaser_offset abc\n" + GOOD, r"line 1: field `robot_frontlaser_offset`"),
        ("PARAM robot_frontlaser_offset\n" + GOOD, r"line 1: PARAM"),
        ("FLASER 1 1 0 0 0 0 0 0\n", r"line 1: field `num_readings`: a 1-beam FLASER"),
        ("ODOM 0 0 0 0 0 0 1.0 host 1.0\n", r"no laser lines"),
        ("", r"no laser lines"),
    ],
)
def test_bad_input_names_file_line_and_field(tmp_path: Path, text: str, pattern: str) -> None:
    p = write(tmp_path, text)
    with pytest.raises(LogError, match=pattern) as info:
        read_carmen(p)
    assert str(p) in str(info.value)
    assert type(info.value) is LogError


def test_missing_laser_type_and_files(tmp_path: Path) -> None:
    p = write(tmp_path, GOOD)
    with pytest.raises(LogError, match=r"no ROBOTLASER1 lines.*FLASER ×1"):
        read_carmen(p, laser="ROBOTLASER1")
    with pytest.raises(LogError, match="file not found"):
        read_carmen(tmp_path / "absent.log")
    gz = tmp_path / "cut.log.gz"
    gz.write_bytes(gzip.compress((GOOD * 50).encode())[:-20])
    with pytest.raises(LogError, match=r"cut.log.gz: cannot decompress"):
        read_carmen(gz)


def test_bad_arguments(tmp_path: Path) -> None:
    p = write(tmp_path, GOOD)
    with pytest.raises(ConfigError, match="laser"):
        read_carmen(p, laser="XLASER")
    with pytest.raises(ConfigError, match="truth"):
        read_carmen(p, truth="gps")
    with pytest.raises(ConfigError, match="period"):
        read_carmen(p, period=0.0)
    with pytest.raises(ConfigError, match="base_from_laser"):
        read_carmen(p, base_from_laser=(0.0, math.nan, 0.0))
    with pytest.raises(LogError, match="range_max"):
        read_carmen(p, range_min=2.0, range_max=1.0)


# --- RecordedLog ------------------------------------------------------------------------------


def recorded(**over: object) -> RecordedLog:
    fields: dict[str, object] = {
        "ranges": np.ones((4, 5)),
        "times": np.arange(4.0),
        "odom_poses": np.zeros((4, 3)),
        "angle_min": -1.0,
        "angle_increment": 0.5,
        "range_min": 0.0,
        "range_max": 10.0,
    }
    fields.update(over)
    return RecordedLog(**fields)  # type: ignore[arg-type]


def test_recorded_log_defaults_and_read_only() -> None:
    log = recorded()
    assert len(log) == 4 and log.beams == 5
    assert log.ranges.dtype == np.float32
    assert np.isnan(log.true_poses).all() and log.true_poses.shape == (4, 3)
    assert not log.has_truth
    assert log.odom_stream.shape == (0, 3) and log.odom_times.shape == (0,)
    with pytest.raises(ValueError, match="read-only"):
        log.ranges[0, 0] = 2.0
    scan = log.scan(2)
    assert scan.angle_min == -1.0 and scan.angle_increment == 0.5 and scan.range_max == 10.0
    np.testing.assert_allclose(log.angles, [-1.0, -0.5, 0.0, 0.5, 1.0])


def test_recorded_log_subset_and_with_map() -> None:
    log = recorded(odom_times=[0.0, 1.5, 3.5], odom_stream=np.zeros((3, 3)))
    sub = log.subset(1, 3)
    np.testing.assert_array_equal(sub.times, [1.0, 2.0])
    np.testing.assert_array_equal(sub.odom_times, [1.5])
    with pytest.raises(LogError, match="selects no scans"):
        log.subset(4)
    grid = sievemcl.OccupancyGrid(np.zeros((3, 3), dtype=np.int8), 0.5)
    assert log.with_map(grid).map is grid and log.map is None


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"ranges": np.ones(5)}, "ranges"),
        ({"ranges": np.ones((0, 5))}, "ranges"),
        ({"times": np.arange(3.0)}, "times"),
        ({"times": [0.0, 2.0, 1.0, 3.0]}, "times"),
        ({"times": [0.0, np.nan, 1.0, 3.0]}, "times"),
        ({"odom_poses": np.zeros((4, 2))}, "odom_poses"),
        ({"odom_poses": np.full((4, 3), np.inf)}, "odom_poses"),
        ({"true_poses": np.zeros((3, 3))}, "true_poses"),
        ({"true_poses": [[0, 0, np.nan]] * 4}, "true_poses"),
        ({"angle_increment": 0.0}, "angle_increment"),
        ({"angle_min": "a"}, "angle_min"),
        ({"range_max": -1.0}, "range_max"),
        ({"base_from_laser": (0.0, 0.0)}, "base_from_laser"),
        ({"odom_times": [0.0], "odom_stream": np.zeros((2, 3))}, "odom_stream"),
        ({"map": "wean.dat"}, "map"),
    ],
)
def test_recorded_log_validates_each_field(over: dict[str, object], field: str) -> None:
    with pytest.raises(LogError, match=field):
        recorded(source="x.log", **over)


# --- the shared real log ----------------------------------------------------------------------


def test_laserazos_real_log(shared_file: Callable[[str], Path]) -> None:
    p = shared_file("csm_laserazos/laserazosSM3.log")
    log = read_carmen(p)
    assert len(log) == 778 and log.beams == 361  # SOURCES.md
    assert log.meta["laser_message"] == "FLASER"
    # 361 beams: −90° … +90° in 0.5° steps.
    assert log.angles[0] == pytest.approx(-math.pi / 2)
    assert log.angles[-1] == pytest.approx(math.pi / 2)
    assert log.angles[180] == pytest.approx(0.0, abs=1e-12)
    # The lines end after odom_theta: no time stamps, so times come from the index.
    assert log.times_synthesized
    np.testing.assert_allclose(log.times[:3], [0.0, 0.1, 0.2])
    # First line, read by eye: odometry 0.536604 -0.437674 -1.002273, first range 3.727.
    np.testing.assert_allclose(log.odom_poses[0], [0.536604, -0.437674, -1.002273])
    assert log.ranges[0, 0] == pytest.approx(3.727)
    # csm writes NaN for invalid readings; the valid ones are an 8 m laser's.
    assert np.isnan(log.ranges).any()
    finite = log.ranges[np.isfinite(log.ranges)]
    assert 0.0 < finite.min() and finite.max() < 8.0
    assert log.base_from_laser == (0.0, 0.0, 0.0)  # no PARAM lines
    # Both poses of every line are the same in this file: "truth" would be the odometry.
    truth = read_carmen(p, truth="laser_pose", range_max=8.0).true_poses
    np.testing.assert_allclose(truth, log.odom_poses, atol=1e-12)
    assert log.scan(0).valid.sum() == 361 - np.isnan(log.ranges[0]).sum()


def test_scans_sharing_a_timestamp_are_kept_with_a_note(tmp_path: Path) -> None:
    # One rule for every reader and writer: equal stamps are kept, said in a note, and the
    # trajectory of such a log can be written (write_tum accepts equal times).
    text = (
        "FLASER 2 1 2 0 0 0 0 0 0 5.0 host 5.0\n"
        "FLASER 2 1 2 0.1 0 0 0.1 0 0 5.0 host 5.0\n"
        "FLASER 2 1 2 0.2 0 0 0.2 0 0 5.1 host 5.1\n"
    )
    log = read_carmen(write(tmp_path, text))
    assert len(log) == 3 and log.times.tolist() == [5.0, 5.0, 5.1]
    assert any("share their timestamp" in n for n in log.notes), log.notes
    from sievemcl.io import read_tum, write_tum

    p = write_tum(tmp_path / "t.tum", log.times, log.odom_poses)
    assert read_tum(p)[0].tolist() == [5.0, 5.0, 5.1]
