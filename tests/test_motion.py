"""Motion models through the Localizer: exact zero-noise motion and noise statistics.

The observation is switched off by a scan whose readings are all invalid (no beam is evaluated,
every particle keeps the same weight), so the particles after an update are the motion model's
samples. With uniform weights, systematic resampling to the same count keeps every particle
exactly once, so it does not disturb the samples either.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl import LaserScan, Localizer, OccupancyGrid
from sievemcl.bench import same_work_config


def room() -> OccupancyGrid:
    return walled_grid((100, 100), 0.1, origin=(-5.0, -5.0, 0.0))


BLIND = LaserScan(np.full(10, np.nan), -1.0, 0.2, 0.1, 8.0)


def compose(a, b):
    x, y, t = a
    return (
        x + math.cos(t) * b[0] - math.sin(t) * b[1],
        y + math.sin(t) * b[0] + math.cos(t) * b[1],
        math.atan2(math.sin(t + b[2]), math.cos(t + b[2])),
    )


def localizer(n=200, **fields) -> Localizer:
    return Localizer(room(), same_work_config(n, seed=5, **fields))


@pytest.mark.parametrize(
    "model", ["diff", "diff-corrected", "omni", "omni-corrected", "nav2_amcl::OmniMotionModel"]
)
@pytest.mark.parametrize(
    "delta",
    [
        (1.0, 0.0, 0.0),  # translate
        (0.6, 0.4, 1.2),  # rotate, translate, rotate
        (-0.8, 0.0, 0.0),  # backwards
        (0.0, 0.0, -2.0),  # turn in place
    ],
)
def test_zero_noise_moves_exactly(model, delta):
    loc = localizer(robot_model_type=model, alpha1=0, alpha2=0, alpha3=0, alpha4=0, alpha5=0)
    start = (1.0, -2.0, 0.7)
    loc.init_pose(start, np.zeros((3, 3)))
    odom0 = (3.0, 4.0, -1.0)
    assert loc.update(odom0, BLIND).updated  # forced first update: no motion
    est = loc.update(compose(odom0, delta), BLIND)
    assert est.updated
    want = compose(start, delta)
    p = loc.particles
    np.testing.assert_allclose(p[:, 0], want[0], atol=1e-9)
    np.testing.assert_allclose(p[:, 1], want[1], atol=1e-9)
    dyaw = np.angle(np.exp(1j * (p[:, 2] - want[2])))
    np.testing.assert_allclose(dyaw, 0.0, atol=1e-9)
    assert est.pose == pytest.approx(want, abs=1e-9)


def test_stationary_without_diffusion_stays_put():
    loc = localizer(
        robot_model_type="stationary",
        stationary_translation_stddev=0.0,
        stationary_rotation_stddev=0.0,
    )
    loc.init_pose((0.5, 0.5, 0.1), np.zeros((3, 3)))
    loc.update((0, 0, 0), BLIND)
    loc.update((2.0, 0.0, 1.0), BLIND)
    np.testing.assert_allclose(loc.particles, [[0.5, 0.5, 0.1]] * 200, atol=1e-12)


def test_diff_corrected_noise_statistics():
    # Straight 1 m with α3 = 0.04 only: δtrans ~ N(1, σ²), σ = sqrt(α3·1²) = 0.2; rotations
    # exact. n = 20 000 samples: the standard error of the mean is σ/√n = 0.0014 and of the
    # standard deviation σ/√(2n) = 0.001; 5 standard errors are allowed.
    n = 20_000
    loc = localizer(
        n=n, robot_model_type="diff-corrected", alpha1=0, alpha2=0, alpha3=0.04, alpha4=0
    )
    loc.init_pose((0.0, 0.0, 0.0), np.zeros((3, 3)))
    loc.update((0.0, 0.0, 0.0), BLIND)
    loc.update((1.0, 0.0, 0.0), BLIND)
    p = loc.particles
    assert abs(p[:, 0].mean() - 1.0) < 5 * 0.0014
    assert abs(p[:, 0].std() - 0.2) < 5 * 0.001
    np.testing.assert_allclose(p[:, 1:], 0.0, atol=1e-12)


def test_legacy_diff_uses_variance_as_stddev():
    # The same motion with ROS 1's `diff`: σ = α3·δtrans² = 0.04 (not 0.2).
    n = 20_000
    loc = localizer(n=n, robot_model_type="diff", alpha1=0, alpha2=0, alpha3=0.04, alpha4=0)
    loc.init_pose((0.0, 0.0, 0.0), np.zeros((3, 3)))
    loc.update((0.0, 0.0, 0.0), BLIND)
    loc.update((1.0, 0.0, 0.0), BLIND)
    assert abs(loc.particles[:, 0].std() - 0.04) < 5 * 0.04 / math.sqrt(2 * n)


def test_is_exported():
    assert sievemcl.Localizer is Localizer
