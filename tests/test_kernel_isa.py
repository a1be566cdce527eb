"""``SIEVEMCL_MAX_ISA`` caps the instruction set the kernels dispatch to: the same bits on every
path, through the whole filter (the speed of the path another CPU takes, timed here)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from sievemcl.cli import main

#: Runs in a fresh interpreter (the cap is read once per process): the kernels' instruction
#: sets, then 30 updates of a global likelihood-field filter and a beam-model one in the
#: simulator's room, their final particles' bits.
SCRIPT = r"""
import hashlib, json, numpy as np, sievemcl
from sievemcl import _core
from sievemcl.sim import simulate
log = simulate("paper-static", "figure8", duration=3.0, seed=2)
out = {"isas": dict(_core.kernel_isas())}
for model in ("likelihood_field", "beam"):
    loc = sievemcl.Localizer(log.map, sievemcl.Config(laser_model_type=model, seed=4,
                             max_particles=3000, raycast_method="lut"))
    for i in range(len(log)):
        loc.update(tuple(log.odom_poses[i]), log.scan(i))
    out[model] = hashlib.sha256(np.ascontiguousarray(loc.particles).tobytes()).hexdigest()
print(json.dumps(out))
"""


def run_with(cap: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "SIEVEMCL_MAX_ISA"}
    if cap is not None:
        env["SIEVEMCL_MAX_ISA"] = cap
    r = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True,
                       check=True, timeout=600)  # fmt: skip
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_every_path_gives_the_same_bits() -> None:
    native, avx2, portable = run_with(None), run_with("avx2"), run_with("portable")
    assert set(portable["isas"].values()) == {"portable"}
    assert native["isas"]["beam model"] in ("avx512f", "avx2", "portable")
    assert avx2["isas"]["beam model"] != "avx512f"
    for model in ("likelihood_field", "beam"):
        assert native[model] == avx2[model] == portable[model], model


def test_bench_refuses_an_unknown_cap(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SIEVEMCL_MAX_ISA", "avx3")
    assert main(["bench", "--quick", "--no-peer", "--no-threads", "--quiet"]) == 2
