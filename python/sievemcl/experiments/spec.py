"""What a reproduction of the paper runs: :class:`PaperSpec`, its presets and its tasks.

The constants of the paper's set-up (its section 6; ``NOTES.md`` §5) live here too: the groups
and paths, the "lost" threshold and the paper's Table 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "FULL",
    "GROUPS",
    "LOST_THRESHOLD",
    "PAPER_TABLE1",
    "PATHS",
    "PRESETS",
    "QUICK",
    "PaperSpec",
    "Task",
    "tasks_of",
]

#: Group name → built-in world.
GROUPS: dict[str, str] = {
    "empty": "paper-empty",
    "static": "paper-static",
    "moving": "paper-moving",
}
PATHS: tuple[str, ...] = ("figure8", "c-shape")

#: A scan whose translation error exceeds this [m] counts as "lost" (on a wrong mode, or not yet
#: on the right one).
LOST_THRESHOLD = 0.5

#: Table 1 of the paper: ray casts normalised to standard MCL.
PAPER_TABLE1 = {"standard": 1.0, "distance_filter": 1.994, "proposed": 0.12832}


@dataclass(frozen=True)
class PaperSpec:
    """What a reproduction runs. :data:`QUICK` and :data:`FULL` are the two presets."""

    name: str
    #: Sieve distances [m] swept; must contain 0 (the baseline of every normalisation).
    d_values: tuple[float, ...]
    #: Seeds; each gives one simulated log per group and path.
    seeds: tuple[int, ...]
    #: Simulated time per run [s].
    duration: float
    groups: tuple[str, ...] = tuple(GROUPS)
    paths: tuple[str, ...] = PATHS
    #: Fixed particle count (min = max; the paper: 1200).
    particles: int = 1200
    #: The proposed model's d in the trajectory comparison and Table 1 (the paper: 0.7).
    proposed_d: float = 0.7
    #: Seconds excluded from error averages while global localization converges.
    warmup: float = 5.0
    #: Also run the distance filter (trajectory figures, Table 1).
    distance_filter: bool = True
    #: The localizer's map: ``"slam"`` (built from a mapping run in the room without the
    #: unmodeled obstacles, with SLAM-like registration error: the paper used gmapping) or
    #: ``"exact"`` (the rasterised modeled objects).
    map: str = "slam"
    #: Simulated time of the mapping run [s] (``map="slam"``).
    mapping_duration: float = 40.0
    #: Localizer settings shared by every run (nav2 names), on top of the fixed ones.
    config: dict[str, Any] = field(
        default_factory=lambda: {
            "laser_model_type": "beam",
            # What the paper's experiments ran (ROS amcl's 1 + Σ p³); the CLI's
            # `--combine product` gives the product of the paper's equations.
            "combine": "amcl",
            "raycast_method": "bresenham",
            "laser_max_range": 8.0,
            # The filter settings the reproduction was run and recorded with (nav2's gates and
            # resampling, augmented-MCL recovery), not today's defaults (docs/config.md).
            "update_min_d": 0.25,
            "update_min_a": 0.2,
            "selective_resampling": False,
            "recovery_alpha_slow": 0.001,
            "recovery_alpha_fast": 0.1,
            "recovery_fit_threshold": 0.0,
            # The simulator's robot turns about base_link: amcl's odometry.
            "odom_centre_std": 0.0,
        }
    )

    def validate(self) -> None:
        """Raises ``ValueError`` on an inconsistent spec."""
        if 0.0 not in self.d_values:
            raise ValueError("d_values must contain 0 (the baseline of every normalisation)")
        if any(d < 0 or not math.isfinite(d) for d in self.d_values):
            raise ValueError(f"d_values must be finite and >= 0, got {self.d_values}")
        unknown = [g for g in self.groups if g not in GROUPS]
        if unknown:
            raise ValueError(f"unknown group(s) {unknown}; expected some of {list(GROUPS)}")
        if not self.seeds:
            raise ValueError("at least one seed is needed")
        if self.map not in ("slam", "exact"):
            raise ValueError(f"map must be 'slam' or 'exact', got {self.map!r}")
        if self.duration <= self.warmup:
            raise ValueError(f"duration ({self.duration} s) must exceed warmup ({self.warmup} s)")


QUICK = PaperSpec(name="quick", d_values=(0.0, 0.2, 0.4, 0.7, 1.0, 1.5), seeds=(1,), duration=30.0)
FULL = PaperSpec(
    name="full",
    d_values=tuple(round(0.1 * i, 1) for i in range(16)),
    seeds=(1, 2, 3, 4, 5),
    duration=60.0,
)
PRESETS = {"quick": QUICK, "full": FULL}


@dataclass(frozen=True)
class Task:
    """One localization run of the sweep."""

    group: str
    path: str
    seed: int
    #: ``"sieve"`` (with ``d``; d = 0 is standard MCL) or ``"distance_filter"``.
    variant: str
    d: float

    @property
    def label(self) -> str:
        return "distance_filter" if self.variant == "distance_filter" else f"d={self.d:g}"


def tasks_of(spec: PaperSpec) -> list[Task]:
    """Every run of ``spec``, the most expensive first (better load balance on the pool)."""
    out = []
    for group in spec.groups:
        for path in spec.paths:
            for seed in spec.seeds:
                if spec.distance_filter:
                    out.append(Task(group, path, seed, "distance_filter", 0.0))
                out.extend(Task(group, path, seed, "sieve", d) for d in spec.d_values)
    # Cost falls with d; the distance filter costs about twice d = 0.
    return sorted(out, key=lambda t: (t.variant != "distance_filter", t.d))
