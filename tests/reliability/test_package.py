"""Structure of the generic package: no private name crosses a module, no application default,
allocation split into modules of a few hundred lines with the same public names."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

import reliability as rel
import reliability.allocation as alloc

PACKAGE = Path(rel.__file__).resolve().parent
MODULES = sorted(PACKAGE.rglob("*.py"))


def _imported_names(path: Path) -> list[tuple[str, str]]:
    """``(module, name)`` of every ``from X import name`` in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        ("." * node.level + (node.module or ""), alias.name)
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    ]


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_private_name_imported_across_modules(path: Path) -> None:
    private = [
        f"{mod}.{name}"
        for mod, name in _imported_names(path)
        if name.startswith("_") and name != "annotations"
    ]
    assert not private, f"{path.name} imports private names {private}"


def test_allocation_is_a_package_of_small_modules() -> None:
    files = sorted((PACKAGE / "allocation").glob("*.py"))
    assert len(files) >= 6
    for f in files:
        n = len(f.read_text(encoding="utf-8").splitlines())
        assert n <= 500, f"{f.name} has {n} lines"


def test_allocation_exports() -> None:
    names = {
        "AllocationCheck",
        "AllocationProblem",
        "AllocationRecord",
        "AllocationResult",
        "allocate_min_cost",
        "allocate_target_matching",
        "ks_min",
        "target_deviation_index",
        "verify_allocation",
    }
    assert set(alloc.__all__) == names
    for name in names:
        assert getattr(rel, name) is getattr(alloc, name) and name in rel.__all__
    # the paper-named entry points are gone (named for what they do now)
    assert not hasattr(rel, "allocate_paper") and not hasattr(rel, "paper_objective")


@pytest.mark.parametrize(
    "func",
    [
        rel.allocate_min_cost,
        rel.allocate_target_matching,
        rel.verify_allocation,
        rel.target_deviation_index,
    ],
    ids=lambda f: f.__name__,
)
def test_target_reliability_is_the_callers(func) -> None:
    # no application default (the suspension paper's 0.997) in the generic package
    param = inspect.signature(func).parameters["target"]
    assert param.kind is inspect.Parameter.KEYWORD_ONLY
    assert param.default is inspect.Parameter.empty
    with pytest.raises(TypeError, match="target"):
        func(None) if func.__name__.startswith("allocate") else func(None, None)


def test_no_suspension_target_default_anywhere() -> None:
    for path in MODULES:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                args = node.args
                pairs = list(zip(args.kwonlyargs, args.kw_defaults, strict=True))
                pos = args.posonlyargs + args.args
                pairs += list(zip(pos[len(pos) - len(args.defaults) :], args.defaults, strict=True))
                for arg, default in pairs:
                    if arg.arg == "target" and default is not None:
                        raise AssertionError(f"{path.name}:{node.name} defaults target")
