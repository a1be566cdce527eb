"""The node's health (sievemcl_ros.diagnostics), the saved-pose file (sievemcl_ros.saved_pose)
and the bounded particle cloud (sievemcl_ros.cdr.bounded_cloud), without ROS."""

from __future__ import annotations

import math
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from sievemcl_ros import diagnostics as d
from sievemcl_ros.cdr import bounded_cloud
from sievemcl_ros.saved_pose import SavedPose, SavedPoseError, read_saved_pose, write_saved_pose


def est(**kw: object) -> SimpleNamespace:
    base = dict(converged=True, n_clusters=1, cluster_weight=1.0, fit=0.9, n_particles=2000)
    return SimpleNamespace(**{**base, **kw})


def health(**kw: object) -> d.Health:
    base: dict[str, object] = dict(
        active=True,
        has_map=True,
        pose_known=True,
        est=est(),
        update_ms=[2.0, 3.0, 4.0],
        scans_received=10,
        scans_used=10,
        since_used=0.1,
        fit_threshold=0.3,
        lasers={"front": 12, "rear": 10},
        clouds_sent=3,
    )
    return d.health(**{**base, **kw})  # type: ignore[arg-type]


def test_ambiguous_is_several_clusters_none_leading() -> None:
    assert not d.is_ambiguous(est(n_clusters=1, cluster_weight=0.5))
    assert not d.is_ambiguous(est(n_clusters=3, cluster_weight=0.95))
    assert d.is_ambiguous(est(n_clusters=2, cluster_weight=0.6))


def test_ambiguous_reads_the_hypotheses_of_a_real_estimate() -> None:
    # The filter's own list (sievemcl.Estimate.hypotheses): clusters side by side are one
    # hypothesis; two places each holding a fifth of the weight or more are ambiguous.
    import sievemcl

    def hyp(weight: float) -> object:
        return SimpleNamespace(weight=weight)

    assert not d.is_ambiguous(SimpleNamespace(hypotheses=[hyp(0.9), hyp(0.1)]))
    assert d.is_ambiguous(SimpleNamespace(hypotheses=[hyp(0.7), hyp(0.3)]))
    # A real filter's estimate carries the list the node reads.
    data = np.zeros((70, 100), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    loc = sievemcl.Localizer(sievemcl.OccupancyGrid(data, resolution=0.1), sievemcl.Config(seed=1))
    ranges = np.full(181, 2.0)
    scan = sievemcl.LaserScan(ranges, angle_min=-math.pi / 2, angle_increment=math.pi / 180,
                              range_min=0.05, range_max=8.0)  # fmt: skip
    e = loc.update((0.0, 0.0, 0.0), scan)
    assert len(e.hypotheses) >= 1 and isinstance(d.is_ambiguous(e), bool)


@pytest.mark.parametrize(
    ("kw", "level", "words"),
    [
        ({}, d.OK, "localized"),
        ({"active": False}, d.STALE, "inactive"),
        ({"has_map": False}, d.ERROR, "no map"),
        ({"pose_known": False}, d.WARN, "no pose"),
        ({"est": None}, d.WARN, "no scan used since"),
        ({"since_used": 6.0}, d.ERROR, "none was used for 6 s"),
        ({"since_used": None}, d.ERROR, "never"),
        ({"est": est(converged=False)}, d.WARN, "not converged"),
        ({"est": est(n_clusters=2, cluster_weight=0.5)}, d.WARN, "ambiguous"),
        ({"est": est(fit=0.1)}, d.WARN, "poor fit"),
        ({"est": est(fit=0.1), "fit_threshold": 0.0}, d.OK, "localized"),
        # A build (a big map's tables) holds the scans back: it says so, not "none was used".
        ({"building": 3.25, "since_used": 9.0}, d.WARN, "building the filter's tables for the map"),
        ({"building": 0.5, "has_map": False}, d.WARN, "building"),
    ],
)
def test_levels_and_messages(kw: dict, level: int, words: str) -> None:
    h = health(**kw)
    assert h.level == level and words in h.message, h


def test_values_name_what_nav2_reads() -> None:
    values = dict(health().values)
    assert values["converged"] == "true" and values["ambiguous"] == "false"
    assert values["fit"] == "0.900" and values["particles"] == "2000"
    assert values["update time [ms]"] == "3.00" and values["update time max [ms]"] == "4.00"
    assert values["lasers"] == "front: 12, rear: 10"
    assert values["particle clouds sent"] == "3"
    assert values["building [s]"] == "no"
    assert dict(health(building=1.0).values)["building [s]"] == "1.0"


def test_saved_pose_round_trip_atomic_and_nav2s_old_format(tmp_path: Path) -> None:
    path = tmp_path / "pose"
    pose = SavedPose(1.25, -2.5, 0.0, 3.0, "map", 1_738_678_400_123_456_789)
    write_saved_pose(path, pose)
    assert read_saved_pose(path) == pose
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pose"]  # no temporary file left
    assert (
        "frame_id: map" in path.read_text()
        and "timestamp: 1738678400.123456789" in path.read_text()
    )
    path.write_text("# old\nx: 3.0\ny: 4.0\nz: 0.0\nyaw: 0.785\n")
    assert read_saved_pose(path) == SavedPose(3.0, 4.0, 0.0, 0.785)


def test_saved_pose_writers_of_one_file_do_not_collide(tmp_path: Path) -> None:
    """Several nodes left at the default ``saved_pose_filepath`` write one file: each write
    stays whole, and none fails for another's temporary file."""
    path = tmp_path / "pose"
    errors: list[BaseException] = []

    def writer(k: int) -> None:
        try:
            for i in range(200):
                write_saved_pose(path, SavedPose(float(k), float(i), 0.0, 0.5, "map"))
        except BaseException as e:  # noqa: BLE001 (reported by the assertion below)
            errors.append(e)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    last = read_saved_pose(path)
    assert last.x in (0.0, 1.0, 2.0, 3.0) and last.y == 199.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pose"]


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("x: 1\ny: 2\n", "no `yaw`"),
        ("x: 1\ny: nan\nyaw: 0\n", "`y`"),
        ("x 1\n", "expected `key: value`"),
        ("timestamp: soon\nx: 1\ny: 1\nyaw: 1\n", "`timestamp`"),
    ],
)
def test_malformed_saved_pose_names_the_file(tmp_path: Path, text: str, what: str) -> None:
    path = tmp_path / "pose"
    path.write_text(text)
    with pytest.raises(SavedPoseError, match=what) as e:
        read_saved_pose(path)
    assert str(path) in str(e.value)
    with pytest.raises(SavedPoseError, match="cannot read"):
        read_saved_pose(tmp_path / "missing")


