"""Absolute and relative pose error of a planar trajectory against a reference.

The definitions are those of evo (``evo_ape``/``evo_rpe``, its ``metrics`` documentation) and of
the TUM RGB-D benchmark, on SE(2) (poses ``[x m, y m, yaw rad]``, :mod:`sievemcl.se2`):

- **Association** (:func:`associate`): each estimated pose takes the reference pose nearest to
  it in time, if that is at most ``max_diff`` [s] away; a reference pose claimed by several
  estimated poses goes to the nearest of them (the earlier one on a tie), so pairs are one to
  one. The K associated pairs are what the errors are computed on.
- **Alignment** (optional, :func:`align_se2`): the rigid motion ``ref_from_est`` that minimises
  ``Σ ‖ref_xy − (R est_xy + t)‖²`` over the associated positions (Umeyama's closed form without
  scale, in the plane), applied to the estimate. Off by default: a localizer's estimate is
  already in the map frame, and aligning it would hide a constant offset.
- **APE** per pair: ``E_k = ref_k⁻¹ ∘ est_k``; the translation error is ``‖trans(E_k)‖`` [m]
  (equal to ``‖est_xy − ref_xy‖``) and the rotation error ``|angle(E_k)|`` [rad] in [0, π].
- **RPE** per pose pair ``(i, j)``: ``E_ij = (ref_i⁻¹ ∘ ref_j)⁻¹ ∘ (est_i⁻¹ ∘ est_j)``, the
  translation error ``‖trans(E_ij)‖`` [m] and rotation error ``|angle(E_ij)|`` [rad].
- **RPE pairs** (:func:`rpe_pairs`), along the estimate by default (evo's default; the reference
  with ``pairs_from="reference"``), with ``s`` its travelled distance [m] (``delta_unit="m"``)
  or its time [s] (``"s"``) at each associated pose: by default consecutive pairs that do not
  overlap, starting at the first pose, each ending at the first pose at least ``delta`` further
  along (``(0, j1), (j1, j2), ...``: evo's pairs); with ``all_pairs``, from every pose ``i`` to
  the pose ``j > i`` whose ``s_j − s_i`` is nearest ``delta``, kept when within
  ``rel_tol · delta`` of it (evo's ``--all_pairs`` with its ``delta_tol`` of 0.1).
- **Statistics** (:class:`ErrorStats`): RMSE ``sqrt(mean(e²))``, mean, median, standard
  deviation (population, ``ddof = 0``, as evo), min and max.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from sievemcl import se2
from sievemcl._format import number, seconds
from sievemcl.errors import ArgumentError, ConfigError, LogError

__all__ = [
    "ErrorStats",
    "Evaluation",
    "align_se2",
    "ape",
    "associate",
    "evaluate",
    "evaluate_files",
    "rpe",
    "rpe_pairs",
]

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

#: The statistics each error series reports, in the order they print.
STAT_NAMES = ("rmse", "mean", "median", "std", "min", "max")

#: Errors [m or rad] from which :class:`ErrorStats` scales the series before squaring it.
_HUGE_ERROR = 1e150
#: Table cells at least this large are written in exponent form (``1e+200``, not 201 digits).
_FIXED_CELL_BELOW = 1e5


def _cell(v: float) -> str:
    """One number of :meth:`Evaluation.table`, 10 characters wide."""
    if math.isfinite(v) and abs(v) >= _FIXED_CELL_BELOW:
        return f"{v:>10.4g}"
    return f"{v:>10.4f}"


#: Relative slack when a travelled distance or elapsed time is compared with ``delta``: sums of
#: sampled steps carry rounding, and a segment of exactly ``delta`` must count as reaching it.
_REACH_RTOL = 1e-9


@dataclass(frozen=True)
class ErrorStats:
    """Statistics of one error series (the unit of the errors: m or rad)."""

    rmse: float
    mean: float
    median: float
    #: Population standard deviation (``ddof = 0``).
    std: float
    min: float
    max: float
    #: Number of errors.
    count: int

    @classmethod
    def of(cls, errors: npt.ArrayLike, skip_nan: bool = False) -> ErrorStats:
        """The statistics of a 1-D series (less its NaN entries with ``skip_nan``); an empty
        one gives NaNs and ``count = 0``."""
        e = np.asarray(errors, dtype=np.float64).ravel()
        if skip_nan:
            e = e[~np.isnan(e)]
        if e.size == 0:
            nan = math.nan
            return cls(nan, nan, nan, nan, nan, nan, 0)
        scale = float(np.max(np.abs(e)))
        if _HUGE_ERROR < scale < math.inf:
            # The squares of errors past ~1e154 overflow: scaled by the largest, the RMSE and
            # the std stay finite (`eval` printed inf for errors of 1e200 m).
            u = e / scale
            rmse, std = float(np.sqrt(np.mean(u * u)) * scale), float(np.std(u) * scale)
        else:
            rmse, std = float(np.sqrt(np.mean(e * e))), float(np.std(e))
        return cls(
            rmse=rmse,
            mean=float(np.mean(e)),
            median=float(np.median(e)),
            std=std,
            min=float(np.min(e)),
            max=float(np.max(e)),
            count=int(e.size),
        )

    def as_dict(self) -> dict[str, float | None]:
        """``{rmse, mean, median, std, min, max}``, NaN and ±inf (an error past the largest
        float) as ``None``: JSON's null, JSON having no infinity."""
        out: dict[str, float | None] = {}
        for name in STAT_NAMES:
            v = getattr(self, name)
            out[name] = v if math.isfinite(v) else None
        return out


