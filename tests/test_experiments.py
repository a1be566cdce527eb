"""The reproduction pipeline on a tiny sweep: invariants of its numbers and its outputs."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import require_module
from sievemcl import sim
from sievemcl.experiments import paper, run_log

TINY = dataclasses.replace(
    paper.QUICK,
    name="tiny",
    groups=("static",),
    paths=("figure8",),
    d_values=(0.0, 0.7),
    seeds=(3,),
    duration=8.0,
    warmup=3.0,
    particles=300,
)


def _label(run: dict[str, str]) -> str:
    """A runs.csv row's label in summary.csv (``d=0.7``, ``distance_filter``)."""
    return "distance_filter" if run["variant"] == "distance_filter" else f"d={float(run['d']):g}"


def test_run_log_tracks_from_a_known_pose() -> None:
    log = sim.simulate("paper-empty", path="figure8", duration=6.0, seed=2)
    cov = np.diag([0.05**2, 0.05**2, 0.03**2])
    cfg = {"min_particles": 500, "max_particles": 500, "seed": 1}
    res = run_log(log, cfg, init=(tuple(log.true_poses[0]), cov))
    assert res.estimates.shape == (len(log), 3)
    # Pose tracking from the true start: stays within a few cells of the truth.
    assert res.translation_errors.max() < 0.3
    assert res.rays_cast == 0  # the default likelihood field casts no rays
    with pytest.raises(ValueError, match="init"):
        run_log(log, {}, init="somewhere")


def test_run_log_calls_on_scan_after_each_update() -> None:
    log = sim.simulate("paper-empty", path="figure8", duration=2.0, seed=2)
    cov = np.diag([0.05**2, 0.05**2, 0.03**2])
    calls: list[tuple[int, tuple[float, float, float], int]] = []

    def on_scan(i: int, scan: sievemcl.LaserScan, est: sievemcl.Estimate, loc: object) -> None:
        assert isinstance(loc, sievemcl.Localizer) and len(scan) == len(log.scan(i))
        calls.append((i, est.pose, loc.particles.shape[0]))

    res = run_log(
        log,
        {"min_particles": 200, "max_particles": 200, "seed": 1},
        init=(tuple(log.true_poses[0]), cov),
        on_scan=on_scan,
    )
    assert [c[0] for c in calls] == list(range(len(log)))
    np.testing.assert_array_equal([c[1] for c in calls], res.estimates)
    assert all(c[2] > 0 for c in calls)


def test_tiny_sweep_outputs_and_invariants(tmp_path: Path) -> None:
    require_module("matplotlib", "plot")
    files = paper.reproduce(TINY, tmp_path, workers=1)
    for key in ("runs", "summary", "table1", "errors", "report", "spec"):
        assert files[key].is_file(), key
    assert (tmp_path / "fig_sweep_static_figure8.png").is_file()
    assert (tmp_path / "fig_trajectory_static.png").is_file()
    with open(files["summary"]) as f:
        rows = {r["label"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"d=0", "d=0.7", "distance_filter"}
    # Every normalised column is the ratio of the seed means of the raw column in runs.csv,
    # this row's over the d = 0 row's of the same group and path (the paper's normalisation);
    # the means of the fractions are the seed means too. Recomputed here from the runs.
    with open(files["runs"]) as f:
        runs = list(csv.DictReader(f))
    assert len(runs) == 3 * len(TINY.seeds)

    def seed_mean(label: str, key: str) -> float:
        v = [float(r[key]) for r in runs if _label(r) == label]
        assert len(v) == len(TINY.seeds)
        v = [x for x in v if not math.isnan(x)]
        return sum(v) / len(v) if v else math.nan

    for label, row in rows.items():
        for norm, raw in (
            ("norm_trans_err", "trans_err_mean"),
            ("norm_rot_err", "rot_err_mean"),
            ("norm_computation", "rays_cast"),
            ("norm_trans_err_tracked", "trans_err_tracked"),
        ):
            expected = seed_mean(label, raw) / seed_mean("d=0", raw)
            got = float(row[norm])
            assert got == pytest.approx(expected, rel=1e-12, nan_ok=True), (label, norm)
        for key in ("trans_err_mean", "rays_cast", "lost_frac", "converged_frac"):
            assert float(row[key]) == pytest.approx(seed_mean(label, key), rel=1e-12), (label, key)
    # The sieve casts far fewer rays than d = 0, the distance filter about twice as many (it
    # casts every beam once to decide and again to weight the survivors).
    assert float(rows["d=0.7"]["norm_computation"]) < 0.5
    assert 1.5 < float(rows["distance_filter"]["norm_computation"]) <= 2.0
    report = files["report"].read_text()
    assert "paper table 1" in report and "claims, checked" in report
    assert "SLAM" in report  # the default map is the SLAM-like one, and the report says so
    errors = np.load(files["errors"])
    assert "static/figure8/seed3/d=0.7/trans_err" in errors.files


def test_sweep_is_independent_of_worker_count() -> None:
    spec = dataclasses.replace(TINY, distance_filter=False, duration=5.0, warmup=1.0)
    one = paper.run_sweep(spec, workers=1)
    # The pool reports each run as it finishes (a progress bar's steps), and still returns
    # the runs in task order.
    seen: list[tuple[int, int, str]] = []
    two = paper.run_sweep(spec, workers=2, progress=lambda i, n, r: seen.append((i, n, r["label"])))
    assert [(i, n) for i, n, _ in seen] == [(1, 2), (2, 2)]
    assert sorted(label for *_, label in seen) == sorted(r["label"] for r in two)
    for a, b in zip(one, two, strict=True):
        assert a["label"] == b["label"] and a["rays_cast"] == b["rays_cast"]
        np.testing.assert_array_equal(a["trans_err"], b["trans_err"])


def test_slam_map_is_imperfect_and_seeded() -> None:
    log = sim.simulate("paper-empty", path="figure8", duration=20.0, seed=4)
    a = sim.slam_map(log, seed=1)
    assert a.shape == log.map.shape and a.origin == log.map.origin
    np.testing.assert_array_equal(a.data, sim.slam_map(log, seed=1).data)
    assert not np.array_equal(a.data, sim.slam_map(log, seed=2).data)
    # Walls are seen from inside only: object interiors and the space behind walls stay unknown.
    free, occupied, unknown = a.class_counts()
    assert occupied < log.map.class_counts()[1] and unknown > log.map.class_counts()[2]
    with pytest.raises(sievemcl.ConfigError, match="resolution"):
        sim.slam_map(log, resolution=0.1)


def test_spec_validation() -> None:
    with pytest.raises(ValueError, match="contain 0"):
        dataclasses.replace(TINY, d_values=(0.5,)).validate()
    with pytest.raises(ValueError, match="group"):
        dataclasses.replace(TINY, groups=("crowded",)).validate()
    with pytest.raises(ValueError, match="map"):
        dataclasses.replace(TINY, map="gmapping").validate()
    with pytest.raises(ValueError, match="warmup"):
        dataclasses.replace(TINY, duration=2.0).validate()
