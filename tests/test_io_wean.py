"""The CMU Wean Hall map and logs (sievemcl.io.wean).

Tiny hand-written files pin the conventions (axes, units, beam order, mounting pose) and every
error path; the shared real files (SOURCES.md) check counts, the picture's orientation, and that
a log runs through the localizer.
"""

from __future__ import annotations

import gzip
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from sievemcl import ConfigError, LogError, MapError
from sievemcl.experiments import run_log
from sievemcl.io import read_wean_log, read_wean_map

HEADER = """\
robot_specifications->global_mapsize_x  100
robot_specifications->global_mapsize_y  150
robot_specifications->resolution 50
robot_specifications->autoshifted_x 0
robot_specifications->autoshifted_y 0

"""
# size_y = 3, size_x = 2: two file rows (x = 0, 1) of three values (y = 0, 1, 2).
TINY_MAP = HEADER + "global_map[0]: 3 2\n1.0 0.0 -1\n0.9 0.5 0.1\n"


def write(tmp_path: Path, text: str, name: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# --- map --------------------------------------------------------------------------------------


def test_map_axes_by_hand(tmp_path: Path) -> None:
    grid = read_wean_map(write(tmp_path, TINY_MAP, "tiny.dat"))
    assert isinstance(grid, sievemcl.OccupancyGrid)
    assert grid.shape == (3, 2)  # rows = size_y, columns = size_x
    assert grid.resolution == pytest.approx(0.5)  # 50 cm
    assert grid.origin == (0.0, 0.0, 0.0)
    # data[row = y, col = x] is file row x, value y; occ = 1 − value:
    # (x0: 1.0 → free, 0.0 → occupied, −1 → unknown; x1: 0.9 → free, 0.5 → unknown, 0.1 → occ).
    np.testing.assert_array_equal(grid.data, [[0, 0], [100, -1], [-1, 100]])
    # The world point (0.25 m, 0.75 m) is in cell (col 0, row 1): x = 0 of the file, y = 1.
    np.testing.assert_array_equal(grid.world_to_cells([[0.25, 0.75]]), [[0, 1]])
    assert grid.data[1, 0] == 100
    np.testing.assert_allclose(grid.cells_to_world([[1, 2]]), [[0.75, 1.25]])


def test_map_thresholds_and_gzip(tmp_path: Path) -> None:
    # free_thresh 0.05: occ 0.1 (value 0.9) is no longer free.
    grid = read_wean_map(write(tmp_path, TINY_MAP, "tiny.dat"), free_thresh=0.05)
    assert grid.data[0, 1] == -1
    # occupied_thresh 0.4: occ 0.5 (value 0.5) becomes occupied.
    grid = read_wean_map(write(tmp_path, TINY_MAP, "tiny.dat"), occupied_thresh=0.4)
    assert grid.data[1, 1] == 100
    gz = tmp_path / "tiny.dat.gz"
    gz.write_bytes(gzip.compress(TINY_MAP.encode()))
    np.testing.assert_array_equal(read_wean_map(gz).data, [[0, 0], [100, -1], [-1, 100]])


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (HEADER + "global_map[0]: 3 2\n1.0 0.0\n0.9 0.5 0.1\n", r"line 8: field `global_map\[0\]`"),
        (HEADER + "global_map[0]: 3 2\n1.0 0.0 -1\n", r"1 map rows, expected size_x = 2"),
        (TINY_MAP + "1 1 1\n", r"line 10: more than size_x = 2"),
        (HEADER + "global_map[0]: 3 2\n1 1 1\n1 x 1\n", r"line 9: field `global_map\[1\]\[1\]`"),
        (HEADER + "global_map[0]: 3 2\n1 1 1\n1 nan 1\n", r"line 9: field `global_map\[1\]\[1\]`"),
        (HEADER + "global_map[0]: 3 2\n1 1 1.5\n1 1 1\n", r"line 8: .*\[0\]\[2\].*got 1.5"),
        (HEADER + "global_map[0]: 3\n", r"line 7: field `global_map\[0\]`"),
        (HEADER + "global_map[0]: 0 2\n", r"line 7: field `global_map\[0\]`"),
        (HEADER, r"no 'global_map\[0\]: size_y size_x' line"),
        ("robot_specifications->resolution 10\nhello\n", r"line 2: expected a header line"),
        ("robot_specifications->resolution\n", r"line 1: expected 'robot_specifications->key"),
        ("global_map[0]: 1 1\n1\n", r"field `resolution`: missing"),
        ("robot_specifications->resolution ten\nglobal_map[0]: 1 1\n1\n", r"line 1: .*resolution"),
        ("robot_specifications->resolution 0\nglobal_map[0]: 1 1\n1\n", r"resolution`: must be"),
        (
            "robot_specifications->resolution 10\nrobot_specifications->autoshifted_x 5\n"
            "global_map[0]: 1 1\n1\n",
            r"line 2: field `autoshifted_x`",
        ),
    ],
)
def test_bad_map_names_file_line_and_field(tmp_path: Path, text: str, pattern: str) -> None:
    p = write(tmp_path, text, "bad.dat")
    with pytest.raises(MapError, match=pattern) as info:
        read_wean_map(p)
    assert str(p) in str(info.value)


