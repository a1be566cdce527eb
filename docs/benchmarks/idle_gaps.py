"""The likelihood field's full update when the filter idles between scans, as on a robot.

    python docs/benchmarks/idle_gaps.py [UPDATES] [--busy]

criterion's `update_lf_5000x60` and `sievemcl bench` time updates that follow each other at
once (a log replayed as fast as it goes). A robot's scans come every 25-100 ms, and between them
the filter's helper threads spin for `SPIN` (200 µs), then sleep, and the cores may idle. This
runs the tracking walk of `update_lf_5000x60` (the paper's world, the figure-8, 5000 particles ×
60 beams, the likelihood field, recovery off, no update gate) for UPDATES updates (default 300)
with a pause of 0, 1, 10, 50 and 100 ms before each, with `threads: 1`, `threads: 2` and the
default (`threads: 0`, measured update by update: `crates/sievemcl/src/filter/threads.rs`),
the localizers taking turns update by update, and prints the median and the 99th percentile
wall time per update (the pause not counted), and the default's against one thread's.
`--busy`: with another process spinning all along (a neighbour on one core).
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from sievemcl import Config, Localizer
from sievemcl.bench import machine_line
from sievemcl.sim import simulate

GAPS_MS = (0.0, 1.0, 10.0, 50.0, 100.0)
SIDES = (1, 2, 0)


def localizer(log, threads: int) -> Localizer:
    cfg = Config(
        laser_model_type="likelihood_field", beam_selection="stride", max_beams=60,
        min_particles=5000, max_particles=5000, update_min_d=0.0, update_min_a=0.0,
        recovery_alpha_slow=0.0, recovery_alpha_fast=0.0, threads=threads, seed=1,
    )  # fmt: skip
    loc = Localizer(log.map, cfg)
    loc.init_pose(tuple(log.true_poses[0]), np.diag([0.01, 0.01, 0.01]))
    loc.update(tuple(log.true_poses[0]), log.scan(0))
    return loc


def main() -> int:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    updates = int(args[0]) if args else 300
    busy = "--busy" in sys.argv
    log = simulate("paper-static", "figure8", duration=20.0, seed=1, laser_fov=2 * np.pi)
    n = len(log)
    scans = [log.scan(i) for i in range(n)]
    spinner = None
    if busy:
        spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    print(machine_line() + (" — another process spinning all along" if busy else ""))
    print("| pause before each update | 1 thread, median / p99 ms | 2 threads, median / p99 ms "
          "| default, median / p99 ms | default against 1 thread (median, p99) |")  # fmt: skip
    print("|---|---|---|---|---|")
    try:
        for gap in GAPS_MS:
            locs = [localizer(log, t) for t in SIDES]
            ms: list[list[float]] = [[] for _ in SIDES]
            for k in range(1, updates + 1):
                # Back and forth along the log, as criterion's walk.
                j = k % (2 * (n - 1))
                i = j if j < n else 2 * (n - 1) - j
                for side in np.roll(np.arange(len(SIDES)), k):
                    if gap > 0:
                        time.sleep(gap / 1e3)
                    t = time.perf_counter()
                    locs[side].update(tuple(log.true_poses[i]), scans[i])
                    ms[side].append((time.perf_counter() - t) * 1e3)
            med = [float(np.median(m)) for m in ms]
            p99 = [float(np.percentile(m, 99)) for m in ms]
            cells = " | ".join(f"{a:.2f} / {b:.2f}" for a, b in zip(med, p99, strict=True))
            print(f"| {gap:g} ms | {cells} | {med[2] / med[0]:.2f}, {p99[2] / p99[0]:.2f} |")
    finally:
        if spinner is not None:
            spinner.kill()
    return 0


if __name__ == "__main__":
    sys.exit(main())
