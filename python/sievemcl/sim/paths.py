"""Paths the simulated robot follows: built-in paths, waypoint files and waypoint arrays,
all as a core :class:`SimPath` (:func:`load_path`)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from sievemcl import _core
from sievemcl.errors import ConfigError
from sievemcl.files import read_input_text
from sievemcl.sim.world import World

__all__ = ["BUILTIN_PATHS", "SimPath", "load_path"]

SimPath = _core.SimPath

#: Names of the built-in paths.
BUILTIN_PATHS: tuple[str, ...] = tuple(_core.SimPath.builtin_names())


def _read_waypoint_file(p: Path) -> tuple[list[list[float]], str | None]:
    if p.suffix.lower() in (".yaml", ".yml"):
        from sievemcl._yaml import read_yaml

        doc = read_yaml(p, ConfigError, "waypoint file")
        mode = None
        if isinstance(doc, dict):
            unknown = sorted(set(doc) - {"waypoints", "mode"})
            if unknown:
                raise ConfigError(f"{p}: field `{unknown[0]}`: unknown key")
            mode = doc.get("mode")
            doc = doc.get("waypoints")
        if not isinstance(doc, list):
            raise ConfigError(f"{p}: field `waypoints`: expected a list of [x, y] points")
        pts = []
        for i, q in enumerate(doc):
            if (
                not isinstance(q, (list, tuple))
                or len(q) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in q)
            ):
                raise ConfigError(f"{p}: field `waypoints[{i}]`: expected [x, y], got {q!r}")
            try:
                pts.append([float(q[0]), float(q[1])])
            except OverflowError:
                raise ConfigError(f"{p}: field `waypoints[{i}]`: out of range, got {q!r}") from None
        return pts, mode
    pts = []
    text = read_input_text(p, ConfigError, "waypoint file")
    for n, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        try:
            if len(fields) != 2:
                raise ValueError
            pts.append([float(fields[0]), float(fields[1])])
        except ValueError:
            raise ConfigError(f"{p}: line {n}: expected two numbers 'x y', got {line!r}") from None
    return pts, None


def load_path(
    path: SimPath | str | os.PathLike[str] | npt.ArrayLike,
    world: World,
    mode: str | None = None,
) -> SimPath:
    """A :class:`SimPath` from itself, a built-in name (:data:`BUILTIN_PATHS`), a waypoint file
    (``.yaml``: a list of [x, y] or ``{waypoints: [...], mode: ...}``; otherwise text with
    'x y' or 'x, y' per line, '#' comments) or an (N, 2) array of waypoints [m]. ``mode``:
    'once' (default), 'loop' or 'back-and-forth' for waypoints."""
    if isinstance(path, _core.SimPath):
        return path
    if isinstance(path, (str, os.PathLike)):
        if isinstance(path, str) and path in BUILTIN_PATHS:
            return _core.SimPath.builtin(path, world._core)
        p = Path(path)
        if not p.exists():
            raise ConfigError(
                f"path: {path!s}: no such waypoint file, and not a built-in path "
                f"{list(BUILTIN_PATHS)}"
            )
        pts, file_mode = _read_waypoint_file(p)
        try:
            return _core.SimPath.waypoints(pts, mode or file_mode or "once")
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None
    arr = np.asarray(path, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ConfigError(f"path: waypoints must have shape (N, 2), got {arr.shape}")
    return _core.SimPath.waypoints([(float(a), float(b)) for a, b in arr], mode or "once")