def test_bad_map_arguments_and_files(tmp_path: Path) -> None:
    p = write(tmp_path, TINY_MAP, "tiny.dat")
    with pytest.raises(MapError, match="free_thresh"):
        read_wean_map(p, free_thresh=0.7)
    with pytest.raises(MapError, match="occupied_thresh"):
        read_wean_map(p, occupied_thresh=1.5)
    with pytest.raises(MapError, match="file not found"):
        read_wean_map(tmp_path / "absent.dat")


def test_real_map_counts_and_orientation(shared_file: Callable[[str], Path]) -> None:
    grid = read_wean_map(shared_file("cmu_wean_hall/wean.dat.gz"))
    assert grid.shape == (800, 800) and grid.resolution == pytest.approx(0.1)
    # (free, occupied, unknown) at map_saver's thresholds on occ = 1 − value: the corridors
    # are free (values near 1), the walls occupied, the outside unknown.
    assert grid.class_counts() == (48332, 20197, 571471)
    # Orientation as wean.gif draws it (x right, y up): the long corridor runs along x, and the
    # room block at the east end lies north of the west corridor. A transposed reading swaps
    # the spans; a mirrored one puts the block south.
    rows, cols = np.nonzero(grid.data == 0)
    x_span = np.subtract(*np.percentile(cols, [95, 5])) * grid.resolution
    y_span = np.subtract(*np.percentile(rows, [95, 5])) * grid.resolution
    assert x_span > 2.0 * y_span > 0
    west, east = cols < 400, cols >= 550
    assert (rows[east].mean() - rows[west].mean()) * grid.resolution > 8.0


# --- log --------------------------------------------------------------------------------------


def l_line(
    robot_cm: tuple[float, float, float],
    forward_cm: float,
    ts: float,
    ranges_cm: list[float] | None = None,
) -> str:
    x, y, th = robot_cm
    xl, yl = x + forward_cm * math.cos(th), y + forward_cm * math.sin(th)
    r = ranges_cm if ranges_cm is not None else [10.0 * (k + 1) for k in range(180)]
    return f"L {x} {y} {th} {xl!r} {yl!r} {th} " + " ".join(f"{v:g}" for v in r) + f" {ts}\n"


TINY_LOG = (
    "O 100 200 1.5707963267948966 0.01\n"
    + l_line((100, 200, math.pi / 2), 25.0, 0.05)
    + "O 110 200 0.5 0.10\n"
    + l_line((110, 205, 0.5), 25.0, 0.15)
)


