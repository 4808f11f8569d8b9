"""API hygiene: exception hierarchy, deeply frozen results, top-level exports, README snippet,
declared dependencies."""

from __future__ import annotations

import ast
import importlib.metadata as md
import inspect
import pickle
import re
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import macpherson as mp
import macpherson.exceptions as mx
import reliability as rel
import reliability.exceptions as rx
from reliability.results import freeze

ROOT = Path(__file__).resolve().parents[1]

# ----------------------------------------------------------------------------------------------
# exceptions


def _classes(module) -> dict[str, type]:
    """Exception and warning classes defined in (or aliased by) an exceptions module."""
    return {
        name: obj
        for name, obj in vars(module).items()
        if inspect.isclass(obj) and issubclass(obj, BaseException | Warning)
    }


INPUT_ERRORS = {
    mx: ("FormatError", "ToleranceFileError", "ModelError", "OutputPathError", "OutputValueError"),
    rx: ("InputError", "LimitStateError"),
}
BASES = {mx: mx.SuspensionError, rx: rx.ReliabilityError}


@pytest.mark.parametrize("module", [mx, rx], ids=["macpherson", "reliability"])
def test_exception_hierarchy(module):
    base = BASES[module]
    assert base.__bases__ == (Exception,)
    for name, cls in _classes(module).items():
        if issubclass(cls, Warning):
            continue  # warnings are not errors
        assert cls.__module__ == module.__name__, name  # defined here, not imported
        assert issubclass(cls, base), f"{name} does not derive from {base.__name__}"
        if name != cls.__name__:  # an alias kept for old code
            assert name not in module.__all__, f"alias {name} in __all__"
        else:
            assert name in module.__all__, f"{name} missing from __all__"
    for name in INPUT_ERRORS[module]:
        assert issubclass(getattr(module, name), ValueError), f"{name} is not a ValueError"
    # the package's top level exports every public exception
    top = mp if module is mx else rel
    for name in module.__all__:
        assert getattr(top, name) is getattr(module, name)


def test_no_class_name_shared_between_the_packages():
    """No two unrelated classes of the same name (e.g. ``ConvergenceError``) in the packages'
    public exceptions; the old macpherson name is an alias of the precise one."""
    ours = {c.__name__ for c in _classes(mx).values()}
    theirs = {c.__name__ for c in _classes(rx).values()}
    assert not ours & theirs
    assert mx.ConvergenceError is mx.EquilibriumConvergenceError
    assert mp.ConvergenceError is mp.EquilibriumConvergenceError
    assert not issubclass(mx.EquilibriumConvergenceError, rx.ConvergenceError)
    assert issubclass(mx.EquilibriumConvergenceError, mx.AssemblyError)


def test_bad_urdf_is_a_value_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/>", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.urdf"):
        mp.load_spec(bad)


def test_bad_tolerance_file_and_model_option_are_value_errors(tmp_path):
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[[variable]]\nname = 1\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.toml"):
        mp.load_tolerances(bad, spec)
    with pytest.raises(ValueError, match=r"mode = 'rigid' is not one of"):
        mp.build_model(spec, mode="rigid")


def test_reliability_input_error_is_a_value_error():
    with pytest.raises(ValueError, match=r"Normal: std must be > 0, got std=-1\.0"):
        rel.Normal(0.0, -1.0)


# ----------------------------------------------------------------------------------------------
# deeply frozen results


@pytest.fixture(scope="module")
def chain():
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    tol = mp.load_tolerances(mp.bundled("macpherson.tolerances.toml"), spec)
    travel = np.array([-0.02, 0.0, 0.02])
    sens = mp.sensitivity_sweep(mp.build_sensitivity_model(spec, tol), tol, travel)
    return sens, mp.mvfo_over_travel(sens)


