"""What the launch files start: nav2's localization bringup with sievemcl's node as ``amcl``.

Pure Python, no ROS import: :func:`localization_nodes` returns the nodes as plain data, which
``launch/localization_launch.py`` turns into ``launch_ros`` actions and the live tests start
the same way, so that the launch file's choices are tested where ``launch`` is not installed
(it is not on PyPI).

nav2_bringup's ``localization_launch.py`` starts nav2's ``map_server``, ``amcl`` and a
``lifecycle_manager_localization`` managing both, either as separate processes or, with
``use_composition`` (nav2's default), as components in one container. A component must be a
C++ class (rclcpp_components); sievemcl's node is Python, so composition is refused with
:data:`COMPOSITION_REFUSED` rather than silently started otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "COMPOSITION_REFUSED",
    "LIFECYCLE_NODES",
    "CompositionRefused",
    "NodeSpec",
    "localization_nodes",
    "parse_bool",
]

#: The nodes the localization lifecycle manager drives, in nav2's order.
LIFECYCLE_NODES = ("map_server", "amcl")

COMPOSITION_REFUSED = (
    "sievemcl_ros: use_composition:=True cannot load sievemcl's amcl: composition loads C++ "
    "components into one process, and sievemcl's node is a Python process of its own. Launch "
    "with use_composition:=False (nav2_bringup's bringup_launch.py passes it on to this file; "
    "the other nav2 servers may stay composed in their own container)."
)


class CompositionRefused(RuntimeError):
    """``use_composition`` was asked for (:data:`COMPOSITION_REFUSED`)."""

    def __init__(self) -> None:
        super().__init__(COMPOSITION_REFUSED)


def parse_bool(value: str | bool, name: str) -> bool:
    """A launch argument's ``true`` / ``false`` (any case, also ``1`` / ``0``), as launch's
    ``IfCondition`` reads it; ``ValueError`` naming the argument otherwise."""
    if isinstance(value, bool):
        return value
    v = value.strip().lower()
    if v in ("true", "1"):
        return True
    if v in ("false", "0"):
        return False
    raise ValueError(f"launch argument {name}: expected true or false, got {value!r}")


@dataclass(frozen=True)
class NodeSpec:
    """One node to start: ``launch_ros.actions.Node``'s arguments."""

    package: str
    executable: str
    name: str
    parameters: list[Any] = field(default_factory=list)
    remappings: list[tuple[str, str]] = field(default_factory=list)
    arguments: list[str] = field(default_factory=list)
    respawn: bool = False


def localization_nodes(
    *,
    params_file: str,
    map_yaml: str,
    use_sim_time: bool = False,
    autostart: bool = True,
    use_respawn: bool = False,
    log_level: str = "info",
    use_composition: bool = False,
    bond_timeout: float = 4.0,
) -> list[NodeSpec]:
    """The nodes of nav2's localization bringup, with sievemcl's ``amcl``.

    ``params_file``: the nav2 parameter file (``amcl: ros__parameters: ...`` and
    ``map_server: ros__parameters: ...``); ``map_yaml``: the map for the map server (empty:
    the file's ``yaml_filename``); ``bond_timeout`` [s]: the lifecycle manager's (nav2's
    default 4 s: the bond is kept). Raises :class:`CompositionRefused` for
    ``use_composition``.
    """
    if use_composition:
        raise CompositionRefused()
    # nav2's launch files remap tf so that a namespaced robot keeps its own tree.
    remappings = [("/tf", "tf"), ("/tf_static", "tf_static")]
    common = {"use_sim_time": use_sim_time}
    args = ["--ros-args", "--log-level", log_level]
    map_params: dict[str, Any] = dict(common)
    if map_yaml:
        map_params["yaml_filename"] = map_yaml
    return [
        NodeSpec(
            "nav2_map_server",
            "map_server",
            "map_server",
            [params_file, map_params],
            remappings,
            args,
            use_respawn,
        ),
        NodeSpec(
            "sievemcl_ros", "amcl", "amcl", [params_file, common], remappings, args, use_respawn
        ),
        NodeSpec(
            "nav2_lifecycle_manager",
            "lifecycle_manager",
            "lifecycle_manager_localization",
            [
                {
                    **common,
                    "autostart": autostart,
                    "node_names": list(LIFECYCLE_NODES),
                    "bond_timeout": bond_timeout,
                }
            ],
            [],
            args,
        ),
    ]
