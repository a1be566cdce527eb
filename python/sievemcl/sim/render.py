"""A PNG of a simulator run (Pillow only): the world's geometry and the localizer's map, side by
side, each with the planned path and the driven ground-truth path.

Left panel, the world: modeled objects black, unmodeled grey (moving ones at their position at
t = 0, their motion polylines dotted), planned path green, driven path blue, odometry (placed at
the start pose) red. Right panel, the map: free white, occupied black, unknown mid-grey, with the
driven path in blue. A strip below both says so (a legend) and holds a 1 m scale bar.
"""

from __future__ import annotations

import itertools
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sievemcl import se2
from sievemcl.files import atomic_write

if TYPE_CHECKING:
    from sievemcl.sim.run import SimLog

__all__ = ["render_png", "object_outlines"]


def _rect(center: Any, size: Any, yaw: float) -> list[tuple[float, float]]:
    # Snap rounding residues (cos(π/2) ≈ 6e-17) so axis-aligned walls draw straight.
    c, s = (0.0 if abs(v) < 1e-12 else v for v in (math.cos(yaw), math.sin(yaw)))
    hx, hy = size[0] / 2, size[1] / 2
    return [
        (center[0] + c * x - s * y, center[1] + s * x + c * y)
        for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
    ]


def object_outlines(obj: dict[str, Any]) -> list[list[tuple[float, float]]]:
    """Polygons [m] outlining one object at time 0 (a circle as a 32-gon; a wall per segment)."""
    kind = obj["type"]
    if kind == "rectangle":
        return [_rect(obj["center"], obj["size"], obj.get("yaw", 0.0))]
    if kind == "polygon":
        return [[(float(p[0]), float(p[1])) for p in obj["points"]]]
    if kind == "circle":
        cx, cy = obj["center"]
        r = obj["radius"]
        return [
            [
                (cx + r * math.cos(2 * math.pi * k / 32), cy + r * math.sin(2 * math.pi * k / 32))
                for k in range(32)
            ]
        ]
    if kind == "wall":
        t = obj["thickness"]
        out = []
        pts = obj["points"]
        for a, b in itertools.pairwise(pts):
            length = math.hypot(b[0] - a[0], b[1] - a[1])
            yaw = math.atan2(b[1] - a[1], b[0] - a[0])
            out.append(_rect(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2), (length + t, t), yaw))
        return out
    raise ValueError(f"unknown object type {kind!r}")


def render_png(
    log: SimLog, path: str | os.PathLike[str], *, pixels_per_metre: float = 50.0
) -> Path:
    """Draws ``log`` (world, map, paths) into a PNG at ``path``; returns it."""
    from PIL import Image, ImageDraw

    grid = log.map
    h, w = grid.data.shape
    res = grid.resolution
    ox, oy, _ = grid.origin
    # Both panels span the map's extent (in the map frame; a rotated grid origin is drawn as
    # its axis-aligned bounding box).
    xs = [ox, ox + w * res]
    ys = [oy, oy + h * res]
    for o in log.world.objects:
        for poly in object_outlines(o):
            xs += [p[0] for p in poly]
            ys += [p[1] for p in poly]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    scale = float(pixels_per_metre)
    pw, ph = int(math.ceil((x1 - x0) * scale)) + 1, int(math.ceil((y1 - y0) * scale)) + 1
    gap = 10

    def px(x: float, y: float, panel: int) -> tuple[float, float]:
        return ((x - x0) * scale + panel * (pw + gap), (y1 - y) * scale)

    img = Image.new("RGB", (2 * pw + gap, ph), (255, 255, 255))
    draw = ImageDraw.Draw(img)

    # Right panel: the map, cell by cell through an image resize (no per-cell Python loop).
    shades = np.full(grid.data.shape, 128, dtype=np.uint8)
    shades[grid.data == 0] = 255
    shades[grid.data >= 65] = 0
    cells = Image.fromarray(np.ascontiguousarray(shades[::-1]), mode="L").convert("RGB")
    cells = cells.resize(
        (max(1, round(w * res * scale)), max(1, round(h * res * scale))), Image.Resampling.NEAREST
    )
    left, top = px(ox, oy + h * res, 1)
    img.paste(cells, (round(left), round(top)))

    # Left panel: the world.
    for o in log.world.objects:
        fill = (0, 0, 0) if o["modeled"] else (150, 150, 150)
        for poly in object_outlines(o):
            draw.polygon([px(x, y, 0) for x, y in poly], fill=fill)
        m = o.get("motion")
        if m:
            ref = o["center"] if "center" in o else m["waypoints"][0]
            dx, dy = ref[0] - m["waypoints"][0][0], ref[1] - m["waypoints"][0][1]
            wp = [(p[0] + dx, p[1] + dy) for p in m["waypoints"]]
            if m["mode"] == "loop":
                wp.append(wp[0])
            for a, b in itertools.pairwise(wp):
                n = max(2, int(math.hypot(b[0] - a[0], b[1] - a[1]) * scale / 6))
                for k in range(0, n, 2):
                    f0, f1 = k / n, min(1.0, (k + 1) / n)
                    draw.line(
                        [
                            px(a[0] + f0 * (b[0] - a[0]), a[1] + f0 * (b[1] - a[1]), 0),
                            px(a[0] + f1 * (b[0] - a[0]), a[1] + f1 * (b[1] - a[1]), 0),
                        ],
                        fill=(255, 140, 0),
                        width=2,
                    )
    planned = log.path.points
    if len(planned) > 1:
        draw.line([px(x, y, 0) for x, y in planned], fill=(0, 170, 0), width=2)
    truth = log.true_stream
    start = truth[0]
    # Odometry drawn from the true start pose: map_from_odom is truth[0] (odom = identity at 0).
    odom_in_map = se2.transform_points(start, log.odom_stream[:, :2])
    for panel in (0, 1):
        if panel == 0:
            draw.line([px(x, y, 0) for x, y in odom_in_map], fill=(220, 0, 0), width=1)
        draw.line([px(x, y, panel) for x, y, _ in truth], fill=(0, 80, 255), width=2)
        sx, sy = px(start[0], start[1], panel)
        draw.ellipse([sx - 4, sy - 4, sx + 4, sy + 4], outline=(0, 80, 255), width=2)
    font = _font(13)
    draw.text((5, 4), f"world {log.world.name}", fill=(200, 0, 0), font=font)
    draw.text((pw + gap + 5, 4), f"map {w}x{h} @ {res:g} m", fill=(200, 0, 0), font=font)
    out = Path(path)
    picture = _with_legend(img, scale, font)
    atomic_write(out, lambda f: picture.save(f, format="PNG"))
    return out


