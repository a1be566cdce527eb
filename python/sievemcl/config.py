"""Reading ROS 1 amcl and nav2 parameter files for :class:`sievemcl.Config`.

The configuration itself — names, defaults, validation — lives in the Rust core
(``sievemcl._core.Config``); this module only turns a parameter file into ``(key, value)`` pairs.

Accepted layouts:

- ROS 1 amcl, flat: ``min_particles: 500`` … (what ``rosparam dump`` writes for the node);
- ROS 1 amcl under the node name: ``amcl: {min_particles: 500, …}``;
- nav2: ``amcl: {ros__parameters: {min_particles: 500, …}}``, also under a namespace, beside
  other nodes' sections and nav2's wildcard ``/**: {ros__parameters: …}`` (whose keys apply to
  every node, the node's own over them).

The section read is the node ``amcl``'s, or that of the node named (``node=``); another node's
parameters are never taken for the localizer's. A key given twice in one mapping is an error.

Nested mappings inside the parameters (nav2's ``initial_pose: {x: …, yaw: …}``) become dotted
keys (``initial_pose.x``): the ROS node's keys, unknown to the filter.
"""

from __future__ import annotations

import os
from typing import Any

import yaml

from sievemcl import _core
from sievemcl._yaml import read_yaml
from sievemcl.errors import ConfigError

Config = _core.Config

_ROS_PARAMETERS = "ros__parameters"


#: The node whose parameters a nav2 or ROS 1 file is read for, unless another is named.
DEFAULT_NODE = "amcl"
#: How deep below namespaces a node's section is looked for.
_MAX_NAMESPACE_DEPTH = 4


def _node_name(path: str) -> str:
    """A section's node name without slashes at the ends: ``/robot1/amcl`` → ``robot1/amcl``."""
    return "/".join(part for part in path.split("/") if part)


