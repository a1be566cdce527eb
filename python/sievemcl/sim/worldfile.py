"""World files (YAML): parsing with clear errors, and writing.

A world file is a mapping::

    name: my-room                 # optional (default: the file's stem)
    base_map: office.yaml         # optional: a map_server map whose occupied cells become exact
                                  # squares (modeled), relative to this file
    interior_point: [5.0, 3.5]    # optional: free point of the driven area [m]; free cells not
                                  # connected to it are unknown in the localizer's map
    home: [5.0, 1.2, 1.5708]      # optional: pose of the `static` path [m, m, rad]
    objects:                      # list, in index order (errors name the index)
      - type: wall                # polyline of thick walls
        points: [[0, 0], [10, 0], [10, 7], [0, 7], [0, 0]]
        thickness: 0.4
        modeled: true             # drawn in the localizer's map (default true; person: false)
      - type: rectangle           # center [m], size [m] (> 0), yaw [rad] (default 0)
        center: [7.0, 3.5]
        size: [1.0, 0.8]
      - type: circle              # center [m], radius [m] (> 0)
        center: [5.5, 4.9]
        radius: 0.2
        modeled: false
        motion:                   # optional: translation along a polyline
          waypoints: [[5.5, 4.9], [4.5, 4.9]]
          speed: 0.3              # [m/s], >= 0
          mode: back-and-forth    # or loop
          start_offset: 0.0       # [m] along the motion at t = 0
      - type: polygon             # simple polygon, >= 3 points
        points: [[1, 1], [2, 1], [1.5, 2]]
      - type: person              # shorthand: unmodeled circle (radius default 0.2 m) walking
        waypoints: [[2, 2], [8, 2]]
        speed: 1.2                # default 1.0 m/s
        mode: back-and-forth

A moving object's shape is given as placed when it is at its first waypoint; ``center`` may be
left out for a moving circle or rectangle (it is then the first waypoint).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from sievemcl.errors import WorldError
from sievemcl.files import write_text

__all__ = ["parse_world", "dump_world", "read_world_file", "write_world_file"]

_TOP_KEYS = {"name", "base_map", "interior_point", "home", "objects"}
_SHAPE_KEYS = {
    "rectangle": {"center", "size", "yaw"},
    "circle": {"center", "radius"},
    "polygon": {"points"},
    "wall": {"points", "thickness"},
    "person": {"radius", "waypoints", "speed", "mode", "start_offset"},
}
_COMMON_KEYS = {"type", "modeled", "motion", "name"}
_MOTION_KEYS = {"waypoints", "speed", "mode", "start_offset"}
_MODES = ("back-and-forth", "loop")


class _Where:
    """Builds error messages that name the file, the object index and the field."""

    def __init__(self, source: str, index: int | None = None, kind: str | None = None) -> None:
        self.source = source
        self.index = index
        self.kind = kind

    def error(self, field: str, why: str) -> WorldError:
        where = self.source
        if self.index is not None:
            where += f": object {self.index}" + (f" ({self.kind})" if self.kind else "")
        return WorldError(f"{where}: field `{field}`: {why}")


def _number(
    w: _Where, field: str, v: Any, *, positive: bool = False, nonneg: bool = False
) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise w.error(field, f"expected a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise w.error(field, f"must be finite, got {v!r}")
    if positive and x <= 0:
        raise w.error(field, f"must be > 0, got {v!r}")
    if nonneg and x < 0:
        raise w.error(field, f"must be >= 0, got {v!r}")
    return x


def _point(w: _Where, field: str, v: Any, n: int = 2) -> list[float]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise w.error(field, f"expected a list of {n} numbers, got {v!r}")
    return [_number(w, field, x) for x in v]


def _points(w: _Where, field: str, v: Any, at_least: int) -> list[list[float]]:
    if not isinstance(v, (list, tuple)):
        raise w.error(field, f"expected a list of [x, y] points, got {v!r}")
    if len(v) < at_least:
        raise w.error(field, f"needs at least {at_least} points, got {len(v)}")
    return [_point(w, f"{field}[{i}]", p) for i, p in enumerate(v)]


def _motion(w: _Where, m: Any) -> dict[str, Any]:
    if not isinstance(m, dict):
        raise w.error("motion", f"expected a mapping, got {m!r}")
    unknown = set(m) - _MOTION_KEYS
    if unknown:
        raise w.error(
            f"motion.{sorted(unknown)[0]}", f"unknown key; expected {sorted(_MOTION_KEYS)}"
        )
    if "waypoints" not in m:
        raise w.error("motion.waypoints", "is required")
    if "speed" not in m:
        raise w.error("motion.speed", "is required")
    mode = m.get("mode", "back-and-forth")
    if mode not in _MODES:
        raise w.error("motion.mode", f"expected one of {list(_MODES)}, got {mode!r}")
    return {
        "waypoints": _points(w, "motion.waypoints", m["waypoints"], 2),
        "speed": _number(w, "motion.speed", m["speed"], nonneg=True),
        "mode": mode,
        "start_offset": _number(w, "motion.start_offset", m.get("start_offset", 0.0), nonneg=True),
    }


def _object(source: str, i: int, o: Any) -> dict[str, Any]:
    w = _Where(source, i)
    if not isinstance(o, dict):
        raise w.error("type", f"an object must be a mapping, got {o!r}")
    kind = o.get("type")
    if kind not in _SHAPE_KEYS:
        raise w.error("type", f"expected one of {sorted(_SHAPE_KEYS)}, got {kind!r}")
    w.kind = kind
    allowed = _SHAPE_KEYS[kind] | _COMMON_KEYS
    unknown = sorted(set(o) - allowed)
    if unknown:
        raise w.error(unknown[0], f"unknown key for a {kind}; expected {sorted(allowed)}")
    modeled = o.get("modeled", kind != "person")
    if not isinstance(modeled, bool):
        raise w.error("modeled", f"expected true or false, got {modeled!r}")
    if kind == "person":
        if "motion" in o:
            raise w.error("motion", "a person takes waypoints, speed and mode directly")
        if "waypoints" not in o:
            raise w.error("waypoints", "is required")
        motion = _motion(
            w,
            {
                "waypoints": o["waypoints"],
                "speed": o.get("speed", 1.0),
                "mode": o.get("mode", "back-and-forth"),
                "start_offset": o.get("start_offset", 0.0),
            },
        )
        return {
            "type": "circle",
            "center": motion["waypoints"][0],
            "radius": _number(w, "radius", o.get("radius", 0.2), positive=True),
            "modeled": modeled,
            "motion": motion,
        }
    moving = _motion(w, o["motion"]) if o.get("motion") is not None else None
    out: dict[str, Any] = {"type": kind, "modeled": modeled, "motion": moving}
    if kind in ("rectangle", "circle"):
        if "center" in o:
            out["center"] = _point(w, "center", o["center"])
        elif moving is not None:
            out["center"] = moving["waypoints"][0]
        else:
            raise w.error("center", "is required")
    if kind == "rectangle":
        if "size" not in o:
            raise w.error("size", "is required")
        out["size"] = _point(w, "size", o["size"])
        if min(out["size"]) <= 0:
            raise w.error("size", f"both sides must be > 0, got {o['size']!r}")
        out["yaw"] = _number(w, "yaw", o.get("yaw", 0.0))
    elif kind == "circle":
        if "radius" not in o:
            raise w.error("radius", "is required")
        out["radius"] = _number(w, "radius", o["radius"], positive=True)
    elif kind == "polygon":
        if "points" not in o:
            raise w.error("points", "is required")
        out["points"] = _points(w, "points", o["points"], 3)
    elif kind == "wall":
        for key in ("points", "thickness"):
            if key not in o:
                raise w.error(key, "is required")
        out["points"] = _points(w, "points", o["points"], 2)
        out["thickness"] = _number(w, "thickness", o["thickness"], positive=True)
    return out


def parse_world(doc: Any, source: str, base_dir: Path | None = None) -> dict[str, Any]:
    """Validates a parsed world document; returns the plain-geometry description.

    The result has keys ``name``, ``objects`` (list of dicts as ``sievemcl._core.SimWorld``
    takes them), ``base_map`` (an absolute path or None), ``interior_point``, ``home``.
    Errors are :class:`sievemcl.WorldError` naming ``source``, the object index and the field.
    """
    w = _Where(source)
    if not isinstance(doc, dict):
        raise w.error("(top level)", f"expected a mapping, got {type(doc).__name__}")
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise w.error(unknown[0], f"unknown key; expected {sorted(_TOP_KEYS)}")
    objects = doc.get("objects", [])
    if objects is None:
        objects = []
    if not isinstance(objects, list):
        raise w.error("objects", f"expected a list, got {type(objects).__name__}")
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise w.error("name", f"expected a non-empty string, got {name!r}")
    base_map = doc.get("base_map")
    if base_map is not None:
        if not isinstance(base_map, str):
            raise w.error("base_map", f"expected a file path, got {base_map!r}")
        p = Path(base_map)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        base_map = str(p)
    if not objects and base_map is None:
        raise w.error("objects", "a world needs objects or a base_map")
    interior = doc.get("interior_point")
    home = doc.get("home")
    return {
        "name": name,
        "objects": [_object(source, i, o) for i, o in enumerate(objects)],
        "base_map": base_map,
        "interior_point": None
        if interior is None
        else tuple(_point(w, "interior_point", interior)),
        "home": None if home is None else tuple(_point(w, "home", home, 3)),
    }


def read_world_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads and validates a world YAML file (see the module doc for the format): a regular
    file of at most :data:`sievemcl.files.MAX_TEXT_FILE_BYTES`, no key twice in a mapping."""
    from sievemcl._yaml import read_yaml

    p = Path(path)
    doc = read_yaml(p, WorldError, "world file")
    return parse_world(doc, str(p), p.parent)


def dump_world(desc: dict[str, Any]) -> dict[str, Any]:
    """The YAML document of a world description (the inverse of :func:`parse_world`)."""
    doc: dict[str, Any] = {"name": desc["name"]}
    if desc.get("base_map"):
        doc["base_map"] = desc["base_map"]
    if desc.get("interior_point") is not None:
        doc["interior_point"] = [float(v) for v in desc["interior_point"]]
    if desc.get("home") is not None:
        doc["home"] = [float(v) for v in desc["home"]]
    objects = []
    for o in desc["objects"]:
        d = {k: v for k, v in o.items() if k != "motion" or v is not None}
        objects.append(_plain(d))
    doc["objects"] = objects
    return doc


def _plain(v: Any) -> Any:
    """Tuples and numpy scalars to YAML-friendly lists and floats."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, bool) or isinstance(v, str) or v is None:
        return v
    if isinstance(v, int):
        return v
    return float(v)


def write_world_file(desc: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Writes a world description as YAML; returns the path."""
    import yaml

    p = Path(path)
    header = "# sievemcl world file (docs/simulator.md); lengths in metres, angles in radians.\n"
    write_text(
        p, header + yaml.safe_dump(dump_world(desc), sort_keys=False, default_flow_style=None)
    )
    return p
