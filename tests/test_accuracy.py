"""``sievemcl accuracy``: the suite command end to end on a short simulated log, the suite file's
checks, and the scores against the independent scorers of the shared data."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import find_shared, require_module
from sievemcl.cli import main
from sievemcl.errors import ConfigError
from sievemcl.experiments import accuracy, scoring
from sievemcl.io import read_tum, write_tum

START = 1_700_000_000.0


@pytest.fixture(scope="module")
def sim_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A data root: a simulated ROS 2 bag, its map and its truth as a TUM reference."""
    require_module("rosbags", "bag")
    from sievemcl.io.rosbag2 import write_bag

    root = tmp_path_factory.mktemp("data")
    log = sievemcl.sim.simulate("paper-static", path="figure8", duration=12.0, seed=2)
    write_bag(log, root / "run", start_time=START)
    log.map.to_yaml(root / "map.yaml")
    t = START + np.asarray(log.times)
    write_tum(root / "reference.tum", t, log.true_poses)
    valid = np.ones(len(t))
    valid[5] = 0  # one row the mask leaves out
    np.savetxt(root / "reference_valid.txt", np.c_[t, valid, np.ones(len(t))], fmt="%.9f %d %.3f")
    return root


def _suite(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


SUITE = """
name: tiny
seeds: [1, 2]
init: [global, known]
configs:
  default: {}
  beam-sieve: [laser_model_type=beam, beam_selection=sieve, sieve_distance=0.7]
quick_first: 50
logs:
  - name: sim
    log: run
    map: map.yaml
    reference: {tum: reference.tum, valid: reference_valid.txt}
    first: 80
"""


def test_accuracy_command_on_a_short_simulated_log(
    sim_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    require_module("amcl", "bench")
    require_module("matplotlib", "plot")
    suite = _suite(tmp_path / "tiny.yaml", SUITE)
    out = tmp_path / "out"
    rc = main(["accuracy", str(suite), "--out", str(out), "--data", str(sim_data), "--jobs", "2",
               "--quiet"])  # fmt: skip
    assert rc == 0
    printed = capsys.readouterr().out
    assert "| sim | sievemcl | beam-sieve | known | 2 |" in printed
    doc = json.loads((out / "results.json").read_text())
    rows = doc["runs"]
    # 2 configurations × 2 initialisations × 2 seeds, and the amcl peer from the known start.
    assert len(rows) == 9
    assert [r["run"] for r in rows][-1] == "sim/amcl/known"
    with (out / "results.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [r["run"] for r in table] == [r["run"] for r in rows]
    assert "| log | localizer |" in (out / "results.md").read_text()
    for r in rows:
        assert r["scans"] == 80
        stem = r["run"].replace("/", "_")
        assert (out / "runs" / f"{stem}.png").stat().st_size > 10_000
        # The row's scores are those of its written trajectory.
        t, p = read_tum(out / "runs" / f"{stem}.tum")
        ref = scoring.read_reference(
            tum=sim_data / "reference.tum", valid=sim_data / "reference_valid.txt"
        )
        s = scoring.score(t, p, ref)
        assert s["within"] == pytest.approx(r["within"], abs=1e-12)
        assert s["median_err"] == pytest.approx(r["median_err"], abs=1e-6)
        assert r["cpu_s"] > 0 and r["x_real_time"] > 0
        # 80 scans, 1 masked out, over the last two thirds.
        assert r["scored"] == 80 - 80 // 3
    known = [r for r in rows if r["init"] == "known" and r["localizer"] == "sievemcl"]
    # From the true start in the simulator, on its exact map: right on nearly every scan.
    for r in known:
        assert r["within"] >= 0.9, r
        assert r["median_err"] < 0.1, r
        assert r["confident_wrong"] == 0.0
    # Seeds are runs of their own: the same seed again gives the same numbers.
    again = accuracy.run_one(accuracy.load_suite(suite, data=str(sim_data)).runs[2])
    assert again["median_err"] == rows[2]["median_err"]


def test_quick_keeps_one_seed_and_the_first_scans(sim_data: Path, tmp_path: Path) -> None:
    suite = accuracy.load_suite(_suite(tmp_path / "t.yaml", SUITE), data=str(sim_data),
                                quick=True, peer=False)  # fmt: skip
    assert {r.seed for r in suite.runs} == {1}
    assert {r.first for r in suite.runs} == {50}
    assert len(suite.runs) == 4


def test_data_root_resolution(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    repo = tmp_path / "repo"
    (repo / "suites").mkdir(parents=True)
    (repo / "pyproject.toml").write_text("")
    suite = _suite(repo / "suites" / "s.yaml", "logs: [{log: a.log, map: m.yaml}]\n")
    monkeypatch.delenv("SIEVEMCL_DATA", raising=False)
    default = accuracy.load_suite(suite, peer=False)
    assert default.data_root == (tmp_path / "shared" / "data").resolve()
    assert default.runs[0].log == str((tmp_path / "shared" / "data" / "a.log").resolve())
    assert [r.name for r in default.runs] == ["a.log/default/global/seed1"]
    monkeypatch.setenv("SIEVEMCL_DATA", str(tmp_path / "env"))
    assert accuracy.load_suite(suite, peer=False).data_root == (tmp_path / "env").resolve()
    given = accuracy.load_suite(suite, data=str(tmp_path / "d"), peer=False)
    assert given.data_root == (tmp_path / "d").resolve()
    with pytest.raises(ConfigError, match=r"missing .*a\.log.*--data, \$SIEVEMCL_DATA"):
        accuracy.run_suite(given, workers=1)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("logs: []\n", r"logs: expected a non-empty list"),
        ("colour: red\nlogs: [{log: a, map: m}]\n", r"unknown key\(s\) \['colour'\]"),
        ("logs: [{log: a}]\n", r"logs\[0\]: `map` is required"),
        ("logs: [{log: a, map: m, configs: [fast]}]\n", r"'fast' is not one of \['default'\]"),
        ("init: known\nlogs: [{log: a, map: m}]\n", r"init known needs a reference"),
        ("seeds: [a]\nlogs: [{log: a, map: m}]\n", r"seeds: expected a list of integer seeds"),
        ("configs: {x: [nokey]}\nlogs: [{log: a, map: m}]\n", r"configs: x 'nokey'.*KEY=VALUE"),
        ("logs: [{log: a, map: m, reference: {csv: r}}]\n", r"reference: expected \{tum"),
        ("logs: [{log: a, map: m}, {log: a, map: m}]\n", r"a second log named 'a'"),
        ("amcl_peer: {zz: 1}\nlogs: [{log: a, map: m}]\n", r"amcl_peer: unknown key\(s\) \['zz'\]"),
        ("amcl_peer: {z_hit: a}\nlogs: [{log: a, map: m}]\n", r"amcl_peer: values must be numb"),
    ],
)
def test_bad_suites(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        accuracy.load_suite(_suite(tmp_path / "s.yaml", body), data=str(tmp_path), peer=False)


def _perturbed(ref: scoring.Reference, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference with errors a localizer makes: noise around the tolerances, a stretch 1.5 m
    off (a twin corridor), a jump, and a heading off by about π."""
    rng = np.random.default_rng(seed)
    p = ref.poses.copy()
    n = len(p)
    p[:, :2] += rng.normal(0.0, 0.12, (n, 2))
    p[:, 2] += rng.normal(0.0, 0.05, n)
    a = n // 2
    p[a : a + n // 20, 0] += 1.5
    p[n - 10, :2] += 3.0
    p[n // 3 + 7, 2] += math.pi - 0.01
    return ref.times.copy(), p


def _tum_scorer(est: Path, refdir: Path, relations: Path) -> dict[str, float]:
    tool = find_shared().parent / "tools" / "score_tum_reference.py"
    if not tool.is_file():
        pytest.skip(f"the shared scorer {tool} is missing")
    out = subprocess.run(
        [sys.executable, str(tool), str(est), str(refdir), str(relations), "--json"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return dict(json.loads(out.stdout))


@pytest.mark.parametrize("building", ["mit-csail", "intel"])
def test_scores_agree_with_the_shared_tum_scorer(
    shared_file: Callable[[str], Path], tmp_path: Path, building: str
) -> None:
    refdir = shared_file(f"slam2d/{building}/reference.tum").parent
    relations = shared_file(f"slam2d/{building}/{building}.relations")
    ref = scoring.read_reference(tum=refdir / "reference.tum", valid=refdir / "reference_valid.txt")
    t, p = _perturbed(ref, 7)
    keep = np.ones(len(t), dtype=bool)
    keep[len(t) // 2 + 100 : len(t) // 2 + 110] = False  # scans without an estimate
    est = write_tum(tmp_path / "est.tum", t[keep], p[keep])
    theirs = _tum_scorer(est, refdir, relations)
    t2, p2 = read_tum(est)
    ours = scoring.score(t2, p2, ref, relations=scoring.read_relations(relations))
    assert 0.3 < ours["within"] < 0.95  # a trajectory that tests the rules, not a perfect one
    assert ours["scored"] == theirs["scored"]
    for key in ("within", "median_err", "p95_err", "rot_median", "max_step",
                "max_step_last2_3", "rel_trans_mean", "rel_trans_std", "rel_rot_mean_deg",
                "rel_rot_std_deg"):  # fmt: skip
        assert ours[key] == pytest.approx(theirs[key], rel=1e-9, abs=1e-9), key
    assert ours["rel_n"] == theirs["rel_n"]


def test_scores_agree_with_the_shared_wean_scorer(
    shared_file: Callable[[str], Path], tmp_path: Path
) -> None:
    path = shared_file("cmu_wean_hall/reference/robotdata1.txt")
    tool = find_shared().parent / "tools" / "score_reference.py"
    if not tool.is_file():
        pytest.skip(f"the shared scorer {tool} is missing")
    ref = scoring.read_reference(wean=path)
    t, p = _perturbed(ref, 3)
    est = write_tum(tmp_path / "est.tum", t, p)
    out = subprocess.run(
        [sys.executable, str(tool), str(path), str(est)], capture_output=True, text=True,
        check=True,
    ).stdout  # fmt: skip
    m = re.match(
        r"([\d.]+) of (\d+) scored scans within .*median ([\d.]+) m, p95 ([\d.]+) m; "
        r"largest step between estimates ([\d.]+) m; (\d+) scored scans without",
        out,
    )
    assert m, out
    t2, p2 = read_tum(est)
    ours = scoring.score(t2, p2, ref)
    assert 0.3 < ours["within"] < 0.95
    assert f"{ours['within']:.3f}" == m[1]
    assert ours["scored"] == int(m[2])
    assert f"{ours['median_err']:.3f}" == m[3]
    assert f"{ours['p95_err']:.3f}" == m[4]
    assert f"{ours['max_step']:.2f}" == m[5]
    assert m[6] == "0"


def test_confidently_wrong_counts_converged_scans_far_off() -> None:
    t = np.arange(30, dtype=np.float64)
    truth = np.c_[t * 0.1, np.zeros(30), np.zeros(30)]
    ref = scoring.Reference(t, truth, np.ones(30, dtype=bool))
    est = truth.copy()
    est[10:16, 1] += 2.0  # 6 scans 2 m off
    conv = np.ones(30, dtype=bool)
    conv[10:13] = False  # 3 of them flagged unsure
    s = scoring.score(t, est, ref, converged=conv)
    assert s["confident_wrong"] == pytest.approx(3 / 30)
    assert s["max_step"] == pytest.approx(2.0, abs=0.01)
    # Scored: rows 10..29, of which the 6 off ones are wrong.
    assert s["within"] == pytest.approx(14 / 20)


def test_dask_gives_the_pools_numbers(sim_data: Path, tmp_path: Path) -> None:
    require_module("distributed", "dask")
    suite = _suite(tmp_path / "tiny.yaml", SUITE)
    outs = []
    for name, extra in (
        ("pool", ["--jobs", "2"]),
        ("dask", ["--scheduler", "local", "--jobs", "2"]),
    ):
        out = tmp_path / name
        argv = ["accuracy", str(suite), "--out", str(out), "--data", str(sim_data), "--quick"]
        assert main([*argv, "--no-peer", "--no-figures", "--quiet", *extra]) == 0
        outs.append(json.loads((out / "results.json").read_text()))
    assert "Dask LocalCluster" in outs[1]["where"]
    keys = ("run", "within", "median_err", "p95_err", "max_step", "confident_wrong")
    assert [[r[k] for k in keys] for r in outs[0]["runs"]] == [
        [r[k] for k in keys] for r in outs[1]["runs"]
    ]


def test_the_peers_parameters_from_the_suite(tmp_path: Path) -> None:
    require_module("amcl", "bench")
    body = (
        "amcl_peer: {z_hit: 0.8, z_rand: 0.05}\n"
        "logs: [{name: a, log: a, map: m, reference: {wean: r}}]\n"
    )
    suite = accuracy.load_suite(_suite(tmp_path / "s.yaml", body), data=str(tmp_path))
    peer = suite.runs[-1]
    assert (peer.kind, peer.init, peer.name) == ("amcl", "known", "a/amcl/known")
    assert peer.config == "nav2, z_hit=0.8, z_rand=0.05"
    assert dict(peer.overrides) == {"z_hit": 0.8, "z_rand": 0.05}
    none = accuracy.load_suite(_suite(tmp_path / "s.yaml", body), data=str(tmp_path), peer=False)
    assert [r.kind for r in none.runs] == ["sievemcl"]
