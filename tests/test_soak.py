"""``make soak`` cannot rot: its short mode runs for a few seconds and writes the CSV, the plot
and the verdict; and the verdict's two criteria fail where they should (a growing resident set,
a drifting CPU-time p99) and pass a flat run."""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

from conftest import require_module

SOAK = Path(__file__).resolve().parents[1] / "tools" / "soak.py"


def soak_module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("soak", SOAK)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["soak"] = mod  # dataclasses look the module up
    spec.loader.exec_module(mod)
    return mod


def test_the_short_mode_writes_its_outputs(tmp_path: Path) -> None:
    require_module("matplotlib", "plot")
    env = {**os.environ, "SOAK_SECONDS": "4", "SOAK_INTERVAL": "1", "SOAK_OUT": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, str(SOAK)], env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode in (0, 1), proc.stderr
    with open(tmp_path / "soak.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 3
    assert all(float(r["updates"]) > 0 and float(r["rss_mib"]) > 1 for r in rows)
    verdict = json.loads((tmp_path / "soak.json").read_text())
    assert verdict["updates"] > 0 and verdict["ok"] == (proc.returncode == 0)
    assert (tmp_path / "soak.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ("PASS" if verdict["ok"] else "FAIL") in proc.stdout


def test_the_criteria_can_fail() -> None:
    soak = soak_module()
    rng = np.random.default_rng(0)

    def hist(scale: float) -> object:
        h = soak.Histogram()
        h.add(list(rng.lognormal(np.log(scale), 0.3, 20000)))
        return h

    def rows(rss: list[float], probe_late: float = 0.2) -> list[dict[str, float]]:
        # The probe's median is 0.2 ms, or ``probe_late`` in the last fifth (rows 17-20).
        return [
            {"t_s": 10.0 * (i + 1), "rss_mib": v, "probe_cpu_p50_ms": 0.2 if i < 16 else probe_late}
            for i, v in enumerate(rss)
        ]

    flat = rows([50.0] * 20)
    leak = rows([50.0 + 0.5 * i for i in range(20)])
    same, slower = (hist(1.0), hist(1.0)), (hist(1.0), hist(1.3))
    ok = soak.judge(flat, same, same, 25.0, 40000)
    assert ok.memory_ok and ok.latency_ok and abs(ok.normalised_p99_drift) < 0.05
    v = soak.judge(leak, same, same, 25.0, 40000)
    assert not v.memory_ok and v.rss_growth > 0.05
    # The run slows down, the probe (a fresh filter) does not: the run's own drift, a failure.
    v = soak.judge(flat, slower, same, 25.0, 40000)
    assert v.memory_ok and not v.latency_ok and 0.25 < v.normalised_p99_drift < 0.35
    # The machine slows down (the probe by as much): no drift of the localizer's own.
    v = soak.judge(rows([50.0] * 20, probe_late=0.26), slower, same, 25.0, 40000)
    assert v.latency_ok and abs(v.normalised_p99_drift) < 0.05 and v.cpu_p99_drift > 0.25
    # The histogram's quantile is within its 0.2 % bins of numpy's.
    values = rng.lognormal(0.0, 1.0, 50000)
    h = soak.Histogram()
    h.add(list(values))
    assert abs(h.quantile(0.99) / np.percentile(values, 99) - 1) < 0.005
