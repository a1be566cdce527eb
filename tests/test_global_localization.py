"""Global localization, recovery and the ``converged`` flag with the default configuration.

- Wean Hall (shared data): tracking from the reference's first pose and global localization on
  ``robotdata1``, scored against ``reference/robotdata1.txt`` as
  ``shared/tools/score_reference.py`` scores a TUM file (reimplemented here in numpy), and seed
  agreement on ``robotdata3``, which has no reference. One or two seeds each, to keep the suite
  short; ``docs/real_data/evaluate_wean.py`` runs ten and ``docs/real_data.md`` records them.
- The simulator: global localization in the paper's room (20 seeds) and a kidnapped robot in a
  furnished version of it (10 seeds).
- mit-csail (shared data): the pose reported while the global set collapses.

The bounds are the targets of issue 11. Runs are seeded, so each test is deterministic; what
can make one fail is a change of the filter, not chance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from conftest import SHARED_DATA, require_module
from sievemcl import Config, Localizer, OccupancyGrid, io, sim
from sievemcl.experiments import RunResult, run_log

TOL_XY, TOL_YAW = 0.3, 0.1


@pytest.fixture(scope="module")
def wean() -> dict[str, object]:
    d = SHARED_DATA / "cmu_wean_hall"
    names = ("wean.dat.gz", "robotdata1.log.gz", "robotdata3.log.gz", "reference/robotdata1.txt")
    if not all((d / n).is_file() for n in names):
        pytest.skip(f"the Wean Hall data is not complete in {d}")
    return {
        "map": io.read_wean_map(d / "wean.dat.gz"),
        "robotdata1": io.read_wean_log(d / "robotdata1.log.gz"),
        "robotdata3": io.read_wean_log(d / "robotdata3.log.gz"),
        "ref": np.loadtxt(d / "reference" / "robotdata1.txt", ndmin=2),
    }


def score(res: RunResult, ref: np.ndarray) -> dict[str, float]:
    """The scorer's figures: share of the valid reference rows of the last two thirds within
    0.3 m and 0.1 rad (one estimate per scan, at the reference's stamps), plus per-scan errors."""
    n = len(ref)
    assert len(res.times) == n and np.abs(res.times - ref[:, 0]).max() < 0.05
    scored = (np.arange(n) >= n // 3) & (ref[:, 4] > 0)
    p = res.estimates
    d = np.hypot(p[:, 0] - ref[:, 1], p[:, 1] - ref[:, 2])
    dyaw = np.abs((p[:, 2] - ref[:, 3] + math.pi) % (2 * math.pi) - math.pi)
    ok = (d <= TOL_XY) & (dyaw <= TOL_YAW)
    steps = np.hypot(*np.diff(p[:, :2], axis=0).T)
    conv = np.flatnonzero(res.converged)
    return {
        "within": float(ok[scored].mean()),
        "largest_step": float(steps.max()),
        "largest_step_once_converged": float(steps[conv[0] :].max()) if conv.size else 0.0,
        "d": d,
    }


def test_wean_tracking_from_the_reference_start(wean: dict) -> None:
    ref = wean["ref"]
    # `sievemcl localize --pose X Y YAW` with the CLI's default --pose-std 0.5 m, 0.3 rad.
    init = (tuple(ref[0, 1:4]), np.diag([0.5**2, 0.5**2, 0.3**2]))
    locs: list[Localizer] = []
    res = run_log(
        wean["robotdata1"], Config(seed=1), init=init, grid=wean["map"], on_start=locs.append
    )
    s = score(res, ref)
    # The default likelihood field measured this map's surfaces inside its occupied bands,
    # built from range data (median depth of the end points at the reference poses: 1.3 cells).
    band = locs[0].learnt["likelihood_field_surface_band_m"]
    h = wean["map"].resolution
    assert 0.5 * h <= band <= 2.0 * h, band
    assert s["within"] >= 0.95, s["within"]
    assert s["largest_step"] <= 1.0, s["largest_step"]
    assert res.converged[len(ref) // 3 :].mean() >= 0.9


def test_wean_global_localization_with_the_defaults(wean: dict) -> None:
    ref = wean["ref"]
    res = run_log(wean["robotdata1"], Config(seed=1), grid=wean["map"])
    s = score(res, ref)
    assert s["within"] >= 0.95, s["within"]
    assert s["largest_step_once_converged"] <= 1.0, s["largest_step_once_converged"]
    # The flag: false where the estimate is more than 1 m off (the global phase, about 60 scans
    # of 713), true where it is right. The target, 90 % of the right scans, is met over ten
    # seeds (docs/real_data.md); one seed's share moves by a few points with the length of its
    # hand-over, the ~50 scans after the estimate is right and before the last alternative
    # hypotheses have lost their weight (the filter is right not to be sure yet there).
    valid = ref[:, 4] > 0
    good, bad = valid & (s["d"] <= TOL_XY), valid & (s["d"] > 1.0)
    assert bad.sum() > 20
    assert res.converged[good].mean() >= 0.85, res.converged[good].mean()
    assert (~res.converged[bad]).mean() >= 0.9, (~res.converged[bad]).mean()
    summary = res.summary()
    assert summary["median_fit"] > 0.8  # the reference's own fit is 0.87 (with 0.15 m)
    assert summary["time_to_converged"] is not None and summary["time_to_converged"] < 40.0


def test_wean_robotdata3_seeds_agree_or_say_they_are_unsure(wean: dict) -> None:
    runs = [run_log(wean["robotdata3"], Config(seed=s), grid=wean["map"]) for s in (1, 2)]
    n = len(runs[0].times)
    last = np.arange(n) >= n // 3
    a, b = (r.estimates[:, :2] for r in runs)
    apart = np.hypot(*(a - b).T)
    agree = apart <= TOL_XY
    # Where the two seeds are far apart, at least one of them is wrong, and must say so.
    far = last & (apart > 2.0)
    unsure = ~(runs[0].converged & runs[1].converged)
    assert agree[last].mean() >= 0.95 or unsure[far].mean() >= 0.9, (agree[last].mean(),)
    for r in runs:
        assert r.summary()["median_fit"] > 0.8


def _found(d: np.ndarray, dyaw: np.ndarray, tol: float) -> int | None:
    """Index from which every estimate is within `tol` [m] and 0.2 rad, to the end; None if the
    last one is not."""
    bad = np.flatnonzero(~((d <= tol) & (dyaw <= 0.2)))
    if bad.size == 0:
        return 0
    return None if bad[-1] == len(d) - 1 else int(bad[-1]) + 1


def _track(log: sim.SimLog, loc: Localizer) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = len(log)
    p, conv = np.empty((n, 3)), np.empty(n, dtype=bool)
    for i in range(n):
        e = loc.update(tuple(log.odom_poses[i]), log.scan(i))
        p[i], conv[i] = e.pose, e.converged
    t = log.true_poses
    d = np.hypot(*(p[:, :2] - t[:, :2]).T)
    dyaw = np.abs((p[:, 2] - t[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    return d, dyaw, conv


def test_paper_room_global_localization_converges_within_10_s() -> None:
    # 20 seeds of 30 s on the figure-8 in paper-static (8 unmodeled obstacles). Converged at the
    # first flagged scan from which the estimate stays within 0.5 m / 0.2 rad to the end (the
    # room's tracking error with the default likelihood field reaches 0.3 m); after it the flag
    # must hold on 95 % of the scans (a scan whose end points fall on the unmapped obstacles
    # may fit below 0.6 and clear it).
    times, held = [], []
    for seed in range(1, 21):
        log = sim.simulate("paper-static", path="figure8", duration=30.0, seed=seed)
        d, dyaw, conv = _track(log, Localizer(log.map, Config(seed=seed)))
        k = _found(d, dyaw, tol=0.5)
        j = None if k is None or not conv[k:].any() else k + int(np.argmax(conv[k:]))
        times.append(math.inf if j is None else float(log.times[j]))
        held.append(conv[j:].mean() if j is not None else 0.0)
    ok = [t <= 10.0 and h >= 0.95 for t, h in zip(times, held, strict=True)]
    assert sum(ok) >= 19, (times, held)


def furnished_room() -> sim.World:
    """paper-static plus five modeled objects near the walls (the core's kidnap test world):
    the bare room is nearly symmetric under a half turn along the figure-8, so a filter that is
    unsure between a pose and its mirror image there is right to be."""
    base = sim.World.builtin("paper-static")
    extra = [
        {"type": "circle", "center": [1.0, 1.0], "radius": 0.3},
        {"type": "rectangle", "center": [4.0, 6.3], "size": [0.8, 0.6], "yaw": 0.3},
        {"type": "rectangle", "center": [8.8, 6.0], "size": [0.5, 0.5], "yaw": 0.0},
        {"type": "circle", "center": [6.5, 0.8], "radius": 0.25},
        {"type": "rectangle", "center": [0.7, 5.5], "size": [0.4, 1.0], "yaw": 0.0},
    ]
    return sim.World(
        "paper-furnished", base.objects + extra, interior_point=(5.0, 3.5), home=base.home
    )


def kidnapped_log(world: sim.World, seed: int) -> tuple[sim.SimLog, int]:
    """The figure-8 with the robot carried, at about 8 + 1.3·seed s, to the next pose of its
    path that is at least 5 m away (the odometry does not see it); the scan index of the jump."""
    plain = sim.simulate(world, path="figure8", duration=60.0, seed=seed)
    tp = plain.true_poses
    k = int(round((8.0 + 1.3 * seed) * 10))
    while True:
        far = np.flatnonzero(np.hypot(*(tp[k + 1 :, :2] - tp[k, :2]).T) >= 5.0)
        if far.size:
            break
        k += 5  # near the figure-8's crossing nothing on the path is 5 m away
    to = tuple(float(v) for v in tp[k + 1 + far[0]])
    log = sim.simulate(
        world, "figure8", k / 10 + 20.0, seed=seed, kidnap_time=k / 10, kidnap_pose=to
    )
    return log, k


def test_kidnapped_robot_is_found_and_unsure_while_lost() -> None:
    world = furnished_room()
    found, lost_scans, lost_converged = [], 0, 0
    for seed in range(1, 11):
        log, k = kidnapped_log(world, seed)
        assert np.hypot(*(log.true_poses[k, :2] - log.true_poses[k - 1, :2])) > 4.5
        assert np.hypot(*(log.odom_poses[k, :2] - log.odom_poses[k - 1, :2])) < 0.2
        loc = Localizer(log.map, Config(seed=seed))
        loc.init_pose(tuple(log.true_poses[0]), np.diag([0.01, 0.01, 0.003]))
        d, dyaw, conv = (a[k:] for a in _track(log, loc))
        j = _found(d, dyaw, tol=0.5)
        found.append(math.inf if j is None else j / 10.0)
        lost = d > 1.0
        lost_scans += int(lost.sum())
        lost_converged += int(conv[lost].sum())
    assert sum(f <= 10.0 for f in found) >= 9, found
    assert lost_scans > 100
    # "converged = false while it is lost": at most 2 % of the lost scans (measured: none).
    assert lost_converged <= 0.02 * lost_scans, (lost_converged, lost_scans)


def test_recovery_off_stays_lost() -> None:
    log, k = kidnapped_log(furnished_room(), 1)
    cfg = Config(seed=1, recovery_fit_threshold=0.0)
    loc = Localizer(log.map, cfg)
    loc.init_pose(tuple(log.true_poses[0]), np.diag([0.01, 0.01, 0.003]))
    d, _, conv = _track(log, loc)
    assert (d[-20:] > 1.0).all(), d[-20:]


def test_global_set_is_sized_to_the_free_area(shared_file: Callable[[str], Path]) -> None:
    grid = io.read_wean_map(shared_file("cmu_wean_hall/wean.dat.gz"))
    free = float((np.asarray(grid.data) == 0).sum()) * grid.resolution**2
    c = Config()
    loc = Localizer(grid, c)
    assert abs(loc.n_particles - c.global_particles_per_m2 * free) <= 1.0
    # A cap below that bounds the set; the tracking particles are the floor.
    loc = Localizer(grid, Config(global_max_particles=50_000))
    assert loc.n_particles == 50_000
    small = sim.simulate("paper-empty", path="static", duration=0.1).map
    loc = Localizer(small, Config(global_particles_per_m2=1.0))
    assert loc.n_particles == c.max_particles


def twin_room() -> sim.World:
    """paper-empty's 10 m × 7 m room with two equal boxes placed so that a half turn about the
    room's centre maps the room onto itself: every pose has a twin with the same scans."""
    walls = sim.World.builtin("paper-empty").objects[0]
    boxes = [
        {"type": "rectangle", "center": [c[0], c[1]], "size": [1.0, 0.6], "yaw": 0.4}
        for c in ((2.6, 2.0), (7.4, 5.0))
    ]
    return sim.World("twin-room", [walls, *boxes], interior_point=(5.0, 3.5), home=(1.2, 1.0, 0.0))


# A loop along the walls of the twin room, itself mapped onto itself by the half turn.
TWIN_LOOP = [[1.2, 1.0], [8.8, 1.0], [8.8, 6.0], [1.2, 6.0]]


def test_twin_places_stay_two_hypotheses_and_never_converged() -> None:
    # The scans cannot tell a pose from its twin: resampling must keep both alive, the estimate
    # must list both, and the filter must not say `converged` (issue 24: never confidently
    # wrong). Without the hypotheses' floor one twin dies of resampling noise within seconds.
    world = twin_room()

    def twin(p: np.ndarray) -> np.ndarray:
        return np.array([10.0 - p[0], 7.0 - p[1], (p[2] + 2 * math.pi) % (2 * math.pi) - math.pi])

    for seed in (1, 2, 3):
        log = sim.simulate(world, path=TWIN_LOOP, duration=30.0, seed=seed, path_mode="loop")
        loc = Localizer(log.map, Config(seed=seed))
        n, both, converged = len(log), 0, 0
        late = range(n - 100, n)  # the last 10 s
        for i in range(n):
            e = loc.update(tuple(log.odom_poses[i]), log.scan(i))
            converged += e.converged
            if i in late and len(e.hypotheses) >= 2:
                t = log.true_poses[i]
                a, b = (np.array(h.pose) for h in e.hypotheses[:2])
                near = lambda p, q: np.hypot(*(p[:2] - q[:2])) < 0.5  # noqa: E731
                hit = (near(a, t) and near(b, twin(t))) or (near(b, t) and near(a, twin(t)))
                both += hit and min(h.weight for h in e.hypotheses[:2]) > 0.05
        assert converged <= 0.01 * n, (seed, converged)
        assert both >= 0.9 * len(late), (seed, both)


def test_a_spread_belief_reports_its_densest_place(shared_file: Callable[[str], Path]) -> None:
    # mit-csail's robot stands still for 12 s, then drives; the global set takes about 8 s of
    # motion to collapse. Meanwhile the best cluster is most of the set: its mean lay between
    # the candidate places, 10 m from the truth 2 s into the motion and 5 m after 4 s (seeds
    # 1-3). The densest place of the set is the pose reported then (issue 24): within 1 m of
    # the reference from 2 s of motion on, well before `converged` (20 s in), on seeds 1-3.
    require_module("rosbags", "bag")
    d = shared_file("slam2d/mit-csail/mit-csail.sort.bag").parent
    log = io.read_log(d / "mit-csail.sort.bag")
    grid = OccupancyGrid.from_yaml(d / "map.yaml")
    ref_t, ref_p = io.read_tum(d / "reference.tum")
    t0, seen = log.times[0], []
    loc = Localizer(grid, Config(seed=1))
    for i in np.flatnonzero(log.times - t0 <= 18.0):
        e = loc.update(tuple(log.odom_poses[i]), log.scan(i))
        k = int(np.argmin(np.abs(ref_t - log.times[i])))
        if log.times[i] - t0 >= 14.0 and abs(ref_t[k] - log.times[i]) < 0.05:
            assert not e.converged
            seen.append(float(np.hypot(*(np.array(e.pose[:2]) - ref_p[k, :2]))))
    assert len(seen) >= 15 and max(seen) < 1.0, seen