def _times(name: str, t: npt.ArrayLike) -> Array:
    a = np.asarray(t, dtype=np.float64)
    if a.ndim != 1:
        raise ArgumentError(f"{name}: expected shape (N,), got {a.shape}")
    if not np.isfinite(a).all():
        raise ArgumentError(f"{name}: times must be finite")
    if a.size > 1 and np.any(np.diff(a) < 0):
        # Equal times are allowed, as every reader and write_tum allow them (a log may stamp
        # two scans alike): association keeps the earlier of two poses at one time.
        raise ArgumentError(f"{name}: times must not decrease")
    return a


def _poses(name: str, p: npt.ArrayLike, n: int | None = None) -> Array:
    a = np.asarray(p, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3)"
        raise ArgumentError(f"{name}: expected shape {want} [x, y, yaw], got {a.shape}")
    return a


def associate(
    est_times: npt.ArrayLike, ref_times: npt.ArrayLike, max_diff: float = 0.01
) -> tuple[IndexArray, IndexArray]:
    """Pairs of indices ``(i_est (K,), i_ref (K,))`` of poses matched by time, both increasing.

    ``est_times`` (N,), ``ref_times`` (M,): non-decreasing [s]. Each estimated pose takes
    the nearest reference time (the earlier one on a tie) if it is within ``max_diff`` [s],
    ``>= 0``; a reference pose wanted by several estimated ones keeps the nearest (the earlier
    on a tie). Returns empty arrays when nothing matches.
    """
    te, tr = _times("est_times", est_times), _times("ref_times", ref_times)
    if not (isinstance(max_diff, int | float) and math.isfinite(max_diff) and max_diff >= 0):
        raise ConfigError(f"max_diff: expected a finite number >= 0 [s], got {number(max_diff)}")
    empty = np.zeros(0, dtype=np.int64)
    if te.size == 0 or tr.size == 0:
        return empty, empty
    right = np.clip(np.searchsorted(tr, te), 0, tr.size - 1)
    left = np.clip(right - 1, 0, tr.size - 1)
    d_left, d_right = np.abs(te - tr[left]), np.abs(tr[right] - te)
    j = np.where(d_left <= d_right, left, right)
    d = np.minimum(d_left, d_right)
    i = np.flatnonzero(d <= max_diff)
    j, d = j[i], d[i]
    # One to one: per reference index, the nearest estimated pose (stable sort: the earlier
    # one on a tie, since i is increasing).
    order = np.lexsort((i, d, j))
    first = np.ones(order.size, dtype=bool)
    first[1:] = j[order][1:] != j[order][:-1]
    keep = np.sort(order[first])
    return i[keep].astype(np.int64), j[keep].astype(np.int64)