def test_log_fields_by_hand(tmp_path: Path) -> None:
    log = read_wean_log(write(tmp_path, TINY_LOG, "tiny.log"))
    assert len(log) == 2 and log.beams == 180
    np.testing.assert_allclose(log.odom_poses, [[1.0, 2.0, math.pi / 2], [1.1, 2.05, 0.5]])
    np.testing.assert_allclose(log.times, [0.05, 0.15])
    # cm → m, as float32; r1 = 10 cm, r180 = 1800 cm.
    assert log.ranges.dtype == np.float32
    assert log.ranges[0, 0] == pytest.approx(0.1) and log.ranges[0, 179] == pytest.approx(18.0)
    # Counter-clockwise from the right: beam 0 at −90°, beam 90 straight ahead, beam 179 at +89°.
    assert log.angles[0] == pytest.approx(-math.pi / 2)
    assert log.angles[90] == pytest.approx(0.0, abs=1e-12)
    assert math.degrees(log.angles[179]) == pytest.approx(89.0)
    # The laser 25 cm ahead on the L lines gives base_from_laser (0.25 m, 0, 0).
    np.testing.assert_allclose(log.base_from_laser, (0.25, 0.0, 0.0), atol=1e-12)
    assert log.scan(0).base_from_laser == pytest.approx((0.25, 0.0, 0.0))
    np.testing.assert_allclose(log.odom_times, [0.01, 0.10])
    np.testing.assert_allclose(log.odom_stream, [[1.0, 2.0, math.pi / 2], [1.1, 2.0, 0.5]])
    assert np.isnan(log.true_poses).all() and log.map is None
    assert log.range_max == pytest.approx(81.83)
    np.testing.assert_array_equal(log.meta["lines"], [2, 4])


def test_beam_zero_points_to_the_robot_right(tmp_path: Path) -> None:
    # Robot at the origin facing +y: its right is +x, its left −x.
    ranges = [100.0] * 180
    log = read_wean_log(write(tmp_path, l_line((0, 0, math.pi / 2), 0.0, 0.0, ranges), "a.log"))
    heading = log.odom_poses[0, 2] + log.base_from_laser[2] + log.angles
    end = log.ranges[0, :, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    np.testing.assert_allclose(end[0], [1.0, 0.0], atol=1e-6)  # r1: right
    np.testing.assert_allclose(end[90], [0.0, 1.0], atol=1e-6)  # r91: ahead
    assert end[179, 0] < -0.99  # r180: left


def test_log_with_map_gzip_and_overrides(tmp_path: Path) -> None:
    gz = tmp_path / "tiny.log.gz"
    gz.write_bytes(gzip.compress(TINY_LOG.encode()))
    m = write(tmp_path, TINY_MAP, "tiny.dat")
    log = read_wean_log(gz, map_path=m, base_from_laser=(0.3, 0.0, 0.0), range_max=20.0)
    assert log.name == "tiny" and log.map is not None and log.map.shape == (3, 2)
    assert log.base_from_laser == (0.3, 0.0, 0.0) and log.range_max == 20.0
    # r180 = 18 m is below range_max 20 m: a valid reading.
    assert log.scan(0).valid.all()
    with pytest.raises(ConfigError, match="base_from_laser"):
        read_wean_log(gz, base_from_laser=(0.3, 0.0))


GOOD_L = l_line((0, 0, 0), 25.0, 1.0)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (GOOD_L + GOOD_L.rsplit(" ", 2)[0] + "\n", r"line 2: truncated line: an L line has 188"),
        (GOOD_L + GOOD_L.strip() + " 7\n", r"line 2: too many fields"),
        (GOOD_L + "O 1 2 3\n", r"line 2: truncated line: an O line has 5"),
        (GOOD_L + "O 1 2 3 4 5\n", r"line 2: too many fields"),
        (GOOD_L + "O 1 x 3 4\n", r"line 2: field `y`"),
        (GOOD_L + "O 1 2 nan 4\n", r"line 2: field `theta`"),
        (GOOD_L + GOOD_L.replace(" 0 0 0 ", " 0 nan 0 ", 1), r"line 2: field `y`"),
        (GOOD_L + GOOD_L.replace(" 30 ", " abc ", 1), r"line 2: field `r\[2\]`: .*'abc'"),
        (GOOD_L + GOOD_L.replace(" 30 ", " -30 ", 1), r"line 2: field `r\[2\]`: .*negative"),
        (GOOD_L + GOOD_L.replace(" 1.0\n", " x\n"), r"line 2: field `ts`"),
        (GOOD_L + GOOD_L.replace(" 1.0\n", " 0.5\n"), r"line 2: field `ts`: 0.5 is earlier"),
        (GOOD_L + "X 1 2 3\n", r"line 2: unknown record type 'X'"),
        ("O 1 2 3 4\n", r"no laser \(L\) lines"),
        # The laser 40 cm ahead on one line: not one mounting pose.
        (GOOD_L * 2 + l_line((0, 0, 0), 40.0, 2.0), r"line 3: field `xl`.*base_from_laser"),
    ],
)
def test_bad_log_names_file_line_and_field(tmp_path: Path, text: str, pattern: str) -> None:
    p = write(tmp_path, text, "bad.log")
    with pytest.raises(LogError, match=pattern) as info:
        read_wean_log(p)
    assert str(p) in str(info.value)
    assert type(info.value) is LogError


