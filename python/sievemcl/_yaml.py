"""Reading the YAML files sievemcl takes (maps, parameter files, worlds, waypoints): one loader.

:func:`read_yaml` reads a regular file of at most
:data:`~sievemcl.files.MAX_TEXT_FILE_BYTES` (:func:`sievemcl.files.read_input_text`) and parses
it with PyYAML's safe loader, except that a key given twice in one mapping is an error naming the
key and both lines: YAML's last key wins silently, so ``resolution: 0.05`` and then
``resolution: 5`` loaded a 5 m grid (issue 28). A merge key's (``<<: *base``) entries may be
overridden by the mapping's own: that is what merging is for. Nesting deeper than Python's
recursion limit is an error too (PyYAML recurses once per level).
"""

from __future__ import annotations

import os
from typing import Any

import yaml

from sievemcl.files import read_input_text

_MERGE = "tag:yaml.org,2002:merge"


class DuplicateKeyError(yaml.YAMLError):
    """A key given twice in one mapping: ``key``, and its two lines (1-based)."""

    def __init__(self, key: Any, first: int, second: int) -> None:
        super().__init__(f"the key `{key}` is given twice, on lines {first} and {second}")
        self.key, self.first, self.second = key, first, second


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key given twice in one mapping."""

    def compose_mapping_node(self, anchor: Any) -> Any:
        node = super().compose_mapping_node(anchor)
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _MERGE:
                continue  # complex keys are rare enough; merged keys may be overridden
            construct = self.yaml_constructors.get(key_node.tag)
            try:
                key = construct(self, key_node) if construct else key_node.value
                hash(key)
            except Exception:  # noqa: BLE001 - an unhashable or odd key: PyYAML reports it
                continue
            line = key_node.start_mark.line + 1
            if key in seen:
                raise DuplicateKeyError(key, seen[key], line)
            seen[key] = line
        return node


def load_yaml(text: str, source: str, error: type[Exception]) -> Any:
    """``text`` parsed (see the module docstring); ``error`` naming ``source`` on any fault."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader
    except DuplicateKeyError as exc:
        raise error(f"{source}: {exc}; YAML would keep the last one silently") from None
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: YAML nested too deeply to read") from None


def read_yaml(path: str | os.PathLike[str], error: type[Exception], what: str) -> Any:
    """The YAML file ``path`` parsed; ``error`` naming it (and ``what`` it is) on any fault."""
    return load_yaml(read_input_text(path, error, what), os.fspath(path), error)


__all__ = ["DuplicateKeyError", "load_yaml", "read_yaml"]