def _sections(doc: dict[Any, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Every node's section of a parsed file, ``(node path, parameters)``: nav2's ``<node>:
    ros__parameters: {…}`` (a node named ``/**`` or ``<namespace>/**`` is nav2's wildcard) and ROS
    1's ``<node>: {…}`` holding filter parameters, below namespaces."""
    known = set(_core.Config().to_dict())
    out: list[tuple[str, dict[str, Any]]] = []

    def walk(d: dict[Any, Any], path: str, depth: int) -> None:
        for k, v in d.items():
            if not isinstance(v, dict) or depth > _MAX_NAMESPACE_DEPTH:
                continue
            name = _node_name(f"{path}/{k}")
            params = v.get(_ROS_PARAMETERS)
            if isinstance(params, dict):
                out.append((name, params))
            elif any(isinstance(kk, str) and kk in known for kk in v):
                out.append((name, v))
            else:
                walk(v, name, depth + 1)

    walk(doc, "", 0)
    return out


def _find_parameters(doc: Any, source: str, node: str | None = None) -> dict[str, Any]:
    """The mapping of parameters inside a parsed parameter file, for ``node`` (default
    :data:`DEFAULT_NODE`): a flat file's top level, else that node's section (a name with a
    namespace, ``robot1/amcl``, picks one of several), over the file's nav2 wildcards
    (``/**``) above it. Refuses another node's section, naming the nodes the file has."""
    if not isinstance(doc, dict):
        raise ConfigError(f"{source}: expected a mapping of parameters, got {type(doc).__name__}")
    known = set(_core.Config().to_dict())
    named = _node_name(node) if node is not None else DEFAULT_NODE
    if not named:
        raise ConfigError(f"node: expected a node name, got {node!r}")
    # A flat ROS 1 file (`rosparam dump` of the node): parameter names at the top level.
    if node is None and any(isinstance(k, str) and k in known for k in doc):
        return doc
    sections = _sections(doc)
    wildcards = [(n, p) for n, p in sections if n.split("/")[-1] == "**"]
    nodes = [(n, p) for n, p in sections if n.split("/")[-1] != "**"]
    if "/" in named:
        mine = [(n, p) for n, p in nodes if n == named]
    else:
        mine = [(n, p) for n, p in nodes if n.split("/")[-1] == named]
    if len(mine) > 1:
        names = ", ".join(n for n, _ in mine)
        raise ConfigError(
            f"{source}: several nodes `{named}` ({names}); name one with its namespace "
            f"(node='{mine[-1][0]}'; sievemcl localize --params-node {mine[-1][0]})"
        )
    if not mine:
        if not nodes:
            raise ConfigError(
                f"{source}: no amcl parameters found (flat, `amcl:` or `ros__parameters:`)"
            )
        names = ", ".join(n for n, _ in nodes)
        raise ConfigError(
            f"{source}: no amcl parameters: no node `{named}` in the file (nodes with "
            f"parameters: {names}); another node's parameters are not the localizer's: name "
            f"the node to read (node=...; sievemcl localize --params-node NAME)"
        )
    path, params = mine[0]
    merged: dict[str, Any] = {}
    for wild, p in wildcards:
        ns = wild[: -len("**")].rstrip("/")
        if not ns or path == ns or path.startswith(ns + "/"):
            merged.update(p)
    merged.update(params)
    return merged


#: The most ``(key, value)`` pairs a parameter file may flatten to (amcl has about 50 keys; a
#: whole nav2 file a few hundred): YAML aliases can make a small file name a nested mapping
#: 2^k times (an "alias bomb"), which flattened without a bound never finished.
MAX_PARAMETERS = 10_000


def _flatten(d: dict[str, Any], source: str) -> list[tuple[str, Any]]:
    """Depth first, in file order (as a recursion would), without recursing."""
    out: list[tuple[str, Any]] = []
    stack: list[tuple[str, Any]] = [("", iter(d.items()))]
    visited = 0
    while stack:
        prefix, items = stack[-1]
        item = next(items, None)
        if item is None:
            stack.pop()
            continue
        visited += 1
        if visited > MAX_PARAMETERS:
            raise ConfigError(
                f"{source}: more than {MAX_PARAMETERS} parameters (nested YAML aliases?)"
            )
        k, v = item
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            stack.append((key + ".", iter(v.items())))
        else:
            out.append((key, v))
    return out


def read_parameter_file(
    path: str | os.PathLike[str], node: str | None = None
) -> tuple[list[tuple[str, Any]], str]:
    """The ``(key, value)`` pairs of an amcl / nav2 parameter file for ``node`` (default
    ``amcl``; see :func:`Config.from_yaml`), and the file's name for messages.

    Raises :class:`sievemcl.ConfigError` naming the file when it cannot be read or parsed: not
    a regular file, larger than :data:`sievemcl.files.MAX_TEXT_FILE_BYTES`, not UTF-8, not
    YAML, a key given twice in one mapping (naming it and both lines), no section of the node.
    """
    source = os.fspath(path)
    doc = read_yaml(source, ConfigError, "parameter file")
    params = _find_parameters(doc, source, node)
    return _flatten(params, source), source


def _from_yaml(cls: type[Config], path: str | os.PathLike[str], node: str | None = None) -> Config:
    """Reads a ROS 1 amcl parameter file (flat or under a node name) or a nav2 parameter file
    (``amcl: ros__parameters: …``, among other nodes, below namespaces, over nav2's ``/**``
    wildcard). The section read is that of the node ``amcl``, or of ``node`` (the name the
    node runs under, ``-r __node:=...``; with a namespace, ``robot1/amcl``, when the file has
    several); another node's section is refused, naming the nodes the file has. Errors name
    the file and the key; unknown keys are a warning and ``.unknown_keys``."""
    pairs, source = read_parameter_file(path, node)
    return cls.from_pairs(pairs, source)


# File formats are Python's job, so the YAML reading lives here; it is attached to the core
# class so that `Config.from_yaml` stays where users look for it (and the core never calls
# back into Python).
Config.from_yaml = classmethod(_from_yaml)  # type: ignore[assignment, method-assign]

_BEGIN = "<!-- BEGIN GENERATED: sievemcl.Config.markdown()"
_END = "<!-- END GENERATED -->"


def parse_overrides(items: list[str] | tuple[str, ...], what: str = "--set") -> dict[str, Any]:
    """``KEY=VALUE`` strings (``sievemcl localize --set``, a suite's configurations) as a dict,
    each value read as YAML (``0.7`` a float, ``beam`` a string, ``true`` a bool). A malformed
    item raises :class:`sievemcl.ConfigError` naming ``what``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{what} {item!r}: expected KEY=VALUE")
        if not value.strip():
            raise ConfigError(f"{what} {item!r}: no value after '=' (expected KEY=VALUE)")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except (yaml.YAMLError, RecursionError) as e:
            raise ConfigError(f"{what} {item!r}: value is not valid YAML: {e}") from e
    return out


def render_docs(text: str) -> str:
    """``text`` (``docs/config.md``) with its generated block replaced by the tables of
    :meth:`Config.markdown`, generated from the core's key table."""
    a = text.index(_BEGIN)
    a = text.index("\n", a) + 1
    b = text.index(_END, a)
    return text[:a] + "\n" + Config.markdown() + text[b:]


__all__ = ["DEFAULT_NODE", "Config", "parse_overrides", "read_parameter_file", "render_docs"]
