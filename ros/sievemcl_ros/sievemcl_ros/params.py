"""The node's parameters: the one table of the node's own keys, and which keys are the filter's.

Pure Python, no ROS import, so that the rules are unit-tested without a ROS environment.

- **Filter parameters** are every key of :class:`sievemcl.Config` (nav2_amcl's names, ROS 1
  amcl's spellings, sievemcl's own keys). They go through the same
  :meth:`Config.from_pairs <sievemcl.Config.from_pairs>` as a parameter file does for the CLI,
  and only those the user set (in the parameter file, on the command line or at run time) are
  passed: a value left at its default is the core's default for the model in use (``z_hit`` is
  0.5 for the likelihood fields and 0.8 for the beam model).
- **Node parameters** are :data:`NODE_KEYS`, declared here and nowhere else: the ROS plumbing
  that nav2_amcl reads (frames, topics, the initial pose, the saved pose, the bond, …). The core
  knows none of them. ``docs/ros2.md``'s table of them is generated from this one
  (:func:`markdown`; a test keeps them equal).
- Anything else that the core knows as ROS plumbing (``use_sim_time``, ROS 1's
  ``gui_publish_rate``, …) is accepted and not used; other keys are unknown: a warning, never an
  error, as for the CLI's parameter files.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from sievemcl import Config
from sievemcl.errors import ConfigError

__all__ = [
    "FILTER_KEYS",
    "NODE_KEYS",
    "RCLPY_PARAMETERS",
    "NodeKey",
    "NodeSettings",
    "ParameterSet",
    "build",
    "filter_defaults",
    "markdown",
]

#: Every filter key spelling (canonical nav2 name and aliases) → its canonical name.
FILTER_KEYS: dict[str, str] = {}
for _d in Config.describe():
    _name = str(_d["name"])
    FILTER_KEYS[_name] = _name
    for _alias in _d["aliases"]:  # type: ignore[attr-defined]
        FILTER_KEYS[str(_alias)] = _name


def _error(key: str, value: Any, why: str, source: str) -> ConfigError:
    e = ConfigError(f"invalid configuration `{key}`: {why}, got {value!r} in {source}")
    e.key, e.value = key, repr(value)
    return e


# The kinds of node key: each checks a value (raising with the key named) and returns it as
# the node uses it.
Check = Callable[[str, Any, str], Any]


def _frame(key: str, v: Any, source: str) -> str:
    if not isinstance(v, str) or not v.lstrip("/"):
        raise _error(key, v, "expected a frame name", source)
    return v.lstrip("/")  # as nav2 strips it


def _topic(key: str, v: Any, source: str) -> str:
    if not isinstance(v, str) or not v.strip("/"):
        raise _error(key, v, "expected a topic name", source)
    return v


def _bool(key: str, v: Any, source: str) -> bool:
    if not isinstance(v, bool):
        raise _error(key, v, "expected true or false", source)
    return v


def _number(key: str, v: Any, source: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _error(key, v, "expected a finite number", source)
    return float(v)


def _integer(key: str, v: Any, source: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not -(2**63) <= v < 2**64:
        raise _error(key, v, "expected an integer", source)
    return int(v)


def _at_least(check: Check, low: float, what: str) -> Check:
    """``check``, and the value at least ``low`` (``what`` says so in the error)."""

    def checked(key: str, v: Any, source: str) -> Any:
        x = check(key, v, source)
        if x < low:
            raise _error(key, v, f"expected {what}", source)
        return x

    return checked


_nonnegative = _at_least(_number, 0.0, "a number >= 0")
_count = _at_least(_integer, 1, "an integer >= 1")


def _path(key: str, v: Any, source: str) -> str:
    if not isinstance(v, str) or "\0" in v:
        raise _error(key, v, "expected a file path (empty: none)", source)
    return v


def _any(key: str, v: Any, source: str) -> Any:
    return v


@dataclass(frozen=True)
class NodeKey:
    """One node parameter: its name, nav2_amcl's default (ours where nav2 has none), how its
    value is checked, and what it does (the row of ``docs/ros2.md``'s table)."""

    name: str
    default: Any
    check: Check
    doc: str
    #: Accepted (declared, checked for nothing) and not used.
    ignored: bool = False

    @property
    def attribute(self) -> str:
        """The :class:`NodeSettings` attribute (``initial_pose.x`` → ``initial_pose_x``)."""
        return self.name.replace(".", "_")


_KEYS = [
    NodeKey(
        "base_frame_id",
        "base_footprint",
        _frame,
        "The robot's base frame (odometry's child frame); a leading `/` is dropped.",
    ),
    NodeKey("odom_frame_id", "odom", _frame, "The odometry frame."),
    NodeKey(
        "global_frame_id", "map", _frame, "The map frame, parent of the published `map → odom`."
    ),
    NodeKey(
        "scan_topic",
        "scan",
        _topic,
        "The sensor_msgs/LaserScan topic; several lasers publish on it, each with its own frame.",
    ),
    NodeKey("map_topic", "map", _topic, "The nav_msgs/OccupancyGrid topic (transient local)."),
    NodeKey("tf_broadcast", True, _bool, "Publish `map → odom` on `/tf`."),
    NodeKey(
        "transform_tolerance",
        1.0,
        _nonnegative,
        "How far [s] `map → odom` is post-dated "
        "past its scan's stamp; also how long a scan waits for its odometry.",
    ),
    NodeKey("set_initial_pose", False, _bool, "Initialise at `initial_pose.*` on activation."),
    NodeKey("initial_pose.x", 0.0, _number, "Initial x [m] in the map frame."),
    NodeKey("initial_pose.y", 0.0, _number, "Initial y [m] in the map frame."),
    NodeKey(
        "initial_pose.z",
        0.0,
        _number,
        "Initial z [m]: stored and saved back, unused by a 2D filter.",
    ),
    NodeKey("initial_pose.yaw", 0.0, _number, "Initial yaw [rad] in the map frame."),
    NodeKey(
        "initial_cov_xx",
        0.25,
        _nonnegative,
        "Variance [m²] in x of an initial pose from "
        "parameters or the saved-pose file (ROS 1's key; nav2 has none).",
    ),
    NodeKey("initial_cov_yy", 0.25, _nonnegative, "Variance [m²] in y, likewise."),
    NodeKey(
        "initial_cov_aa", (math.pi / 12.0) ** 2, _nonnegative, "Variance [rad²] in yaw, likewise."
    ),
    NodeKey(
        "always_reset_initial_pose",
        False,
        _bool,
        "After cleanup, wait for a new initial pose instead of starting from the last one.",
    ),
    NodeKey("first_map_only", False, _bool, "Use the first map received, ignore later ones."),
    NodeKey(
        "save_pose_rate",
        0.5,
        _number,
        "Rate [Hz] at which the last pose is stored in "
        "`initial_pose.*`, `initial_cov_*` and the saved-pose file; ≤ 0: off (also done at "
        "deactivation and cleanup).",
    ),
    NodeKey(
        "initialize_at_saved_pose",
        False,
        _bool,
        "On activation without `set_initial_pose`, start at the pose in `saved_pose_filepath`.",
    ),
    NodeKey(
        "saved_pose_filepath",
        "/tmp/amcl_saved_pose",
        _path,
        "The saved-pose file "
        "(nav2's format: `timestamp`, `frame_id`, `x`, `y`, `z`, `yaw`), written atomically; "
        "empty: none.",
    ),
    NodeKey(
        "random_seed",
        -1,
        _integer,
        "≥ 0: the filter's seed (sievemcl's `seed`). < 0 "
        "(nav2's default, a seed from the clock there): sievemcl's `seed`, default 0, so "
        "that runs repeat.",
    ),
    NodeKey(
        "bond_heartbeat_period",
        0.1,
        _number,
        "Period [s] of the bond heartbeat to the lifecycle manager (nav2_util's); ≤ 0: no bond.",
    ),
    NodeKey(
        "bond_disable_heartbeat_timeout",
        False,
        _bool,
        "bondcpp's: never declare the bond broken for want of the manager's heartbeat.",
    ),
    NodeKey(
        "autostart", False, _bool, "Configure and activate at start, without a lifecycle manager."
    ),
    NodeKey(
        "particle_cloud_max_poses",
        5000,
        _count,
        "The most poses in one `particle_cloud` "
        "message: a larger set is drawn by weight (systematic resampling), each pose then "
        "weighing 1/n.",
    ),
    NodeKey(
        "freespace_downsampling",
        False,
        _any,
        "nav2's memory saving for the uniform pose "
        "generator: accepted, not used (the global set is sized by "
        "`global_particles_per_m2`).",
        ignored=True,
    ),
]

#: The node's own parameters, by name: declared once, here.
NODE_KEYS: dict[str, NodeKey] = {k.name: k for k in _KEYS}

#: Parameters that rclpy itself declares or reads (not in the core's list of ROS plumbing).
RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
RCLPY_PREFIXES = ("qos_overrides.",)


class NodeSettings:
    """The node parameters, checked: one attribute per :data:`NODE_KEYS` entry
    (:attr:`NodeKey.attribute`: ``settings.initial_pose_x``), plus :attr:`initial_pose` and
    :attr:`initial_cov`. Frames have lost a leading ``/``."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any] | None = None) -> None:
        v = {k.attribute: k.default for k in _KEYS}
        v.update(values or {})
        object.__setattr__(self, "_values", v)

    @staticmethod
    def from_values(values: Mapping[str, Any], source: str = "parameters") -> NodeSettings:
        """The settings from ``values`` (parameter name → value; missing names take the
        defaults). Raises :class:`sievemcl.ConfigError` naming the key and ``source`` for a
        wrong type or an out-of-range value."""
        return NodeSettings(
            {k.attribute: k.check(k.name, values.get(k.name, k.default), source) for k in _KEYS}
        )

    def __getattr__(self, name: str) -> Any:
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"'NodeSettings' has no attribute {name!r}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("NodeSettings is read-only")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NodeSettings) and self._values == other._values

    def __hash__(self) -> int:
        return hash(tuple(sorted((k, repr(v)) for k, v in self._values.items())))

    def __repr__(self) -> str:
        return f"NodeSettings({self._values!r})"

    @property
    def initial_pose(self) -> tuple[float, float, float, float]:
        """``initial_pose.{x, y, z, yaw}``."""
        v = self._values
        return (
            v["initial_pose_x"],
            v["initial_pose_y"],
            v["initial_pose_z"],
            v["initial_pose_yaw"],
        )

    @property
    def initial_cov(self) -> tuple[float, float, float]:
        """``initial_cov_{xx, yy, aa}``."""
        v = self._values
        return (v["initial_cov_xx"], v["initial_cov_yy"], v["initial_cov_aa"])


def filter_defaults() -> dict[str, bool | int | float | str]:
    """The canonical filter keys with the values in effect by default, for declaring them
    (the ROS parameter then shows what the filter uses)."""
    return dict(Config().to_dict())


@dataclass(frozen=True)
class ParameterSet:
    """What :func:`build` made of the node's parameters."""

    config: Config
    settings: NodeSettings
    #: Keys that are neither filter, node nor known ROS plumbing keys (a warning each).
    unknown_keys: tuple[str, ...]
    #: Known ROS plumbing keys the node does not use either (``use_sim_time`` is rclpy's).
    ignored_keys: tuple[str, ...]


def build(
    values: Mapping[str, Any], explicit: Iterable[str], source: str = "parameters"
) -> ParameterSet:
    """The filter configuration and node settings from the node's parameters.

    ``values``: every parameter (name → value); ``explicit``: the names the user set (file,
    command line, run time). Filter keys are passed to :meth:`sievemcl.Config.from_pairs` only
    when explicit; node keys are checked by :meth:`NodeSettings.from_values`; a
    ``random_seed`` ≥ 0 is the filter's ``seed`` (an explicit ``seed`` that differs is an
    error). Raises :class:`sievemcl.ConfigError` naming the key and ``source``; unknown keys
    are returned, not raised.
    """
    explicit = set(explicit)
    settings = NodeSettings.from_values(values, source)
    pairs: list[tuple[str, object]] = []
    others: list[tuple[str, object]] = []
    ignored: list[str] = []
    for name, value in values.items():
        if name in NODE_KEYS:
            if NODE_KEYS[name].ignored:
                ignored.append(name)
            continue
        if name in RCLPY_PARAMETERS or name.startswith(RCLPY_PREFIXES):
            ignored.append(name)
            continue
        if name in FILTER_KEYS:
            if name in explicit:
                pairs.append((name, value))
        else:
            others.append((name, value))
    seed = settings.random_seed
    if seed >= 0:
        given = [v for k, v in pairs if FILTER_KEYS[k] == "seed"]
        if given and given[0] != seed:
            raise _error(
                "random_seed", seed, f"disagrees with `seed` ({given[0]!r}); set one", source
            )
        pairs.append(("seed", seed))
    with warnings.catch_warnings():
        # Unknown keys are returned to the caller, who logs them through ROS.
        warnings.simplefilter("ignore")
        config = Config.from_pairs(pairs + others, source)
    return ParameterSet(
        config,
        settings,
        tuple(config.unknown_keys),
        tuple(config.ignored_keys) + tuple(k for k in ignored if k not in config.ignored_keys),
    )


def markdown() -> str:
    """The table of the node's own parameters for ``docs/ros2.md`` (Markdown)."""
    rows = ["| key | default | |", "|---|---|---|"]
    for k in _KEYS:
        default = k.default
        if isinstance(default, bool):
            text = "true" if default else "false"
        elif isinstance(default, float) and k.name == "initial_cov_aa":
            text = "(π/12)²"
        elif isinstance(default, str):
            text = f"`{default}`" if default else "(empty)"
        else:
            text = repr(default)
        rows.append(f"| `{k.name}` | {text} | {k.doc} |")
    return "\n".join(rows) + "\n"
