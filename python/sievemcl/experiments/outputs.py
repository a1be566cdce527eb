"""The reproduction's files: runs.csv, summary.csv, table1.csv, errors.npz, spec.json, the
figures (:mod:`.plots`) and report.md (:mod:`.report`)."""

from __future__ import annotations

import csv
import json
import warnings
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import IO, Any

import numpy as np

from sievemcl.errors import SievemclError
from sievemcl.experiments import plots, report
from sievemcl.experiments.analysis import claims, summarize, table1
from sievemcl.experiments.spec import PAPER_TABLE1, PaperSpec
from sievemcl.files import atomic_write, write_text

__all__ = ["write_outputs"]

_RUN_COLUMNS = (
    "group",
    "path",
    "seed",
    "variant",
    "d",
    "trans_err_mean",
    "rot_err_mean",
    "trans_err_rmse",
    "trans_err_final",
    "trans_err_all_mean",
    "rays_cast",
    "beam_evaluations",
    "updates",
    "converged_frac",
    "lost_frac",
    "trans_err_tracked",
    "rot_err_tracked",
    "wall_time",
)


def _write_csv(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> None:
    def write(f: IO[str]) -> None:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in columns})

    atomic_write(path, write, text=True)


def write_outputs(
    spec: PaperSpec,
    results: Sequence[dict[str, Any]],
    out_dir: Path,
    *,
    elapsed: float,
    ran_on: str | None = None,
    figures: bool = True,
) -> dict[str, Path]:
    """Writes runs.csv, summary.csv, table1.csv, errors.npz, the figures and report.md.

    ``ran_on``: where the runs executed, for the report header ("on a local pool of 2
    processes"); omitted when unknown. ``figures``: draw the figures (needs matplotlib); when
    False, or when drawing them fails (a warning then says why), the report is still written
    and says that it has no figures: the sweep's numbers are never lost to a plotting problem.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(spec, results)
    t1 = table1(spec, summary)
    checked = claims(spec, summary)
    files = {
        "runs": out_dir / "runs.csv",
        "summary": out_dir / "summary.csv",
        "table1": out_dir / "table1.csv",
        "errors": out_dir / "errors.npz",
        "spec": out_dir / "spec.json",
        "report": out_dir / "report.md",
    }
    _write_csv(files["runs"], results, _RUN_COLUMNS)
    _write_csv(files["summary"], summary, list(summary[0]))

    def write_table1(f: IO[str]) -> None:
        w = csv.writer(f)
        w.writerow(["method", "normalised_ray_casts", "paper"])
        for k, v in t1.items():
            w.writerow([k, f"{v:.5f}", PAPER_TABLE1[k]])

    atomic_write(files["table1"], write_table1, text=True)
    series = {}
    for r in results:
        key = f"{r['group']}/{r['path']}/seed{r['seed']}/{r['label']}"
        series[key + "/times"] = r["times"]
        series[key + "/trans_err"] = r["trans_err"]
        series[key + "/rot_err"] = r["rot_err"]
    atomic_write(files["errors"], lambda f: np.savez_compressed(f, **series))
    write_text(files["spec"], json.dumps(asdict(spec), indent=2) + "\n")
    drawn: dict[str, Path] = {}
    note = None
    if not figures:
        note = "they were not asked for (`--no-figures`)."
    else:
        try:
            drawn = plots.write_figures(spec, summary, results, out_dir)
        except (SievemclError, ImportError) as exc:
            note = f"drawing them failed ({exc})."
            warnings.warn(
                f"figures not drawn: {exc}; {files['report']} is written without them",
                stacklevel=2,
            )
    files.update(drawn)
    report.write_report(
        files["report"],
        spec,
        summary,
        t1,
        checked,
        drawn,
        elapsed=elapsed,
        ran_on=ran_on,
        figures_note=note,
    )
    return files
