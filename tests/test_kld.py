"""sievemcl.kld_sample_bound against Fox's formula and the chi-square quantile it approximates."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from sievemcl import kld_sample_bound


def fox(k: int, err: float, z: float) -> int:
    """Fox 2003, eq. 9 (Wilson-Hilferty approximation of the chi-square quantile), ceiling."""
    b = 2.0 / (9.0 * (k - 1))
    return math.ceil((k - 1) / (2.0 * err) * (1.0 - b + math.sqrt(b) * z) ** 3)


@pytest.mark.parametrize("k", [2, 3, 10, 57, 100, 1000, 10_000])
@pytest.mark.parametrize(("err", "z"), [(0.05, 3.0), (0.01, 2.326), (0.05, 0.99), (0.2, 1.0)])
def test_matches_fox_formula(k, err, z):
    assert kld_sample_bound(k, err, z) == fox(k, err, z)


def test_hand_computed_value():
    # k = 2, ε = 0.05, z = 3: b = 2/9, (1 − 2/9 + √(2/9)·3)³ = 2.19202…³ = 10.5325…, ×1/0.1
    # = 105.325… → 106.
    assert kld_sample_bound(2, 0.05, 3.0) == 106
    assert kld_sample_bound(1, 0.05, 3.0) == 1


@pytest.mark.parametrize("k", [50, 200, 2000])
@pytest.mark.parametrize("z", [2.326, 3.0])
def test_approximates_the_chi_square_quantile(k, z):
    # Fox's bound is χ²_{k−1, 1−δ} / (2ε) with the Wilson-Hilferty approximation of the quantile;
    # for k ≥ 50 that approximation is within 0.5 % (its error falls like 1/k).
    err = 0.05
    exact = stats.chi2.ppf(stats.norm.cdf(z), k - 1) / (2.0 * err)
    assert abs(kld_sample_bound(k, err, z) - exact) / exact < 0.005


def test_grows_with_bins_and_confidence():
    ns = [kld_sample_bound(k, 0.05, 3.0) for k in range(2, 300)]
    assert all(a < b for a, b in zip(ns, ns[1:], strict=False))
    assert kld_sample_bound(100, 0.05, 0.99) < kld_sample_bound(100, 0.05, 3.0)
    assert kld_sample_bound(100, 0.01, 3.0) > kld_sample_bound(100, 0.05, 3.0)


@pytest.mark.parametrize(
    ("args", "name"), [((0, 0.05, 3.0), "bins"), ((5, 1.0, 3.0), "err"), ((5, 0.05, 0.0), "z")]
)
def test_invalid_arguments(args, name):
    with pytest.raises(ValueError, match=name):
        kld_sample_bound(*args)
