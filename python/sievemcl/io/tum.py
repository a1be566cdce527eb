"""2D trajectories in the TUM RGB-D format: ``timestamp tx ty tz qx qy qz qw`` per line.

The format of the TUM RGB-D benchmark (and of ``evo``): one pose per line, separated by spaces,
``timestamp`` [s], the position ``tx ty tz`` [m] and the orientation as a unit quaternion
``qx qy qz qw`` (scalar last); lines starting with ``#`` are comments. Here the poses are planar:

- :func:`write_tum` writes ``(x, y, yaw)`` as ``tz = 0`` and the rotation about z,
  ``q = (0, 0, sin(yaw/2), cos(yaw/2))``, under a ``#`` header line, atomically (a temporary
  file renamed into place, so a failure never leaves half a file).
- :func:`read_tum` returns the x, y of the position (``tz`` is ignored) and the yaw of the
  quaternion, ``atan2(2(qw·qz + qx·qy), 1 − 2(qy² + qz²))`` (the z angle of its z-y-x Euler
  decomposition, exact for planar rotations; a 3D trajectory is projected on the ground plane).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt

from sievemcl._format import number
from sievemcl.errors import ArgumentError, ConfigError, LogError
from sievemcl.files import atomic_write
from sievemcl.io.log import TextLines, parse_floats
from sievemcl.se2 import quaternion_from_yaw, yaw_from_quaternion

__all__ = ["HEADER", "read_tum", "write_tum"]

#: The comment line :func:`write_tum` writes first.
HEADER = "# timestamp tx ty tz qx qy qz qw"
_FIELDS = ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw")


def write_tum(path: str | os.PathLike[str], times: npt.ArrayLike, poses: npt.ArrayLike) -> Path:
    """Writes a planar trajectory as a TUM file; returns its path.

    ``times``: (N,) float [s], finite and never decreasing (two poses may share a time, as two
    scans of a log may: every reader keeps both, with a note). ``poses``: (N, 3) float
    ``[x m, y m, yaw rad]`` (say ``map_from_base``), finite. Times and positions are written with
    9 decimals (1 ns, 1 nm), quaternions with 12. Raises :class:`sievemcl.LogError` naming the
    file and the field on bad input (the file is then left untouched).
    """
    p = Path(path)
    t = np.asarray(times, dtype=np.float64)
    x = np.asarray(poses, dtype=np.float64)
    if t.ndim != 1:
        raise LogError(f"{p}: field `times`: expected shape (N,), got {t.shape}")
    if x.shape != (t.shape[0], 3):
        raise LogError(f"{p}: field `poses`: expected shape ({t.shape[0]}, 3), got {x.shape}")
    if not np.isfinite(t).all():
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise LogError(f"{p}: field `times[{k}]`: must be finite, got {t[k]}")
    if not np.isfinite(x).all():
        k = int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])
        raise LogError(f"{p}: field `poses[{k}]`: must be finite, got {x[k].tolist()}")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise LogError(f"{p}: field `times[{k}]`: must not decrease, got {t[k]} after {t[k - 1]}")
    table = np.column_stack([t, x[:, 0], x[:, 1], np.zeros_like(t), quaternion_from_yaw(x[:, 2])])

    def write(f: IO[Any]) -> None:
        np.savetxt(
            f,
            table,
            fmt=["%.9f"] * 4 + ["%.12f"] * 4,
            header=HEADER[2:],
            comments="# ",
            encoding="utf-8",
        )

    try:
        atomic_write(p, write)
    except OSError as exc:
        raise LogError(f"{p}: cannot write: {exc.strerror or exc}") from None
    except ArgumentError as exc:  # a path no output may be written to (sievemcl.files)
        raise LogError(f"cannot write: {exc}") from None
    return p


def read_tum(
    path: str | os.PathLike[str], *, quaternion_tol: float = 1e-3
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Reads a TUM trajectory (plain or gzip) as ``(times (N,) [s], poses (N, 3))``.

    ``poses`` rows are ``[x m, y m, yaw rad]``, yaw in (−π, π]. Every non-comment line must hold
    8 finite numbers; the quaternion's norm must be within ``quaternion_tol`` of 1 (it is then
    normalised); times must not decrease (equal times are kept, as every log reader keeps
    them). Raises :class:`sievemcl.LogError` naming the file, the line and the field.
    """
    src = os.fspath(path)
    if not (isinstance(quaternion_tol, int | float) and quaternion_tol >= 0):
        raise ConfigError(f"quaternion_tol: expected a number >= 0, got {quaternion_tol!r}")
    rows: list[npt.NDArray[np.float64]] = []
    linenos: list[int] = []
    for lineno, line in enumerate(TextLines(src, what="trajectory"), start=1):
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        where = f"{src}: line {lineno}"
        if len(tok) != len(_FIELDS):
            raise LogError(
                f"{where}: expected {len(_FIELDS)} fields ({' '.join(_FIELDS)}), got {len(tok)}"
            )
        v = parse_floats(tok, _FIELDS, where)
        bad = ~np.isfinite(v)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise LogError(f"{where}: field `{_FIELDS[k]}`: expected a finite number, got {v[k]}")
        norm = math.sqrt(float(np.sum(v[4:] ** 2)))
        if abs(norm - 1.0) > quaternion_tol:
            raise LogError(
                f"{where}: field `qw`: the quaternion (qx qy qz qw) has norm {norm:.6g}, "
                f"not 1 within {quaternion_tol:g}"
            )
        if rows and v[0] < rows[-1][0]:
            raise LogError(
                f"{where}: field `timestamp`: {tok[0]} is before the previous pose's "
                f"{number(rows[-1][0])} (line {linenos[-1]}); times must not decrease"
            )
        rows.append(v)
        linenos.append(lineno)
    if not rows:
        return np.zeros(0), np.zeros((0, 3))
    a = np.stack(rows)
    q = a[:, 4:] / np.linalg.norm(a[:, 4:], axis=1, keepdims=True)
    return a[:, 0].copy(), np.column_stack([a[:, 1], a[:, 2], yaw_from_quaternion(q)])
