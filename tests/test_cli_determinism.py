"""The whole command line is deterministic (issue 15): ``sievemcl localize`` run twice with the
same seed, at 1, 2, 3 and 7 threads, in fresh processes, writes byte-identical files (issue 28
found this held at those counts; it is kept so).

Each run happens in its own empty working folder with a relative ``--out``, and every file the
command leaves there is compared, so an output added to ``localize`` later (a CSV, a summary) is
covered without changing this test. Global localization is used: the particle count changes
from update to update (KLD-sampling), resampling and recovery draw random numbers, and the
ray-casting and likelihood loops run in parallel, so every stage that could depend on the
thread count is exercised.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

import sievemcl
from conftest import walled_grid


def run_cli(args: list[str], cwd: Path) -> dict[str, bytes]:
    """Runs ``sievemcl ARGS`` in a new process in ``cwd``; returns every file left there."""
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    proc = subprocess.run(
        [sys.executable, "-m", "sievemcl.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return {p.name: p.read_bytes() for p in sorted(cwd.iterdir()) if p.is_file()}


def runs(tmp_path: Path, args: list[str]) -> list[dict[str, bytes]]:
    """Runs at 1, 2, 3 and 7 threads and again at 1, each in a fresh folder (3 and 7: chunks
    of particles that do not share out evenly, more threads than cores)."""
    out = []
    for threads in (1, 2, 3, 7, 1):
        cwd = tmp_path / f"run{len(out)}_t{threads}"
        cwd.mkdir()
        out.append(run_cli([*args, "--set", f"threads={threads}"], cwd))
    return out


def room_log(tmp_path: Path) -> tuple[Path, Path]:
    """A CARMEN log with noisy ranges in a room with boxes, and the room's map."""
    grid = walled_grid((60, 80), 0.1, np.s_[35:45, 15:22], np.s_[12:18, 50:65])
    grid.to_yaml(tmp_path / "room.yaml")
    # 60 scans over 4 m: long enough for global localization to settle, so that the median
    # fit passes the CLI's poor-fit check (30 scans over 2 m ended in it for seed 7 when the
    # default became the sieve, which evaluates about 40 beams here).
    s = np.linspace(0.0, 4.0, 60)
    poses = np.column_stack([2.0 + s, 3.0 + 0.3 * np.sin(s), 0.3 * np.cos(s)])
    angles = -np.pi / 2 + np.arange(181) * (np.pi / 180)
    ranges = sievemcl.RayCaster(grid, "exact", max_range=20.0).cast(poses, angles)
    ranges = ranges + np.random.default_rng(4).normal(0.0, 0.02, ranges.shape)
    lines = []
    for i, (p, r) in enumerate(zip(poses, ranges, strict=True)):
        pose = " ".join(f"{v:.6f}" for v in p)
        fields = " ".join(f"{v:.4f}" for v in r)
        lines.append(f"FLASER 181 {fields} {pose} {pose} {0.1 * i:.3f} host {0.1 * i:.3f}")
    log = tmp_path / "room.log"
    log.write_text("\n".join(lines) + "\n")
    return log, tmp_path / "room.yaml"


def check_identical(results: list[dict[str, bytes]]) -> None:
    names = set(results[0])
    assert "trajectory.tum" in names
    for k, r in enumerate(results[1:], start=1):
        assert set(r) == names, (k, set(r) ^ names)
        for name in names:
            assert r[name] == results[0][name], f"{name} differs between run 0 and run {k}"


def test_localize_is_byte_identical_at_any_thread_count(tmp_path: Path) -> None:
    log, grid = room_log(tmp_path)
    args = ["localize", str(log), "--map", str(grid), "--seed", "7", "--quiet"]
    args += ["--set", "max_particles=4000", "--set", "update_min_d=0.05"]
    check_identical(runs(tmp_path, args))


def test_localize_on_real_data_is_byte_identical(
    shared_file: Callable[[str], Path], tmp_path: Path
) -> None:
    """The Wean Hall log on its map (global localization in a building, 120 scans: long enough
    for the scans to fit the map; 40 end in the poor-fit warning, exit 1)."""
    log = shared_file("cmu_wean_hall/robotdata1.log.gz")
    grid = shared_file("cmu_wean_hall/wean.dat.gz")
    args = ["localize", str(log), "--map", str(grid), "--first", "120", "--seed", "3", "--quiet"]
    args += ["--set", "max_particles=3000"]
    check_identical(runs(tmp_path, args))
