"""The package layout of docs/architecture.md, checked on the source: which layer may import
which (every import, including the lazy ones inside functions), the only Exudyn importer, and no
import circles between modules (at import time or lazily)."""
from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "pilotsim"

#: layer of each top-level part of the package (docs/architecture.md); a module may import its
#: own layer and the layers below it
LAYER = {
    "errors": 0, "units": 0, "paths": 0, "schema": 0, "numerics": 0, "runinfo": 0, "opensim_lib": 0, "jit": 0,
    "anthropometry": 1, "case": 1, "model": 1, "references": 1, "io": 1,
    "backend": 2,
    "stages": 3, "vehicle": 3,
    "viz": 4, "orchestration": 4,
    "commands": 5, "cli": 5, "__main__": 5, "api": 5, "<root>": 0,
}


def _module(p: Path) -> str:
    parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports():
    """module -> set of pilotsim modules it imports (submodule names resolved)."""
    out = {}
    for p in PKG.rglob("*.py"):
        m = _module(p)
        deps = set()
        for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(n, ast.ImportFrom) and n.level == 0 and n.module and n.module.split(".")[0] == "pilotsim":
                for a in n.names:
                    sub = f"{n.module}.{a.name}"
                    is_mod = (PKG.parent / (sub.replace(".", "/") + ".py")).exists() or \
                        (PKG.parent / sub.replace(".", "/") / "__init__.py").exists()
                    deps.add(sub if is_mod else n.module)
            elif isinstance(n, ast.Import):
                deps |= {a.name for a in n.names if a.name.split(".")[0] == "pilotsim"}
        out[m] = deps - {m}
    return out


def _part(m: str) -> str:
    parts = m.split(".")
    return parts[1] if len(parts) > 1 else "<root>"


def test_every_part_has_a_layer():
    parts = {_part(m) for m in _imports()}
    assert parts <= set(LAYER), sorted(parts - set(LAYER))


#: the package root re-exports the public API lazily (PEP 562 ``__getattr__`` in
#: pilotsim/__init__.py): the one edge that goes up, by design (``import pilotsim`` stays light)
FACADE = {("pilotsim", "pilotsim.api")}


def test_layers_import_only_downwards():
    bad = []
    for m, deps in _imports().items():
        for d in deps:
            if (m, d) in FACADE:
                continue
            if LAYER[_part(d)] > LAYER[_part(m)]:
                bad.append(f"{m} -> {d}")
    assert not bad, bad


def test_only_the_backend_imports_exudyn():
    users = []
    for p in PKG.rglob("*.py"):
        for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            names = [a.name for a in n.names] if isinstance(n, ast.Import) else \
                [n.module or ""] if isinstance(n, ast.ImportFrom) else []
            if any(x.split(".")[0] == "exudyn" for x in names):
                users.append(_module(p))
    assert set(users) == {"pilotsim.backend.exudyn_backend"}, sorted(set(users))


def _opensim_imports(p: Path) -> bool:
    """Does ``p`` import the opensim wheel directly (``import opensim``, ``from opensim ...`` or
    ``pytest.importorskip("opensim")`` with its module kept)?"""
    for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
        names = [a.name for a in n.names] if isinstance(n, ast.Import) else \
            [n.module or ""] if isinstance(n, ast.ImportFrom) else []
        if any(x.split(".")[0] == "opensim" for x in names):
            return True
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Call) and \
                getattr(n.value.func, "attr", None) == "importorskip" and n.value.args and \
                getattr(n.value.args[0], "value", None) == "opensim":
            return True
    return False


def test_opensim_is_imported_with_its_log_file_off():
    """OpenSim writes opensim.log into the working folder (or a model's folder) unless its file
    sink is removed: every user goes through pilotsim.opensim_lib.import_opensim (the tests
    through helpers_osim.opensim_or_skip)."""
    root = PKG.parent
    files = [p for d in ("pilotsim", "tests", "benchmarks", "tools", "docs") for p in (root / d).rglob("*.py")]
    users = {str(p.relative_to(root)) for p in files if _opensim_imports(p)}
    assert users == {"pilotsim/opensim_lib.py"}, sorted(users)


def test_no_import_circles():
    graph = _imports()
    # package __init__ files re-export their modules: an edge into a package is an edge into its __init__
    seen, stack, cycles = set(), [], []

    def visit(m):
        if m in stack:
            cycles.append(stack[stack.index(m):] + [m])
            return
        if m in seen:
            return
        seen.add(m)
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if d in graph:
                visit(d)
        stack.pop()

    for m in sorted(graph):
        visit(m)
    assert not cycles, [" -> ".join(c) for c in cycles[:5]]
