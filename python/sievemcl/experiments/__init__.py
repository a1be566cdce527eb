"""Experiments: running localizers over logs, and the paper's reproduction (:mod:`.paper`)."""

from __future__ import annotations

from sievemcl.experiments.runner import RunResult, run_log

__all__ = ["RunResult", "run_log"]
