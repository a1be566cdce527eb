"""Property-based fuzzing of every reader and of LaserScan, Config and Localizer.update
(issue 15): a valid result or a SievemclError, a finite estimate, never another exception, a
crash or a hang. The targets, their seeds (the real files of the shared data) and the mutations
are in ``tests/fuzz_targets.py``; ``make fuzz`` runs the same targets for longer, coverage-guided.

Sizing: the suite's budget is about a minute for all of these on the 2 shared cores. An example
costs 1-7 ms of CPU here (a parse of a trimmed seed plus, for a valid result, a 50-100-particle
localizer on a 40 × 30 map; the bag's first read builds rosbags' type store, ~0.3 s, once), so
the file targets get 600-1000 examples and the structured ones 2000 (``EXAMPLES``): 23.5 s of
CPU time in all (user + system, measured 2026-12-15), which was 132 s of wall time with the
machine at a load average of 11 (a soak, a fuzz run and four other agents beside it), and
about 30 s on quiet cores. The examples are derandomized (the same inputs every run: a failing
CI run is reproducible, and the suite stays deterministic); ``make fuzz`` explores new inputs.
``deadline`` is 10 s a call: a generous multiple of the slowest example, so that a loaded
machine never trips it and only a hang does (a hang inside native code is ended by
``fuzz_targets.deadline``'s faulthandler watchdog instead of blocking the suite).
"""

from __future__ import annotations

from datetime import timedelta

import pytest

from conftest import find_shared, require_module

hypothesis = require_module("hypothesis", "test")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import fuzz_targets  # noqa: E402

#: Examples per target (see the module docstring for the sizing).
EXAMPLES = {
    "carmen": 1000,
    "wean_log": 1000,
    "wean_map": 800,
    "read_log": 600,
    "map_yaml": 800,
    "map_pgm": 600,
    "map_png": 600,
    "bag": 600,
    "tum": 1000,
    "params": 600,
    "world": 400,
    "config": 2000,
    "laser_scan": 2000,
    "localizer": 2000,
}

#: Targets whose seeds are made from the shared data (the others need none).
NEEDS_SHARED = {"carmen", "wean_log", "wean_map", "read_log", "map_yaml", "map_pgm", "map_png"}
NEEDS_SHARED |= {"bag", "tum"}


def test_every_target_has_a_budget() -> None:
    assert set(EXAMPLES) == set(fuzz_targets.TARGETS)


@pytest.mark.parametrize("name", sorted(fuzz_targets.TARGETS))
def test_fuzz(name: str) -> None:
    target = fuzz_targets.TARGETS[name]
    if name in NEEDS_SHARED:
        fuzz_targets.seeds_of(target, find_shared())
    if name == "bag":
        require_module("rosbags", "bag")

    @settings(
        max_examples=EXAMPLES[name],
        deadline=timedelta(seconds=10),
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(st.binary(min_size=0, max_size=200))
    def check(data: bytes) -> None:
        target.run(fuzz_targets.mutated_input(target, data))

    check()


@pytest.mark.parametrize("name", sorted(fuzz_targets.TARGETS))
def test_seeds_are_valid_inputs(name: str) -> None:
    """The unmutated seeds pass (so a mutation test that fails found a real break), and the
    file readers accept them: the seeds are the real files, not junk."""
    target = fuzz_targets.TARGETS[name]
    if name in NEEDS_SHARED:
        find_shared()
    if name == "bag":
        require_module("rosbags", "bag")
    for seed in fuzz_targets.seeds_of(target, find_shared() if name in NEEDS_SHARED else None):
        fuzz_targets.reset_outcomes()
        target.run(seed)
        if target.run_file is not None:
            assert fuzz_targets.OUTCOMES[0] is None, (
                f"the reader refused its seed: {fuzz_targets.OUTCOMES[0]}"
            )
            assert all(o is None for o in fuzz_targets.OUTCOMES), fuzz_targets.OUTCOMES
