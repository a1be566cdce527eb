"""``sievemcl localize``'s values in and out: ``--pose`` takes a negative number in any form
Python reads (issue 24, point 6), and the per-scan CSV keeps epoch times to the last bit and
the poses to the TUM file's 9 decimals (issue 24, point 7)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sievemcl.cli import build_parser, main
from sievemcl.io import read_log, read_tum
from test_cli_localize import room, truth_path

#: A CARMEN ipc_timestamp of the MIT CSAIL log: at 1.1e9 s, 9 significant digits are 10 s.
EPOCH = 1134864629.895182


def _carmen_at_epoch(path: Path) -> None:
    """The room's exact scans along :func:`truth_path`, 0.1 s apart from :data:`EPOCH`, the
    stamps written with 6 decimals as CARMEN writes them."""
    import sievemcl

    grid = room()
    poses = truth_path()
    angles = -math.pi / 2 + np.arange(181) * (math.pi / 180)
    ranges = sievemcl.RayCaster(grid, "exact", max_range=20.0).cast(poses, angles)
    lines = ["PARAM robot_frontlaser_offset 0.0 nohost 0.0"]
    for i, (p, r) in enumerate(zip(poses, ranges, strict=True)):
        t = f"{EPOCH + 0.1 * i:.6f}"
        pose = " ".join(f"{v:.6f}" for v in p)
        lines.append(f"FLASER 181 {' '.join(f'{v:.4f}' for v in r)} {pose} {pose} {t} host {t}")
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "text", ["-6.286e-05", "-6.286E-05", "-1e3", "-5.", "-.5", "-0", "-inf", "-1_000.5"]
)
def test_pose_takes_any_negative_number(text: str) -> None:
    args = build_parser().parse_args(["localize", "log", "--pose", text, text, text])
    assert args.pose == [float(text)] * 3
    argv = ["localize", "log", "--pose-std", "1", "2", "--pose", "1", text, "2"]
    args = build_parser().parse_args(argv)
    assert args.pose == [1.0, float(text), 2.0] and args.pose_std == [1.0, 2.0]


def test_pose_still_refuses_options_and_missing_values(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["localize", "log", "--pose", "1", "2", "--quiet"])
    assert "expected 3 arguments" in capsys.readouterr().err


def test_csv_times_round_trip_on_epoch_stamps(tmp_path: Path) -> None:
    grid = room()
    grid.to_yaml(tmp_path / "room.yaml")
    log = tmp_path / "run.log"
    _carmen_at_epoch(log)
    out = tmp_path / "est.tum"
    args = ["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--out", str(out)]
    args += ["--pose", "2.0", "3.5", "-6.286e-05", "--pose-std", "0.1", "0.05", "--seed", "3"]
    args += ["--set", "update_min_d=0.05", "--quiet"]
    assert main(args) == 0
    rows = out.with_suffix(".csv").read_text().splitlines()[1:]
    times = np.array([float(r.split(",")[0]) for r in rows])
    want = read_log(log).times
    assert len(set(times)) == len(times) == 61  # 9 significant digits gave 7 distinct times
    np.testing.assert_array_equal(times, want)  # to the last bit
    tum_t, tum_p = read_tum(out)
    np.testing.assert_array_equal(tum_t, want)  # the TUM file's 9 decimals keep them too
    table = np.array([[float(v) for v in r.split(",")] for r in rows])
    # x, y, yaw as the TUM file writes them (9 decimals); the variances to 9 digits.
    np.testing.assert_allclose(table[:, 1:4], tum_p, rtol=0, atol=1e-9)
    assert (table[:, 4:7] > 0).all()
    cells = rows[0].split(",")
    assert all(len(c.split(".")[1].rstrip("0") or "0") <= 9 for c in cells[1:4])
