"""EM learning of the beam model recovers the parameters that simulated the data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import walled_grid
from sievemcl import BeamModel, ConfigError, LaserScan, OccupancyGrid, learn_beam_model

# A 6 m × 5 m room of 0.05 m cells walled by one cell: the inner wall faces are at x = 0.05,
# 5.95 and y = 0.05, 4.95, so the expected range from (x, y) along θ is in closed form.
X0, X1, Y0, Y1 = 0.05, 5.95, 0.05, 4.95


def room() -> OccupancyGrid:
    return walled_grid((100, 120), 0.05)


def expected_ranges(x: float, y: float, theta: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 0, (X1 - x) / c, np.where(c < 0, (X0 - x) / c, np.inf))
        ty = np.where(s > 0, (Y1 - y) / s, np.where(s < 0, (Y0 - y) / s, np.inf))
    return np.minimum(tx, ty)


def test_em_recovers_parameters() -> None:
    truth = {
        "z_hit": 0.7,
        "z_short": 0.15,
        "z_max": 0.05,
        "z_rand": 0.1,
        "sigma_hit": 0.1,
        "lambda_short": 0.8,
    }
    z_max, m = 8.0, 180
    rng = np.random.default_rng(2026)
    scans, poses = [], []
    for _ in range(40):
        pose = (rng.uniform(0.5, 5.5), rng.uniform(0.5, 4.5), rng.uniform(-math.pi, math.pi))
        angles = 2 * math.pi / m * np.arange(m)
        zs = np.minimum(expected_ranges(pose[0], pose[1], pose[2] + angles), z_max)
        # Sample the mixture of NOTES §2 given z*: hit (Gaussian truncated to [0, z_max), by
        # rejection), short (exponential truncated to [0, z*], inverse CDF), max, rand.
        comp = rng.choice(4, size=m, p=[0.7, 0.15, 0.05, 0.1])
        z = np.empty(m)
        for k in range(m):
            if comp[k] == 0:
                v = -1.0
                while not 0.0 <= v < z_max:
                    v = rng.normal(zs[k], truth["sigma_hit"])
                z[k] = v
            elif comp[k] == 1:
                lam = truth["lambda_short"]
                z[k] = -math.log(1 - rng.uniform() * (1 - math.exp(-lam * zs[k]))) / lam
            elif comp[k] == 2:
                z[k] = np.inf
            else:
                z[k] = rng.uniform(0.0, z_max)
        scans.append(LaserScan(z, 0.0, 2 * math.pi / m, 0.0, z_max))
        poses.append(pose)
    learned = learn_beam_model(room(), scans, np.array(poses))
    assert isinstance(learned, BeamModel) and learned.combine == "product"
    # 7200 readings: the binomial std-error of a weight is ≤ √(0.25/7200) = 0.006; 0.025 is
    # 4 std-errors. σ_hit from ~5000 hits (rel. std-error 1 %) to 5 %; λ_short from ~1000
    # short readings overlapping z_rand (rel. std-error ~5 %) to 20 %.
    for key in ("z_hit", "z_short", "z_max", "z_rand"):
        assert getattr(learned, key) == pytest.approx(truth[key], abs=0.025), key
    assert learned.sigma_hit == pytest.approx(truth["sigma_hit"], rel=0.05)
    assert learned.lambda_short == pytest.approx(truth["lambda_short"], rel=0.2)


def test_em_errors() -> None:
    grid = room()
    scan = LaserScan([1.0, 2.0], 0.0, 0.1, 0.0, 5.0)
    with pytest.raises(ValueError, match="poses"):
        learn_beam_model(grid, [scan, scan], np.array([[1.0, 1.0, 0.0]]))
    with pytest.raises(ValueError, match="scans"):
        learn_beam_model(grid, [], np.zeros((0, 3)))
    with pytest.raises(ConfigError, match="max_iterations"):
        learn_beam_model(grid, [scan], np.array([[1.0, 1.0, 0.0]]), max_iterations=0)
