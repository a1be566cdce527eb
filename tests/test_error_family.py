"""Every error a user can cause is a :class:`sievemcl.SievemclError` (and a ``ValueError``)
that names the argument, key or field: the cases issue 15 found raising builtins."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl import ArgumentError, ConfigError, MapError, ScanError, SievemclError


def grid() -> sievemcl.OccupancyGrid:
    return walled_grid((40, 40), 0.1)


def scan() -> sievemcl.LaserScan:
    return sievemcl.LaserScan(np.full(30, 1.5), -1.5, 0.1, 0.05, 5.0)


def localizer() -> sievemcl.Localizer:
    loc = sievemcl.Localizer(grid(), sievemcl.Config(max_particles=500, min_particles=500, seed=1))
    loc.init_pose((2.0, 2.0, 0.0), np.diag([0.01, 0.01, 0.01]))
    return loc


def check(exc: pytest.ExceptionInfo[BaseException], cls: type, field: str) -> None:
    assert isinstance(exc.value, cls) and isinstance(exc.value, SievemclError)
    assert isinstance(exc.value, ValueError)
    assert field in str(exc.value)


def test_localizer_arguments() -> None:
    loc = localizer()
    with pytest.raises(ArgumentError) as e:
        loc.update((float("nan"), 0.0, 0.0), scan())
    check(e, ArgumentError, "odom_pose")
    assert e.value.field == "odom_pose"
    with pytest.raises(ArgumentError) as e:
        loc.init_pose((float("nan"), 0.0, 0.0), np.eye(3))
    check(e, ArgumentError, "pose")
    with pytest.raises(ArgumentError) as e:
        loc.init_pose((1.0, 1.0), np.eye(3))  # type: ignore[arg-type]
    check(e, ArgumentError, "pose")
    with pytest.raises(ArgumentError) as e:
        loc.init_pose((1.0, 1.0, 0.0), np.eye(2))
    check(e, ArgumentError, "cov")
    with pytest.raises(ArgumentError) as e:
        loc.init_pose((1.0, 1.0, 0.0), -np.eye(3))
    check(e, ArgumentError, "cov")
    # Off the map: a wrong frame or unit, said so.
    with pytest.raises(ArgumentError, match="outside the map"):
        loc.init_pose((400.0, 2.0, 0.0), np.eye(3) * 0.01)
    # A 1e300 m odometry jump gave a NaN pose; now an error, and the filter goes on.
    loc.update((0.0, 0.0, 0.0), scan())
    with pytest.raises(ArgumentError, match="odometry moved"):
        loc.update((1e300, 0.0, 0.0), scan())
    est = loc.update((0.01, 0.0, 0.0), scan())
    assert np.isfinite(est.pose).all() and np.isfinite(est.covariance).all()


def test_array_arguments() -> None:
    g, s = grid(), scan()
    rc = sievemcl.RayCaster(g, "exact", max_range=5.0)
    with pytest.raises(ArgumentError) as e:
        rc.cast(np.zeros((3, 2)), np.zeros(4))
    check(e, ArgumentError, "poses")
    with pytest.raises(ArgumentError) as e:
        rc.cast(np.zeros((3, 3)), np.zeros((2, 2)))
    check(e, ArgumentError, "angles")
    m = sievemcl.LikelihoodFieldModel()
    poses = np.array([[2.0, 2.0, 0.0], [1.0, 1.0, 0.5]])
    with pytest.raises(ArgumentError) as e:
        m.log_likelihood(g, poses, s, select=[0, 99])
    check(e, ArgumentError, "select")
    with pytest.raises(ArgumentError) as e:
        m.log_likelihood(g, poses, s, select="distance_filter", weights=np.array([1.0, -1.0]))
    check(e, ArgumentError, "weights")
    with pytest.raises(ArgumentError) as e:
        m.log_likelihood(g, poses, s, select="distance_filter", weights=np.ones(5))
    check(e, ArgumentError, "weights")
    with pytest.raises(ArgumentError) as e:
        sievemcl.kld_sample_bound(0, 0.05, 3.0)
    check(e, ArgumentError, "bins")
    with pytest.raises(ArgumentError) as e:
        sievemcl.learn_beam_model(g, [], np.zeros((0, 3)))
    check(e, ArgumentError, "scans")
    with pytest.raises(ArgumentError) as e:
        g.world_to_cell(float("nan"), 0.0)
    check(e, ArgumentError, "not finite")


def test_tuples_of_the_wrong_length() -> None:
    with pytest.raises(MapError) as e:
        sievemcl.OccupancyGrid(np.zeros((4, 4), np.int8), 0.1, origin=(0.0, 0.0))
    check(e, MapError, "origin")
    assert e.value.field == "origin"
    with pytest.raises(ScanError) as e:
        sievemcl.LaserScan([1.0, 2.0], 0.0, 0.1, 0.0, 5.0, base_from_laser=(0.1, 0.0))
    check(e, ScanError, "base_from_laser")
    # A range below 1 mm made the beam model's log-likelihood NaN.
    with pytest.raises(ScanError) as e:
        sievemcl.LaserScan([1e-21], 0.0, 0.1, 0.0, 1e-20)
    check(e, ScanError, "range_max")


def test_parameter_files(tmp_path: Path) -> None:
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("min_particles: 100 # caf\xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError) as e:
        sievemcl.Config.from_yaml(bad)
    check(e, ConfigError, "latin1.yaml")
    # PyYAML reads `5e-2` and `1e3` as strings; ROS and map_server read numbers.
    good = tmp_path / "amcl.yaml"
    good.write_text("pf_err: 5e-2\nmin_particles: 1e3\nmax_particles: 2e3\n")
    c = sievemcl.Config.from_yaml(good)
    assert (c.pf_err, c.min_particles, c.max_particles) == (0.05, 1000, 2000)
    with pytest.raises(ConfigError) as e:
        sievemcl.Config(max_particles=10**9)
    check(e, ConfigError, "GB")
    assert e.value.key == "max_particles" and e.value.value == str(10**9)


def test_a_localizer_shared_by_threads() -> None:
    # pyo3 raised "Already mutably borrowed" when two threads updated one Localizer.
    loc = localizer()
    errors: list[BaseException] = []

    def work(k: int) -> None:
        try:
            for i in range(20):
                loc.update((0.01 * (i + k), 0.0, 0.0), scan())
                _ = loc.particles, loc.estimate, loc.n_particles
        except BaseException as exc:  # noqa: BLE001 - collected and asserted below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors, errors
    assert np.isfinite(loc.estimate.pose).all()


# --- issue 28 ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "bad", [None, "1 2 3", b"xyz", [1.0, None, 0.0], {"x": 1}, ["a", "b", "c"]]
)
def test_what_is_not_numbers_is_a_type_error(bad: object) -> None:
    """``update(None, scan)`` gave an ArgumentError about NaN (issue 28, 12): numpy made None a
    NaN. A value that is not numbers at all is a TypeError naming the argument, as in any
    Python API; numbers of a wrong value stay ArgumentErrors."""
    loc, g = localizer(), grid()
    calls = [
        ("odom_pose", lambda: loc.update(bad, scan())),  # type: ignore[arg-type]
        ("pose", lambda: loc.init_pose(bad, np.eye(3) * 0.01)),  # type: ignore[arg-type]
        ("cov", lambda: loc.init_pose((2.0, 2.0, 0.0), bad)),  # type: ignore[arg-type]
        ("poses", lambda: sievemcl.RayCaster(g, "exact", max_range=5.0).cast(bad, np.zeros(3))),  # type: ignore[arg-type]
        (
            "angles",
            lambda: sievemcl.RayCaster(g, "exact", max_range=5.0).cast(np.zeros((1, 3)), bad),
        ),  # type: ignore[arg-type]
        ("poses", lambda: sievemcl.LikelihoodFieldModel().log_likelihood(g, bad, scan())),  # type: ignore[arg-type]
        ("ranges", lambda: sievemcl.LaserScan(bad, -1.0, 0.1, 0.05, 5.0)),  # type: ignore[arg-type]
        ("data", lambda: sievemcl.OccupancyGrid(bad, 0.1)),  # type: ignore[arg-type]
    ]
    for name, call in calls:
        with pytest.raises(TypeError, match=name) as e:
            call()
        assert not isinstance(e.value, SievemclError), (name, e.value)
    # Numbers are still numbers: a Python int past 64 bits, bools, numpy scalars.
    est = loc.update([2**70 // 2**69, np.float32(0.0), False], scan())
    assert np.isfinite(est.pose).all()


def test_a_key_with_no_value_says_so() -> None:
    """``--set max_particles=`` said "NoneType" (issue 28, 12)."""
    with pytest.raises(ConfigError, match="max_particles.*no value given") as e:
        sievemcl.Config(max_particles=None)
    assert e.value.key == "max_particles" and "NoneType" not in str(e.value)


def test_an_initial_spread_beyond_the_map_is_refused() -> None:
    """diag(1e18, 1e18, 0.1) on a 4 m map gave an estimate 4e8 m away (issue 28, 14)."""
    loc = localizer()
    for cov in (
        np.diag([1e18, 1e18, 0.1]),
        np.diag([40.0, 0.0, 0.1]),
        [[20, 19.9, 0], [19.9, 20, 0], [0, 0, 0.1]],
    ):
        with pytest.raises(ArgumentError, match="diagonal") as e:
            loc.init_pose((2.0, 2.0, 0.0), np.asarray(cov, dtype=float))
        assert e.value.field == "cov"
    loc.init_pose((2.0, 2.0, 0.0), np.diag([25.0, 25.0, 10.0]))  # 5 m: within the 5.66 m
    est = loc.update((0.0, 0.0, 0.0), scan())
    assert np.isfinite(est.pose).all() and abs(est.pose[0]) < 10 and abs(est.pose[1]) < 10