def _font(size: int) -> Any:
    """Pillow's bundled scalable font at ``size`` px (its small bitmap font on Pillow < 10.1)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:
        return ImageFont.load_default()


#: The legend's entries: (label, symbol, colour); symbols "box", "line", "dashes", "ring".
_LEGEND: tuple[tuple[str, str, tuple[int, int, int]], ...] = (
    ("modeled object", "box", (0, 0, 0)),
    ("unmodeled object (at t = 0)", "box", (150, 150, 150)),
    ("its motion", "dashes", (255, 140, 0)),
    ("planned path", "line", (0, 170, 0)),
    ("driven path (ground truth)", "line", (0, 80, 255)),
    ("start", "ring", (0, 80, 255)),
    ("odometry from the start pose", "line", (220, 0, 0)),
    ("map: free", "box", (255, 255, 255)),
    ("occupied", "box", (0, 0, 0)),
    ("unknown", "box", (128, 128, 128)),
)


def _with_legend(img: Any, scale: float, font: Any) -> Any:
    """``img`` with a legend strip below it: the symbols of both panels and a 1 m scale bar."""
    from PIL import Image, ImageDraw

    width = img.width
    probe = ImageDraw.Draw(img)
    sym, pad, row_h, margin = 26, 16, 20, 8
    # The scale bar is the first item: one metre at the drawing scale.
    bar = max(1, round(scale))
    items = [("1 m", "scale", (0, 0, 0))] + list(_LEGEND)
    placed: list[tuple[int, int, str, str, tuple[int, int, int]]] = []
    x, y = margin, margin
    for label, kind, colour in items:
        w_sym = bar if kind == "scale" else sym
        w_item = w_sym + 6 + int(probe.textlength(label, font=font))
        if x > margin and x + w_item > width - margin:
            x, y = margin, y + row_h
        placed.append((x, y, label, kind, colour))
        x += w_item + pad
    strip_h = y + row_h + margin
    out = Image.new("RGB", (width, img.height + strip_h), (255, 255, 255))
    out.paste(img, (0, 0))
    draw = ImageDraw.Draw(out)
    top = img.height
    draw.line([(0, top), (width, top)], fill=(180, 180, 180), width=1)
    for x, y, label, kind, colour in placed:
        cy = top + y + row_h // 2
        if kind == "scale":
            draw.rectangle([x, cy - 2, x + bar, cy + 2], fill=colour)
            draw.line([(x, cy - 6), (x, cy + 6)], fill=colour, width=2)
            draw.line([(x + bar, cy - 6), (x + bar, cy + 6)], fill=colour, width=2)
            tx = x + bar + 6
        else:
            if kind == "box":
                draw.rectangle([x + 4, cy - 7, x + sym - 4, cy + 7], fill=colour, outline=(0, 0, 0))
            elif kind == "line":
                draw.line([(x, cy), (x + sym, cy)], fill=colour, width=2)
            elif kind == "dashes":
                for k in range(0, sym, 8):
                    draw.line([(x + k, cy), (x + min(k + 4, sym), cy)], fill=colour, width=2)
            elif kind == "ring":
                c = x + sym // 2
                draw.ellipse([c - 4, cy - 4, c + 4, cy + 4], outline=colour, width=2)
            tx = x + sym + 6
        draw.text((tx, cy), label, fill=(0, 0, 0), font=font, anchor="lm")
    return out
