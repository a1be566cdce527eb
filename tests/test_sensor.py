"""Observation models and beam selection through the Python API: closed-form values on tiny
hand-made grids (derivations in the comments), selection rules, ray-cast counts and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl import (
    BeamModel,
    ConfigError,
    LaserScan,
    LikelihoodFieldModel,
    OccupancyGrid,
    select_beams,
)

PHI_1 = 0.841344746068543  # Φ(1), from tables
INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


def wall_grid() -> OccupancyGrid:
    """10 × 3 cells of 1 m at the origin; column 6 (x in [6, 7)) occupied."""
    data = np.zeros((3, 10), dtype=np.int8)
    data[:, 6] = 100
    return OccupancyGrid(data, 1.0)


def dot_grid() -> OccupancyGrid:
    """5 × 5 cells of 1 m; cell (col 4, row 2) occupied."""
    data = np.zeros((5, 5), dtype=np.int8)
    data[2, 4] = 100
    return OccupancyGrid(data, 1.0)


def test_beam_model_closed_form() -> None:
    grid = wall_grid()
    # Base (0.5, 1.5) facing +x, laser at the base, range_max = z_max = 6.
    # Beam 0 (angle 0): z* = 5.5 (the ray enters column 6 at x = 6); z = 5.
    #   η_hit = 1/(Φ(1) − Φ(−11)) ≈ 1/Φ(1); p_hit = η_hit e^{−1/2}/(0.5√(2π));
    #   p_short = 0.5 e^{−2.5}/(1 − e^{−2.75}); p_rand = 1/6.
    # Beam 1 (angle π/2): z* = 1.5 (top edge, off-map counts as a hit); +inf: max-range,
    #   p = 0.7 η_hit(1.5) e^{−40.5}/(0.5√(2π)) + 0.1 ≈ 0.1.
    # Beam 2: NaN, not evaluated.
    scan = LaserScan([5.0, np.inf, np.nan], 0.0, math.pi / 2, 0.0, 6.0)
    mixture = dict(z_hit=0.7, z_short=0.1, z_max=0.1, z_rand=0.1, sigma_hit=0.5, lambda_short=0.5)
    model = BeamModel(**mixture)
    p0 = (
        0.7 * math.exp(-0.5) * INV_SQRT_2PI / 0.5 / PHI_1
        + 0.1 * 0.5 * math.exp(-2.5) / (1 - math.exp(-2.75))
        + 0.1 / 6
    )
    eta1 = 1.0 / (1.0 - 0.0013498980316301)
    p1 = 0.7 * eta1 * math.exp(-40.5) * INV_SQRT_2PI / 0.5 + 0.1
    ps = model.beam_likelihoods(grid, (0.5, 1.5, 0.0), scan)
    assert ps.shape == (3,) and ps.dtype == np.float64
    assert ps[0] == pytest.approx(p0, rel=1e-12)
    assert ps[1] == pytest.approx(p1, rel=1e-12)
    assert np.isnan(ps[2])

    poses = np.array([[0.5, 1.5, 0.0]])
    ll, rays = model.log_likelihood_with_rays(grid, poses, scan)
    assert rays == 2  # the NaN beam costs no cast
    assert ll[0] == pytest.approx(math.log(p0) + math.log(p1), rel=2e-4)
    exact = BeamModel(**mixture, exact_normaliser=True)
    assert exact.log_likelihood(grid, poses, scan)[0] == pytest.approx(
        math.log(p0) + math.log(p1), rel=1e-12
    )
    amcl = BeamModel(**mixture, combine="amcl", exact_normaliser=True)
    # amcl's rule: ln(1 + p0³ + p1³).
    assert amcl.log_likelihood(grid, poses, scan)[0] == pytest.approx(
        math.log(1 + p0**3 + p1**3), rel=1e-12
    )
    tempered = BeamModel(**mixture, temper=0.5, exact_normaliser=True)
    assert tempered.log_likelihood(grid, poses, scan)[0] == pytest.approx(
        0.5 * (math.log(p0) + math.log(p1)), rel=1e-12
    )
    # The sieve never evaluates max-range readings: only beam 0.
    ll, rays = exact.log_likelihood_with_rays(grid, poses, scan, select="sieve", d=0.0)
    assert rays == 1 and ll[0] == pytest.approx(math.log(p0), rel=1e-12)


def test_likelihood_field_closed_form() -> None:
    grid = dot_grid()
    # The default field measures to the obstacle's faces (here x = 4, y = 2, y = 3; x = 5 is the
    # grid border), at the centres of half-cell sub-cells ((i + 1/2)/2 m).
    # Laser at (0.5, 2.5) facing +x, from base (1.5, 2.5, π/2) and mount (0, 1, −π/2).
    # Beam 0 (z = 3.25): end (3.75, 2.5), whose sub-cell centres (3.75, 2.25) and (3.75, 2.75)
    #   are both 0.25 m in front of the face x = 4: 0.6 e^{−0.25²/(2·0.5²)} + 0.4/5.
    # Beam 1 (z = 1): end (0.5, 3.5), > 3 m from the obstacle → truncated to 2: 0.6 e^{−8} + 0.08.
    # Beam 2 (z = 2): off the map → 2 m: same. Beam 3: max-range, skipped (NaN).
    # (amcl's cell-centre field, `likelihood_field_distance: cell_centre`, is checked by hand in
    # crates/sievemcl/tests/sensor_models.rs.)
    scan = LaserScan(
        [3.25, 1.0, 2.0, 5.0], 0.0, math.pi / 2, 0.0, 5.0, base_from_laser=(0.0, 1.0, -math.pi / 2)
    )
    pose = (1.5, 2.5, math.pi / 2)
    p0 = 0.6 * math.exp(-0.125) + 0.08
    p1 = 0.6 * math.exp(-8.0) + 0.08
    lf = LikelihoodFieldModel(
        z_hit=0.6, z_rand=0.4, sigma_hit=0.5, max_dist=2.0, likelihood_field_distance="surface"
    )
    ps = lf.beam_likelihoods(grid, pose, scan)
    assert ps[:3] == pytest.approx([p0, p1, p1], rel=1e-12)
    assert np.isnan(ps[3])
    ll, rays = lf.log_likelihood_with_rays(grid, np.array([pose]), scan)
    assert rays == 0
    assert ll[0] == pytest.approx(math.log(p0) + 2 * math.log(p1), rel=1e-6)
    amcl = LikelihoodFieldModel(
        z_hit=0.6,
        z_rand=0.4,
        sigma_hit=0.5,
        max_dist=2.0,
        combine="amcl",
        likelihood_field_distance="surface",
    )
    assert amcl.log_likelihood(grid, [pose], scan)[0] == pytest.approx(
        math.log(1 + p0**3 + 2 * p1**3), rel=1e-6
    )
    # Explicit beam indices.
    assert lf.log_likelihood(grid, [pose], scan, select=[0])[0] == pytest.approx(
        math.log(p0), rel=1e-6
    )


def test_select_beams_by_hand() -> None:
    # End points e0 = (1, 0), e1 = (0, 1), e2 = (−1, 0), e3 NaN, e4 = (1.05, 0).
    # d = 1.5: keep 0; |e1 − e0| = 1.414 ≤ 1.5 drop; |e2 − e0| = 2 keep; |e4 − e2| = 2.05 keep.
    scan = LaserScan([1.0, 1.0, 1.0, np.nan, 1.05], 0.0, math.pi / 2, 0.0, 10.0)
    idx = select_beams(scan, "sieve", d=1.5)
    assert idx.dtype == np.int64 and idx.tolist() == [0, 2, 4]
    assert select_beams(scan, "sieve", d=1.0).tolist() == [0, 1, 2, 4]
    assert select_beams(scan, "all").tolist() == [0, 1, 2, 4]
    # amcl stride: 10 beams, max_beams 4: step (10 − 1) // (4 − 1) = 3.
    ten = LaserScan(np.ones(10), 0.0, 0.1, 0.0, 10.0)
    assert select_beams(ten, "stride", max_beams=4).tolist() == [0, 3, 6, 9]
    assert select_beams(ten, "stride_ceil", max_beams=3).tolist() == [0, 4, 8]


def test_d_zero_selects_every_valid_beam() -> None:
    rng = np.random.default_rng(3)
    ranges = rng.uniform(0.1, 9.0, 200)
    ranges[::7] = np.nan
    ranges[::11] = np.inf
    ranges[::13] = 10.0  # = range_max: max-range
    scan = LaserScan(ranges, -math.pi, 2 * math.pi / 200, 0.05, 10.0)
    assert select_beams(scan, "sieve", d=0.0).tolist() == np.flatnonzero(scan.valid).tolist()
    kept = select_beams(scan, "all", keep_max_range=True)
    assert kept.tolist() == np.flatnonzero(scan.valid | scan.max_range).tolist()
    # Larger d keeps fewer beams, always a subset of the valid ones.
    counts = [len(select_beams(scan, "sieve", d=d)) for d in (0.0, 0.3, 0.7, 1.5)]
    assert counts == sorted(counts, reverse=True) and counts[-1] < counts[0]


def test_sieve_saves_ray_casts() -> None:
    grid = wall_grid()
    scan = LaserScan(np.full(90, 5.0), -0.3, 0.6 / 89, 0.0, 6.0)
    model = BeamModel()
    poses = np.array([[0.5, 1.5, 0.0], [1.0, 1.0, 0.1], [2.0, 0.5, -0.1]])
    _, rays_all = model.log_likelihood_with_rays(grid, poses, scan, select="all")
    kept = select_beams(scan, "sieve", d=0.5)
    _, rays_sieve = model.log_likelihood_with_rays(grid, poses, scan, select="sieve", d=0.5)
    assert rays_all == 90 * 3
    assert rays_sieve == len(kept) * 3 < rays_all


def test_distance_filter_rejects_short_beams() -> None:
    # A 4 m room; beams 10..15 shortened to 0.4 m by an object not in the map.
    grid = walled_grid((80, 80), 0.05)
    truth = (2.0, 2.0, 0.3)
    m = 72
    angles = 2 * math.pi / m * np.arange(m)
    # True ranges in closed form: the walls' inner faces are at 0.05 and 3.95 m (cells 0, 79).
    ang = truth[2] + angles
    c, s = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (3.95 - 2.0) / c, (0.05 - 2.0) / c)
        ty = np.where(s > 0, (3.95 - 2.0) / s, (0.05 - 2.0) / s)
    ranges = np.minimum(np.abs(tx), np.abs(ty))
    ranges[10:16] = 0.4
    scan = LaserScan(ranges, 0.0, 2 * math.pi / m, 0.0, 8.0)
    poses = np.array([[2.0 + dx, 2.0 + dy, 0.3] for dx in (-0.01, 0, 0.01) for dy in (-0.01, 0.01)])
    model = BeamModel(sigma_hit=0.05)
    ll_f, rays_f = model.log_likelihood_with_rays(grid, poses, scan, select="distance_filter")
    _, rays_a = model.log_likelihood_with_rays(grid, poses, scan, select="all")
    keep = [k for k in range(m) if not 10 <= k <= 15]
    ll_k, rays_k = model.log_likelihood_with_rays(grid, poses, scan, select=keep)
    # The filter decides with one cast per (beam, particle), then weights the survivors.
    assert rays_f == m * len(poses) + rays_k
    assert np.array_equal(ll_f, ll_k)
    assert rays_a == m * len(poses)


def test_results_are_deterministic() -> None:
    grid = wall_grid()
    rng = np.random.default_rng(0)
    poses = np.column_stack(
        [rng.uniform(0.2, 5.8, 3000), rng.uniform(0.2, 2.8, 3000), rng.uniform(-3, 3, 3000)]
    )
    scan = LaserScan(rng.uniform(0.5, 5.0, 60), -1.0, 2.0 / 59, 0.0, 6.0)
    for model in (BeamModel(), LikelihoodFieldModel()):
        a = model.log_likelihood(grid, poses, scan, select="sieve", d=0.2)
        b = model.log_likelihood(grid, poses, scan, select="sieve", d=0.2)
        assert a.shape == (3000,) and np.array_equal(a, b)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"z_hit": 1.5}, "z_hit"),
        ({"z_hit": 0.0, "z_short": 0.0, "z_max": 0.0, "z_rand": 0.0}, "z_hit"),
        ({"sigma_hit": 0.0}, "sigma_hit"),
        ({"sigma_hti": 0.3}, "did you mean `sigma_hit`"),
        ({"lambda_short": -1.0}, "lambda_short"),
        ({"combine": "sum"}, "combine"),
        ({"temper": 0.0}, "temper"),
    ],
)
def test_beam_model_errors(kwargs: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError, match=key):
        BeamModel(**kwargs)  # type: ignore[arg-type]


def test_other_errors() -> None:
    with pytest.raises(ConfigError, match="laser_likelihood_max_dist"):
        LikelihoodFieldModel(max_dist=0.0)
    scan = LaserScan([1.0, 2.0], 0.0, 0.1, 0.0, 5.0)
    with pytest.raises(ConfigError, match="sieve_distance"):
        select_beams(scan, "sieve", d=-1.0)
    with pytest.raises(ConfigError, match="max_beams"):
        select_beams(scan, "stride", max_beams=1)
    with pytest.raises(ConfigError, match="beam_selection"):
        select_beams(scan, "best")
    grid = wall_grid()
    with pytest.raises(ValueError, match="poses"):
        BeamModel().log_likelihood(grid, np.zeros((4, 2)), scan)
    with pytest.raises(ValueError, match="poses"):
        BeamModel().log_likelihood(grid, [[0.0, np.nan, 0.0]], scan)
    with pytest.raises(ValueError, match="select"):
        BeamModel().log_likelihood(grid, [[0.5, 0.5, 0.0]], scan, select=[5])
    with pytest.raises(ConfigError, match="method"):
        BeamModel().beam_likelihoods(grid, (0.5, 0.5, 0.0), scan, raycaster="magic")


def test_exports() -> None:
    for name in ("BeamModel", "LikelihoodFieldModel", "select_beams", "learn_beam_model"):
        assert name in sievemcl.__all__
    assert "peak_ratio" in sievemcl.__all__
    m = BeamModel()
    assert m.params() == {
        "z_hit": 0.8,
        "z_short": 0.1,
        "z_max": 0.05,
        "z_rand": 0.05,
        "sigma_hit": 0.2,
        "lambda_short": 0.1,
        "exact_normaliser": False,
        "combine": "product",
        "temper": 1.0,
    }
    assert m.params() == BeamModel.defaults()
    assert m.combine == "product" and "BeamModel(" in repr(m)
    assert isinstance(m, sievemcl.ObservationModel) and m.model == "beam"


def test_raycaster_argument() -> None:
    grid = wall_grid()
    scan = LaserScan([5.0, 2.0, 1.0], -0.2, 0.2, 0.0, 6.0)
    model = BeamModel()
    pose = (0.5, 1.5, 0.0)
    default = model.beam_likelihoods(grid, pose, scan)
    assert np.array_equal(model.beam_likelihoods(grid, pose, scan, raycaster="exact"), default)
    caster = sievemcl.RayCaster(grid, "exact", max_range=6.0)
    assert np.array_equal(model.beam_likelihoods(grid, pose, scan, raycaster=caster), default)
    # Another method gives finite likelihoods of the same scan.
    other = model.beam_likelihoods(grid, pose, scan, raycaster="bresenham")
    assert np.isfinite(other).all()
    with pytest.raises(sievemcl.ArgumentError, match="raycaster"):
        model.beam_likelihoods(grid, pose, scan, raycaster=3.0)  # type: ignore[arg-type]
