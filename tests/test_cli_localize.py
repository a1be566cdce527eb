"""``sievemcl localize``: a CARMEN log written here from exact ray casts in a hand-made room is
tracked from a given initial pose, the trajectory file is right, bad input exits 2 with one line;
and a short run on the real Wean Hall data (shared data)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import require_module, walled_grid
from sievemcl.cli import main
from sievemcl.io import read_tum, sniff_format


def room() -> sievemcl.OccupancyGrid:
    """10 m × 8 m at 0.1 m: border walls and two boxes of different size (no symmetry)."""
    return walled_grid((80, 100), 0.1, np.s_[50:60, 20:26], np.s_[20:24, 60:75])


def truth_path() -> np.ndarray:
    """(T, 3) poses a differential drive can drive: 3 m along an arc of radius 2 m from
    (2, 3.5) heading +x (sideways motion would make the diff model's rotation noise huge)."""
    s = np.linspace(0.0, 3.0, 61)
    return np.column_stack([2.0 + 2.0 * np.sin(s / 2), 3.5 + 2.0 * (1 - np.cos(s / 2)), s / 2])


def write_carmen(path: Path, grid: sievemcl.OccupancyGrid, poses: np.ndarray) -> None:
    """FLASER lines with exact ranges (181 beams over 180°, CARMEN's convention) and the true
    pose as odometry, 0.1 s apart."""
    angles = -math.pi / 2 + np.arange(181) * (math.pi / 180)
    ranges = sievemcl.RayCaster(grid, "exact", max_range=20.0).cast(poses, angles)
    lines = ["# CARMEN Logfile", "PARAM robot_frontlaser_offset 0.0 nohost 0.0"]
    for i, (p, r) in enumerate(zip(poses, ranges, strict=True)):
        t = 0.1 * i
        fields = " ".join(f"{v:.4f}" for v in r)
        pose = " ".join(f"{v:.6f}" for v in p)
        lines.append(f"FLASER 181 {fields} {pose} {pose} {t:.3f} host {t:.3f}")
    path.write_text("\n".join(lines) + "\n")


def room_run(tmp_path: Path, poses: np.ndarray | None = None) -> Path:
    """Writes the room's map, ``room.yaml``, and a CARMEN log of it driven along ``poses``
    (default: :func:`truth_path`), ``run.log``, into ``tmp_path``; returns the log."""
    grid = room()
    grid.to_yaml(tmp_path / "room.yaml")
    log = tmp_path / "run.log"
    write_carmen(log, grid, truth_path() if poses is None else poses)
    return log


def test_tracks_a_carmen_log_and_writes_tum(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    poses = truth_path()
    log = room_run(tmp_path, poses)
    assert sniff_format(log) == "carmen"
    out = tmp_path / "est.tum"
    args = ["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--out", str(out)]
    args += ["--pose", "2.0", "3.5", "0.0", "--pose-std", "0.1", "0.05", "--seed", "3"]
    args += ["--set", "max_particles=2000", "--set", "update_min_d=0.05"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "61 scans" in printed and f"trajectory: {out}" in printed
    # The reader's notes, then a one-line summary.
    assert "note: base_from_laser (0.0, 0.0, 0.0) from PARAM robot_frontlaser_offset" in printed
    summary = next(line for line in printed.splitlines() if "converged after" in line)
    assert "median fit" in summary and "scans/s" in summary and "x real time" in summary
    # The CSV beside the trajectory: one row per scan.
    csv = out.with_suffix(".csv")
    assert f"per-scan estimates: {csv}" in printed
    lines = csv.read_text().splitlines()
    assert lines[0] == (
        "time,x,y,yaw,var_x,var_y,var_yaw,converged,particles,fit,"
        "hypotheses,alt_x,alt_y,alt_yaw,alt_weight"
    )
    table = np.genfromtxt(csv, delimiter=",", skip_header=1)
    assert table.shape == (61, 15)
    # One hypothesis, or a second one's weight in [0, 1) and its pose where there is one.
    assert (table[:, 10] >= 1).all() and ((table[:, 14] >= 0) & (table[:, 14] < 1)).all()
    assert (np.isnan(table[:, 11]) == (table[:, 10] == 1)).all()
    times, est = read_tum(out)
    np.testing.assert_allclose(table[:, 0], times, atol=1e-6)
    np.testing.assert_allclose(table[:, 1:4], est, atol=1e-6)
    assert (table[:, 4:7] >= 0).all() and set(np.unique(table[:, 7])) <= {0.0, 1.0}
    assert (table[:, 8] >= 500).all() and ((table[:, 9] >= 0) & (table[:, 9] <= 1)).all()
    # Exact ranges in the right map: every end point on a wall, the filter sure of itself.
    assert np.median(table[:, 9]) > 0.95 and table[-20:, 7].all()
    np.testing.assert_allclose(times, 0.1 * np.arange(61), atol=1e-9)
    # Exact ranges, noiseless odometry: the estimate stays within a few cm of the truth.
    err = np.hypot(*(est[:, :2] - poses[:, :2]).T)
    assert err.max() < 0.15, err.max()
    assert err[-20:].mean() < 0.06, err[-20:].mean()
    yaw_err = np.abs(np.angle(np.exp(1j * (est[:, 2] - poses[:, 2]))))
    assert yaw_err[-20:].max() < 0.05


def test_same_seed_same_trajectory(tmp_path: Path) -> None:
    log = room_run(tmp_path)
    outs = []
    for k in range(2):
        out = tmp_path / f"est{k}.tum"
        args = ["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--out", str(out)]
        args += ["--seed", "5", "--set", "max_particles=3000", "--quiet"]
        assert main(args) == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


def test_scans_that_do_not_fit_the_map_end_with_a_warning_and_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    grid = room()
    log = tmp_path / "run.log"
    write_carmen(log, grid, truth_path())
    # The wrong map: a 20 m square hall of pillars 1.5 m apart, no wall a scan could lie along.
    other = np.zeros((200, 200), dtype=np.int8)
    other[5::15, 5::15] = 100
    sievemcl.OccupancyGrid(other, 0.1).to_yaml(tmp_path / "hall.yaml")
    out = tmp_path / "est.tum"
    args = ["localize", str(log), "--map", str(tmp_path / "hall.yaml"), "--out", str(out)]
    args += ["--seed", "1", "--set", "global_particles_per_m2=5", "--quiet"]
    assert main(args) == 1
    captured = capsys.readouterr()
    assert "warning: the scans do not fit the map: median fit 0." in captured.err
    assert out.exists() and out.with_suffix(".csv").exists()  # the results are still written


def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = room_run(tmp_path, truth_path()[:5])
    junk = tmp_path / "junk.log"
    junk.write_text("hello world\n")
    cases = [
        (["localize", str(log)], "no map"),
        (["localize", str(junk), "--map", str(tmp_path / "room.yaml")], "not a CARMEN log"),
        (["localize", str(log), "--map", str(tmp_path / "room.png")], "expected a map_server"),
        (["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--set", "x"], "KEY=VALUE"),
        (
            ["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--set", "alpha1=-1"],
            "alpha1",
        ),
        (["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--first", "0"], "--first"),
        (["localize", str(tmp_path / "missing.log"), "--map", "m.yaml"], "missing.log"),
    ]
    for args, pattern in cases:
        assert main([*args, "--out", str(tmp_path / "x.tum")]) == 2, args
        err = capsys.readouterr().err.strip()
        assert err.startswith("sievemcl: error:") and pattern in err, (args, err)
        assert len(err.splitlines()) == 1
    assert not (tmp_path / "x.tum").exists()


def test_wean_hall_real_log(shared_file: Callable[[str], Path], tmp_path: Path) -> None:
    log, grid = (
        shared_file("cmu_wean_hall/robotdata1.log.gz"),
        shared_file("cmu_wean_hall/wean.dat.gz"),
    )
    out = tmp_path / "wean.tum"
    args = ["localize", str(log), "--map", str(grid)]
    # Global localization takes this log's first 20-30 s (about 100 scans): over 200 scans the
    # median fit is that of a localized robot, and no warning makes the exit status 1.
    args += ["--first", "200", "--set", "max_particles=5000", "--seed", "1", "--out", str(out)]
    assert main([*args, "--quiet"]) == 0
    times, est = read_tum(out)
    assert len(times) == 200 and np.isfinite(est).all()


def test_localizes_a_ros2_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    require_module("rosbags", "bag")
    from sievemcl.io.rosbag2 import DEFAULT_START_TIME, write_bag

    sim = sievemcl.sim.simulate("paper-static", path="figure8", duration=5.0, seed=1)
    bag = write_bag(sim, tmp_path / "bag")
    sim.map.to_yaml(tmp_path / "map.yaml")
    assert sniff_format(bag) == "bag"  # a folder with metadata.yaml
    (tmp_path / "x.bag").write_bytes(b"#ROSBAG V2.0\n")
    assert sniff_format(tmp_path / "x.bag") == "bag"  # by name; read_bag judges the contents
    out = tmp_path / "est.tum"
    x, y, yaw = (str(float(v)) for v in sim.true_poses[0])
    args = ["localize", str(bag), "--map", str(tmp_path / "map.yaml"), "--out", str(out)]
    args += ["--pose", x, y, yaw, "--pose-std", "0.1", "0.05", "--seed", "1"]
    args += ["--set", "update_min_d=0.05", "--set", "update_min_a=0.05"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert f"{len(sim.times)} scans" in printed
    # The default likelihood field says how deep it measured the map's surfaces: on the
    # simulator's raster (a cell is occupied when its centre is inside), within half a cell
    # of the faces.
    band = re.search(r"likelihood field: the map's surfaces lie ([0-9.]+) m behind", printed)
    assert band is not None, printed
    assert float(band.group(1)) <= 0.5 * sim.map.resolution
    times, est = read_tum(out)
    # The bag's absolute stamps (the writer's start time + sim time).
    np.testing.assert_allclose(times, DEFAULT_START_TIME + sim.times, rtol=0, atol=1e-5)
    err = np.hypot(*(est[:, :2] - sim.true_poses[:, :2]).T)
    assert err[-1] < 0.3, err[-1]
    assert main(["localize", str(bag), "--format", "bag", "--first", "3", "--quiet"]) == 2
    assert "no map" in capsys.readouterr().err


def test_truth_from_a_tum_file_plot_and_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--truth FILE.tum (associated by time), --plot, --record: the errors after convergence are
    printed and agree with the written trajectory; the picture and the MCAP file are there."""
    require_module("matplotlib", "plot")
    require_module("mcap", "viz")
    from mcap.reader import make_reader

    from sievemcl.io import write_tum

    poses = truth_path()
    log = room_run(tmp_path, poses)
    # The reference 4 ms off the scans' times: within the default 0.02 s.
    write_tum(tmp_path / "ref.tum", 0.1 * np.arange(len(poses)) + 0.004, poses)
    out, png, mcap = tmp_path / "est.tum", tmp_path / "run.png", tmp_path / "run.mcap"
    args = ["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--out", str(out)]
    args += ["--pose", "2.0", "3.5", "0.0", "--pose-std", "0.1", "0.05", "--seed", "3"]
    args += ["--truth", str(tmp_path / "ref.tum"), "--plot", str(png), "--record", str(mcap)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    line = next(x for x in printed.splitlines() if "against the ground truth (61 scans)" in x)
    _, est = read_tum(out)
    err = np.hypot(*(est[:, :2] - poses[:, :2]).T)
    assert f"translation {err.mean():.3f} m mean" in line
    assert "after convergence (" in printed
    assert f"plot: {png}" in printed and f"recording: {mcap}" in printed
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with mcap.open("rb") as f:
        topics = [ch.topic for _, ch, _ in make_reader(f).iter_messages()]
    assert topics.count("/scan") == 61 and topics.count("/truth") == 61 and "/map" in topics
    # Too strict a tolerance: nothing pairs, a clear error naming the option.
    args2 = args[:6] + ["--truth", str(tmp_path / "ref.tum"), "--truth-max-diff", "0.001"]
    assert main(args2) == 2
    assert "no pose within 0.001 s of a scan" in capsys.readouterr().err


def test_truth_options_on_the_wrong_log_are_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = room_run(tmp_path)
    base = ["localize", str(log), "--map", str(tmp_path / "room.yaml")]
    base += ["--out", str(tmp_path / "e.tum")]
    assert main([*base, "--truth-topic", "/ground_truth"]) == 2
    assert "--truth-topic" in capsys.readouterr().err
    assert main([*base, "--truth", str(tmp_path / "missing.tum")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_simulated_bag_with_its_truth_topic(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The simulator's bag and /ground_truth, as issue 13 asked: the summary has the errors."""
    require_module("rosbags", "bags")
    assert main(["simulate", "paper-static", "--duration", "8", "--out", str(tmp_path / "s")]) == 0
    args = ["localize", str(tmp_path / "s" / "bag"), "--map", str(tmp_path / "s" / "map.yaml")]
    args += ["--truth-topic", "/ground_truth", "--out", str(tmp_path / "e.tum"), "--seed", "1"]
    args += ["--set", "likelihood_field_distance=surface"]
    capsys.readouterr()
    main(args)
    printed = capsys.readouterr().out
    assert "against the ground truth (81 scans)" in printed, printed


def test_prepare_builds_the_caster_before_the_first_scan() -> None:
    """The beam model's table is built by `localize` before the first scan (under a progress
    bar on a terminal when it takes over a second); a failing build raises on the caller."""
    from sievemcl.cli.localize import _prepare

    loc = sievemcl.Localizer(room(), sievemcl.Config(laser_model_type="beam"))
    assert loc.raycaster is None
    _prepare(loc, 8.0, quiet=True)
    assert loc.raycaster is not None and loc.raycaster_choice is not None
    with pytest.raises(sievemcl.SievemclError, match="range"):
        _prepare(sievemcl.Localizer(room(), sievemcl.Config(laser_model_type="beam")), -1.0, True)
