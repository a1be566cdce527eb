"""The default likelihood field, measured to the obstacle surface (``likelihood_field_distance:
surface``, ``likelihood_field_surface_band: auto``), against amcl's cell-centre field and the
beam model, in the simulator's paper rooms: tracking error and bias, and global localization
(issue 10's targets). The same default on the real Wean Hall map, built from range data, is held
to issue 11's targets by ``tests/test_global_localization.py`` (``docs/config.md``, deviation 8).

Runs: figure-8 and C-shaped paths at 1 m/s (the paper's), ``DURATION`` s each, 5 simulator seeds
per world and path, the localizer started at the true pose with a small covariance. 40 s covers
2.2 laps of the figure-8 (17.8 m) and the whole C (17.7 m), its in-place turn and half the way
back: every wall, obstacle and turn of the path is seen, with 400 scans and as many filter
updates per run (``update_min_d`` 0.05 m). The simulator's noise is small (odometry
alphas 0.005/0.001, laser σ 0.01 m), so the five seeds differ little: the errors below are
systematic, not luck, and a 5-run mean resolves differences of a few millimetres. Each
localizer uses its ``Config`` defaults but for the model and field (seed 0, deterministic at
any thread count), so a result changes only with the code.

Limits are the issue's targets (issue 10), not today's numbers. Where the surface field misses
one, the case is marked ``xfail(strict=True)`` with the measured value: it documents the gap and
fails the suite the day the gap closes, so that the marker goes.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from sievemcl import Config, LikelihoodFieldModel, Localizer, OccupancyGrid, sim

DURATION = 40.0
SEEDS = tuple(range(1, 6))
WORLDS = ("paper-moving", "paper-static", "paper-empty")
PATHS = ("figure8", "c-shape")
MODELS = {
    # The default Config() (the surface field, its band measured) and the same but for the
    # field or the model.
    "surface": {},
    "cell_centre": {"likelihood_field_distance": "cell_centre"},
    "beam": {"laser_model_type": "beam", "raycast_method": "lut"},
}
# Initial covariance: 0.1 m, 0.05 rad standard deviations around the true pose.
INIT_COV = np.diag([0.01, 0.01, 0.0025])


@functools.cache
def simulated(world: str, path: str, seed: int) -> sim.SimLog:
    return sim.simulate(world, path=path, duration=DURATION, seed=seed)


def track(log: sim.SimLog, loc: Localizer) -> tuple[np.ndarray, np.ndarray]:
    """Runs ``loc`` from the true start pose over every scan of ``log``: the position error
    of each estimate, (T, 2) [m], and the true poses, (T, 3)."""
    loc.init_pose(tuple(log.true_poses[0]), INIT_COV)
    est = np.array(
        [loc.update(tuple(log.odom_poses[i]), log.scan(i)).pose for i in range(len(log))]
    )
    truth = np.asarray(log.true_poses)
    return est[:, :2] - truth[:, :2], truth


@functools.cache
def tracking(world: str, path: str, model: str) -> tuple[np.ndarray, np.ndarray]:
    """Per seed: the mean position error [m] over all scans and the mean offset of the estimate
    along the robot's heading [m] (positive: ahead of the truth)."""
    errors, forward = [], []
    for seed in SEEDS:
        log = simulated(world, path, seed)
        d, truth = track(log, Localizer(log.map, Config(**MODELS[model])))
        errors.append(np.hypot(d[:, 0], d[:, 1]).mean())
        forward.append((np.cos(truth[:, 2]) * d[:, 0] + np.sin(truth[:, 2]) * d[:, 1]).mean())
    return np.array(errors), np.array(forward)


def cases(xfail: dict[tuple[str, str], str]) -> list[object]:
    return [
        pytest.param(w, p, marks=pytest.mark.xfail(strict=True, reason=xfail[(w, p)]))
        if (w, p) in xfail
        else pytest.param(w, p)
        for w in WORLDS
        for p in PATHS
    ]


# Measured misses of the default field: none. Means of the 5 runs (2026-12-25, band `auto`):
# 0.007-0.010 m, +0.000…+0.003 m along the heading; the beam model 0.012-0.024 m. The table is
# in docs/benchmarks/likelihood_field.md. Until the band's depth was fitted with the estimate's
# own shift and turn (2026-12-25) the field was 0.016-0.018 m, +0.011…+0.013 m, and 1.38-1.43
# of the beam model's error on the figure-8: the median depth at the estimate fed the error
# along the path back into the band.
ERROR_MISSES: dict[tuple[str, str], str] = {}
BIAS_MISSES: dict[tuple[str, str], str] = {}
BEAM_MISSES: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize(("world", "path"), cases(ERROR_MISSES))
def test_surface_field_tracks_within_the_target(world: str, path: str) -> None:
    errors, _ = tracking(world, path, "surface")
    limit = 0.04 if world == "paper-empty" else 0.05
    assert errors.mean() <= limit, errors


