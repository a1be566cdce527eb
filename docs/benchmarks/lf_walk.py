"""The likelihood field's full update on `sievemcl bench`'s walk, for longer, with its accuracy.

    SIEVEMCL_SHARED_DATA=../shared/data python docs/benchmarks/lf_walk.py [UPDATES]

`sievemcl bench` times 20 updates; this runs its scenario (`sievemcl.bench.make_scenario`: a
seeded random walk with 0.3 m steps, exact odometry, exact ranges with σ 0.01 m noise, 360 beams
over 360°, 12 m range) for UPDATES updates (default 200) on the shared real maps, with the
likelihood field at 5000 particles × 60 beams, on 1 and 2 threads, for two configurations:

- `default`: `Config()` but for the counts (amcl's stride of 60 beams), recovery off and no
  update gate, as the bench runs it: amcl's combine rule `ln(1 + Σ p³)`;
- `product`: the same with `combine: product` (Σ ln p, the paper's eqs. 10-13).

It prints, per map and configuration, the median wall time per update (the first update, which
builds the field, left out) and the median, 95th percentile and maximum position error of the
estimate against the true pose. The configurations differ in how far the particle cloud spreads,
and a spread cloud reads the field's table all over the map (cache misses): the time depends on
the accuracy.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sievemcl import Config, Localizer
from sievemcl.bench import Scenario, load_map, make_scenario

MAPS = ("turtlebot3_world", "willow-full-0.05", "warehouse")
CONFIGS = {"default": {}, "product": {"combine": "product"}}


def run(sc: Scenario, extra: dict[str, object], threads: int) -> tuple[float, np.ndarray]:
    cfg = Config(
        laser_model_type="likelihood_field", beam_selection="stride", max_beams=60,
        min_particles=5000, max_particles=5000, update_min_d=0.0, update_min_a=0.0,
        recovery_alpha_slow=0.0, recovery_alpha_fast=0.0, threads=threads, seed=1, **extra,
    )  # fmt: skip
    loc = Localizer(sc.grid, cfg)
    loc.init_pose(tuple(sc.poses[0]), np.diag([0.05**2, 0.05**2, 0.03**2]))
    loc.update(tuple(sc.poses[0]), sc.scan(0))
    scans = [sc.scan(k) for k in range(len(sc.poses))]
    ms, err = [], []
    for k in range(1, len(sc.poses)):
        t = time.perf_counter()
        est = loc.update(tuple(sc.poses[k]), scans[k])
        ms.append((time.perf_counter() - t) * 1e3)
        err.append(float(np.hypot(*(np.asarray(est.pose[:2]) - sc.poses[k][:2]))))
    return float(np.median(ms)), np.asarray(err)


def main() -> int:
    updates = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    head = "| map | config | 1 thread, ms | 2 threads, ms | speed-up | error med. / p95 / max [m] |"
    print(head)
    print("|---|---|---|---|---|---|")
    for name in MAPS:
        _, grid = load_map(name)
        sc = make_scenario(name, grid, updates=updates)
        for label, extra in CONFIGS.items():
            t1, e = run(sc, extra, 1)
            t2, e2 = run(sc, extra, 2)
            assert np.array_equal(e, e2), "results depend on the thread count"
            print(
                f"| {name} | {label} | {t1:.2f} | {t2:.2f} | {t1 / t2:.2f}× "
                f"| {np.median(e):.3f} / {np.percentile(e, 95):.3f} / {e.max():.3f} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
