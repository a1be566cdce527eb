"""Scoring a run on a real log against a reference trajectory: what ``sievemcl accuracy`` reports.

A reference is one pose per scan in the map's frame, each with a valid flag: a TUM file with a
valid mask beside it (``reference.tum`` and ``reference_valid.txt``, rows ``t valid fit``, as in
the SLAM benchmark folders of the shared data) or the Wean Hall format (one file of rows
``ts x y yaw valid fit``). :func:`read_reference` reads either.

:func:`score` follows the rules of the independent scorers the shared data ships
(``score_tum_reference.py`` and ``score_reference.py``; ``tests/test_accuracy.py`` runs them and
this module on one trajectory and compares the numbers):

- each reference pose takes the estimate nearest in time, within :data:`MATCH_TOL` s (none:
  infinitely far);
- the scored scans are the valid reference rows of the last two thirds (row index ≥ T // 3);
- ``within``: the share of the scored scans within 0.3 m and 0.1 rad;
- ``median_err``, ``p95_err`` [m]: position error over the scored scans; ``rot_median`` [rad];
- ``max_step`` [m]: the largest step between consecutive estimates; ``max_step_last2_3``: the
  same from the time of reference row T // 3 on;
- relations (Kümmerle et al. 2009; rows ``t1 t2 x y z roll pitch yaw``): each relation takes
  the estimates within 1 ms of its two stamps; the error of the estimated relative pose against
  the relation's: translation mean and std [m], rotation mean and std [deg].

and adds what the scorers do not measure: ``confident_wrong``, the share of the valid reference
rows (the whole log) where the estimate is ``converged`` and more than 1 m off.

A run over part of a log (``first``) is scored against the reference rows within its time span,
so that its thirds are its own.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl.errors import ConfigError
from sievemcl.se2 import angle_diff, between

__all__ = [
    "CONFIDENT_WRONG_M",
    "MATCH_TOL",
    "Reference",
    "read_reference",
    "read_relations",
    "score",
]

#: Most seconds between a reference pose and the estimate it is compared with.
MATCH_TOL = 0.05
#: Most seconds between a relation's stamp and an estimate's.
RELATION_TOL = 1e-3
#: Tolerances of "right" [m], [rad].
TOL_XY, TOL_YAW = 0.3, 0.1
#: Farther than this [m] and ``converged``: confidently wrong.
CONFIDENT_WRONG_M = 1.0

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Reference:
    """One pose per scan: times (T,) [s], poses (T, 3) [m, m, rad], valid (T,) bool."""

    times: Array
    poses: Array
    valid: npt.NDArray[np.bool_]

    def window(self, t0: float, t1: float) -> Reference:
        """The rows within ``[t0 - MATCH_TOL, t1 + MATCH_TOL]``."""
        keep = (self.times >= t0 - MATCH_TOL) & (self.times <= t1 + MATCH_TOL)
        return Reference(self.times[keep], self.poses[keep], self.valid[keep])

    @property
    def first_valid_pose(self) -> tuple[float, float, float]:
        """The first valid pose (the known start)."""
        k = np.flatnonzero(self.valid)
        if not k.size:
            raise ConfigError("the reference has no valid pose")
        p = self.poses[int(k[0])]
        return (float(p[0]), float(p[1]), float(p[2]))


def _load(path: Path, what: str) -> npt.NDArray[np.float64]:
    try:
        a = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{what} {path}: cannot read it: {exc}") from None
    if a.size == 0:
        raise ConfigError(f"{what} {path}: no rows")
    return np.asarray(a, dtype=np.float64)


def read_reference(
    *, tum: str | os.PathLike[str] | None = None, valid: str | os.PathLike[str] | None = None,
    wean: str | os.PathLike[str] | None = None,
) -> Reference:  # fmt: skip
    """A reference: ``tum`` (``t x y z qx qy qz qw``) with its ``valid`` mask (``t valid fit``,
    one row per TUM row; without it every row is valid), or ``wean`` (``ts x y yaw valid
    fit``). Raises :class:`sievemcl.ConfigError` on a missing or malformed file."""
    if (tum is None) == (wean is None):
        raise ConfigError("a reference is either tum (+ valid) or wean")
    if wean is not None:
        a = _load(Path(wean), "reference")
        if a.shape[1] < 5:
            raise ConfigError(f"reference {wean}: expected rows `ts x y yaw valid fit`")
        return Reference(a[:, 0].copy(), a[:, 1:4].copy(), a[:, 4] > 0)
    from sievemcl.io import read_tum

    t, p = read_tum(tum)  # type: ignore[arg-type]
    if valid is None:
        return Reference(np.asarray(t), np.asarray(p), np.ones(len(t), dtype=bool))
    v = _load(Path(valid), "valid mask")
    if v.shape[0] != len(t) or not np.allclose(v[:, 0], t, atol=1e-4):
        raise ConfigError(
            f"valid mask {valid}: its {v.shape[0]} rows do not match the {len(t)} poses of "
            f"{tum} row by row"
        )
    return Reference(np.asarray(t), np.asarray(p), v[:, 1] > 0)


def read_relations(path: str | os.PathLike[str]) -> Array:
    """A relations file: (R, 8) rows ``t1 t2 x y z roll pitch yaw``."""
    r = _load(Path(path), "relations")
    if r.shape[1] < 8:
        raise ConfigError(f"relations {path}: expected rows `t1 t2 x y z roll pitch yaw`")
    return r


def _nearest(
    ts: Array, tq: Array, tol: float
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """For each query time, the index of the nearest of the sorted ``ts`` (ties: the earlier),
    and whether it is within ``tol``."""
    if len(ts) == 1:
        k = np.zeros(len(tq), dtype=np.int64)
    else:
        k = np.clip(np.searchsorted(ts, tq), 1, len(ts) - 1)
        k = np.where(np.abs(ts[k - 1] - tq) <= np.abs(ts[k] - tq), k - 1, k)
    return k, np.abs(ts[k] - tq) <= tol


def score(
    times: npt.ArrayLike,
    estimates: npt.ArrayLike,
    reference: Reference,
    *,
    converged: npt.ArrayLike | None = None,
    relations: npt.ArrayLike | None = None,
) -> dict[str, Any]:
    """The figures of the module doc for one run: estimate ``times`` (N,) [s] and
    ``estimates`` (N, 3), scored against ``reference`` (the rows within the run's time span);
    ``converged`` (N,) the run's flags, ``relations`` (R, 8) a relations file's rows."""
    te = np.asarray(times, dtype=np.float64)
    pe = np.asarray(estimates, dtype=np.float64)
    order = np.argsort(te, kind="stable")
    te, pe = te[order], pe[order]
    ref = reference.window(float(te[0]), float(te[-1]))
    nan = math.nan
    out: dict[str, Any] = dict(
        est_scans=int(len(te)), ref_scans=int(len(ref.times)), scored=0, within=nan,
        median_err=nan, p95_err=nan, rot_median=nan, confident_wrong=nan,
    )  # fmt: skip
    steps = np.hypot(*np.diff(pe[:, :2], axis=0).T) if len(te) > 1 else np.zeros(0)
    out["max_step"] = float(steps.max()) if steps.size else 0.0
    n = len(ref.times)
    if n:
        sel = ref.valid & (np.arange(n) >= n // 3)
        k, ok = _nearest(te, ref.times, MATCH_TOL)
        dp = np.hypot(pe[k, 0] - ref.poses[:, 0], pe[k, 1] - ref.poses[:, 1])
        dth = np.abs(angle_diff(pe[k, 2], ref.poses[:, 2]))
        dp[~ok] = np.inf
        dth[~ok] = np.inf
        good = (dp <= TOL_XY) & (dth <= TOL_YAW)
        t_third = ref.times[n // 3]
        late = te[1:] >= t_third
        out["max_step_last2_3"] = float(steps[late].max()) if late.any() else 0.0
        if sel.any():
            out.update(
                scored=int(sel.sum()),
                within=float(good[sel].mean()),
                median_err=float(np.median(dp[sel])),
                p95_err=float(np.percentile(dp[sel], 95)),
                rot_median=float(np.median(dth[sel])),
            )
        if converged is not None:
            conv = np.asarray(converged, dtype=bool)[order]
            rows = ref.valid & ok
            if rows.any():
                wrong = conv[k] & (dp > CONFIDENT_WRONG_M)
                out["confident_wrong"] = float(wrong[rows].mean())
    else:
        out["max_step_last2_3"] = nan
    if relations is not None:
        out.update(_relations(te, pe, np.asarray(relations, dtype=np.float64)))
    return out


def _relations(te: Array, pe: Array, r: Array) -> dict[str, Any]:
    inside = (r[:, 0] >= te[0] - RELATION_TOL) & (r[:, 1] <= te[-1] + RELATION_TOL)
    r = r[inside]
    nan = math.nan
    if not len(r):
        return dict(rel_n=0, rel_trans_mean=nan, rel_trans_std=nan, rel_rot_mean_deg=nan,
                    rel_rot_std_deg=nan)  # fmt: skip
    i, a = _nearest(te, r[:, 0], RELATION_TOL)
    j, b = _nearest(te, r[:, 1], RELATION_TOL)
    m = a & b
    z = np.c_[r[m, 2], r[m, 3], r[m, 7]]
    d = between(z, between(pe[i[m]], pe[j[m]]))
    et, er = np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2])
    if not et.size:
        return dict(rel_n=0, rel_trans_mean=nan, rel_trans_std=nan, rel_rot_mean_deg=nan,
                    rel_rot_std_deg=nan)  # fmt: skip
    return dict(
        rel_n=int(m.sum()),
        rel_trans_mean=float(et.mean()),
        rel_trans_std=float(et.std()),
        rel_rot_mean_deg=float(np.degrees(er).mean()),
        rel_rot_std_deg=float(np.degrees(er).std()),
    )
