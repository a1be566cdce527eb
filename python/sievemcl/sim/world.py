"""Simulated worlds: :class:`World` (objects with ``modeled`` flags and motions, optionally on
an occupancy grid), the built-in worlds and :func:`load_world`.

The geometry lives in the core (``sievemcl::sim::world``); this module builds it from world-file
descriptions (:mod:`sievemcl.sim.worldfile`) and hands out Python :class:`sievemcl.OccupancyGrid`
maps.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl import _core
from sievemcl.errors import ArgumentError, WorldError
from sievemcl.files import all_or_none, derived_path
from sievemcl.maps import OccupancyGrid
from sievemcl.sim import worldfile

__all__ = ["BUILTIN_WORLDS", "World", "load_world"]

#: Names of the built-in worlds.
BUILTIN_WORLDS: tuple[str, ...] = tuple(_core.SimWorld.builtin_names())


def _as_grid(g: _core.OccupancyGrid) -> OccupancyGrid:
    """The core grid as the Python :class:`sievemcl.OccupancyGrid` (with map_server I/O)."""
    if isinstance(g, OccupancyGrid):
        return g
    return OccupancyGrid(g.data, g.resolution, g.origin)


class World:
    """A simulated world: objects with ``modeled`` flags and motions, optionally on top of the
    occupied cells of an occupancy grid (exact squares).

    ``objects``: list of dicts as in a world file (``type`` 'rectangle' | 'circle' | 'polygon' |
    'wall' | 'person', with the fields :mod:`sievemcl.sim.worldfile` documents). Lengths in
    metres, angles in radians, map frame.
    """

    def __init__(
        self,
        name: str,
        objects: Sequence[dict[str, Any]] = (),
        *,
        base_map: OccupancyGrid | None = None,
        interior_point: tuple[float, float] | None = None,
        home: tuple[float, float, float] | None = None,
        source: str = "<world>",
    ) -> None:
        desc = worldfile.parse_world(
            {
                "name": name,
                "objects": list(objects),
                **({"base_map": "<grid>"} if base_map is not None else {}),
                **({"interior_point": list(interior_point)} if interior_point is not None else {}),
                **({"home": list(home)} if home is not None else {}),
            },
            source,
        )
        self._init(desc, base_map, source, None)

    def _init(
        self,
        desc: dict[str, Any],
        base_map: OccupancyGrid | None,
        source: str,
        base_file: str | None,
    ) -> None:
        try:
            self._core = _core.SimWorld(
                desc["name"],
                desc["objects"],
                base_map=base_map,
                interior_point=desc["interior_point"],
                home=desc["home"],
            )
        except WorldError as exc:
            raise WorldError(f"{source}: {exc}") from None
        self.source = source
        self._base_map_file: str | None = base_file

    @classmethod
    def _wrap(cls, core: _core.SimWorld, source: str) -> World:
        self = cls.__new__(cls)
        self._core = core
        self.source = source
        self._base_map_file = None
        return self

    @classmethod
    def builtin(cls, name: str) -> World:
        """A built-in world: one of :data:`BUILTIN_WORLDS` (the paper's room, docs/simulator.md)."""
        return cls._wrap(_core.SimWorld.builtin(name), f"<builtin {name}>")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> World:
        """Loads a world file. Errors are :class:`sievemcl.WorldError` naming the file, the object
        index and the field (a bad ``base_map`` raises :class:`sievemcl.MapError`)."""
        desc = worldfile.read_world_file(path)
        base = OccupancyGrid.from_yaml(desc["base_map"]) if desc["base_map"] else None
        self = cls.__new__(cls)
        self._init(desc, base, str(path), desc["base_map"])
        return self

    @classmethod
    def from_grid(
        cls,
        grid: _core.OccupancyGrid,
        objects: Sequence[dict[str, Any]] = (),
        *,
        name: str = "grid",
        interior_point: tuple[float, float] | None = None,
        home: tuple[float, float, float] | None = None,
    ) -> World:
        """A world whose occupied cells (value >= 65) are exact, modeled squares, with
        ``objects`` (unmodeled obstacles, ``type: person`` walkers) on top."""
        return cls(
            name,
            objects,
            base_map=_as_grid(grid),
            interior_point=interior_point,
            home=home,
            source=f"<grid world {name}>",
        )

    @property
    def name(self) -> str:
        """The world's name."""
        return self._core.name

    @property
    def objects(self) -> list[dict[str, Any]]:
        """The objects as plain-geometry dicts, in index order."""
        return self._core.objects()

    @property
    def base_map(self) -> OccupancyGrid | None:
        """The base grid of a world built from one."""
        g = self._core.base_map
        return None if g is None else _as_grid(g)

    @property
    def interior_point(self) -> tuple[float, float] | None:
        """Free point whose connected free region stays free in the raster [m]."""
        return self._core.interior_point

    @property
    def home(self) -> tuple[float, float, float] | None:
        """Pose of the ``static`` path (x m, y m, yaw rad)."""
        return self._core.home

    def rasterize(self, resolution: float = 0.05) -> OccupancyGrid:
        """The modeled geometry as the localizer's map, ``resolution`` [m] per cell."""
        return _as_grid(self._core.rasterize(resolution))

    def cast(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        theta: npt.ArrayLike,
        max_range: float = 8.0,
        t: float = 0.0,
    ) -> npt.NDArray[np.float64]:
        """Exact ranges [m] from map-frame points along headings [rad] at time ``t`` [s]
        (arrays broadcast to (N,)); NaN where nothing is hit within ``max_range``. An origin
        inside an object raises :class:`sievemcl.WorldError` naming it."""
        xs, ys, ths = np.broadcast_arrays(
            np.asarray(x, dtype=np.float64),
            np.asarray(y, dtype=np.float64),
            np.asarray(theta, dtype=np.float64),
        )
        return self._core.cast(
            np.ascontiguousarray(xs.ravel()),
            np.ascontiguousarray(ys.ravel()),
            np.ascontiguousarray(ths.ravel()),
            float(max_range),
            float(t),
        )

    def object_positions(self, t: float = 0.0) -> npt.NDArray[np.float64]:
        """Reference points of all objects at time ``t`` [s], (N, 2) float64 [m]."""
        return self._core.object_positions(float(t))

    def to_dict(self) -> dict[str, Any]:
        """The world file document (plain YAML types)."""
        return worldfile.dump_world(
            {
                "name": self.name,
                "objects": self.objects,
                "base_map": self._base_map_file,
                "interior_point": self.interior_point,
                "home": self.home,
            }
        )

    def to_yaml(self, path: str | os.PathLike[str]) -> Path:
        """Writes the world as a world file. A world built from a grid also writes that grid
        beside it (``<stem>_base.yaml`` + ``.pgm``) and refers to it: ``path`` must then be a
        regular file or a new path (nothing is made beside a device), all three files or
        none."""
        p = Path(path)
        desc = {
            "name": self.name,
            "objects": self.objects,
            "base_map": None,
            "interior_point": self.interior_point,
            "home": self.home,
        }
        base = self.base_map
        if base is None:
            return worldfile.write_world_file(desc, p)
        base_yaml = derived_path(p, p.stem + "_base.yaml")
        if base_yaml is None:
            raise ArgumentError(
                f"{p}: is not a regular file, and the world's base map goes beside it: write "
                "the world to a file in a folder"
            )
        with all_or_none():
            base.to_yaml(base_yaml)
            desc["base_map"] = base_yaml.name
            return worldfile.write_world_file(desc, p)

    def __repr__(self) -> str:
        return f"World(name={self.name!r}, objects={len(self.objects)}, source={self.source!r})"


def load_world(world: World | str | os.PathLike[str]) -> World:
    """A :class:`World` from itself, a built-in name or a world file path."""
    if isinstance(world, World):
        return world
    if isinstance(world, str) and world in BUILTIN_WORLDS:
        return World.builtin(world)
    p = Path(world)
    if not p.exists():
        raise WorldError(
            f"{world}: no such world file, and not a built-in world {list(BUILTIN_WORLDS)}"
        )
    return World.from_yaml(p)
