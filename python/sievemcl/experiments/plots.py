"""Figures of the reproduction (matplotlib, an optional dependency: ``pip install sievemcl[plot]``).

- ``fig_sweep_<group>_<path>.png``: normalised translation error, rotation error and computation
  versus ``d`` (the paper's figures 5-10).
- ``fig_trajectory_<group>.png``: translation error over time for standard MCL, MCL with the
  distance filter and the proposed model (the paper's figures 11-13), first seed, each path.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sievemcl.errors import SievemclError
from sievemcl.files import atomic_write

if TYPE_CHECKING:
    from sievemcl.experiments.spec import PaperSpec


#: What to do when matplotlib is missing.
MISSING_MATPLOTLIB = "figures need matplotlib: pip install 'sievemcl[plot]' (or pass --no-figures)"


# The series of a sweep figure: (key of a summary row, line style, colour, legend label).
_SWEEP_SERIES = (
    ("norm_trans_err", "o-", "tab:blue", "translation error"),
    ("norm_rot_err", "s-", "tab:red", "rotation error"),
    ("norm_computation", "^-", "goldenrod", "computation (ray casts)"),
    ("norm_trans_err_tracked", "o--", "tab:cyan", "translation error, localized scans"),
    ("lost_frac", "x:", "black", "share of scans lost (absolute)"),
)


def require_matplotlib() -> None:
    """Raises :class:`sievemcl.SievemclError` (with :data:`MISSING_MATPLOTLIB`) unless matplotlib
    imports: checked before a sweep starts, so that a missing extra costs no run."""
    _pyplot()


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise SievemclError(f"{MISSING_MATPLOTLIB} [{exc}]") from None
    return plt


def write_figures(
    spec: PaperSpec,
    summary: Sequence[dict[str, Any]],
    results: Sequence[dict[str, Any]],
    out_dir: Path,
) -> dict[str, Path]:
    """Writes every figure into ``out_dir``; returns {name: path}."""
    plt = _pyplot()
    files: dict[str, Path] = {}
    for group in spec.groups:
        for path in spec.paths:
            rows = sorted(
                (
                    s
                    for s in summary
                    if s["group"] == group and s["path"] == path and s["variant"] == "sieve"
                ),
                key=lambda s: s["d"],
            )
            d = [s["d"] for s in rows]
            fig, ax = plt.subplots(figsize=(6.0, 3.6), dpi=120)
            for key, style, color, label in _SWEEP_SERIES:
                ax.plot(d, [s[key] for s in rows], style, color=color, label=label)
            ax.axhline(1.0, color="grey", lw=0.8, ls=":")
            ax.set_xlabel("sieve distance d [m]")
            ax.set_ylabel("normalised to d = 0")
            ax.set_title(f"{group} obstacles, {path} path ({len(spec.seeds)} seed(s))")
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
            fig.tight_layout()
            name = f"fig_sweep_{group}_{path}"
            files[name] = out_dir / f"{name}.png"
            atomic_write(files[name], lambda f, fig=fig: fig.savefig(f, format="png"))
            plt.close(fig)
    if spec.distance_filter:
        prop = f"d={spec.proposed_d:g}"
        seed = spec.seeds[0]
        for group in spec.groups:
            fig, axes = plt.subplots(
                len(spec.paths), 1, figsize=(7.0, 2.6 * len(spec.paths)), dpi=120, squeeze=False
            )
            for ax, path in zip(axes[:, 0], spec.paths, strict=True):
                for label, name, style in (
                    ("d=0", "standard MCL", "tab:gray"),
                    ("distance_filter", "MCL + distance filter", "tab:orange"),
                    (prop, f"proposed ({prop})", "tab:blue"),
                ):
                    r = next(
                        (
                            r
                            for r in results
                            if r["group"] == group
                            and r["path"] == path
                            and r["seed"] == seed
                            and r["label"] == label
                        ),
                        None,
                    )
                    if r is not None:
                        ax.plot(r["times"], r["trans_err"], color=style, lw=1.0, label=name)
                ax.set_yscale("log")
                ax.set_ylabel("translation error [m]")
                ax.set_title(f"{group} obstacles, {path} path, seed {seed}", fontsize=9)
                ax.grid(alpha=0.3, which="both")
            axes[-1, 0].set_xlabel("time [s]")
            axes[0, 0].legend(fontsize=8)
            fig.tight_layout()
            name = f"fig_trajectory_{group}"
            files[name] = out_dir / f"{name}.png"
            atomic_write(files[name], lambda f, fig=fig: fig.savefig(f, format="png"))
            plt.close(fig)
    return files
