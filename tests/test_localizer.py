"""sievemcl.Localizer on simulated runs: API, tracking accuracy, determinism across threads."""

from __future__ import annotations

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl import Config, Estimate, LaserScan, Localizer, select_beams, sim


@pytest.fixture(scope="module")
def run():
    return sim.simulate("paper-static", path="figure8", duration=20.0, seed=3)


def yaw_err(a, b):
    return abs(np.angle(np.exp(1j * (a - b))))


def test_tracking_on_a_figure8(run):
    # The beam model with the product rule (the paper's eqs. 10-13); amcl's initial covariance.
    cfg = Config(
        laser_model_type="beam", combine="product", max_particles=1000, min_particles=500, seed=1
    )
    loc = Localizer(run.map, cfg)
    a = np.pi / 12
    loc.init_pose(tuple(run.true_poses[0]), np.diag([0.25, 0.25, a * a]))
    errs = []
    for i in range(len(run)):
        est = loc.update(tuple(run.odom_poses[i]), run.scan(i))
        if est.updated:
            t = run.true_poses[i]
            errs.append(
                (np.hypot(est.pose[0] - t[0], est.pose[1] - t[1]), yaw_err(est.pose[2], t[2]))
            )
    errs = np.array(errs[5:])
    assert len(errs) > 60
    assert errs[:, 0].mean() < 0.1 and errs[:, 1].mean() < 0.05, errs.mean(axis=0)
    assert loc.estimate.converged


def test_estimate_and_state_api(run):
    # Resampling at every update (nav2's way), so the first one resamples.
    cfg = Config(max_particles=800, min_particles=200, seed=2, selective_resampling=False)
    loc = Localizer(run.map, cfg)
    # Global initialisation by default: global_particles_per_m2 over the free area.
    free = float((np.asarray(run.map.data) == 0).sum()) * run.map.resolution**2
    assert loc.n_particles == int(np.ceil(cfg.global_particles_per_m2 * free))
    loc.init_pose(tuple(run.true_poses[0]), np.diag([0.04, 0.04, 0.01]))
    est = loc.update(tuple(run.odom_poses[0]), run.scan(0))
    assert isinstance(est, Estimate)
    assert est.updated and est.resampled and not est.uniform_fallback
    assert len(est.pose) == 3 and len(est.mean) == 3
    c = est.covariance
    assert c.shape == (3, 3) and c.dtype == np.float64
    np.testing.assert_allclose(c, c.T)
    assert np.all(np.linalg.eigvalsh(c) >= -1e-12)
    assert 1.0 <= est.ess <= 800
    # The default selection: the sieve (d = 0.3 m), then amcl's stride when it kept more than
    # max_beams (60): the beams select_beams picks from the scan alone, with the configuration's
    # d and max_beams (its defaults).
    assert est.beams_used == len(select_beams(run.scan(0), "sieve_cap"))
    assert 10 < est.beams_used <= 61
    assert est.rays_cast == 0  # the likelihood field casts no rays
    assert est.n_particles == loc.n_particles
    # No motion: gated, the previous estimate comes back.
    again = loc.update(tuple(run.odom_poses[0]), run.scan(1))
    assert not again.updated and again.pose == est.pose and again.rays_cast == 0
    loc.force_update()
    assert loc.update(tuple(run.odom_poses[0]), run.scan(1)).updated
    p, w = loc.particles, loc.weights
    assert p.shape == (loc.n_particles, 3) and p.dtype == np.float64
    assert w.shape == (loc.n_particles,) and w.sum() == pytest.approx(1.0)
    p[:] = 0.0  # a copy: the filter is unaffected
    assert np.any(loc.particles != 0.0)
    assert loc.config.max_particles == 800


def test_rays_cast_counts_beam_model_casts(run):
    cfg = Config(laser_model_type="beam", max_particles=300, min_particles=300, seed=4)
    loc = Localizer(run.map, cfg)
    loc.init_pose(tuple(run.true_poses[0]), np.diag([0.01, 0.01, 0.01]))
    est = loc.update(tuple(run.odom_poses[0]), run.scan(0))
    # One cast per particle and selected beam.
    assert est.rays_cast == 300 * est.beams_used
    assert loc.rays_cast == est.rays_cast
    sieve = Localizer(run.map, cfg.replace(beam_selection="sieve", sieve_distance=0.7))
    sieve.init_pose(tuple(run.true_poses[0]), np.diag([0.01, 0.01, 0.01]))
    e2 = sieve.update(tuple(run.odom_poses[0]), run.scan(0))
    assert 0 < e2.beams_used < 181 and e2.rays_cast == 300 * e2.beams_used


def particles_after_50(run, threads):
    cfg = Config(
        max_particles=2000,
        min_particles=100,
        update_min_d=0.0,
        update_min_a=0.0,
        seed=42,
        threads=threads,
    )
    loc = Localizer(run.map, cfg)
    for i in range(50):
        loc.update(tuple(run.odom_poses[i]), run.scan(i))
    return loc.particles, loc.weights


