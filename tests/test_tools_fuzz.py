"""``make fuzz`` (tools/fuzz.py) cannot rot: a short run of its fallback engine writes the report
with cases per second, and a failing target is recorded (type, line, first input) without
stopping the run."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import fuzz_targets

FUZZ = Path(__file__).resolve().parents[1] / "tools" / "fuzz.py"


def fuzz_module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("fuzz_tool", FUZZ)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_short_run_reports_cases_per_second(tmp_path: Path) -> None:
    args = [sys.executable, str(FUZZ), "--seconds", "2", "--targets", "config,laser_scan"]
    args += ["--engine", "random", "--out", str(tmp_path)]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads((tmp_path / "report.json").read_text())
    assert [r["target"] for r in report] == ["config", "laser_scan"]
    assert all(r["runs"] > 10 and r["cases_per_s"] > 5 and r["findings"] == {} for r in report)
    assert "cases" in proc.stdout and "/s" in proc.stdout


def test_a_failure_is_recorded_and_the_run_goes_on(tmp_path: Path) -> None:
    tool = fuzz_module()
    calls = []

    def broken(data: bytes) -> None:
        calls.append(data)
        if len(data) % 2:
            raise KeyError("a stray exception")

    name = "broken_for_test"
    fuzz_targets.TARGETS[name] = fuzz_targets.Target(
        name, None, broken, fuzz_targets.seeds_structured, text=False
    )
    try:
        tool.worker(name, 0.5, "random", tmp_path)
    finally:
        del fuzz_targets.TARGETS[name]
    stats = json.loads((tmp_path / "stats" / f"{name}.json").read_text())
    assert stats["runs"] == len(calls) > 10
    (key, found), *rest = stats["findings"].items()
    assert not rest and key.startswith("KeyError at test_tools_fuzz.py:")
    assert 0 < found["count"] < len(calls)
    saved = (tmp_path / "findings" / name / found["input"]).read_bytes()
    assert len(saved) % 2 == 1
