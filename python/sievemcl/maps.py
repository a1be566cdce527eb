"""Occupancy grid maps: :class:`OccupancyGrid` and ROS map_server files.

Loading follows the Nav2 map_server loader (``nav2_map_server/src/map_io.cpp``), which agrees with
the ROS 1 ``map_server`` on every map in common use:

- The YAML file must hold ``image`` (a path relative to the YAML file, or absolute),
  ``resolution`` [m/cell], ``origin`` ``[x, y, yaw]`` (the map pose of the lower-left pixel; yaw
  is honoured), ``negate`` (0/1 or a bool), ``occupied_thresh`` and ``free_thresh`` (in [0, 1],
  free < occupied). ``mode`` is optional: ``trinary`` (default), ``scale`` or ``raw``. Other keys
  are ignored, as map_server ignores them.
- The image is 8-bit PGM or PNG, grey, grey + alpha, RGB, RGBA or palette. The *shade* of a
  pixel is the mean of its R, G, B channels (a grey pixel counts three times) divided by 255; in
  ``trinary`` mode an alpha channel is averaged in as a fourth channel.
- ``occ = shade`` if ``negate`` else ``1 − shade``. ``trinary``: ``occ > occupied_thresh`` →
  100, ``occ < free_thresh`` → 0, else −1. ``scale``: a pixel that is not fully opaque → −1,
  then the same thresholds, and between them ``rint(100·(occ − free)/(occupied − free))``.
  ``raw``: ``round(255·shade)`` if it is in 0..100, else −1 (``negate`` is not applied, as in
  Nav2; ROS 1 applied it).
- Image rows are stored top-down; grid row 0 is the bottom row of the image.

Known difference from ROS 1 ``map_server``: for grey + alpha images it averaged the grey value
and alpha as two channels, and its ``scale`` mode wrote ``1 + 98·ratio`` truncated. Nav2's rules
are the ones implemented here.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl import _core, se2
from sievemcl._yaml import read_yaml
from sievemcl.errors import ArgumentError, MapError
from sievemcl.files import all_or_none, atomic_write, derived_path, input_file

MODES = ("trinary", "scale", "raw")

# What :meth:`OccupancyGrid.to_yaml` writes for trinary grids (map_saver's conventions): free
# 254, occupied 0, unknown 205, with thresholds that load those three values back exactly
# (205 gives occ = 50/255 ≈ 0.19608, not below 0.196, so it stays unknown).
_SAVE_FREE, _SAVE_OCCUPIED, _SAVE_UNKNOWN = 254, 0, 205
_SAVE_OCCUPIED_THRESH, _SAVE_FREE_THRESH = 0.65, 0.196


class OccupancyGrid(_core.OccupancyGrid):
    """A 2D occupancy grid as ``nav_msgs/OccupancyGrid``.

    ``OccupancyGrid(data, resolution, origin=(x, y, yaw))``: ``data`` is an int8 array of shape
    (height, width), row 0 at the bottom (the map-frame y-min side), values 0 free, 100 occupied,
    −1 unknown (1..99 from ``scale`` maps); ``resolution`` the cell side [m]; ``origin`` the map
    pose of the lower-left corner of cell (0, 0). Cell ``(col, row)`` has its centre at
    ``origin ⊕ ((col + 0.5)·res, (row + 0.5)·res)``.
    """

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> OccupancyGrid:
        """Loads a map_server map (YAML + PGM/PNG) exactly as map_server does.

        Raises :class:`sievemcl.MapError` naming the file and the field on any bad input.
        """
        yaml_path = Path(path)
        meta = _read_yaml(yaml_path)
        image_path = Path(meta["image"])
        if not image_path.is_absolute():
            image_path = yaml_path.parent / image_path
        try:
            data = load_image(
                image_path,
                negate=meta["negate"],
                occupied_thresh=meta["occupied_thresh"],
                free_thresh=meta["free_thresh"],
                mode=meta["mode"],
            )
        except MapError as exc:
            # The image's errors name the image; the user named the YAML file.
            raise MapError(f"{yaml_path}: {exc}") from None
        try:
            return cls(data, meta["resolution"], meta["origin"])
        except MapError as exc:
            raise MapError(f"{yaml_path}: {exc}") from None

    def to_yaml(self, path: str | os.PathLike[str], image_format: str = "pgm") -> Path:
        """Writes the map as map_server YAML plus an image beside it; returns the image path.

        Grids holding only 0, 100 and −1 are written in ``trinary`` mode with map_saver's grey
        levels; any other grid in ``raw`` mode (pixel = cell value, 255 = unknown). Either way
        :meth:`from_yaml` loads back an identical grid. Both files are written atomically (a
        temporary file renamed into place), both or neither, so a failure never leaves a
        half-written map; ``path`` must be a regular file or a new path (an
        :class:`~sievemcl.ArgumentError` otherwise: nothing is made beside a device).
        ``image_format`` is ``"pgm"`` or ``"png"``.
        """
        if image_format not in ("pgm", "png"):
            raise MapError(f"image_format: expected 'pgm' or 'png', got {image_format!r}")
        yaml_path = Path(path)
        image_path = derived_path(yaml_path, yaml_path.with_suffix("." + image_format).name)
        if image_path is None:
            raise ArgumentError(
                f"{yaml_path}: is not a regular file, and the map's image goes beside its YAML "
                "file: write the map to a file in a folder"
            )
        data = self.data
        trinary = bool(np.isin(data, (-1, 0, 100)).all())
        if trinary:
            pixels = np.full(data.shape, _SAVE_UNKNOWN, dtype=np.uint8)
            pixels[data == 0] = _SAVE_FREE
            pixels[data == 100] = _SAVE_OCCUPIED
            mode = "trinary"
        else:
            pixels = np.where(data < 0, 255, data).astype(np.uint8)
            mode = "raw"
        pixels = np.ascontiguousarray(pixels[::-1])  # image rows are top-down

        from PIL import Image

        def write_image(f: Any) -> None:
            Image.fromarray(pixels, mode="L").save(
                f, format="PPM" if image_format == "pgm" else "PNG"
            )

        x, y, yaw = self.origin
        meta = {
            "image": image_path.name,
            "mode": mode,
            "resolution": float(self.resolution),
            "origin": [float(x), float(y), float(yaw)],
            "negate": 0,
            "occupied_thresh": _SAVE_OCCUPIED_THRESH,
            "free_thresh": _SAVE_FREE_THRESH,
        }
        import yaml

        with all_or_none():  # both files or neither
            atomic_write(image_path, write_image)
            atomic_write(
                yaml_path, lambda f: f.write(yaml.safe_dump(meta, sort_keys=False).encode("utf-8"))
            )
        return image_path

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of :attr:`data`."""
        return (self.height, self.width)

    def world_to_cells(self, points: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Cells ``(col, row)`` containing map-frame points: (N, 2) float [m] → (N, 2) int64.

        Off-grid points give off-grid indices (negative or ≥ width/height).
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        g = se2.untransform_points(self.origin, p) / self.resolution
        return np.floor(g).astype(np.int64)

    def cells_to_world(self, cells: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Map-frame centres [m] of cells ``(col, row)``: (N, 2) int → (N, 2) float64."""
        g = (np.asarray(cells, dtype=np.float64).reshape(-1, 2) + 0.5) * self.resolution
        return se2.transform_points(self.origin, g)


#: The most cells a map image may have (2²⁷ ≈ 134 M: 16 384 × 8 192, a 820 × 410 m building at
#: 0.05 m). Decoding takes about 9 bytes a pixel; a larger header is refused before decoding.
MAX_MAP_CELLS = 1 << 27


def _is_number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _number(v: object) -> object:
    """``v``, with a numeric string made a float: PyYAML reads ``5e-2`` (no dot) as a string,
    map_server's YAML reader as a number. An integer too large for a float becomes ±inf (a
    400-digit ``resolution`` raised OverflowError in ``math.isfinite``)."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    if isinstance(v, int) and not isinstance(v, bool):
        try:
            float(v)
        except OverflowError:
            return math.inf if v > 0 else -math.inf
    return v


def _read_yaml(path: Path) -> dict[str, Any]:
    # A regular file of a bounded size, no key twice (sievemcl._yaml).
    doc = read_yaml(path, MapError, "map YAML")
    if not isinstance(doc, dict):
        raise MapError(f"{path}: expected a mapping of map_server keys, got {type(doc).__name__}")

    def fail(key: str, why: str) -> MapError:
        return MapError(f"{path}: field `{key}`: {why}")

    for key in ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"):
        if key not in doc:
            raise fail(key, "missing (required by map_server)")
    image = doc["image"]
    if not isinstance(image, str) or not image:
        raise fail("image", f"expected a file name, got {image!r}")
    res = _number(doc["resolution"])
    if not _is_number(res) or not math.isfinite(res) or res <= 0:
        raise fail("resolution", f"expected a finite number > 0, got {res!r}")
    origin = doc["origin"]
    if isinstance(origin, list):
        origin = [_number(v) for v in origin]
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or not all(_is_number(v) and math.isfinite(v) for v in origin)
    ):
        raise fail("origin", f"expected [x, y, yaw] of finite numbers, got {origin!r}")
    negate = doc["negate"]
    if isinstance(negate, bool):
        negate = int(negate)
    if not isinstance(negate, int) or negate not in (0, 1):
        raise fail("negate", f"expected 0, 1, true or false, got {negate!r}")
    thresh = {}
    for key in ("occupied_thresh", "free_thresh"):
        v = _number(doc[key])
        if not _is_number(v) or not 0.0 <= v <= 1.0:
            raise fail(key, f"expected a number in [0, 1], got {v!r}")
        thresh[key] = float(v)
    if thresh["free_thresh"] >= thresh["occupied_thresh"]:
        raise fail(
            "free_thresh",
            f"must be below occupied_thresh ({thresh['occupied_thresh']}), "
            f"got {thresh['free_thresh']}",
        )
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise fail("mode", f"expected one of {', '.join(MODES)}, got {mode!r}")
    return {
        "image": image,
        "resolution": float(res),
        "origin": tuple(float(v) for v in origin),
        "negate": bool(negate),
        "occupied_thresh": thresh["occupied_thresh"],
        "free_thresh": thresh["free_thresh"],
        "mode": mode,
    }