def align_se2(est: npt.ArrayLike, ref: npt.ArrayLike) -> Array:
    """The pose ``ref_from_est`` (3,) that best maps the estimated positions onto the reference.

    ``est``, ``ref``: (K, 3) associated poses (only x, y are used). Minimises
    ``Σ ‖ref_xy − (R(θ) est_xy + t)‖²``: with the centroids removed, ``θ = atan2(Σ a × b,
    Σ a · b)`` (``a`` estimate, ``b`` reference), then ``t = mean(ref_xy) − R(θ) mean(est_xy)``.
    Apply it with ``se2.compose(ref_from_est, est)``. Raises :class:`sievemcl.ConfigError` when
    the estimated positions do not span a line (fewer than 2 distinct ones): the rotation is
    then undetermined.
    """
    e, r = _poses("est", est), _poses("ref", ref, None)
    if e.shape != r.shape:
        raise ArgumentError(f"est {e.shape} and ref {r.shape} differ in shape")
    ce, cr = e[:, :2].mean(axis=0), r[:, :2].mean(axis=0)
    a, b = e[:, :2] - ce, r[:, :2] - cr
    if e.shape[0] < 2 or not np.any(np.hypot(a[:, 0], a[:, 1]) > 1e-12):
        raise ConfigError("align: needs at least 2 distinct estimated positions")
    cross = float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    dot = float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    theta = math.atan2(cross, dot)
    c, s = math.cos(theta), math.sin(theta)
    t = cr - np.array([c * ce[0] - s * ce[1], s * ce[0] + c * ce[1]])
    return np.array([t[0], t[1], float(se2.wrap_angle(theta))])


def ape(est: npt.ArrayLike, ref: npt.ArrayLike) -> tuple[Array, Array]:
    """Absolute pose errors of associated poses: ``(translation (K,) [m], rotation (K,) [rad])``.

    ``E = ref⁻¹ ∘ est``; translation ``‖trans(E)‖``, rotation ``|angle(E)|`` in [0, π].
    """
    e, r = _poses("est", est), _poses("ref", ref)
    if e.shape != r.shape:
        raise ArgumentError(f"est {e.shape} and ref {r.shape} differ in shape")
    err = se2.between(r, e)
    return np.hypot(err[:, 0], err[:, 1]), np.abs(err[:, 2])


def rpe_pairs(
    values: npt.ArrayLike, delta: float, *, all_pairs: bool = False, rel_tol: float = 0.1
) -> IndexArray:
    """Index pairs ``(P, 2)`` of rows ``[i, j]``, ``i < j``, ``values[j] − values[i]`` ≈ ``delta``.

    ``values`` (K,): non-decreasing, the travelled distance [m] or the time [s] at each pose.
    ``delta > 0`` in that unit. Consecutive (default): ``i₀ = 0`` and each ``j`` the first pose
    with ``values[j] − values[i] ≥ delta``, the next pair starting at that ``j``. ``all_pairs``:
    for every ``i``, the ``j > i`` with ``values[j] − values[i]`` nearest ``delta`` (the earlier
    on a tie), kept if within ``rel_tol · delta`` of it.
    """
    s = np.asarray(values, dtype=np.float64).ravel()
    if not (isinstance(delta, int | float) and math.isfinite(delta) and delta > 0):
        raise ConfigError(f"delta: expected a finite number > 0, got {number(delta)}")
    if s.size and (not np.isfinite(s).all() or np.any(np.diff(s) < 0)):
        raise ArgumentError(
            "values: expected finite, non-decreasing values (a path length past float range?)"
        )
    reach = delta * (1.0 - _REACH_RTOL)
    if not all_pairs:
        pairs: list[tuple[int, int]] = []
        i = 0
        # One searchsorted per pair, not per pose.
        while i < s.size:
            j = int(np.searchsorted(s, s[i] + reach, side="left"))
            j = max(j, i + 1)
            if j >= s.size:
                break
            pairs.append((i, j))
            i = j
        return np.array(pairs, dtype=np.int64).reshape(-1, 2)
    if not (isinstance(rel_tol, int | float) and rel_tol >= 0):
        raise ConfigError(f"rel_tol: expected a number >= 0, got {number(rel_tol)}")
    n = s.size
    idx = np.arange(n)
    k = np.searchsorted(s, s + delta, side="left")
    # The candidates either side of s_i + delta, both after i.
    lo = np.clip(np.maximum(k - 1, idx + 1), 0, max(n - 1, 0))
    hi = np.clip(np.maximum(k, idx + 1), 0, max(n - 1, 0))
    d_lo, d_hi = np.abs(s[lo] - s - delta), np.abs(s[hi] - s - delta)
    j = np.where(d_lo <= d_hi, lo, hi)
    d = np.minimum(d_lo, d_hi)
    ok = (j > idx) & (d <= rel_tol * delta)
    return np.column_stack([idx[ok], j[ok]]).astype(np.int64).reshape(-1, 2)


