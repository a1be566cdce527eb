"""``make fuzz``: the fuzz targets of the test suite (``tests/fuzz_targets.py``) for a long run.

Each target runs in its own process for ``--seconds`` (default 60):

- ``--engine atheris`` (the default where ``atheris`` imports: ``pip install atheris``, or the
  ``fuzz`` extra): coverage-guided, libFuzzer's mutator on the real files of the shared data
  and issue 28's cases (``fuzz_targets.seeds_of``: the starting corpus, kept under
  ``fuzz-out/corpus/<target>``), with
  sievemcl's Python code, PyYAML, Pillow's Python layer and rosbags instrumented for coverage.
  The Rust core is not instrumented (no sanitizer build on the stable toolchain), so inside it
  the search is blind, but every input still runs through it.
- ``--engine random`` (the fallback): the suite's own mutations (``fuzz_targets.mutate``) driven
  by random bytes, without coverage feedback.

A failure does not stop the run: each distinct one (exception type and the line it came from)
is counted, its first input saved under ``fuzz-out/findings/<target>/`` (replay it with
``fuzz_targets.TARGETS[target].run(bytes)``), and the run goes on.
Hangs: the random engine uses the suite's ``deadline`` guard; under atheris libFuzzer's own
``-timeout`` (30 s) ends the target on a hang (the guard's SIGALRM would clash with it).

At the end a table gives, per target, the executions, the cases per second, libFuzzer's
coverage counters (atheris) and the failures; it is also written to ``fuzz-out/report.json``.
Exit status 1 when anything was found.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))


def _have_atheris() -> bool:
    try:
        import atheris  # noqa: F401
    except ImportError:
        return False
    return True


class Findings:
    """Distinct failures of one target: ``(type, file:line)`` → count, first message, input."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.seen: dict[str, dict[str, Any]] = {}
        self.runs = 0

    def record(self, exc: BaseException, data: bytes) -> None:
        tb = traceback.extract_tb(exc.__traceback__)
        where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"
        key = f"{type(exc).__name__} at {where}"
        entry = self.seen.get(key)
        if entry is None:
            self.folder.mkdir(parents=True, exist_ok=True)
            name = hashlib.sha1(data).hexdigest()[:12]
            (self.folder / f"{name}.bin").write_bytes(data)
            tb_text = "".join(traceback.format_tb(exc.__traceback__))[-3000:]
            entry = {"count": 0, "message": str(exc)[:500], "input": f"{name}.bin",
                     "traceback": tb_text}  # fmt: skip
            self.seen[key] = entry
            print(f"  found: {key}: {entry['message'][:200]}", file=sys.stderr, flush=True)
        entry["count"] += 1


def worker(name: str, seconds: float, engine: str, out: Path) -> None:
    """Fuzzes one target in this process; writes ``out/stats/<name>.json``."""
    findings = Findings(out / "findings" / name)
    stats_path = out / "stats" / f"{name}.json"
    stats_path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def save(extra: dict[str, Any] | None = None) -> None:
        elapsed = time.perf_counter() - t0
        stats = {
            "target": name,
            "engine": engine,
            "runs": findings.runs,
            "seconds": elapsed,
            "cases_per_s": findings.runs / elapsed if elapsed > 0 else 0.0,
            "findings": findings.seen,
            **(extra or {}),
        }
        stats_path.write_text(json.dumps(stats, indent=1))

    if engine == "atheris":
        import atheris

        os.environ["SIEVEMCL_FUZZ_DEADLINE"] = "0"  # libFuzzer's -timeout owns SIGALRM
        with atheris.instrument_imports(
            include=["sievemcl", "yaml", "PIL", "rosbags", "fuzz_targets"]
        ):
            import fuzz_targets
        target = fuzz_targets.TARGETS[name]
        corpus = out / "corpus" / name
        corpus.mkdir(parents=True, exist_ok=True)
        for k, seed in enumerate(fuzz_targets.seeds_of(target)):
            (corpus / f"seed{k}").write_bytes(seed)
        # Time-based saving: libFuzzer ends the process with exit() after max_total_time.
        last = [time.perf_counter()]

        def one(data: bytes) -> None:
            findings.runs += 1
            try:
                target.run(data)
            except Exception as exc:  # noqa: BLE001 - every failure is recorded, none stops
                findings.record(exc, data)
            if time.perf_counter() - last[0] > 5:
                last[0] = time.perf_counter()
                save()

        import atexit

        atexit.register(save)
        max_len = max(len(s) for s in fuzz_targets.seeds_of(target)) + 4096
        argv = [sys.argv[0], str(corpus), f"-max_total_time={int(seconds)}", "-timeout=30",
                "-rss_limit_mb=6144", f"-max_len={max_len}", "-print_final_stats=1"]  # fmt: skip
        atheris.Setup(argv, one)
        atheris.Fuzz()
        return

    import random

    import fuzz_targets

    target = fuzz_targets.TARGETS[name]
    fuzz_targets.seeds_of(target)
    rng = random.Random(int.from_bytes(os.urandom(8), "little"))
    while time.perf_counter() - t0 < seconds:
        # The input itself (a whole file for file targets) is what is saved: replay it with
        # fuzz_targets.TARGETS[name].run(open(path, "rb").read()), under either engine.
        data = fuzz_targets.mutated_input(target, rng.randbytes(rng.randint(0, 256)))
        findings.runs += 1
        try:
            target.run(data)
        except (Exception, fuzz_targets.Hang) as exc:  # noqa: BLE001 - recorded, none stops
            findings.record(exc, data)
    save()