def test_bounded_cloud_keeps_small_sets_and_draws_large_ones_by_weight() -> None:
    rng = np.random.default_rng(5)
    poses = rng.normal(size=(100, 3))
    w = rng.uniform(size=100)
    p, q = bounded_cloud(poses, w, 100)
    assert p is not None and np.array_equal(p, poses) and np.array_equal(q, w)
    # 200 000 particles, 90 % of the weight on the first 1000: about 90 % of 5000 drawn there.
    n = 200_000
    poses = np.zeros((n, 3))
    poses[:, 0] = np.arange(n)
    w = np.full(n, 0.1 / (n - 1000))
    w[:1000] = 0.9 / 1000
    p, q = bounded_cloud(poses, w, 5000)
    assert p.shape == (5000, 3) and np.allclose(q, 1 / 5000)
    share = np.mean(p[:, 0] < 1000)
    assert share == pytest.approx(0.9, abs=1e-3)  # systematic: exact to one draw in 5000
    assert np.all(np.diff(p[:, 0]) >= 0)  # the particles' order is kept
    # Every particle heavier than 1/5000 of the total is kept.
    heavy = np.flatnonzero(w / w.sum() >= 1 / 5000)
    assert set(heavy) <= set(p[:, 0].astype(int))
    with pytest.raises(ValueError, match="max_poses"):
        bounded_cloud(poses, w, 0)
    zero = bounded_cloud(poses, np.zeros(n), 10)[0]
    assert zero.shape == (10, 3) and math.isclose(zero[1, 0], n / 10)