def _assert_frozen(value, where: str) -> None:
    """Every array read-only, every mapping read-only, no list, all the way down."""
    if isinstance(value, np.ndarray):
        assert not value.flags.writeable, where
        with pytest.raises(ValueError, match="read-only"):
            value.flat[0] = 0 if value.dtype != object else None
    elif isinstance(value, dict):
        raise AssertionError(f"{where} is a dict")
    elif isinstance(value, list):
        raise AssertionError(f"{where} is a list")
    elif hasattr(value, "keys") and hasattr(value, "items"):
        with pytest.raises(TypeError):
            value["__new__"] = 1
        for k, v in value.items():
            _assert_frozen(v, f"{where}[{k!r}]")
    elif isinstance(value, tuple):
        for i, v in enumerate(value):
            _assert_frozen(v, f"{where}[{i}]")
    elif hasattr(value, "__dataclass_fields__") and type(value).__module__.startswith(
        (
            "macpherson.solve.sweep",
            "macpherson.sensitivity.direct",
            "macpherson.reliability",
            "reliability",
        )
    ):
        for name in value.__dataclass_fields__:
            _assert_frozen(getattr(value, name), f"{where}.{name}")


def test_sweep_result_is_deeply_frozen(chain):
    res = chain[0].sweep
    with pytest.raises(TypeError, match="does not support item assignment"):
        res.values["new"] = np.zeros(3)
    with pytest.raises(TypeError, match="does not support item assignment"):
        res.design["toe"] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        res.values["toe"][0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        res.q[0, 0] = 1.0
    _assert_frozen(res, "sweep")
    # still usable: arithmetic makes new arrays, the JSON layout is unchanged
    assert np.all(np.isfinite(res.relative("toe")))
    assert res.to_dict()["travel_mm"] == [-20.0, 0.0, 20.0]


def test_sensitivity_and_reliability_results_are_deeply_frozen(chain):
    sens, tr = chain
    with pytest.raises(ValueError, match="read-only"):
        sens.gradient["toe"][0, 0] = 1.0
    _assert_frozen(sens, "sensitivity")
    for name, r in tr.items():
        with pytest.raises(ValueError, match="read-only"):
            r.reliability[0] = 1.0
        _assert_frozen(r, name)


def test_frozen_results_pickle_and_stay_frozen(chain):
    res = pickle.loads(pickle.dumps(chain[0].sweep))
    assert list(res.values) == list(chain[0].sweep.values)
    with pytest.raises(TypeError):
        res.values["new"] = 1
    mv = rel.mvfo_from_gradient(1.0, np.array([1.0, 2.0]), np.array([0.1, 0.1]))
    back = pickle.loads(pickle.dumps(mv))
    with pytest.raises(ValueError, match="read-only"):
        back.gradient[0] = 0.0


def test_freeze_copies_what_the_caller_can_still_change():
    a = np.zeros(3)
    f = freeze({"a": a, "l": [a[:2]]})
    a[0] = 1.0  # the caller's array is untouched and stays writable
    assert f["a"][0] == 0.0 and f["l"][0][0] == 0.0
    assert isinstance(f["l"], tuple)
    ro = np.ones(2)
    ro.flags.writeable = False
    assert freeze(ro) is ro  # nothing can change it: no copy


# ----------------------------------------------------------------------------------------------
# top-level exports and the README


MAIN_CHAIN = (
    "load_spec",
    "build_model",
    "sweep",
    "travel_grid",
    "load_tolerances",
    "build_sensitivity_model",
    "sensitivity_sweep",
    "mvfo_over_travel",
    "monte_carlo_at",
    "form_at",
    "run_study",
    "StudyOptions",
    "bundled",
)


def test_top_level_exports_the_main_chain():
    for name in MAIN_CHAIN:
        assert name in mp.__all__, name
    for name in mp.__all__:
        assert getattr(mp, name) is not None, name
    for name in mx.__all__:
        assert name in mp.__all__, name


def _public_functions(module):
    for name in module.__all__:
        obj = getattr(module, name)
        if inspect.isfunction(obj):
            yield name, obj


KEYWORD_ONLY_AFTER = {
    # function: how many leading positional parameters are natural
    mp.load_spec: 1,
    mp.build_model: 1,
    mp.sweep: 2,
    mp.load_tolerances: 2,
    mp.sensitivity_sweep: 3,
    mp.mvfo_over_travel: 1,
    mp.monte_carlo_at: 4,
    mp.form_at: 4,
    mp.run_study: 2,
}


@pytest.mark.parametrize("func", list(KEYWORD_ONLY_AFTER), ids=lambda f: f.__name__)
def test_main_chain_options_are_keyword_only(func):
    params = list(inspect.signature(func).parameters.values())
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    assert len(positional) <= KEYWORD_ONLY_AFTER[func], [p.name for p in positional]
    assert all(p.default is p.empty for p in positional), "an option is positional"


@pytest.mark.parametrize("module", [mp, rel], ids=["macpherson", "reliability"])
def test_every_public_option_is_keyword_only(module):
    """Every public function of both packages: a parameter with a default is keyword-only
    (``bundled(name)``, whose one argument is the file, excepted)."""
    allowed = {"bundled"}
    bad = []
    for name, func in _public_functions(module):
        for p in inspect.signature(func).parameters.values():
            if p.kind == p.POSITIONAL_OR_KEYWORD and p.default is not p.empty:
                if name not in allowed:
                    bad.append(f"{name}({p.name}=...)")
    assert not bad, bad


def test_readme_python_snippet_runs():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "no Python snippet in the README"
    for code in blocks:
        namespace: dict = {}
        exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["rel"]["toe"].reliability.shape == namespace["res"].travel.shape


# ----------------------------------------------------------------------------------------------
# dependencies


def _imported_top_levels(package: Path) -> set[str]:
    names = set()
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def _requirement_name(req: str) -> str:
    return re.split(r"[\s<>=!~;\[(]", req.strip(), maxsplit=1)[0].lower().replace("_", "-")


def test_every_imported_package_is_declared():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    declared = {_requirement_name(r) for r in project["dependencies"]}
    for extra in project.get("optional-dependencies", {}).values():
        declared |= {_requirement_name(r) for r in extra}
    ours = {"macpherson", "reliability", "tests"}
    dists = md.packages_distributions()
    missing = {}

    def owners_of(module: str) -> set[str]:
        found = set(dists.get(module, []))
        if not found:  # installed under a prefix (Pinocchio's cmeel.prefix/...)
            tails = (f"/{module}/__init__.py", f"/{module}.py")
            for dist in md.distributions():
                if any(str(f).endswith(tails) for f in dist.files or ()):
                    found.add(dist.metadata["Name"])
        return {d.lower().replace("_", "-") for d in found}

    for module in sorted(
        _imported_top_levels(ROOT / "macpherson") | _imported_top_levels(ROOT / "reliability")
    ):
        if module in ours or module in sys.stdlib_module_names or module == "__future__":
            continue
        owners = owners_of(module)
        assert owners, f"imported module {module!r} belongs to no installed distribution"
        if not owners & declared:
            missing[module] = sorted(owners)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"


def test_meshcat_range_is_pinned():
    """The viewer relies on meshcat's internals (its server process, ZMQ protocol): a range."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    (req,) = [r for r in project["dependencies"] if _requirement_name(r) == "meshcat"]
    assert "<" in req, req


# ----------------------------------------------------------------------------------------------
# markers

#: A test using one of these fixtures carries the marker (so ``-m "not browser"`` / ``-m "not
#: dask"`` deselects every test that needs Chromium or a Dask cluster).
MARKER_OF_FIXTURE = {"browser": "browser", "dask_client": "dask"}


def test_markers_are_registered():
    ini = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    names = {m.split(":")[0] for m in ini["tool"]["pytest"]["ini_options"]["markers"]}
    assert {"browser", "dask", "slow"} <= names


def test_tests_needing_a_browser_or_dask_carry_the_marker(request):
    """Checked over the session's collected tests (the whole suite in a full run)."""
    missing = []
    for item in request.session.items:
        needed = {m for f, m in MARKER_OF_FIXTURE.items() if f in getattr(item, "fixturenames", ())}
        missing += [f"{item.nodeid}: {m}" for m in needed if item.get_closest_marker(m) is None]
    assert not missing, missing