_LIBFUZZER_STAT = re.compile(r"stat::(\w+):\s+(\d+)")
_COVERAGE = re.compile(r"cov: (\d+) ft: (\d+)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="per target (default 60)")
    ap.add_argument("--targets", default="all", help="comma-separated (default: all)")
    ap.add_argument("--engine", choices=("auto", "atheris", "random"), default="auto")
    ap.add_argument("--out", default="fuzz-out", help="output folder (default fuzz-out)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    out = Path(args.out).resolve()
    engine = args.engine
    if engine == "auto":
        engine = "atheris" if _have_atheris() else "random"
    if args.worker:
        # Before fuzz_targets (and so sievemcl) is imported: atheris instruments on import.
        worker(args.worker, args.seconds, engine, out)
        return 0
    import fuzz_targets

    names = list(fuzz_targets.TARGETS) if args.targets == "all" else args.targets.split(",")
    print(f"fuzz: {len(names)} targets, {args.seconds:g} s each, engine {engine} -> {out}/")
    report = []
    for name in names:
        cmd = [sys.executable, __file__, "--worker", name, "--seconds", str(args.seconds),
               "--engine", engine, "--out", str(out)]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.seconds * 3 + 600)
        stats_path = out / "stats" / f"{name}.json"
        stats: dict[str, Any] = (
            json.loads(stats_path.read_text()) if stats_path.exists() else {"target": name}
        )
        stats["exit_code"] = proc.returncode
        lib = dict(_LIBFUZZER_STAT.findall(proc.stderr))
        if lib:
            stats["libfuzzer"] = {k: int(v) for k, v in lib.items()}
        cov = _COVERAGE.findall(proc.stderr)
        if cov:
            stats["coverage"] = {"cov": int(cov[-1][0]), "ft": int(cov[-1][1])}
        if engine == "atheris" and proc.returncode not in (0,) and not stats.get("findings"):
            # libFuzzer stopped on its own (a timeout, a crash in native code, out of memory).
            tail = proc.stderr.strip().splitlines()[-15:]
            stats.setdefault("findings", {})[f"libFuzzer exit {proc.returncode}"] = {
                "count": 1, "message": "\n".join(tail)}  # fmt: skip
        report.append(stats)
        found = stats.get("findings", {})
        cps = stats.get("cases_per_s", 0.0)
        extra = f", cov {stats['coverage']['cov']}" if "coverage" in stats else ""
        print(
            f"  {name:<11} {stats.get('runs', 0):>8} cases {cps:>8.1f}/s{extra}  "
            f"{sum(f['count'] for f in found.values())} failures, {len(found)} distinct",
            flush=True,
        )
        for key, f in found.items():
            print(f"      {key} (x{f['count']}): {f['message'][:160]}")
    (out / "report.json").write_text(json.dumps(report, indent=1))
    total = sum(len(r.get("findings", {})) for r in report)
    runs = sum(r.get("runs", 0) for r in report)
    print(f"fuzz: {runs} cases in all, {total} distinct failures; {out}/report.json")
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
