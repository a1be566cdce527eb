"""The odometry's centre of rotation, learnt (`odom_centre_std`, docs/config.md deviation 10).

The simulator's robot turns about its own origin. Putting `base_link` at a laser 0.15 m ahead of
it (the scans with no mounting offset, the truth moved to the laser) gives what the shared
SLAM-benchmark bags look like: odometry of the wheels' axis reported as `base_link`'s, so that
every turn on the spot moves `base_link` along a circle the odometry does not report. The path
goes back and forth along a clear diagonal of the paper room with a turn on the spot at each
end; 120 s has about 20 turns.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sievemcl import Config, LaserScan, Localizer, sim

LEVER = 0.15
PATH = np.array([[4.0, 2.75], [6.3, 4.45]])
INIT_COV = np.diag([0.01, 0.01, 0.0025])


@functools.cache
def run(lever: float, std: float, seed: int = 1) -> tuple[np.ndarray, dict[str, float]]:
    """Position errors of a run from the true start, and what the filter learnt."""
    log = sim.simulate(
        "paper-static",
        path=PATH,
        path_mode="back-and-forth",
        duration=120.0,
        seed=seed,
        base_from_laser=(lever, 0.0, 0.0),
    )
    tr = np.asarray(log.true_poses, dtype=np.float64)
    truth = tr[:, :2] + lever * np.c_[np.cos(tr[:, 2]), np.sin(tr[:, 2])]
    loc = Localizer(log.map, Config(seed=1, threads=1, odom_centre_std=std))
    loc.init_pose((truth[0, 0], truth[0, 1], tr[0, 2]), INIT_COV)
    est = []
    for i in range(len(log)):
        s = log.scan(i)  # base_link at the laser: no mounting offset
        s = LaserScan(s.ranges, s.angle_min, s.angle_increment, s.range_min, s.range_max)
        est.append(loc.update(tuple(log.odom_poses[i]), s).pose)
    e = np.asarray(est)[:, :2] - truth
    return np.hypot(e[:, 0], e[:, 1]), dict(loc.learnt)


def test_learns_a_lever_arm_and_tracks_better_with_it() -> None:
    off, _ = run(LEVER, 0.0)
    on, learnt = run(LEVER, 0.1)
    assert learnt["odom_centre_x_m"] == pytest.approx(LEVER, abs=0.05), learnt
    half = len(on) // 2
    # Measured: 0.080-0.082 m off, 0.044-0.048 m learnt over the second half (seeds 1-3).
    assert on[half:].mean() < 0.7 * off[half:].mean(), (on[half:].mean(), off[half:].mean())
    assert on.mean() < off.mean()


def test_keeps_the_axis_when_base_link_is_on_it() -> None:
    off, learnt_off = run(0.0, 0.0)
    on, learnt = run(0.0, 0.1)
    assert "odom_centre_x_m" not in learnt_off  # off: nothing learnt
    assert np.hypot(learnt["odom_centre_x_m"], learnt["odom_centre_y_m"]) < 0.03, learnt
    # Measured: the mean error moves by at most 0.0007 m (seeds 1-3).
    assert on.mean() < off.mean() * 1.05 + 0.001, (on.mean(), off.mean())


def test_off_gives_the_same_run_as_a_filter_that_never_learnt() -> None:
    # Until 20 windows agree the centre is the origin: the same bits as learning off.
    log = sim.simulate("paper-static", path="figure8", duration=20.0, seed=2)
    poses = []
    for std in (0.0, 0.1):
        loc = Localizer(log.map, Config(seed=3, threads=1, odom_centre_std=std))
        loc.init_pose(tuple(log.true_poses[0]), INIT_COV)
        poses.append(
            [loc.update(tuple(log.odom_poses[i]), log.scan(i)).pose for i in range(len(log))]
        )
        assert loc.learnt.get("odom_centre_x_m", 0.0) == 0.0
    assert poses[0] == poses[1]
