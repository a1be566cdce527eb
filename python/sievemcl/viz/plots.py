"""Pictures of a run on its map (matplotlib, an optional extra: ``pip install 'sievemcl[plot]'``).

- :func:`plot_run`: the map (free white, occupied black, unknown grey), the estimated
  trajectory coloured by a per-scan score (a colour bar) or by ``converged`` (two colours), the
  ground truth when there is one, start and end markers, a legend and a scale bar. What
  ``sievemcl localize --plot run.png`` draws.
- :func:`plot_eval`: the picture of ``sievemcl eval``: both trajectories, the estimate coloured
  by its absolute translation error, and the absolute and relative errors over time.

Figures are drawn on a :class:`matplotlib.figure.Figure` of their own and written with the Agg
renderer; pyplot's global state and backend are never touched, so these functions are safe to
call from a notebook or a worker process. Axes are map-frame metres with equal scales.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from sievemcl import se2
from sievemcl.errors import SievemclError
from sievemcl.files import atomic_write

if TYPE_CHECKING:
    from sievemcl.evaluation import Evaluation

__all__ = ["nice_length", "plot_eval", "plot_run", "require_matplotlib"]

Array = npt.NDArray[np.float64]

#: Map colours (RGB, 0-255): free, occupied, unknown; the core's classes (docs/conventions.md:
#: 0..25 free, >= 65 occupied, anything else unknown).
FREE_RGB = (255, 255, 255)
OCCUPIED_RGB = (30, 30, 30)
UNKNOWN_RGB = (200, 200, 200)

_CONVERGED = "tab:blue"
_NOT_CONVERGED = "tab:red"
_TRUTH = "tab:green"
_ALTERNATIVE = "tab:orange"


def _matplotlib() -> Any:
    try:
        import matplotlib
        from matplotlib.figure import Figure  # noqa: F401
    except ImportError as exc:
        raise SievemclError(
            f"pictures need matplotlib: pip install 'sievemcl[plot]' ({exc})"
        ) from None
    return matplotlib


def require_matplotlib() -> None:
    """Raises :class:`sievemcl.SievemclError` (one line, naming the extra) unless matplotlib
    imports: a command checks it before its work, not after."""
    _matplotlib()


def _poses(name: str, a: npt.ArrayLike) -> Array:
    p = np.asarray(a, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3) [x, y, yaw], got {p.shape}")
    return p


def nice_length(span: float) -> float:
    """A round scale-bar length [m] (1, 2 or 5 × 10^k) near a fifth of ``span`` [m] > 0."""
    target = max(span, 1e-9) / 5.0
    k = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**k <= target:
            return m * 10.0**k
    return 10.0**k


def _map_rgb(data: npt.NDArray[Any]) -> npt.NDArray[np.uint8]:
    rgb = np.empty((*data.shape, 3), dtype=np.uint8)
    rgb[...] = UNKNOWN_RGB
    rgb[(data >= 0) & (data <= 25)] = FREE_RGB
    rgb[data >= 65] = OCCUPIED_RGB
    return rgb


def _known_bounds(grid: Any) -> tuple[float, float, float, float] | None:
    """(xmin, xmax, ymin, ymax) [m] of the map's known (free or occupied) cells, or None."""
    d = np.asarray(grid.data)
    known = ((d >= 0) & (d <= 25)) | (d >= 65)
    rows = np.flatnonzero(known.any(axis=1))
    cols = np.flatnonzero(known.any(axis=0))
    if rows.size == 0:
        return None
    res = grid.resolution
    c0, c1, r0, r1 = cols[0], cols[-1] + 1, rows[0], rows[-1] + 1
    corners = np.array([[c0, r0], [c1, r0], [c1, r1], [c0, r1]], dtype=np.float64) * res
    world = se2.transform_points(np.asarray(grid.origin, dtype=np.float64), corners)
    return (
        float(world[:, 0].min()),
        float(world[:, 0].max()),
        float(world[:, 1].min()),
        float(world[:, 1].max()),
    )


