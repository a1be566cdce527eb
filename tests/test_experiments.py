"""The reproduction pipeline on a tiny sweep: invariants of its numbers and its outputs."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import sievemcl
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


def test_tiny_sweep_outputs_and_invariants(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    files = paper.reproduce(TINY, tmp_path, workers=1)
    for key in ("runs", "summary", "table1", "errors", "report", "spec"):
        assert files[key].is_file(), key
    assert (tmp_path / "fig_sweep_static_figure8.png").is_file()
    assert (tmp_path / "fig_trajectory_static.png").is_file()
    with open(files["summary"]) as f:
        rows = {r["label"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"d=0", "d=0.7", "distance_filter"}
    # Normalisation is by d = 0; the sieve casts far fewer rays, the distance filter about
    # twice as many (it casts every beam once to decide and again to weight the survivors).
    assert float(rows["d=0"]["norm_computation"]) == 1.0
    assert float(rows["d=0.7"]["norm_computation"]) < 0.5
    assert 1.5 < float(rows["distance_filter"]["norm_computation"]) <= 2.0
    assert 0.0 <= float(rows["d=0"]["lost_frac"]) <= 1.0
    # The localized-scan error is normalised by d = 0 too (NaN only if d = 0 was always lost).
    tracked = float(rows["d=0"]["norm_trans_err_tracked"])
    assert tracked == 1.0 or math.isnan(tracked)
    report = files["report"].read_text()
    assert "paper table 1" in report and "claims, checked" in report
    assert "SLAM" in report  # the default map is the SLAM-like one, and the report says so
    errors = np.load(files["errors"])
    assert "static/figure8/seed3/d=0.7/trans_err" in errors.files


def test_sweep_is_independent_of_worker_count() -> None:
    spec = dataclasses.replace(TINY, distance_filter=False, duration=5.0, warmup=1.0)
    one = paper.run_sweep(spec, workers=1)
    two = paper.run_sweep(spec, workers=2)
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


def test_reproduce_cli_combine_rule(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from sievemcl.cli import main

    args = ["reproduce", "--quick", "--seeds", "1", "--duration", "6", "--d", "0.7"]
    args += ["--groups", "empty", "--paths", "figure8", "--no-distance-filter", "--quiet"]
    for rule in ("product", "amcl"):
        out = tmp_path / rule
        assert main([*args, "--combine", rule, "--out", str(out)]) == 0
        report = (out / "report.md").read_text()
        assert f"`combine={rule}`" in report
    # The default is amcl's rule, what the paper's experiments ran.
    assert paper.QUICK.config["combine"] == "amcl" and paper.FULL.config["combine"] == "amcl"
