"""``sievemcl reproduce``: the command end to end on a tiny sweep."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import pytest

from conftest import require_module
from sievemcl.cli import main
from sievemcl.experiments import paper

TINY_ARGS = ["reproduce", "--quick", "--seeds", "1", "--duration", "6", "--d", "0.7"]
TINY_ARGS += ["--groups", "empty", "--paths", "figure8", "--no-distance-filter", "--quiet"]


def test_reproduce_cli_combine_rule(tmp_path: Path) -> None:
    require_module("matplotlib", "plot")
    args = TINY_ARGS
    (tmp_path / "amcl").mkdir()  # an existing empty folder is fine; an absent one is created
    for rule in ("product", "amcl"):
        out = tmp_path / rule
        assert main([*args, "--combine", rule, "--out", str(out)]) == 0
        report = (out / "report.md").read_text()
        assert f"`combine={rule}`" in report
    # Running again into a folder with a report in it is refused before the sweep starts: the
    # files of two sweeps never mix (tests/test_cli.py checks the message).
    before = (out / "report.md").read_bytes()
    assert main([*args, "--combine", "product", "--out", str(out)]) == 2
    assert (out / "report.md").read_bytes() == before
    # The default is amcl's rule, what the paper's experiments ran.
    assert paper.QUICK.config["combine"] == "amcl" and paper.FULL.config["combine"] == "amcl"


def _hide_matplotlib(monkeypatch: pytest.MonkeyPatch) -> None:
    """Makes ``import matplotlib`` fail, as on a machine without the plot extra."""
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)


def test_reproduce_without_matplotlib(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _hide_matplotlib(monkeypatch)
    args = [*(a for a in TINY_ARGS if a != "--quiet"), "--workers", "1"]
    # Without --no-figures: refused before the first run, the way out named, nothing written.
    out = tmp_path / "refused"
    assert main([*args, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "matplotlib" in captured.err and "--no-figures" in captured.err
    assert "[  1/" not in captured.out and not out.exists()
    # With --no-figures: the report, saying it has none, and every table and CSV.
    out = tmp_path / "plain"
    assert main([*args, "--no-figures", "--out", str(out)]) == 0
    assert "no figures: --no-figures" in capsys.readouterr().out
    report = (out / "report.md").read_text()
    assert "No figures in this report" in report and "![" not in report
    assert {p.suffix for p in out.iterdir()} == {".md", ".csv", ".npz", ".json"}


def test_a_late_plotting_failure_still_writes_the_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # matplotlib disappears between the check and the figures (a broken install, say): the
    # sweep's numbers and report are written anyway, and a warning says what is missing.
    spec = dataclasses.replace(
        paper.QUICK,
        seeds=(1,),
        duration=6.0,
        d_values=(0.0, 0.7),
        groups=("empty",),
        paths=("figure8",),
        distance_filter=False,
        particles=300,
    )
    results = paper.run_sweep(spec, workers=1)
    _hide_matplotlib(monkeypatch)
    with pytest.warns(UserWarning, match="figures not drawn"):
        files = paper.write_outputs(spec, results, tmp_path, elapsed=1.0)
    report = files["report"].read_text()
    assert "No figures in this report" in report and "drawing them failed" in report
    assert not list(tmp_path.glob("*.png")) and files["summary"].is_file()


def test_reproduce_with_the_likelihood_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--model likelihood_field`: the sieve feeds the likelihood field; no ray casts, so the
    computation is beam·particle evaluations, normalised to d = 0, and the sieve cuts them."""
    import csv

    args = [a for a in TINY_ARGS if a != "--no-distance-filter"]
    out = tmp_path / "lf"
    assert main([*args, "--model", "likelihood_field", "--no-figures", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "beam evaluations, proposed:" in printed and "distance_filter" not in printed
    report = (out / "report.md").read_text()
    assert "`laser_model_type=likelihood_field`" in report
    # The default field on the SLAM-like map too.
    assert "`likelihood_field_distance=surface`, `likelihood_field_surface_band=auto`" in report
    assert "| run | trans. err [m] | rot. err [rad] | beam evaluations |" in report
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert {r["variant"] for r in rows} == {"sieve"}  # no distance filter
    by_d = {float(r["d"]): r for r in rows}
    assert all(int(float(r["rays_cast"])) == 0 for r in rows)
    # The sieve at 0.7 m keeps a fraction of the beams: far fewer evaluations than d = 0.
    assert 0 < float(by_d[0.7]["beam_evaluations"]) < 0.5 * float(by_d[0.0]["beam_evaluations"])