def _png_bit_depth(path: Path) -> int | None:
    with open(path, "rb") as f:
        head = f.read(26)
    if head[:8] == b"\x89PNG\r\n\x1a\n" and len(head) >= 25 and head[12:16] == b"IHDR":
        return head[24]
    return None


def load_image(
    path: str | os.PathLike[str],
    *,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    mode: str = "trinary",
) -> npt.NDArray[np.int8]:
    """Converts a map image to cell values by map_server's rules (see the module doc).

    Returns an int8 array of shape (height, width), row 0 at the bottom.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if mode not in MODES:
        raise MapError(f"{path}: field `mode`: expected one of {', '.join(MODES)}, got {mode!r}")
    try:
        input_file(path, MapError, "image")  # not a directory, a FIFO or /dev/zero
    except MapError as exc:
        raise MapError(f"field `image`: {exc}") from None
    depth = _png_bit_depth(path)
    if depth is not None and depth > 8:
        raise MapError(f"{path}: field `image`: {depth}-bit PNG, expected an 8-bit image")
    try:
        with warnings.catch_warnings():
            # Our own bound (MAX_MAP_CELLS) is checked on the header, before decoding.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img_cm = Image.open(path)
        with img_cm as img:
            w, h = img.size
            if w * h > MAX_MAP_CELLS:
                raise MapError(
                    f"{path}: field `image`: {w} × {h} pixels is over the limit of "
                    f"{MAX_MAP_CELLS} cells (about {w * h * 9 / 2**30:.0f} GiB to decode)"
                )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                img.load()
            if img.mode in ("I", "I;16", "I;16B", "I;16L", "I;16N", "F"):
                raise MapError(
                    f"{path}: field `image`: pixel format {img.mode} is not 8-bit "
                    "(a PGM with maxval > 255 or a 16-bit image)"
                )
            if img.mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif img.mode == "1":
                img = img.convert("L")
            elif img.mode == "PA":
                img = img.convert("RGBA")
            if img.mode not in ("L", "LA", "RGB", "RGBA"):
                raise MapError(f"{path}: field `image`: unsupported pixel format {img.mode}")
            pixels = np.asarray(img, dtype=np.float64)
            pil_mode = img.mode
    except MapError:
        raise
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise MapError(f"{path}: field `image`: cannot decode image (truncated?): {exc}") from None
    except Image.DecompressionBombError as exc:
        raise MapError(
            f"{path}: field `image`: over the limit of {MAX_MAP_CELLS} cells: {exc}"
        ) from None

    if pil_mode == "L":
        grey = pixels
        alpha = None
    elif pil_mode == "LA":
        grey, alpha = pixels[..., 0], pixels[..., 1]
    else:
        grey = pixels[..., :3].mean(axis=2)
        alpha = pixels[..., 3] if pil_mode == "RGBA" else None

    # The mean over R, G, B (a grey pixel counts three times), plus alpha in trinary mode.
    if mode == "trinary" and alpha is not None:
        mean = (3.0 * grey + alpha) / 4.0
    else:
        mean = grey
    shade = mean / 255.0
    occ = shade if negate else 1.0 - shade

    out = np.empty(shade.shape, dtype=np.int8)
    if mode == "raw":
        v = np.floor(mean + 0.5)
        out[:] = np.where((v >= 0) & (v <= 100), v, -1).astype(np.int8)
    else:
        if mode == "trinary":
            out[:] = -1
        else:
            ratio = (occ - free_thresh) / (occupied_thresh - free_thresh)
            out[:] = np.clip(np.rint(ratio * 100.0), 0, 100).astype(np.int8)
        out[occ > occupied_thresh] = 100
        out[occ < free_thresh] = 0
        if mode == "scale" and alpha is not None:
            out[alpha != 255] = -1  # scale mode: any transparency means unknown
    return np.ascontiguousarray(out[::-1])


__all__ = ["MODES", "OccupancyGrid", "load_image"]