def _view(grid: Any, tracks: list[Array], crop: bool) -> tuple[float, float, float, float]:
    """The axes limits: the map's known part (all of it with ``crop=False``) and every track."""
    boxes: list[tuple[float, float, float, float]] = []
    if grid is not None:
        h, w = grid.data.shape
        res = grid.resolution
        full = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=np.float64) * res
        world = se2.transform_points(np.asarray(grid.origin, dtype=np.float64), full)
        box = (world[:, 0].min(), world[:, 0].max(), world[:, 1].min(), world[:, 1].max())
        if crop:
            box = _known_bounds(grid) or box
        boxes.append(tuple(float(v) for v in box))  # type: ignore[arg-type]
    for t in tracks:
        ok = np.isfinite(t[:, :2]).all(axis=1)
        if ok.any():
            xy = t[ok, :2]
            boxes.append(
                (
                    float(xy[:, 0].min()),
                    float(xy[:, 0].max()),
                    float(xy[:, 1].min()),
                    float(xy[:, 1].max()),
                )
            )
    if not boxes:
        return (-1.0, 1.0, -1.0, 1.0)
    x0 = min(b[0] for b in boxes)
    x1 = max(b[1] for b in boxes)
    y0 = min(b[2] for b in boxes)
    y1 = max(b[3] for b in boxes)
    pad = max(0.03 * max(x1 - x0, y1 - y0), 0.25)
    return (x0 - pad, x1 + pad, y0 - pad, y1 + pad)


def _draw_map(ax: Any, grid: Any, view: tuple[float, float, float, float]) -> None:
    from matplotlib.transforms import Affine2D

    data = np.asarray(grid.data)
    res = float(grid.resolution)
    ox, oy, oyaw = (float(v) for v in grid.origin)
    h, w = data.shape
    c0, c1, r0, r1 = 0, w, 0, h
    if oyaw == 0.0:
        # Only the cells in view: a large map (Wean Hall, 10⁷ cells) stays cheap to draw.
        c0 = int(np.clip(math.floor((view[0] - ox) / res), 0, w))
        c1 = int(np.clip(math.ceil((view[1] - ox) / res), 0, w))
        r0 = int(np.clip(math.floor((view[2] - oy) / res), 0, h))
        r1 = int(np.clip(math.ceil((view[3] - oy) / res), 0, h))
        if c1 <= c0 or r1 <= r0:
            return
    rgb = _map_rgb(data[r0:r1, c0:c1])
    extent = (ox + c0 * res, ox + c1 * res, oy + r0 * res, oy + r1 * res)
    kw: dict[str, Any] = {}
    if oyaw != 0.0:
        kw["transform"] = Affine2D().rotate_around(ox, oy, oyaw) + ax.transData
    # Row 0 of the grid is its bottom row (nav_msgs/OccupancyGrid): origin="lower".
    ax.imshow(rgb, origin="lower", extent=extent, interpolation="nearest", zorder=0, **kw)


def _scale_bar(ax: Any, view: tuple[float, float, float, float]) -> None:
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = nice_length(view[1] - view[0])
    label = f"{length:g} m"
    bar = AnchoredSizeBar(
        ax.transData,
        length,
        label,
        "lower right",
        pad=0.4,
        borderpad=0.6,
        sep=3,
        frameon=True,
        size_vertical=(view[3] - view[2]) / 150.0,
        color="black",
        fontproperties={"size": 8},
    )
    bar.patch.set_alpha(0.8)
    ax.add_artist(bar)