@pytest.mark.parametrize(("world", "path"), cases(BIAS_MISSES))
def test_surface_field_has_no_forward_bias(world: str, path: str) -> None:
    # amcl's field leaves end points behind a wall's face free, which pulls the pose towards
    # the walls a forward-facing scanner sees: +0.06 to +0.09 m on the figure-8.
    _, forward = tracking(world, path, "surface")
    assert abs(forward.mean()) <= 0.02, forward


@pytest.mark.parametrize(("world", "path"), cases({}))
def test_surface_never_worse_than_cell_centre(world: str, path: str) -> None:
    surface, _ = tracking(world, path, "surface")
    centre, _ = tracking(world, path, "cell_centre")
    assert np.all(surface <= centre), (surface, centre)


@pytest.mark.parametrize(("world", "path"), cases(BEAM_MISSES))
def test_surface_within_20_percent_of_the_beam_model(world: str, path: str) -> None:
    surface, _ = tracking(world, path, "surface")
    beam, _ = tracking(world, path, "beam")
    assert surface.mean() <= 1.2 * beam.mean(), (surface, beam)


def test_global_localization_converges_at_least_as_often_as_cell_centre() -> None:
    # The paper room with its 8 unmodeled obstacles, 10 simulator and filter seeds, the
    # default particle counts (2000-5000), uniform start. Converged: within 0.3 m and 0.2 rad of
    # the truth after 30 s (the room's near-symmetric wrong answer is 6 m away).
    def converged(model: dict[str, str], seed: int) -> bool:
        log = sim.simulate("paper-static", path="figure8", duration=30.0, seed=seed)
        loc = Localizer(log.map, Config(seed=seed, **model))
        loc.init_global()
        for i in range(len(log)):
            est = loc.update(tuple(log.odom_poses[i]), log.scan(i))
        t = log.true_poses[-1]
        yaw = abs(math.remainder(est.pose[2] - t[2], 2 * math.pi))
        return math.hypot(est.pose[0] - t[0], est.pose[1] - t[1]) < 0.3 and yaw < 0.2

    seeds = range(1, 11)
    surface = sum(converged(MODELS["surface"], s) for s in seeds)
    centre = sum(converged(MODELS["cell_centre"], s) for s in seeds)
    assert surface >= centre and surface >= 9, (surface, centre)


@pytest.mark.parametrize("tolerance", [0.0, 1.0])
def test_scan_likelihood_peaks_at_the_true_pose_not_ahead_of_it(tolerance: float) -> None:
    # The field alone, without a filter: summed over 40 scans of the empty room (figure-8),
    # the product-rule log-likelihood of the pose shifted along the heading peaks within
    # 1 cm of the truth with the exact face distance (the field's sampling error is at most
    # 1.8 cm and has no sign), and within a quarter cell (a fixed band's offset: one cell
    # behind the face, half a cell in front) plus the 5 mm step of the shifts with the band.
    log = simulated("paper-empty", "figure8", 1)
    limit = tolerance * log.map.resolution / 4 + 0.005 if tolerance else 0.01
    model = LikelihoodFieldModel(
        combine="product",
        likelihood_field_distance="surface",
        likelihood_field_surface_band="fixed",
        surface_tolerance=tolerance,
    )
    shifts = np.arange(-0.1, 0.1001, 0.005)
    total = np.zeros_like(shifts)
    for i in range(0, 400, 10):
        x, y, yaw = log.true_poses[i]
        poses = np.column_stack(
            [x + shifts * math.cos(yaw), y + shifts * math.sin(yaw), np.full_like(shifts, yaw)]
        )
        total += model.log_likelihood(log.map, poses, log.scan(i))
    profile = dict(zip(shifts.round(3), total.round(1), strict=True))
    assert abs(shifts[np.argmax(total)]) <= limit + 1e-9, profile