def rpe(est: npt.ArrayLike, ref: npt.ArrayLike, pairs: npt.ArrayLike) -> tuple[Array, Array]:
    """Relative pose errors over index ``pairs`` (P, 2): ``(translation (P,) [m], rotation (P,)
    [rad])``, with ``E_ij = (ref_i⁻¹ ∘ ref_j)⁻¹ ∘ (est_i⁻¹ ∘ est_j)``."""
    e, r = _poses("est", est), _poses("ref", ref)
    if e.shape != r.shape:
        raise ArgumentError(f"est {e.shape} and ref {r.shape} differ in shape")
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    i, j = p[:, 0], p[:, 1]
    err = se2.between(se2.between(r[i], r[j]), se2.between(e[i], e[j]))
    return np.hypot(err[:, 0], err[:, 1]), np.abs(err[:, 2])


def _path_length(poses: Array) -> Array:
    """Travelled distance [m] at each pose, starting at 0."""
    if poses.shape[0] == 0:
        return np.zeros(0)
    step = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    return np.concatenate([[0.0], np.cumsum(step)])


@dataclass(frozen=True)
class Evaluation:
    """APE and RPE of an estimated trajectory against a reference (see the module docstring)."""

    #: Estimate times of the K associated pairs [s], (K,).
    times: Array
    #: Associated estimated poses (K, 3), after the alignment when there is one.
    est: Array
    #: Associated reference poses (K, 3).
    ref: Array
    #: APE per pair, translation [m] and rotation [rad], (K,) each.
    ape_trans: Array
    ape_rot: Array
    #: RPE pose pairs (P, 2), indices into the K associated poses.
    pairs: IndexArray
    #: RPE per pair, translation [m] and rotation [rad], (P,) each.
    rpe_trans: Array
    rpe_rot: Array
    #: ``delta`` and its unit (``"m"`` or ``"s"``) of the RPE pairs.
    delta: float
    delta_unit: str
    #: The applied ``ref_from_est`` (3,), or None when not aligned.
    alignment: Array | None = None
    #: Poses in each input trajectory: (estimate, reference).
    counts: tuple[int, int] = (0, 0)
    #: How the pairs were chosen and associated (for reports).
    settings: dict[str, Any] = field(default_factory=dict)

    def stats(self) -> dict[str, ErrorStats]:
        """``{"ape_trans", "ape_rot", "rpe_trans", "rpe_rot"}`` → :class:`ErrorStats`."""
        return {
            "ape_trans": ErrorStats.of(self.ape_trans),
            "ape_rot": ErrorStats.of(self.ape_rot),
            "rpe_trans": ErrorStats.of(self.rpe_trans),
            "rpe_rot": ErrorStats.of(self.rpe_rot),
        }

    def as_dict(self) -> dict[str, Any]:
        """The JSON form: ``{"ape_trans": {rmse, mean, median, std, min, max}, "ape_rot": ...,
        "rpe_trans": ..., "rpe_rot": ..., "pairs": K}`` in m and rad (``pairs``: associated
        pose pairs; NaN statistics of an empty series are ``None``)."""
        out: dict[str, Any] = {k: v.as_dict() for k, v in self.stats().items()}
        out["pairs"] = int(self.times.size)
        return out

    def table(self) -> str:
        """The statistics as a plain-text table, one row per error series."""
        labels = {
            "ape_trans": "APE translation [m]",
            "ape_rot": "APE rotation [rad]",
            "rpe_trans": "RPE translation [m]",
            "rpe_rot": "RPE rotation [rad]",
        }
        width = max(map(len, labels.values()))
        lines = [" " * width + "".join(f"{name:>10}" for name in STAT_NAMES)]
        for key, st in self.stats().items():
            cells = "".join(_cell(getattr(st, name)) for name in STAT_NAMES)
            lines.append(f"{labels[key]:<{width}}{cells}")
        return "\n".join(lines)


