"""How the package imports: ``import sievemcl`` is enough for ``sievemcl.io`` and imports no
optional extra; and no import cycles, counting every import a module makes.

The graph has an edge from a module to each package module it imports anywhere in its source:
at the top, inside functions (where a cycle hides until the function runs: the old
``experiments.paper`` ↔ ``experiments.report`` one) and under ``if TYPE_CHECKING:`` (a cycle of
types is still a cycle of design). ``from pkg import name`` counts as importing ``pkg.name``
when that is a module (``from sievemcl import _core``), else ``pkg``. A package's implicit
import of its parents does not count: every submodule would then be in a cycle with a package
that re-exports it.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import sievemcl


def test_import_sievemcl_gives_io_without_the_extras() -> None:
    # A fresh interpreter: this one has imported everything already.
    code = (
        "import sys, sievemcl\n"
        "log = sievemcl.io.read_carmen, sievemcl.io.read_log, sievemcl.io.RecordedLog\n"
        "assert sievemcl.io.read_bag.__module__ == 'sievemcl.io.bag.read'\n"
        "assert callable(sievemcl.sim.simulate)\n"
        "extras = ('rosbags', 'matplotlib', 'distributed', 'dask', 'sievemcl.experiments',\n"
        "          'tqdm', 'mcap', 'foxglove_schemas_protobuf', 'sievemcl.viz')\n"
        "print(sorted(m for m in extras if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Module name → source file, for every ``.py`` (and ``.pyi``-only module) under ``root``."""
    out: dict[str, Path] = {}
    for f in sorted(root.rglob("*.py*")):
        if f.suffix not in (".py", ".pyi") or "__pycache__" in f.parts:
            continue
        parts = [package, *f.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        name = ".".join(parts)
        if f.suffix == ".py" or name not in out:
            out[name] = f
    return out


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module → the modules of ``package`` it imports (see the module docstring)."""
    modules = module_names(root, package)

    def known(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.stem == "__init__"
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == package:
                        target = known(alias.name)
                        if target:
                            edges.add(target)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base_parts = name.split(".") if is_pkg else name.split(".")[:-1]
                    base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                    base = ".".join(base_parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                if base.split(".")[0] != package:
                    continue
                for alias in node.names:
                    target = known(f"{base}.{alias.name}")
                    if target != f"{base}.{alias.name}":
                        target = known(base)
                    if target:
                        edges.add(target)
        edges.discard(name)
        graph[name] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def test_the_package_has_no_import_cycle() -> None:
    root = Path(sievemcl.__file__).parent
    graph = import_graph(root, "sievemcl")
    # The walk sees the whole package, the extension's stub and the edges that matter.
    assert {"sievemcl.se2", "sievemcl._core", "sievemcl.cli", "sievemcl.io.bag.read"} <= set(graph)
    assert "sievemcl.se2" in graph["sievemcl.metrics"]
    assert "sievemcl._core" in graph["sievemcl.maps"]
    assert "sievemcl.experiments.spec" in graph["sievemcl.experiments.report"]
    assert cycles(graph) == []


def test_the_check_finds_a_cycle_hidden_in_a_function(tmp_path: Path) -> None:
    pkg = tmp_path / "demo"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from demo import a\n")
    (pkg / "a.py").write_text("from demo.sub import b\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..c import g\n    return g\n")
    (pkg / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from demo.a import x\n"
    )
    (pkg / "d.py").write_text("import demo.c\nfrom demo import sub\n")
    graph = import_graph(pkg, "demo")
    assert graph["demo"] == {"demo.a"}
    assert graph["demo.sub.b"] == {"demo.c"}  # relative, inside a function
    assert graph["demo.d"] == {"demo.c", "demo.sub"}
    assert cycles(graph) == [["demo.a", "demo.c", "demo.sub.b"]]
    (pkg / "c.py").write_text("x = 1\n")
    assert cycles(import_graph(pkg, "demo")) == []


# --- the Rust core ---------------------------------------------------------------------------

CORE = Path(__file__).resolve().parents[1] / "crates" / "sievemcl" / "src"


def rust_module_graph(src: Path) -> dict[str, set[str]]:
    """The core's modules and what each uses: an edge from a file's module (``sensor.beam``) to
    every module it names through ``crate::a::b`` or ``super::b`` (a sibling), test modules and
    comments excluded; and one from each top-level module (``filter``) to every other it names.
    A name resolves to the longest module path that exists (``crate::sensor::BeamModel`` →
    ``sensor``)."""
    files = {
        ".".join(f.relative_to(src).with_suffix("").parts).removesuffix(".mod"): f
        for f in src.rglob("*.rs")
    }
    files.pop("lib", None)
    modules = set(files)

    def resolve(parts: list[str]) -> str | None:
        for n in range(len(parts), 0, -1):
            cand = ".".join(parts[:n])
            if cand in modules:
                return cand
        return None

    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in files.items():
        text = path.read_text(encoding="utf-8")
        text = text.split("#[cfg(test)]\nmod tests", 1)[0]
        code = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("//"))
        is_mod = path.name == "mod.rs"
        parent = name.split(".") if is_mod else name.split(".")[:-1]
        for m in re.finditer(r"\bcrate::((?:[a-z_][a-z0-9_]*::)*[a-z_][a-z0-9_]*)", code):
            target = resolve(m.group(1).split("::"))
            if target and target != name:
                graph[name].add(target)
        for m in re.finditer(r"\bsuper::((?:[a-z_][a-z0-9_]*::)*[a-z_][a-z0-9_]*)", code):
            base = parent[:-1] if is_mod else parent
            target = resolve([*base, *m.group(1).split("::")])
            if target and target != name:
                graph[name].add(target)
    return graph


def test_the_rust_core_has_no_module_cycle() -> None:
    graph = rust_module_graph(CORE)
    # The walk sees the modules and edges that matter.
    assert "sensor.beam" in graph and "filter.mcl" in graph and "sim.world" in graph
    assert "sensor.beam.normaliser" in graph["sensor.beam.kernel"]
    assert "sensor" in graph["filter.mcl"]
    # Files within a module, and the top-level modules among themselves.
    assert cycles(graph) == []
    top: dict[str, set[str]] = {}
    for m, targets in graph.items():
        t = top.setdefault(m.split(".")[0], set())
        t.update(x.split(".")[0] for x in targets if x.split(".")[0] != m.split(".")[0])
    assert {"config", "geometry", "map", "raycast", "sensor", "motion", "filter"} <= set(top)
    assert cycles(top) == []
