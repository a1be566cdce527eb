"""Reading ROS 1 amcl and nav2 parameter files for :class:`sievemcl.Config`.

The configuration itself — names, defaults, validation — lives in the Rust core
(``sievemcl._core.Config``); this module only turns a parameter file into ``(key, value)`` pairs.

Accepted layouts:

- ROS 1 amcl, flat: ``min_particles: 500`` … (what ``rosparam dump`` writes for the node);
- ROS 1 amcl under the node name: ``amcl: {min_particles: 500, …}``;
- nav2: ``amcl: {ros__parameters: {min_particles: 500, …}}``, also under a namespace.

Nested mappings inside the parameters (nav2's ``initial_pose: {x: …, yaw: …}``) become dotted
keys (``initial_pose.x``): the ROS node's keys, unknown to the filter.
"""

from __future__ import annotations

import os
from typing import Any

import yaml

from sievemcl import _core
from sievemcl.errors import ConfigError

Config = _core.Config

_ROS_PARAMETERS = "ros__parameters"


def _find_parameters(doc: Any, source: str) -> dict[str, Any]:
    """The mapping of parameters inside a parsed parameter file."""
    if not isinstance(doc, dict):
        raise ConfigError(f"{source}: expected a mapping of parameters, got {type(doc).__name__}")
    known = set(_core.Config().to_dict())
    # Flat ROS 1 file: parameter names at the top level.
    if any(isinstance(k, str) and k in known for k in doc):
        return doc
    # nav2 (`<node>: ros__parameters:`), possibly below namespaces; ROS 1 under a node name.
    # Prefer a node called `amcl`, then the only candidate.
    candidates: list[tuple[str, dict[str, Any]]] = []

    def walk(d: dict[str, Any], path: str, depth: int) -> None:
        for k, v in d.items():
            if not isinstance(v, dict) or depth > 4:
                continue
            name = f"{path}/{k}" if path else str(k)
            params = v.get(_ROS_PARAMETERS)
            if isinstance(params, dict):
                # A nav2 node; only one with filter parameters can be amcl's.
                if any(isinstance(kk, str) and kk in known for kk in params):
                    candidates.append((name, params))
            elif any(isinstance(kk, str) and kk in known for kk in v):
                candidates.append((name, v))
            else:
                walk(v, name, depth + 1)

    walk(doc, "", 0)
    if not candidates:
        raise ConfigError(
            f"{source}: no amcl parameters found (flat, `amcl:` or `ros__parameters:`)"
        )
    amcl = [c for c in candidates if c[0].split("/")[-1] == "amcl"]
    if len(amcl) == 1:
        return amcl[0][1]
    if len(candidates) == 1:
        return candidates[0][1]
    names = ", ".join(c[0] for c in candidates)
    raise ConfigError(
        f"{source}: several parameter sets ({names}); expected one, or one named amcl"
    )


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


def read_parameter_file(path: str | os.PathLike[str]) -> tuple[list[tuple[str, Any]], str]:
    """The ``(key, value)`` pairs of an amcl / nav2 parameter file, and its name for messages.

    Raises :class:`sievemcl.ConfigError` naming the file when it cannot be read or parsed.
    """
    source = os.fspath(path)
    try:
        with open(source, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise ConfigError(f"{source}: cannot read: {e.strerror or e}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"{source}: not UTF-8 text (byte {e.start}): {e.reason}") from e
    except yaml.YAMLError as e:
        raise ConfigError(f"{source}: not valid YAML: {e}") from e
    except RecursionError:  # PyYAML recurses once per nesting level
        raise ConfigError(f"{source}: YAML nested too deeply to read") from None
    params = _find_parameters(doc, source)
    return _flatten(params, source), source


def _from_yaml(cls: type[Config], path: str | os.PathLike[str]) -> Config:
    """Reads a ROS 1 amcl parameter file (flat or under a node name) or a nav2 parameter file
    (``amcl: ros__parameters: …``). Errors name the file and the key; unknown keys are a
    warning and ``.unknown_keys`` (such files carry other nodes' keys)."""
    pairs, source = read_parameter_file(path)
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


__all__ = ["Config", "parse_overrides", "read_parameter_file", "render_docs"]
