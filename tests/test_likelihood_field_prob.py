"""amcl's `likelihood_field_prob` through the Python API: beam skipping on a hand-made room
(which beams an unmodeled obstacle takes out, the convergence gate, the error threshold) and
agreement with the plain likelihood field on the beams it integrates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import walled_grid
from sievemcl import (
    ConfigError,
    LaserScan,
    LikelihoodFieldModel,
    LikelihoodFieldProbModel,
    OccupancyGrid,
    RayCaster,
    peak_ratio,
)

CENTRE = (2.5, 2.5, 0.0)


def room() -> OccupancyGrid:
    """5 m × 5 m at 0.1 m, walls one cell thick on the border."""
    return walled_grid((50, 50), 0.1)


def scan_with_obstacle(grid: OccupancyGrid) -> LaserScan:
    """Eight beams from the room's centre; beams 0-2 stopped 1 m out by an unmodeled obstacle
    (their end points are ~1.3-1.5 m from every wall), the rest reach the walls."""
    angles = np.arange(8) * (math.pi / 4)
    caster = RayCaster(grid, "exact", max_range=10.0)
    ranges = caster.cast([CENTRE], angles)[0].copy()
    ranges[:3] = 1.0
    return LaserScan(ranges, 0.0, math.pi / 4, 0.0, 10.0)


def particles(n: int = 200) -> np.ndarray:
    rng = np.random.default_rng(3)
    return np.column_stack(
        [
            CENTRE[0] + rng.uniform(-0.05, 0.05, n),
            CENTRE[1] + rng.uniform(-0.05, 0.05, n),
            rng.uniform(-0.02, 0.02, n),
        ]
    )


def test_beam_skipping_drops_the_beams_no_particle_explains() -> None:
    grid = room()
    scan = scan_with_obstacle(grid)
    poses = particles()
    model = LikelihoodFieldProbModel(do_beamskip=True)
    # Beams 0-2 end > 0.5 m (beam_skip_distance) from every obstacle for every particle: a
    # fraction 0 of the particles agrees, below beam_skip_threshold 0.3, so they are skipped;
    # beams 3-7 end on a wall (within a few cm) for every particle: fraction 1, kept. 3 of 8
    # skipped is below beam_skip_error_threshold 0.9 × 8, so the skip stands.
    kept = model.integrated_beams(grid, poses, scan)
    assert kept.dtype == np.int64
    assert kept.tolist() == [3, 4, 5, 6, 7]
    # amcl skips only once the filter has converged.
    assert model.integrated_beams(grid, poses, scan, converged=False).tolist() == list(range(8))
    # Skipping 3 of 8 reaches an error threshold of 0.3 (3 >= 2.4): every beam is used again.
    strict = LikelihoodFieldProbModel(do_beamskip=True, beam_skip_error_threshold=0.3)
    assert strict.integrated_beams(grid, poses, scan).tolist() == list(range(8))
    # Off by default, as in amcl.
    assert LikelihoodFieldProbModel().integrated_beams(grid, poses, scan).tolist() == list(range(8))
    # An explicit selection is filtered, not replaced.
    assert model.integrated_beams(grid, poses, scan, select=[1, 4, 6]).tolist() == [4, 6]


def test_log_likelihood_is_the_product_field_over_the_integrated_beams() -> None:
    grid = room()
    scan = scan_with_obstacle(grid)
    poses = particles()
    prob = LikelihoodFieldProbModel(do_beamskip=True, z_hit=0.9, z_rand=0.1, sigma_hit=0.1)
    plain = LikelihoodFieldModel(z_hit=0.9, z_rand=0.1, sigma_hit=0.1, combine="product")
    ll = prob.log_likelihood(grid, poses, scan)
    assert ll.shape == (len(poses),)
    np.testing.assert_array_equal(
        ll, plain.log_likelihood(grid, poses, scan, select=[3, 4, 5, 6, 7])
    )
    np.testing.assert_array_equal(
        prob.log_likelihood(grid, poses, scan, converged=False),
        plain.log_likelihood(grid, poses, scan, converged=False),
    )
    # Per-beam values are the likelihood field's.
    np.testing.assert_array_equal(
        prob.beam_likelihoods(grid, CENTRE, scan), plain.beam_likelihoods(grid, CENTRE, scan)
    )
    # Usable by the peak analysis like the other models.
    out = peak_ratio(grid, [scan], [CENTRE, (1.0, 1.0, 0.0)], d=0.0, model=prob)
    assert out["first"][0, 0] == 0


def test_properties_repr_and_errors() -> None:
    m = LikelihoodFieldProbModel(do_beamskip=True, beam_skip_distance=0.4)
    assert (m.do_beamskip, m.beam_skip_distance, m.beam_skip_threshold) == (True, 0.4, 0.3)
    assert (m.beam_skip_error_threshold, m.z_hit, m.max_dist) == (0.9, 0.5, 2.0)
    assert "do_beamskip=True" in repr(m)
    for kwargs, key in [
        ({"beam_skip_distance": 0.0}, "beam_skip_distance"),
        ({"beam_skip_threshold": 1.5}, "beam_skip_threshold"),
        ({"beam_skip_error_threshold": math.nan}, "beam_skip_error_threshold"),
        ({"max_dist": -1.0}, "laser_likelihood_max_dist"),
    ]:
        with pytest.raises(ConfigError, match=key):
            LikelihoodFieldProbModel(**kwargs)  # type: ignore[arg-type]