def _colorbar(fig: Any, ax: Any, mappable: Any, label: str) -> None:
    """A colour bar as tall as the (equal-aspect) axes, beside them."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    cax = make_axes_locatable(ax).append_axes("right", size="3%", pad=0.08)
    fig.colorbar(mappable, cax=cax).set_label(label)


def _legend_below(fig: Any, ax: Any, handles: list[Any], ncol: int) -> None:
    """The legend under the axes, clear of the x label whatever the axes' height: anchored
    0.45 inch below their bottom edge, a transform resolved when the figure is drawn (after
    the equal aspect has shrunk the axes)."""
    from matplotlib.transforms import ScaledTranslation

    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        bbox_transform=ax.transAxes + ScaledTranslation(0.0, -0.45, fig.dpi_scale_trans),
        ncol=ncol,
        fontsize=8,
        frameon=False,
    )


def _segments(poses: Array) -> Array:
    xy = poses[:, :2]
    return np.stack([xy[:-1], xy[1:]], axis=1)


def _start_end(ax: Any, poses: Array, handles: list[Any]) -> None:
    from matplotlib.lines import Line2D

    style = {"markersize": 8, "markeredgecolor": "black", "linestyle": "none", "zorder": 5}
    ax.plot(poses[0, 0], poses[0, 1], marker="o", markerfacecolor="white", **style)
    ax.plot(poses[-1, 0], poses[-1, 1], marker="s", markerfacecolor="black", **style)
    handles.append(Line2D([], [], marker="o", markerfacecolor="white", label="start", **style))
    handles.append(Line2D([], [], marker="s", markerfacecolor="black", label="end", **style))


def _frame(ax: Any, view: tuple[float, float, float, float]) -> None:
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _figure_size(view: tuple[float, float, float, float], width: float) -> tuple[float, float]:
    aspect = (view[3] - view[2]) / max(view[1] - view[0], 1e-9)
    return (width, float(np.clip(width * aspect, 2.5, 1.6 * width)) + 1.0)


def plot_run(
    path: str | os.PathLike[str],
    grid: Any,
    poses: npt.ArrayLike,
    *,
    score: npt.ArrayLike | None = None,
    score_label: str = "fit score",
    converged: npt.ArrayLike | None = None,
    truth: npt.ArrayLike | None = None,
    alternative: npt.ArrayLike | None = None,
    title: str | None = None,
    crop: bool = True,
    width: float = 8.0,
    dpi: int = 120,
    truth_label: str = "ground truth",
) -> Path:
    """Draws a run on its map into a PNG at ``path``; returns the path.

    ``grid``: the :class:`sievemcl.OccupancyGrid` the run localized on (or None: no map).
    ``poses``: (N, 3) float64, the estimated ``map_from_base`` ``[x m, y m, yaw rad]`` per scan,
    N >= 1. The trajectory is coloured by ``score`` ((N,) float, a colour bar labelled
    ``score_label``; each segment takes the score of the scan it ends at) when given, else by
    ``converged`` ((N,) bool: blue converged, red not), else drawn in one colour. ``truth``:
    (M, 3) ground-truth poses in the map frame, NaN rows where there is none (drawn as gaps;
    all NaN, as in a log without truth, draws none and puts none in the legend), named
    ``truth_label`` in the legend.
    ``alternative``: (N, 4) the second hypothesis per scan, ``[x, y, yaw, weight]``
    (:attr:`sievemcl.experiments.RunResult.alternative`): drawn as crosses where its weight
    is at least 1 % (where the filter is unsure between two places).
    ``crop``: limit the view to the map's known cells and the trajectories (else the whole
    grid). ``width`` [inch] and ``dpi`` size the picture.
    """
    mpl = _matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    est = _poses("poses", poses)
    if est.shape[0] == 0:
        raise ValueError("poses: the run has no pose to draw")
    tracks = [est]
    ref = None
    if truth is not None:
        ref = _poses("truth", truth)
        if np.isfinite(ref[:, :2]).all(axis=1).any():
            tracks.append(ref)
        else:
            ref = None  # a log without truth: RunResult.truth is all NaN
    view = _view(grid, tracks, crop)
    fig = Figure(figsize=_figure_size(view, width), dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    handles: list[Any] = []
    if grid is not None:
        _draw_map(ax, grid, view)
        handles.append(Patch(facecolor=np.array(OCCUPIED_RGB) / 255, label="occupied"))
        handles.append(
            Patch(facecolor=np.array(UNKNOWN_RGB) / 255, edgecolor="0.5", label="unknown")
        )
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], color=_TRUTH, lw=1.2, ls="--", zorder=2)
        handles.append(Line2D([], [], color=_TRUTH, lw=1.2, ls="--", label=truth_label))
    segs = _segments(est)
    if score is not None:
        s = np.asarray(score, dtype=np.float64).ravel()
        if s.shape != (est.shape[0],):
            raise ValueError(f"score: expected shape ({est.shape[0]},), got {s.shape}")
        finite = s[np.isfinite(s)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        lines = LineCollection(
            segs,
            cmap=mpl.colormaps["viridis"],
            norm=mpl.colors.Normalize(lo, hi if hi > lo else lo + 1.0),
            linewidths=1.8,
            zorder=3,
        )
        lines.set_array(s[1:])
        ax.add_collection(lines)
        _colorbar(fig, ax, lines, score_label)
        mid = mpl.colormaps["viridis"](0.5)
        handles.append(Line2D([], [], color=mid, lw=1.8, label=f"estimate (colour: {score_label})"))
    elif converged is not None:
        c = np.asarray(converged, dtype=bool).ravel()
        if c.shape != (est.shape[0],):
            raise ValueError(f"converged: expected shape ({est.shape[0]},), got {c.shape}")
        colours = np.where(
            c[1:, None],
            mpl.colors.to_rgba_array(_CONVERGED),
            mpl.colors.to_rgba_array(_NOT_CONVERGED),
        )
        ax.add_collection(LineCollection(segs, colors=colours, linewidths=1.8, zorder=3))
        share = 100.0 * float(c.mean())
        handles.append(
            Line2D([], [], color=_CONVERGED, lw=1.8, label=f"estimate, converged ({share:.0f} %)")
        )
        handles.append(
            Line2D([], [], color=_NOT_CONVERGED, lw=1.8, label="estimate, not converged")
        )
    else:
        ax.add_collection(LineCollection(segs, colors=_CONVERGED, linewidths=1.8, zorder=3))
        handles.append(Line2D([], [], color=_CONVERGED, lw=1.8, label="estimate"))
    if alternative is not None:
        alt = np.asarray(alternative, dtype=np.float64).reshape(-1, 4)
        if alt.shape[0] != est.shape[0]:
            raise ValueError(f"alternative: expected shape ({est.shape[0]}, 4), got {alt.shape}")
        seen = alt[(alt[:, 3] >= 0.01) & np.isfinite(alt[:, :2]).all(axis=1)]
        if seen.size:
            ax.scatter(
                seen[:, 0], seen[:, 1], s=9, marker="x", color=_ALTERNATIVE, lw=0.8, zorder=4
            )
            handles.append(
                Line2D(
                    [],
                    [],
                    color=_ALTERNATIVE,
                    marker="x",
                    ls="none",
                    label=f"second hypothesis, ≥ 1 % ({len(seen)} scans)",
                )
            )
    _start_end(ax, est, handles)
    _frame(ax, view)
    _scale_bar(ax, view)
    if title:
        ax.set_title(title, fontsize=10)
    _legend_below(fig, ax, handles, ncol=min(3, len(handles)))
    out = Path(path)
    atomic_write(out, lambda f: fig.savefig(f, format="png", bbox_inches="tight"))
    return out


def plot_eval(
    evaluation: Evaluation,
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    dpi: int = 120,
) -> Path:
    """Draws an :class:`sievemcl.evaluation.Evaluation` into a PNG at ``path``; returns it.

    Left: the associated reference (dashed) and estimate, coloured by the APE translation [m],
    with start, end and a scale bar. Right: the APE (line) and RPE (dots, at each pair's end
    time) over time, translation [m] above and rotation [rad] below.
    """
    mpl = _matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    ev = evaluation
    view = _view(None, [ev.est, ev.ref], crop=False)
    fig = Figure(figsize=(12.0, 5.2), dpi=dpi)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.1))
    ax = fig.add_subplot(grid[:, 0])
    handles: list[Any] = []
    ax.plot(ev.ref[:, 0], ev.ref[:, 1], color="0.35", lw=1.2, ls="--", zorder=2)
    handles.append(Line2D([], [], color="0.35", lw=1.2, ls="--", label="reference"))
    hi = float(ev.ape_trans.max()) if ev.ape_trans.size else 1.0
    lines = LineCollection(
        _segments(ev.est),
        cmap=mpl.colormaps["plasma"],
        norm=mpl.colors.Normalize(0.0, hi if hi > 0 else 1.0),
        linewidths=1.8,
        zorder=3,
    )
    lines.set_array(ev.ape_trans[1:])
    ax.add_collection(lines)
    _colorbar(fig, ax, lines, "APE translation [m]")
    handles.append(Line2D([], [], color=mpl.colormaps["plasma"](0.5), lw=1.8, label="estimate"))
    _start_end(ax, ev.est, handles)
    _frame(ax, view)
    _scale_bar(ax, view)
    _legend_below(fig, ax, handles, ncol=4)
    t0 = float(ev.times[0])
    t = ev.times - t0
    t_pair = ev.times[ev.pairs[:, 1]] - t0 if ev.pairs.size else np.zeros(0)
    stats = ev.stats()
    unit = "m" if ev.delta_unit == "m" else "s"
    for row, (kind, label) in enumerate((("trans", "translation [m]"), ("rot", "rotation [rad]"))):
        a = fig.add_subplot(grid[row, 1])
        ape = getattr(ev, f"ape_{kind}")
        rpe = getattr(ev, f"rpe_{kind}")
        a.plot(
            t, ape, color="tab:purple", lw=1.0, label=f"APE (RMSE {stats[f'ape_{kind}'].rmse:.3g})"
        )
        if rpe.size:
            a.plot(
                t_pair,
                rpe,
                "o",
                color="tab:orange",
                ms=3,
                label=f"RPE per {ev.delta:g} {unit} (RMSE {stats[f'rpe_{kind}'].rmse:.3g})",
            )
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        # Above the axes: the errors fill the whole plot area.
        a.legend(fontsize=8, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, frameon=False)
        if row == 1:
            a.set_xlabel("time since the first associated pose [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    atomic_write(out, lambda f: fig.savefig(f, format="png", bbox_inches="tight"))
    return out
