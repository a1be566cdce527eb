"""``sievemcl bench``: the scenario both sides get, and the command end to end (small)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import require_module
from sievemcl.bench import CROP_CELLS, CROP_SIDE, make_scenario, synthetic_campus, synthetic_room
from sievemcl.cli import main


def test_the_scenario_is_a_collision_free_walk_with_exact_scans() -> None:
    g = synthetic_room()
    a = make_scenario("room", g, beams=90, updates=12, step=0.3, seed=4)
    b = make_scenario("room", g, beams=90, updates=12, step=0.3, seed=4)
    assert np.array_equal(a.ranges, b.ranges)  # seeded
    assert a.poses.shape == (13, 3) and a.ranges.shape == (13, 90)
    steps = np.hypot(*np.diff(a.poses[:, :2], axis=0).T)
    # Every update moves 0.3 m (or turns in place where blocked): no update gate skips it.
    assert np.all((np.abs(steps - 0.3) < 1e-9) | (steps < 1e-12))
    assert (steps > 0).sum() >= 10
    # In free space, with ranges no longer than the sensor's.
    for x, y, _ in a.poses:
        c, r = g.world_to_cell(x, y)
        assert np.asarray(g.data)[r, c] == 0
    assert a.ranges.max() <= a.range_max and a.ranges.min() > 0
    assert math.isclose(a.angles[1] - a.angles[0], 2 * math.pi / 90)


def test_a_campus_is_walked_in_a_window_of_it() -> None:
    # `--map big`'s plan at a size just over the crop threshold: rooms, walls, doors, boxes; the
    # walk stays in one CROP_SIDE² window (no distance transform of the whole map).
    g = synthetic_campus(2500, 6500)
    assert g.width * g.height > CROP_CELLS
    data = np.asarray(g.data)
    assert {-1, 0, 100} <= set(np.unique(data).tolist())
    assert 0.5 < float(np.mean(data == 0)) < 0.95
    sc = make_scenario("big", g, beams=60, updates=15, seed=3)
    cells = np.array([g.world_to_cell(x, y) for x, y, _ in sc.poses])
    assert np.all(data[cells[:, 1], cells[:, 0]] == 0)
    assert np.ptp(cells, axis=0).max() < CROP_SIDE
    assert sc.ranges.shape == (16, 60) and 0 < sc.ranges.min() and sc.ranges.max() <= sc.range_max


def test_the_cpu_line_names_the_model_and_its_family(tmp_path: Path) -> None:
    from sievemcl.bench import cpu_model

    info = tmp_path / "cpuinfo"
    block = "vendor_id\t: AuthenticAMD\ncpu family\t: {f}\nmodel\t\t: {m}\nmodel name\t: AMD EPYC\n"
    info.write_text(block.format(f=26, m=2) + "\n" + block.format(f=25, m=17))
    # The first processor's block only.
    assert cpu_model(str(info)) == "AMD EPYC (family 26, model 2)"
    info.write_text("model name\t: Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz\n")
    assert cpu_model(str(info)) == "Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz"
    # No model name (an ARM board's cpuinfo): what the platform says, never empty.
    info.write_text("processor\t: 0\nBogoMIPS\t: 108.00\nCPU part\t: 0xd0c\n")
    assert cpu_model(str(info))
    assert cpu_model(str(tmp_path / "absent"))


def test_bench_runs_end_to_end(capsys: pytest.CaptureFixture[str]) -> None:
    require_module("amcl", "bench")
    args = ["bench", "--quick", "--particles", "150", "--beams", "60", "--lf-particles", "300"]
    assert main([*args, "--no-threads", "--quiet"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| room")]
    assert len(rows) == 2, out
    # The CPU and the instruction set of each kernel, as dispatched on this machine.
    cpu = next(line for line in out.splitlines() if line.startswith("CPU: "))
    isas = ("avx512f", "avx2", "portable")
    for kernel in ("beam model", "likelihood field", "slice maths"):
        assert any(f"{kernel} {isa}" in cpu for isa in isas), cpu
    beam = rows[0].split("|")
    # sievemcl and nav2_amcl both timed on the beam model, their ratio printed.
    assert float(beam[5]) > 0 and float(beam[6]) > 0 and beam[7].strip().endswith("×")


def test_the_thread_speed_up_comes_from_localizers_updated_in_turns(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from sievemcl.bench import PASSES, time_threads, walk

    g = synthetic_room()
    sc = make_scenario("room", g, beams=90, updates=6, seed=2)
    one, two = time_threads(sc, "likelihood_field", 200, 30, 2, passes=1)
    # Every update after the first, timed on both sides.
    assert len(one) == len(two) == 6 and min(one + two) > 0
    one, two = time_threads(sc, "likelihood_field", 200, 30, 2)
    assert len(one) == len(two) == 6 * PASSES
    # Back and forth between neighbouring scans, ending where the walk ends.
    assert walk(4, 3) == [1, 2, 3, 2, 1, 0, 1, 2, 3]
    w = walk(7)
    assert w[-1] == 6 and all(abs(a - b) == 1 for a, b in zip(w, w[1:], strict=False))
    # End to end (no peer needed): the table's speed-up column is a number.
    args = ["bench", "--quick", "--no-peer", "--particles", "150", "--beams", "60"]
    assert main([*args, "--lf-particles", "300", "--quiet"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| room")]
    assert len(rows) == 2
    for row in rows:
        speedup = row.split("|")[8].strip()
        assert speedup.endswith("×") and float(speedup[:-1]) > 0, row
