"""Property-based fuzzing of every reader and of LaserScan, Config and Localizer.update
(issue 15): a valid result or a SievemclError, a finite estimate, never another exception, a
crash or a hang. The targets, their seeds (the real files of the shared data) and the mutations
are in ``tests/fuzz_targets.py``; ``make fuzz`` runs the same targets for longer, coverage-guided.

Sizing: the suite's budget is about a minute for all of these on the 2 shared cores. An example
costs 1-7 ms of CPU here (a parse of a trimmed seed plus, for a valid result, a 50-100-particle
localizer on a 40 × 30 map; the bag's first read builds rosbags' type store, ~0.3 s, once), so
the file targets get 600-1000 examples (the world files 400, the ROS 2 bags 300: each example
writes and opens a bag folder) and the structured ones 2000 (``EXAMPLES``): 37 s of CPU time
in all, issue 28's cases and the seed checks included (user + system, measured 2026-12-25),
which was 93 s of wall time with the machine at a load average of 4-9 (other agents building
and testing beside it). The examples are derandomized (the same inputs every run: a failing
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
    "bag2": 300,
    "tum": 1000,
    "params": 600,
    "world": 400,
    "config": 2000,
    "laser_scan": 2000,
    "localizer": 2000,
}

#: Targets whose seeds are made from the shared data (the others need none).
NEEDS_SHARED = {"carmen", "wean_log", "wean_map", "read_log", "map_yaml", "map_pgm", "map_png"}
NEEDS_SHARED |= {"bag", "bag2", "tum"}


def test_every_target_has_a_budget() -> None:
    assert set(EXAMPLES) == set(fuzz_targets.TARGETS)


@pytest.mark.parametrize("name", sorted(fuzz_targets.TARGETS))
def test_fuzz(name: str) -> None:
    target = fuzz_targets.TARGETS[name]
    if name in NEEDS_SHARED:
        fuzz_targets.seeds_of(target, find_shared())
    if name in ("bag", "bag2"):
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
    if name in ("bag", "bag2"):
        require_module("rosbags", "bag")
    shared = find_shared() if name in NEEDS_SHARED else None
    for seed in fuzz_targets.valid_seeds_of(target, shared):
        fuzz_targets.reset_outcomes()
        target.run(seed)
        if target.run_file is not None:
            assert fuzz_targets.OUTCOMES[0] is None, (
                f"the reader refused its seed: {fuzz_targets.OUTCOMES[0]}"
            )
            assert all(o is None for o in fuzz_targets.OUTCOMES), fuzz_targets.OUTCOMES


@pytest.mark.parametrize("name", sorted(n for n, t in fuzz_targets.TARGETS.items() if t.cases))
def test_issue_28_cases(name: str) -> None:
    """Issue 28's cases keep the property, and each is read or refused as it must be: the
    readers refuse a key twice, another node's parameters, a map image that is a device or a
    directory, a corrupt gzip tail, scan angles that disagree with angle_max and a NaN scan
    geometry; they read a byte-order mark's first record, a hole in the odometry (dropping the
    scans inside) and times of 1e300 s."""
    target = fuzz_targets.TARGETS[name]
    if name in ("bag", "bag2"):
        require_module("rosbags", "bag")
    if name == "map_yaml":
        find_shared()  # the image the YAML names
    cases = fuzz_targets.cases_of(target)
    assert cases
    for k, (data, refused) in enumerate(cases):
        fuzz_targets.reset_outcomes()
        target.run(data)
        first = fuzz_targets.OUTCOMES[0]
        assert (first is not None) == refused, (k, first)


def test_issue_28_cases_seed_every_file_reader() -> None:
    """The cases are in the corpus of every file reader's target, beside the real files: the
    corpus the mutations here start from, and the one ``make fuzz`` (tools/fuzz.py) writes
    for libFuzzer. Maps, parameter files, CARMEN and Wean Hall logs and maps, ROS 1 and ROS 2
    bags, TUM trajectories and world files."""
    require_module("rosbags", "bag")
    shared = find_shared()
    want = {"carmen", "wean_log", "wean_map", "read_log", "map_yaml", "bag", "bag2", "tum"}
    want |= {"params", "world"}
    have = {n for n, t in fuzz_targets.TARGETS.items() if t.cases}
    assert want <= have, want - have
    for name in sorted(have):
        target = fuzz_targets.TARGETS[name]
        corpus = fuzz_targets.seeds_of(target, shared if name in NEEDS_SHARED else None)
        cases = fuzz_targets.cases_of(target)
        assert all(data in corpus for data, _ in cases), name
        assert len(corpus) > len(cases), name  # and the real files
