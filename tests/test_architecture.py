"""The package layout's rules, checked on the source: no import cycles at module level, no
private name used outside its module, no module over 700 lines, and ``reliability`` never
imports ``macpherson`` (it stays generic)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("macpherson", "reliability")
MAX_LINES = 700


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}
TREES = {m: ast.parse(p.read_text(), filename=str(p)) for m, p in MODULES.items()}


def _target(module: str, node: ast.ImportFrom) -> str | None:
    if not node.level:
        return node.module
    base = module.split(".")
    if MODULES[module].name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _top_level(tree: ast.Module):
    """Statements run at import time (inside ``try``/``if`` too, not inside functions)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Try):
            stack += node.body + node.orelse + node.finalbody
            stack += [s for h in node.handlers for s in h.body]
        elif isinstance(node, ast.If):
            if not (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
                stack += node.body + node.orelse
        else:
            yield node


def _imported(module: str, nodes) -> set[str]:
    out = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            t = _target(module, node)
            if t and t.split(".")[0] in PACKAGES:
                for a in node.names:
                    full = f"{t}.{a.name}"
                    out.add(full if full in MODULES else t)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] in PACKAGES}
    return {m for m in out if m in MODULES and m != module}


GRAPH = {m: _imported(m, _top_level(t)) for m, t in TREES.items()}


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    assert _cycles() == []


def test_no_private_name_used_outside_its_module():
    found = []
    for m, tree in TREES.items():
        aliases = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                t = _target(m, node)
                if not t or t.split(".")[0] not in PACKAGES:
                    continue
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        found.append(f"{m} imports {t}.{a.name}")
                    if f"{t}.{a.name}" in MODULES:
                        aliases[a.asname or a.name] = f"{t}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] in PACKAGES and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
            ):
                found.append(f"{m} uses {aliases[node.value.id]}.{node.attr}")
    assert sorted(set(found)) == []


def test_no_module_over_the_size_limit():
    sizes = {m: len(p.read_text().splitlines()) for m, p in MODULES.items()}
    assert {m: n for m, n in sizes.items() if n > MAX_LINES} == {}


def test_reliability_stays_generic():
    for m, tree in TREES.items():
        if m.split(".")[0] != "reliability":
            continue
        every = _imported(m, ast.walk(tree))
        assert not [d for d in every if d.startswith("macpherson")], m


@pytest.mark.parametrize("package", ["macpherson", "reliability"])
def test_every_module_declares_all(package):
    missing = [
        m
        for m, tree in TREES.items()
        if m.split(".")[0] == package
        and MODULES[m].name not in ("__init__.py", "__main__.py")
        and not any(
            isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in n.targets)
            for n in tree.body
        )
    ]
    assert missing == []


#: Stages after the description (stage 1) that it must not import, at module level or inside
#: a function (a function-local import hides the break from the cycle check). Known, not yet
#: moved: ``description.design_targets`` and ``design_problem`` read the names of the
#: characteristics (``characteristics``, ``sensitivity.direct``), ``hardpoints`` and
#: ``urdf_format`` the element kinds' vocabulary (``elements``).
LATER_THAN_DESCRIPTION = (
    "macpherson.model",
    "macpherson.solve",
    "macpherson.analysis",
    "macpherson.events",
    "macpherson.axle",
    "macpherson.output",
    "macpherson.viewer",
    "macpherson.cli",
    "macpherson.execution",
)


def _later_imports(prefix: str, later: tuple[str, ...]) -> list[str]:
    return sorted(
        f"{m} imports {d}"
        for m, tree in TREES.items()
        if m.startswith(prefix)
        for d in _imported(m, ast.walk(tree))
        if d.startswith(later)
    )


def test_the_description_imports_no_later_stage():
    assert _later_imports("macpherson.description", LATER_THAN_DESCRIPTION) == []
    # the check can fail: the model imports the description
    assert "macpherson.model.model imports macpherson.description.spec" in _later_imports(
        "macpherson.model", ("macpherson.description",)
    )


def test_the_cycle_check_can_fail():
    """The checks can fail: a two-module cycle is found by the same Tarjan pass."""
    saved = dict(GRAPH)
    try:
        GRAPH["macpherson.exceptions"] = {"macpherson.conventions"}
        GRAPH["macpherson.conventions"] = {"macpherson.exceptions"}
        assert ["macpherson.conventions", "macpherson.exceptions"] in _cycles()
    finally:
        GRAPH.clear()
        GRAPH.update(saved)


def test_the_architecture_document_lists_every_module():
    """docs/architecture.md's tree is the source's (``python tools/architecture_tree.py``)."""
    import subprocess
    import sys

    tool = ROOT / "tools" / "architecture_tree.py"
    assert subprocess.run([sys.executable, str(tool), "--check"]).returncode == 0


def test_every_package_is_installed():
    """A non-editable install (``pip install .``, the README's first command) ships only the
    packages pyproject.toml lists: every folder with an ``__init__.py`` must be there."""
    import tomllib

    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    folders = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for pkg in PACKAGES
        for p in (ROOT / pkg).rglob("__init__.py")
    }
    assert folders - listed == set()