def test_missing_log_file(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="file not found"):
        read_wean_log(tmp_path / "absent.log")


# --- the shared real logs ---------------------------------------------------------------------


@pytest.mark.parametrize("name", ["robotdata1.log.gz", "robotdata3.log.gz"])
def test_real_logs(shared_file: Callable[[str], Path], name: str) -> None:
    p = shared_file(f"cmu_wean_hall/{name}")
    with gzip.open(p, "rt") as f:
        kinds = [line.split(maxsplit=1)[0] for line in f if line.strip()]
    n_l, n_o = kinds.count("L"), kinds.count("O")
    assert n_l + n_o == len(kinds)  # only O and L records
    log = read_wean_log(p)
    assert len(log) == n_l and len(log.odom_stream) == n_o
    assert n_l == {"robotdata1.log.gz": 713, "robotdata3.log.gz": 1241}[name]  # SOURCES.md
    assert log.beams == 180
    # instruct.txt: "approximately 25 cm offset forward".
    np.testing.assert_allclose(log.base_from_laser, (0.25, 0.0, 0.0), atol=1e-6)
    assert np.all(np.diff(log.times) > 0)
    assert np.isfinite(log.ranges).all() and log.ranges.min() > 0.0
    # Readings >= 8183 cm are SICK status codes; every other one is a distance under 60 m.
    no_return = log.ranges >= np.float32(81.83)
    assert log.ranges[~no_return].max() < 60.0 and log.ranges.max() <= np.float32(81.91)
    # They are all max-range readings (float32(81.83) is not below range_max 81.83).
    i = int(np.argmax(no_return.sum(axis=1)))
    assert no_return[i].sum() > 0
    assert log.scan(i).max_range.sum() == no_return[i].sum()


def test_real_log_runs_through_the_localizer(shared_file: Callable[[str], Path]) -> None:
    """Proves the pieces fit (reader → RecordedLog → run_log on the Wean map); no accuracy
    claim: 50 scans are far too few to localize globally in a building."""
    log = read_wean_log(
        shared_file("cmu_wean_hall/robotdata1.log.gz"),
        map_path=shared_file("cmu_wean_hall/wean.dat.gz"),
    ).subset(0, 50)
    start = time.perf_counter()
    res = run_log(log, {"min_particles": 200, "max_particles": 1000, "seed": 7}, init="global")
    assert time.perf_counter() - start < 10.0
    assert res.estimates.shape == (50, 3)
    assert np.isfinite(res.estimates).all()
    assert res.updated.any()
    # Estimates lie on the map.
    assert log.map is not None
    cells = log.map.world_to_cells(res.estimates[:, :2])
    assert ((cells >= 0) & (cells < 800)).all()
    assert np.isnan(res.truth).all()