@pytest.mark.parametrize("world", ["paper-static", "paper-moving"])
def test_default_field_on_a_map_built_from_range_data(world: str) -> None:
    # The simulator's SLAM-like map of the same world (`sim.slam_map`: occupied where the
    # mapping run's beams ended, blurred by its pose noise), as a map built from range data
    # is: the default field measures its surfaces behind the faces (about half a cell here,
    # 0.05-0.22 m on Wean Hall's 0.1 m cells) and tracks at least as well as amcl's field, with
    # less bias along the heading (2026-12-25: 0.019-0.021 m, -0.012…-0.014 m; amcl's
    # 0.038-0.043 m, +0.025…+0.030 m; the beam model 0.048-0.049 m).
    log = simulated(world, "figure8", 1)
    grid = sim.slam_map(log)
    runs = {}
    for name, model in (("surface", MODELS["surface"]), ("cell_centre", MODELS["cell_centre"])):
        loc = Localizer(grid, Config(**model))
        loc.init_pose(tuple(log.true_poses[0]), INIT_COV)
        est = np.array(
            [loc.update(tuple(log.odom_poses[i]), log.scan(i)).pose for i in range(len(log))]
        )
        truth = np.asarray(log.true_poses)
        d = est[:, :2] - truth[:, :2]
        forward = (np.cos(truth[:, 2]) * d[:, 0] + np.sin(truth[:, 2]) * d[:, 1]).mean()
        runs[name] = (np.hypot(d[:, 0], d[:, 1]).mean(), forward, loc.learnt)
    (err, fwd, learnt), (centre_err, centre_fwd, _) = runs["surface"], runs["cell_centre"]
    band = learnt["likelihood_field_surface_band_m"]
    assert 0.1 * grid.resolution <= band <= 2.0 * grid.resolution, band
    assert err <= centre_err and err <= 0.05, runs
    assert abs(fwd) <= abs(centre_fwd), runs


def grown(grid: OccupancyGrid, cells: int) -> OccupancyGrid:
    """``grid`` with its occupied cells grown by ``cells`` on every side (8-connected), as the
    occupied bands of a map built from range data straddle the surface."""
    data = np.asarray(grid.data).copy()
    occupied = data == 100
    for _ in range(cells):
        o = occupied.copy()
        o[1:, :] |= occupied[:-1, :]
        o[:-1, :] |= occupied[1:, :]
        o[:, 1:] |= occupied[:, :-1]
        o[:, :-1] |= occupied[:, 1:]
        o[1:, 1:] |= occupied[:-1, :-1]
        o[1:, :-1] |= occupied[:-1, 1:]
        o[:-1, 1:] |= occupied[1:, :-1]
        o[:-1, :-1] |= occupied[1:, 1:]
        occupied = o
    data[occupied] = 100
    return OccupancyGrid(data, resolution=grid.resolution, origin=grid.origin)


@functools.cache
def tracking_on_grown(cells: int) -> tuple[float, float, float]:
    """The default field tracking in ``paper-static`` on the map grown by ``cells``: the mean
    position error [m] and the median offset along the heading [m] over 3 seeds × both paths,
    and the band learnt (the last run's) [m]."""
    errors, along = [], []
    band = 0.0
    for path in PATHS:
        for seed in (1, 2, 3):
            log = simulated("paper-static", path, seed)
            loc = Localizer(grown(log.map, cells), Config())
            d, truth = track(log, loc)
            errors.append(np.hypot(d[:, 0], d[:, 1]).mean())
            along.append(np.median(np.cos(truth[:, 2]) * d[:, 0] + np.sin(truth[:, 2]) * d[:, 1]))
            band = loc.learnt["likelihood_field_surface_band_m"]
    return float(np.mean(errors)), float(np.median(along)), band


@pytest.mark.parametrize("cells", [0, 1, 2])
def test_no_lag_along_the_path_on_maps_with_thick_bands(cells: int) -> None:
    # Issue 24, point 4. A forward-facing scanner sees the walls across its path from one side
    # only; with every depth inside the band free, the likelihood was flat over the band along
    # the path and the estimate trailed the truth by half of it: -0.024 and -0.049 m on maps
    # grown by 1 and 2 cells of 0.05 m (mean errors 0.041, 0.080 m; bands learnt 0.014,
    # 0.026 m). Measured from a surface at the learnt depth: +0.001..+0.007 m, 0.022-0.024 m,
    # bands 0.04 and 0.09 m; with the depth fitted with the estimate's error, -0.002 / -0.003 m,
    # 0.011 / 0.014 m, bands 0.047 / 0.105 m (2026-12-25).
    error, along, band = tracking_on_grown(cells)
    res = 0.05
    assert abs(along) <= 0.3 * res, (error, along, band)
    assert error <= 0.035, (error, along, band)
    # The band learnt follows the growth to within a cell.
    assert abs(band - cells * res) <= res, (error, along, band)