def test_same_seed_same_particles_at_1_and_2_threads(run):
    p1, w1 = particles_after_50(run, 1)
    p2, w2 = particles_after_50(run, 2)
    assert p1.shape == p2.shape
    assert np.array_equal(p1, p2) and np.array_equal(w1, w2)
    p3, _ = particles_after_50(run, 0)
    assert np.array_equal(p1, p3)


def test_global_localization():
    # The room without unmodeled obstacles; its two boxes of different sizes break the symmetry.
    run = sim.simulate("paper-empty", path="figure8", duration=30.0, seed=11)
    cfg = Config(
        laser_model_type="beam", combine="product", max_particles=6000, min_particles=300, seed=2
    )
    loc = Localizer(run.map, cfg)
    loc.init_global()
    for i in range(len(run)):
        est = loc.update(tuple(run.odom_poses[i]), run.scan(i))
    t = run.true_poses[-1]
    assert np.hypot(est.pose[0] - t[0], est.pose[1] - t[1]) < 0.2
    assert est.converged


def test_invalid_arguments(run):
    loc = Localizer(run.map, Config(max_particles=100, min_particles=100))
    with pytest.raises(ValueError, match="cov"):
        loc.init_pose((0, 0, 0), np.eye(2))
    with pytest.raises(ValueError, match="cov"):
        loc.init_pose((0, 0, 0), [[1, 2, 0], [2, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="odom_pose"):
        loc.update((np.nan, 0, 0), run.scan(0))
    with pytest.raises(TypeError):
        loc.update((0, 0, 0), "not a scan")
    scan = LaserScan(np.ones(5), 0.0, 0.1, 0.0, 8.0)
    assert loc.update((0, 0, 0), scan).updated


def test_the_ray_caster_is_chosen_for_the_scans_range_and_says_why() -> None:
    # The beam model's caster waits for the scans' range (nav2's default laser_max_range of 100 m
    # would size the tables ~10x too large), is built by prepare() or the first update, and the
    # choice of `auto` is visible with its reason.
    grid = walled_grid((60, 80), 0.05)
    loc = sievemcl.Localizer(
        grid, sievemcl.Config(laser_model_type="beam", max_particles=500, min_particles=500)
    )
    assert loc.raycaster is None and loc.raycaster_choice is None
    assert loc.build_progress == (0, 0)
    loc.prepare(8.0)
    choice = loc.raycaster_choice
    assert choice is not None and choice["requested"] == "auto"
    assert choice["method"] in ("lut", "pcddt", "cddt", "bresenham", "raymarch", "exact")
    assert choice["method"] in loc.raycaster and "auto" in choice["reason"]
    done, total = loc.build_progress
    if choice["method"] in ("lut", "cddt", "pcddt"):
        assert total > 0 and done == total
    # The likelihood field casts no rays: no caster, ever.
    lf = sievemcl.Localizer(grid, sievemcl.Config(max_particles=500, min_particles=500))
    lf.prepare(8.0)
    assert lf.raycaster is None
    with pytest.raises(sievemcl.ArgumentError, match="range_max"):
        loc.prepare(float("nan"))


def test_fit_of_the_estimate(run):
    # paper-static: 8 obstacles are not in the map, so some end points miss it even at the truth.
    t0 = tuple(run.true_poses[0])
    loc = Localizer(run.map, Config(seed=5))
    loc.init_pose(t0, np.diag([1e-4, 1e-4, 1e-6]))
    est = loc.update(tuple(run.odom_poses[0]), run.scan(0))
    assert 0.7 <= est.fit <= 1.0, est.fit
    # 1.5 m off and turned: most end points miss the walls.
    wrong = Localizer(run.map, Config(seed=5))
    wrong.init_pose((t0[0] + 1.5, t0[1] - 1.0, t0[2] + 0.5), np.diag([1e-4, 1e-4, 1e-6]))
    bad = wrong.update(tuple(run.odom_poses[0]), run.scan(0))
    assert bad.fit < 0.4 and not bad.converged, bad.fit
    # A scan of max-range readings only has nothing to fit.
    s = run.scan(0)
    empty = LaserScan(
        np.full(len(s.ranges), s.range_max, np.float32),
        s.angle_min,
        s.angle_increment,
        s.range_min,
        s.range_max,
    )
    loc.force_update()
    assert np.isnan(loc.update(tuple(run.odom_poses[0]), empty).fit)


def test_reprs_of_the_estimate_the_config_and_the_grid(run):
    # The texts are the core's Display impls; pinned here as the Python contract.
    loc = Localizer(run.map, Config(min_particles=100, max_particles=100, seed=1))
    e = loc.update(tuple(run.odom_poses[0]), run.scan(0))
    x, y, yaw = e.pose
    assert repr(e) == (
        f"Estimate(pose=({x:.4f}, {y:.4f}, {yaw:.4f}), updated={str(e.updated).lower()}, "
        f"n_particles=100, converged={str(e.converged).lower()}, rays_cast={e.rays_cast})"
    )
    assert repr(Config()) == "Config()"
    assert repr(Config(max_particles=3000)) == "Config(max_particles=3000)"
    g = run.map
    assert repr(g).startswith(f"OccupancyGrid(width={g.width}, height={g.height}, ")