def evaluate(
    est_times: npt.ArrayLike,
    est_poses: npt.ArrayLike,
    ref_times: npt.ArrayLike,
    ref_poses: npt.ArrayLike,
    *,
    max_diff: float = 0.01,
    delta: float = 1.0,
    delta_unit: Literal["m", "s"] = "m",
    all_pairs: bool = False,
    pairs_from: Literal["estimate", "reference"] = "estimate",
    rel_tol: float = 0.1,
    align: bool = False,
) -> Evaluation:
    """APE and RPE of ``est`` against ``ref``; see the module docstring for every definition.

    ``est_times`` (N,), ``est_poses`` (N, 3), ``ref_times`` (M,), ``ref_poses`` (M, 3):
    ``[x m, y m, yaw rad]``, times non-decreasing [s]. ``max_diff`` [s]: the association
    tolerance. ``delta`` > 0 in ``delta_unit`` (``"m"`` travelled, ``"s"`` elapsed) and
    ``all_pairs``, ``rel_tol``, ``pairs_from``: how the RPE pairs are chosen. ``align``: apply
    :func:`align_se2` first. Raises :class:`sievemcl.LogError` when no pose associates.
    """
    te = _times("est_times", est_times)
    tr = _times("ref_times", ref_times)
    pe = _poses("est_poses", est_poses, te.size)
    pr = _poses("ref_poses", ref_poses, tr.size)
    if delta_unit not in ("m", "s"):
        raise ConfigError(f"delta_unit: expected 'm' or 's', got {delta_unit!r}")
    if pairs_from not in ("estimate", "reference"):
        raise ConfigError(f"pairs_from: expected 'estimate' or 'reference', got {pairs_from!r}")
    ie, ir = associate(te, tr, max_diff)
    if ie.size == 0:

        def span(t: Array) -> str:
            return f"{seconds(t[0])}..{seconds(t[-1])} s" if t.size else "no poses"

        raise LogError(
            f"no estimated pose is within max_diff {max_diff:g} s of a reference pose "
            f"(estimate: {te.size} poses, {span(te)}; reference: {tr.size} poses, {span(tr)})"
        )
    est, ref = pe[ie], pr[ir]
    alignment = None
    if align:
        alignment = align_se2(est, ref)
        est = se2.compose(alignment, est)
    ape_t, ape_r = ape(est, ref)
    along = est if pairs_from == "estimate" else ref
    if delta_unit == "m":
        values = _path_length(along)
    else:
        values = te[ie] if pairs_from == "estimate" else tr[ir]
    pairs = rpe_pairs(values, delta, all_pairs=all_pairs, rel_tol=rel_tol)
    rpe_t, rpe_r = rpe(est, ref, pairs)
    return Evaluation(
        times=te[ie],
        est=est,
        ref=ref,
        ape_trans=ape_t,
        ape_rot=ape_r,
        pairs=pairs,
        rpe_trans=rpe_t,
        rpe_rot=rpe_r,
        delta=float(delta),
        delta_unit=delta_unit,
        alignment=alignment,
        counts=(te.size, tr.size),
        settings={
            "max_diff": float(max_diff),
            "all_pairs": bool(all_pairs),
            "pairs_from": pairs_from,
            "rel_tol": float(rel_tol),
        },
    )


def evaluate_files(
    est_path: str | os.PathLike[str], ref_path: str | os.PathLike[str], **kwargs: Any
) -> Evaluation:
    """:func:`evaluate` on two TUM trajectory files (read with :func:`sievemcl.io.read_tum`).

    Keyword arguments are those of :func:`evaluate`. A file that holds no pose raises
    :class:`sievemcl.LogError` naming it.
    """
    from sievemcl.io.tum import read_tum

    te, pe = read_tum(est_path)
    tr, pr = read_tum(ref_path)
    for path, t in ((est_path, te), (ref_path, tr)):
        if t.size == 0:
            raise LogError(f"{os.fspath(path)}: no poses in the trajectory")
    try:
        return evaluate(te, pe, tr, pr, **kwargs)
    except LogError as exc:
        raise LogError(f"{os.fspath(est_path)} against {os.fspath(ref_path)}: {exc}") from None
