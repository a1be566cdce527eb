"""sievemcl.RayCaster: each method against an independent numpy reference; batch API; errors."""

from __future__ import annotations

import math
import threading
import time
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from sievemcl import ConfigError, OccupancyGrid, RayCaster

METHODS = ["exact", "bresenham", "raymarch", "lut"]


_OBSTACLES: dict[tuple[int, bool], tuple[OccupancyGrid, np.ndarray, np.ndarray]] = {}


def _obstacles(grid: OccupancyGrid, unknown_is_obstacle: bool) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the obstacle cells (occupied ≥ 65; unknown −1 or 26..64 if asked), cached."""
    key = (id(grid), unknown_is_obstacle)
    if key not in _OBSTACLES or _OBSTACLES[key][0] is not grid:
        data = grid.data
        blocked = data >= 65
        if unknown_is_obstacle:
            blocked |= (data < 0) | ((data > 25) & (data < 65))
        _OBSTACLES[key] = (grid, *np.nonzero(blocked))
    return _OBSTACLES[key][1], _OBSTACLES[key][2]


def reference(
    grid: OccupancyGrid,
    x: float,
    y: float,
    theta: float,
    max_range: float,
    unknown_is_obstacle: bool = True,
    off_map_is_obstacle: bool = True,
) -> float:
    """Exact range by brute force: the slab-method entry parameter into every obstacle square."""
    ox, oy, yaw = grid.origin
    res = grid.resolution
    c, s = math.cos(yaw), math.sin(yaw)
    gx = (c * (x - ox) + s * (y - oy)) / res
    gy = (-s * (x - ox) + c * (y - oy)) / res
    dx, dy = math.cos(theta - yaw), math.sin(theta - yaw)
    h, w = grid.height, grid.width
    inside = 0 <= gx < w and 0 <= gy < h
    best = math.inf
    if off_map_is_obstacle:
        if not inside:
            return 0.0
        for p, d, hi in ((gx, dx, w), (gy, dy, h)):
            if d > 0:
                best = min(best, (hi - p) / d)
            elif d < 0:
                best = min(best, -p / d)
    rows, cols = _obstacles(grid, unknown_is_obstacle)
    t0 = np.zeros(len(cols))
    t1 = np.full(len(cols), np.inf)
    ok = np.ones(len(cols), dtype=bool)
    for p, d, lo in ((gx, dx, cols.astype(float)), (gy, dy, rows.astype(float))):
        if d == 0:
            ok &= (lo <= p) & (p < lo + 1)
        else:
            a, b = (lo - p) / d, (lo + 1 - p) / d
            t0 = np.maximum(t0, np.minimum(a, b))
            t1 = np.minimum(t1, np.maximum(a, b))
    hit = ok & (t0 < t1)
    if hit.any():
        best = min(best, float(t0[hit].min()))
    return min(best * res, max_range)


def random_grid(rng: np.random.Generator, yaw: float = 0.0) -> OccupancyGrid:
    h, w = rng.integers(5, 30, size=2)
    u = rng.random((h, w))
    data = np.where(u < 0.15, 100, np.where(u < 0.2, -1, 0)).astype(np.int8)
    return OccupancyGrid(data, 0.1, origin=(rng.uniform(-2, 2), rng.uniform(-2, 2), yaw))


def random_poses(rng: np.random.Generator, grid: OccupancyGrid, n: int) -> np.ndarray:
    ox, oy, yaw = grid.origin
    g = rng.uniform(-0.2, 1.2, size=(n, 2)) * [grid.width, grid.height] * grid.resolution
    c, s = math.cos(yaw), math.sin(yaw)
    x = ox + c * g[:, 0] - s * g[:, 1]
    y = oy + s * g[:, 0] + c * g[:, 1]
    return np.column_stack([x, y, rng.uniform(-math.pi, math.pi, n)])


def test_hand_made_room_known_ranges() -> None:
    data = np.zeros((6, 10), dtype=np.int8)
    data[:, 7] = 100  # a wall at x in [3.5, 4.0) m
    grid = OccupancyGrid(data, 0.5)
    poses = np.array([[1.3, 1.1, 0.0], [1.3, 1.1, math.pi / 2]])
    angles = np.array([0.0, math.pi / 2, math.pi])
    rc = RayCaster(grid, "exact", max_range=20.0)
    r = rc.cast(poses, angles)
    assert r.dtype == np.float32 and r.shape == (2, 3)
    # Pose 0 heading +x: wall face 2.2 m ahead; +y: top edge at 3.0 m, 1.9 m; -x: edge 1.3 m.
    np.testing.assert_allclose(r[0], [2.2, 1.9, 1.3], atol=1e-6)
    # Pose 1 heads +y: the angles are relative to it.
    np.testing.assert_allclose(r[1], [1.9, 1.3, 1.1], atol=1e-6)
    assert rc.rays_cast == 6
    rc.cast(poses, angles)
    assert rc.rays_cast == 12
    assert (rc.method, rc.max_range, rc.theta_bins) == ("exact", 20.0, 360)
    assert rc.unknown_is_obstacle and rc.off_map_is_obstacle
    assert "exact" in repr(rc)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("yaw", [0.0, 0.83])
@pytest.mark.parametrize("unknown", [True, False])
@pytest.mark.parametrize("off_map", [True, False])
def test_methods_against_reference(method: str, yaw: float, unknown: bool, off_map: bool) -> None:
    rng = np.random.default_rng(zlib.crc32(f"{method} {yaw} {unknown} {off_map}".encode()))
    grid = random_grid(rng, yaw)
    rc = RayCaster(
        grid,
        method,
        max_range=4.0,
        unknown_is_obstacle=unknown,
        off_map_is_obstacle=off_map,
        theta_bins=72,
    )
    poses = random_poses(rng, grid, 40)
    angles = np.linspace(-math.pi, math.pi, 9)[:-1] + 0.05
    got = rc.cast(poses, angles)
    assert got.shape == (40, 8)
    res = grid.resolution
    near = 0
    for i, (x, y, h) in enumerate(poses):
        for k, a in enumerate(angles):
            want = reference(grid, x, y, h + a, 4.0, unknown, off_map)
            r = float(got[i, k])
            if method in ("exact", "raymarch"):
                assert r == pytest.approx(want, abs=1e-4), (i, k)
            elif method == "lut":
                # Documented: the exact range from the cell centre along the bin centre.
                ox, oy, gyaw = grid.origin
                c, s = math.cos(gyaw), math.sin(gyaw)
                gx = (c * (x - ox) + s * (y - oy)) / res
                gy = (-s * (x - ox) + c * (y - oy)) / res
                if 0 <= gx < grid.width and 0 <= gy < grid.height:
                    cx, cy = grid.cell_to_world(int(gx), int(gy))
                    b = 2 * math.pi / 72
                    t = gyaw + (math.floor((h + a - gyaw) / b) % 72 + 0.5) * b
                    want = reference(grid, cx, cy, t, 4.0, unknown, off_map)
                assert r == pytest.approx(want, abs=1e-4 + 4.0 / 65534), (i, k)
            else:
                near += abs(r - want) <= math.sqrt(2) * res + 1e-4
    if method == "bresenham":
        assert near >= 0.8 * got.size, near


def test_unknown_and_off_map_policies() -> None:
    data = np.zeros((4, 20), dtype=np.int8)
    data[:, 5] = -1
    data[:, 12] = 100
    grid = OccupancyGrid(data, 0.1)
    pose = np.array([[0.05, 0.15, 0.0]])
    fwd = np.array([0.0])
    assert RayCaster(grid, "exact", max_range=5.0).cast(pose, fwd)[0, 0] == pytest.approx(0.45)
    free_unknown = RayCaster(grid, "exact", max_range=5.0, unknown_is_obstacle=False)
    assert free_unknown.cast(pose, fwd)[0, 0] == pytest.approx(1.15)
    back = np.array([math.pi])
    assert RayCaster(grid, "exact", max_range=5.0).cast(pose, back)[0, 0] == pytest.approx(0.05)
    open_edge = RayCaster(grid, "exact", max_range=5.0, off_map_is_obstacle=False)
    assert open_edge.cast(pose, back)[0, 0] == pytest.approx(5.0)
    # Starting off the map: 0 when off-map is an obstacle, else the ray enters the grid.
    outside = np.array([[-1.0, 0.15, 0.0]])
    for m in METHODS:
        assert RayCaster(grid, m, max_range=5.0).cast(outside, fwd)[0, 0] == 0.0
        r = RayCaster(grid, m, max_range=5.0, off_map_is_obstacle=False).cast(outside, fwd)
        assert r[0, 0] == pytest.approx(1.5, abs=0.1), m


def test_inside_obstacle_is_zero_and_nothing_hit_is_max_range() -> None:
    data = np.zeros((30, 30), dtype=np.int8)
    data[10, 10] = 100
    grid = OccupancyGrid(data, 0.1, origin=(0.0, 0.0, 0.3))
    angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    for m in METHODS:
        rc = RayCaster(grid, m, max_range=0.7, off_map_is_obstacle=False)
        inside = np.array([[*grid.cell_to_world(10, 10), 1.0]])
        assert np.all(rc.cast(inside, angles) == 0.0), m
        far = np.array([[*grid.cell_to_world(25, 25), 0.0]])
        assert np.all(rc.cast(far, angles) == np.float32(0.7)), m


def test_batch_is_deterministic_and_matches_single_rays() -> None:
    rng = np.random.default_rng(3)
    grid = random_grid(rng, 0.4)
    poses = random_poses(rng, grid, 500)
    angles = rng.uniform(-math.pi, math.pi, 33)
    for m in METHODS:
        rc = RayCaster(grid, m, max_range=3.0)
        a = rc.cast(poses, angles)
        b = rc.cast(poses, angles)
        assert np.array_equal(a, b)
        one = np.concatenate([rc.cast(poses[i : i + 1], angles) for i in range(0, 500, 50)])
        assert np.array_equal(one, a[::50])
        assert rc.rays_cast == 2 * 500 * 33 + 10 * 33
    # Lists and other real dtypes are accepted; empty batches give empty results.
    rc = RayCaster(grid, max_range=3.0)
    # The default method is the configuration's default `raycast_method` (auto), which picks a
    # concrete method and says why.
    assert rc.requested == sievemcl.Config().raycast_method == "auto"
    assert rc.method in ("lut", "pcddt", "cddt", "bresenham", "raymarch", "exact")
    assert rc.method in rc.choice and "auto" in rc.choice and rc.table_bytes > 0
    assert rc.cast([[0.1, 0.2, 0.0]], [0.0, 1.0]).shape == (1, 2)
    assert rc.cast(poses.astype(np.float32), angles).shape == (500, 33)
    assert rc.cast(np.zeros((0, 3)), angles).shape == (0, 33)
    assert rc.cast(poses, np.zeros(0)).shape == (500, 0)


def test_cast_releases_the_gil() -> None:
    grid = OccupancyGrid(np.zeros((400, 400), dtype=np.int8), 0.05)
    rc = RayCaster(grid, "exact", max_range=30.0)
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(0, 20, (4000, 2)), rng.uniform(-3, 3, 4000)])
    angles = np.linspace(-math.pi, math.pi, 100)
    ticks = [0]
    casting = threading.Event()
    done = threading.Event()

    def count() -> None:
        casting.wait()
        while not done.is_set():
            ticks[0] += 1

    t = threading.Thread(target=count)
    t.start()
    casting.set()
    time.sleep(0.01)
    before = ticks[0]
    start = time.perf_counter()
    rc.cast(poses, angles)
    elapsed = time.perf_counter() - start
    during = ticks[0] - before
    done.set()
    t.join()
    # With the GIL held the counter thread could not run at all during the call.
    assert elapsed > 0.02, "cast too fast to observe"
    assert during > 100, during


def test_bad_arguments_name_the_argument() -> None:
    grid = OccupancyGrid(np.zeros((10, 10), dtype=np.int8), 0.1)
    with pytest.raises(ConfigError, match="method"):
        RayCaster(grid, "bresenhem", max_range=1.0)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ConfigError, match="max_range"):
            RayCaster(grid, "exact", max_range=bad)
    with pytest.raises(ConfigError, match="theta_bins"):
        RayCaster(grid, "lut", max_range=1.0, theta_bins=0)
    with pytest.raises(ConfigError, match="memory_budget_mb"):
        RayCaster(grid, "lut", max_range=1.0, memory_budget_mb=0.0)
    with pytest.raises(TypeError):
        RayCaster(grid, "exact")  # max_range is required
    rc = RayCaster(grid, "exact", max_range=1.0)
    angles = np.zeros(3)
    for poses in (np.zeros((4, 2)), np.zeros(3), np.zeros((2, 3, 1))):
        with pytest.raises(ValueError, match="poses"):
            rc.cast(poses, angles)
    bad = np.zeros((4, 3))
    bad[2, 1] = math.nan
    with pytest.raises(ValueError, match="poses.*row 2"):
        rc.cast(bad, angles)
    with pytest.raises(ValueError, match="angles"):
        rc.cast(np.zeros((4, 3)), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="angles"):
        rc.cast(np.zeros((4, 3)), [0.0, math.inf])
    with pytest.raises(TypeError, match="poses"):  # text is no numbers: a TypeError (issue 28)
        rc.cast([["a", "b", "c"]], angles)
    assert rc.rays_cast == 0


def test_lut_over_budget_is_refused() -> None:
    grid = OccupancyGrid(np.zeros((1000, 1000), dtype=np.int8), 0.05)
    # 10^6 cells × 360 bins × 2 bytes = 720 MB > 1 MiB.
    with pytest.raises(ConfigError, match="lut table needs 720000000 bytes"):
        RayCaster(grid, "lut", max_range=10.0, memory_budget_mb=1.0)
    assert isinstance(sievemcl.ConfigError("x"), ValueError)


@pytest.mark.parametrize("name", ["turtlebot3_world", "willow-full-0.05"])
def test_real_map(shared_file: Callable[[str], Path], name: str) -> None:
    grid = OccupancyGrid.from_yaml(shared_file(f"maps/{name}.yaml"))
    rng = np.random.default_rng(7)
    free_rows, free_cols = np.nonzero(grid.data == 0)
    pick = rng.integers(0, len(free_rows), 30)
    res = grid.resolution
    ox, oy, _ = grid.origin
    poses = np.column_stack(
        [
            ox + (free_cols[pick] + rng.random(30)) * res,
            oy + (free_rows[pick] + rng.random(30)) * res,
            rng.uniform(-math.pi, math.pi, 30),
        ]
    )
    angles = np.linspace(-math.pi, math.pi, 12, endpoint=False)
    exact = RayCaster(grid, "exact", max_range=8.0, unknown_is_obstacle=False).cast(poses, angles)
    for i, (x, y, h) in enumerate(poses):
        for k, a in enumerate(angles):
            want = reference(grid, x, y, h + a, 8.0, unknown_is_obstacle=False)
            assert float(exact[i, k]) == pytest.approx(want, abs=1e-4)
    for m in ("bresenham", "raymarch"):
        got = RayCaster(grid, m, max_range=8.0, unknown_is_obstacle=False).cast(poses, angles)
        close = np.abs(got - exact) <= 2 * res
        # raymarch is exact; bresenham draws an integer line between cell centres (its docs).
        assert close.mean() >= (1.0 if m == "raymarch" else 0.75), (m, close.mean())
    # lut: exactly the range from the cell centre along the bin centre (its documented error),
    # on a 300 × 300 window around the poses' median cell (a whole-map table takes tens of
    # seconds to build on this machine; benches/raycast.rs builds them whole).
    c0, r0 = (int(np.median(v)) - 150 for v in (free_cols[pick], free_rows[pick]))
    c0, r0 = min(max(c0, 0), max(grid.width - 300, 0)), min(max(r0, 0), max(grid.height - 300, 0))
    ox0, oy0 = ox + c0 * res, oy + r0 * res  # these maps have zero origin yaw
    assert grid.origin[2] == 0.0
    grid = OccupancyGrid(grid.data[r0 : r0 + 300, c0 : c0 + 300].copy(), res, (ox0, oy0, 0.0))
    lut = RayCaster(grid, "lut", max_range=8.0, unknown_is_obstacle=False, theta_bins=90)
    got = lut.cast(poses, angles)
    b = 2 * math.pi / 90
    yaw = grid.origin[2]
    for i, (x, y, h) in enumerate(poses):
        cx, cy = grid.cell_to_world(*grid.world_to_cell(x, y))
        for k, a in enumerate(angles):
            t = yaw + (math.floor((h + a - yaw) / b) % 90 + 0.5) * b
            want = reference(grid, cx, cy, t, 8.0, unknown_is_obstacle=False)
            assert float(got[i, k]) == pytest.approx(want, abs=1e-4 + 8.0 / 65534)
