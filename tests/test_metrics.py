"""Trajectory error metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sievemcl import metrics


def test_errors_by_hand() -> None:
    est = [[0.0, 0.0, 3.1], [1.0, 1.0, 0.0], [3.0, 4.0, -3.0]]
    gt = [[0.0, 0.0, -3.1], [1.0, 2.0, 0.5], [0.0, 0.0, 3.0]]
    np.testing.assert_allclose(metrics.translation_errors(est, gt), [0.0, 1.0, 5.0])
    # 3.1 − (−3.1) = 6.2 wraps to 6.2 − 2π ≈ −0.0832; −3 − 3 = −6 wraps to 0.2832.
    np.testing.assert_allclose(
        metrics.rotation_errors(est, gt), [2 * math.pi - 6.2, 0.5, 2 * math.pi - 6.0]
    )


def test_wrap_angle_half_open() -> None:
    w = metrics.wrap_angle([math.pi, -math.pi, 3 * math.pi, 0.0, -0.1])
    np.testing.assert_allclose(w, [math.pi, math.pi, math.pi, 0.0, -0.1])


def test_interpolation_takes_short_arc() -> None:
    times = [0.0, 1.0]
    poses = [[0.0, 0.0, 3.0], [2.0, -2.0, -3.0]]  # yaw passes through ±π, not through 0
    out = metrics.interpolate_poses(times, poses, [0.5, 2.0])
    np.testing.assert_allclose(out[0, :2], [1.0, -1.0])
    assert abs(out[0, 2]) == pytest.approx(math.pi)
    np.testing.assert_allclose(out[1], [2.0, -2.0, -3.0])
    with pytest.raises(ValueError, match="increasing"):
        metrics.interpolate_poses([0.0, 0.0], poses, [0.0])


def test_summary_and_convergence() -> None:
    s = metrics.ErrorSummary.of([3.0, 4.0, float("nan")])
    assert (s.mean, s.median, s.max, s.count) == (3.5, 3.5, 4.0, 2)
    assert s.rmse == pytest.approx(math.sqrt(12.5))
    assert metrics.ErrorSummary.of([]).count == 0
    e = [5.0, 0.1, 4.0, 0.1, 0.1, 0.1, 0.2]
    assert metrics.convergence_index(e, 0.5, hold=3) == 3
    assert metrics.convergence_index(e, 0.05, hold=1) is None
    with pytest.raises(ValueError, match="shape"):
        metrics.translation_errors([[0, 0]], [[0, 0, 0]])
