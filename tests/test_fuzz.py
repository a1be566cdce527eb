"""Property-based fuzzing of every reader and of LaserScan, Config and Localizer.update
(issue 15): a valid result or a SievemclError, a finite estimate, never another exception, a
crash or a hang. The targets, their seeds (the real files of the shared data) and the mutations
are in ``tests/fuzz_targets.py``; ``make fuzz`` runs the same targets for longer, coverage-guided.

Sizing: the suite's budget is about a minute for all of these on the 2 shared cores. An example
costs 2-40 ms here (a parse of a trimmed seed plus, for a valid result, a 50-100-particle
localizer on a 40 × 30 map; the bag's first read builds rosbags' type store, ~0.3 s, once), so
each target gets ``max_examples`` between 40 and 150 (see ``EXAMPLES``), ~35 s in all measured
here. The examples are derandomized (the same inputs every run: a failing CI run is
reproducible, and the suite stays deterministic); ``make fuzz`` explores new inputs.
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
    "carmen": 120,
    "wean_log": 120,
    "wean_map": 80,
    "read_log": 40,
    "map_yaml": 120,
    "map_pgm": 80,
    "map_png": 60,
    "bag": 60,
    "tum": 120,
    "params": 120,
    "config": 150,
    "laser_scan": 150,
    "localizer": 100,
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
        target.run(seed)
