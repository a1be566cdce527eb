"""The likelihood field's full update when the filter idles between scans, as on a robot.

    python docs/benchmarks/idle_gaps.py [UPDATES]

criterion's `update_lf_5000x60` and `sievemcl bench` time updates that follow each other at
once (a log replayed as fast as it goes). A robot's scans come every 25-100 ms, and between them
the filter's helper threads spin for `SPIN` (200 µs), then sleep, and the cores may idle. This
runs the tracking walk of `update_lf_5000x60` (the paper's world, the figure-8, 5000 particles ×
60 beams, the likelihood field, recovery off, no update gate) for UPDATES updates (default 200)
with a pause of 0, 0.1, 1, 10 and 100 ms before each, on 1 and 2 threads, the two localizers
taking turns pause by pause, and prints the median and 90th percentile wall time per update
(the pause not counted).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sievemcl import Config, Localizer
from sievemcl.sim import simulate

GAPS_MS = (0.0, 0.1, 1.0, 10.0, 100.0)


def localizer(log, threads: int) -> Localizer:
    cfg = Config(
        laser_model_type="likelihood_field", max_beams=60, min_particles=5000,
        max_particles=5000, update_min_d=0.0, update_min_a=0.0, recovery_alpha_slow=0.0,
        recovery_alpha_fast=0.0, threads=threads, seed=1,
    )  # fmt: skip
    loc = Localizer(log.map, cfg)
    loc.init_pose(tuple(log.true_poses[0]), np.diag([0.01, 0.01, 0.01]))
    loc.update(tuple(log.true_poses[0]), log.scan(0))
    return loc


def main() -> int:
    updates = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    log = simulate("paper-static", "figure8", duration=20.0, seed=1, laser_fov=2 * np.pi)
    n = len(log)
    scans = [log.scan(i) for i in range(n)]
    print("| pause before each update | 1 thread, median / p90 ms | 2 threads, median / p90 ms "
          "| speed-up (medians) |")  # fmt: skip
    print("|---|---|---|---|")
    for gap in GAPS_MS:
        locs = [localizer(log, t) for t in (1, 2)]
        ms: tuple[list[float], list[float]] = ([], [])
        for k in range(1, updates + 1):
            # Back and forth along the log, as criterion's walk.
            j = k % (2 * (n - 1))
            i = j if j < n else 2 * (n - 1) - j
            for side in (0, 1) if k % 2 else (1, 0):
                if gap > 0:
                    time.sleep(gap / 1e3)
                t = time.perf_counter()
                locs[side].update(tuple(log.true_poses[i]), scans[i])
                ms[side].append((time.perf_counter() - t) * 1e3)
        one, two = (np.asarray(m) for m in ms)
        m1, m2 = float(np.median(one)), float(np.median(two))
        print(
            f"| {gap:g} ms | {m1:.2f} / {np.percentile(one, 90):.2f} | "
            f"{m2:.2f} / {np.percentile(two, 90):.2f} | {m1 / m2:.2f}× |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
