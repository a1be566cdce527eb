"""The paper's Fig. 3 peak analysis: the first peak sits at the true pose and grows less dominant
as the sieve distance d grows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import walled_grid
from sievemcl import LaserScan, LikelihoodFieldModel, OccupancyGrid, peak_ratio


def grid_with_boxes() -> OccupancyGrid:
    return walled_grid((100, 120), 0.05, np.s_[20:45, 30:40], np.s_[60:70, 80:100])


def test_peak_ratio() -> None:
    grid = grid_with_boxes()
    xs, ys = np.meshgrid(np.arange(0.5, 5.6, 0.25), np.arange(0.5, 4.6, 0.25))
    poses = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.3)])
    free = [grid.data[grid.world_to_cell(x, y)[::-1]] == 0 for x, y, _ in poses]
    poses = poses[np.array(free)]
    # Scans simulated at two candidate poses with the likelihood field's own geometry: ranges
    # found by marching along each beam until the end point's cell is occupied.
    truth = [5, len(poses) // 2]
    m = 180
    angles = 2 * math.pi / m * np.arange(m)
    scans = []
    for t in truth:
        x, y, yaw = poses[t]
        r = np.full(m, 7.9)
        for k, a in enumerate(angles):
            for step in np.arange(0.0, 7.9, 0.01):
                col, row = grid.world_to_cell(
                    x + step * math.cos(yaw + a), y + step * math.sin(yaw + a)
                )
                if (
                    not (0 <= col < grid.width and 0 <= row < grid.height)
                    or grid.data[row, col] > 50
                ):
                    r[k] = step
                    break
        scans.append(LaserScan(r, 0.0, 2 * math.pi / m, 0.0, 8.0))
    model = LikelihoodFieldModel(sigma_hit=0.1)
    out = peak_ratio(grid, scans, poses, d=[0.0, 0.05, 0.5], model=model, min_separation=0.3)
    assert out["log_likelihood"].shape == (3, 2, len(poses))
    assert out["log_ratio"].shape == (3, 2)
    assert (out["first"] == np.array(truth)).all()
    for i in range(3):
        for s in range(2):
            second = out["second"][i, s]
            ll = out["log_likelihood"][i, s]
            assert out["log_ratio"][i, s] == pytest.approx(ll[truth[s]] - ll[second])
            p, q = poses[truth[s]], poses[second]
            assert math.hypot(p[0] - q[0], p[1] - q[1]) > 0.3
    # Larger d, fewer beams, less dominant peak.
    assert (np.diff(out["log_ratio"], axis=0) < 0).all()
    # Default model (beam model), one d.
    one = peak_ratio(grid, scans[:1], poses, d=0.7)
    assert one["log_ratio"].shape == (1, 1) and one["first"][0, 0] == truth[0]
