"""World files (YAML): reading (the checks are the core's, with clear errors) and writing.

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

import os
from pathlib import Path
from typing import Any

from sievemcl import _core
from sievemcl.errors import WorldError
from sievemcl.files import write_text

__all__ = ["parse_world", "dump_world", "read_world_file", "write_world_file"]


def parse_world(doc: Any, source: str, base_dir: Path | None = None) -> dict[str, Any]:
    """Validates a parsed world document; returns the plain-geometry description.

    The checks are the core's (``sievemcl::sim::WorldSpec``). The result has keys ``name`` (the
    file's stem when not given), ``objects`` (list of dicts as ``sievemcl._core.SimWorld`` takes
    them), ``base_map`` (a path relative to ``base_dir``, or None), ``interior_point``,
    ``home``. Errors are :class:`sievemcl.WorldError` naming ``source``, the object index and
    type, and the field.
    """
    try:
        desc = dict(_core.parse_world(doc))
    except WorldError as exc:
        raise WorldError(f"{source}: {exc}") from None
    if desc["name"] is None:
        desc["name"] = Path(source).stem
    if desc["base_map"] is not None:
        p = Path(desc["base_map"])
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        desc["base_map"] = str(p)
    return desc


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
