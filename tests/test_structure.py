"""The package's structure: no import circle, no private name used across modules, one
place that knows the model families, capabilities read off the method registry, and one
allocation pipeline for every family (the cases where the pipelines used to disagree)."""

from __future__ import annotations

import ast
import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import recopt
from recopt import Allocator, ConfigurationError, Status
from recopt.allocation import METHODS, MethodInfo, methods_for, methods_where, qp_backends
from recopt.allocation.kernels import box_qp

PACKAGE = Path(recopt.__file__).parent


def _modules() -> dict[str, tuple[Path, bool]]:
    """Every module of recopt: dotted name → (path, is a package)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if package else parts)] = (path, package)
    return out


def _runtime_imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """The import statements that run (also inside functions), not those under
    ``if TYPE_CHECKING:``."""
    typing_only: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                typing_only.update(id(n) for n in ast.walk(child))
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
            and id(n) not in typing_only]


def _target(module: str, package: bool, node: ast.ImportFrom) -> str:
    """The module an ``ImportFrom`` imports from (absolute)."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".")[: None if package else -1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _import_graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, (path, package) in mods.items():
        for node in _runtime_imports(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                graph[m].update(a.name for a in node.names if a.name in mods)
                continue
            target = _target(m, package, node)
            for a in node.names:
                sub = f"{target}.{a.name}"
                graph[m].add(sub if sub in mods else target)
        graph[m] &= set(mods)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
                found.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_recopt_imports_in_no_circle():
    """Counting the imports inside functions too: a circle hidden in a function is still
    one (the model package had _fit ↔ _spline ↔ _schema ↔ _model)."""
    assert _cycles(_import_graph()) == []


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def _private_uses(path: Path, module: str, package: bool, mods: set[str]) -> list[str]:
    """``from x import _name`` (not a submodule) and ``alias._name`` for an imported recopt
    module ``alias``, in one file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found, aliases = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            target = _target(module, package, node)
            if not (target == "recopt" or target.startswith("recopt.")):
                continue
            for a in node.names:
                if f"{target}.{a.name}" in mods:
                    aliases.add(a.asname or a.name)
                elif a.name.startswith("_") and not a.name.startswith("__"):
                    found.append(f"{path.name}:{node.lineno} from {target} import {a.name}")
        elif isinstance(node, ast.Import):
            aliases.update(a.asname or a.name.split(".")[0] for a in node.names
                           if a.name.startswith("recopt"))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                and not node.attr.startswith("__") and isinstance(node.value, ast.Name)
                and node.value.id in aliases):
            found.append(f"{path.name}:{node.lineno} {node.value.id}.{node.attr}")
    return found


def test_no_private_name_is_used_across_modules():
    """A name another module needs is public in a module named for what it holds; private
    modules (``_foo.py``) may be imported inside the package, their private names not."""
    mods = _modules()
    found = [use for m, (path, package) in mods.items()
             for use in _private_uses(path, m, package, set(mods))]
    assert found == []


def test_the_private_name_check_catches_both_forms(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("from recopt.allocation.kernels.pipeline import _store\n"
                 "from recopt.allocation.kernels import pipeline\n"
                 "pipeline._finish\n")
    found = _private_uses(f, "recopt.x", False, set(_modules()))
    assert len(found) == 2 and "_store" in found[0] and "pipeline._finish" in found[1]


def test_only_the_family_table_reads_pressure_model():
    """Nothing outside the model classes and ``recopt.allocation.families`` compares a
    ``pressure_model`` string: every other place asks the model's Family."""
    found = []
    for m, (path, _) in _modules().items():
        if m.startswith("recopt.model") or m == "recopt.allocation.families":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Compare) and "pressure_model" in ast.unparse(node):
                found.append(f"{m}:{node.lineno}")
    assert found == []


def test_every_family_names_what_exists(model, spline_model):
    from recopt.allocation import FAMILIES, family_of

    assert family_of(model).name == "linear" and family_of(spline_model).name == "spline"
    for family in FAMILIES.values():
        assert family.default_method in family.methods()
        for what in ("feasible_region", "c_model"):
            assert callable(family.load(what))


def test_an_unknown_family_is_refused_with_the_list():
    from recopt.allocation import family_of

    with pytest.raises(ConfigurationError, match=r"pressure_model='quadratic', which no model "
                       r"family has; families: 'linear' \(linear in pressure\), 'spline'"):
        family_of(types.SimpleNamespace(pressure_model="quadratic"))


# -- capabilities as data ----------------------------------------------------------------------

def test_capability_lists_are_read_off_the_registry():
    from recopt.bench import ALL_METHODS

    assert list(ALL_METHODS) == methods_for("linear")
    assert qp_backends() == [m for m, i in METHODS.items()
                             if i.backend and "linear" in i.families]
    assert set(methods_where(concurrent=False)) >= set(qp_backends())
    for name, info in METHODS.items():
        assert info.families and None in info.priorities, name


@pytest.fixture
def fake_method(monkeypatch):
    """A method registered only in the registry, whose module is made here: the exact box
    QP's weighted solve under another name, numba-compiled as any kernel."""
    from recopt.allocation._method import Kind, MethodImpl

    module = types.ModuleType("recopt_fake_method")
    module.OPTIONS = ()

    def build(settings, model):
        params = np.array([settings.weights[0], settings.weights[1], 0.0])
        return MethodImpl(Kind.NUMBA, params, solve=box_qp.pipeline_solve_weighted)

    module.build = build
    monkeypatch.setitem(sys.modules, "recopt_fake_method", module)
    monkeypatch.setitem(METHODS, "fake", MethodInfo("recopt_fake_method", "a test's method",
                                                    concurrent=False))
    return "fake"


def test_a_registered_method_is_known_everywhere(fake_method, model):
    """Registering a method is all it takes: the Allocator runs it through the one
    pipeline, the family lists it, the capability queries and the refusals name it."""
    assert fake_method in methods_for("linear") and fake_method in methods_where(
        concurrent=False)
    a = Allocator(model, method=fake_method)
    ref = Allocator(model)
    for args in ((0.3, 5.0, 20.0), (0.3, 500.0, 20.0), (math.nan, 1.0, 1.0)):
        assert repr(a.allocate(*args)[:11]) == repr(ref.allocate(*args)[:11])
    with pytest.raises(ConfigurationError, match="priority='torque' is solved by methods "
                       "'exact', 'nonlinear' and 'compiled' only; 'fake'"):
        Allocator(model, method=fake_method, priority="torque")
    with pytest.raises(ConfigurationError, match="unknown allocation method 'nope'.*fake "
                       r"\(a test's method\)"):
        Allocator(model, method="nope")


# -- one pipeline: the cases where the copies disagreed ---------------------------------------

@pytest.mark.parametrize("branch", [math.nan, math.inf, 2e9, "z"])
def test_a_branch_that_is_not_a_number_is_invalid_for_every_family(model, spline_model,
                                                                    branch):
    """The nonlinear pipeline used to drop the branch: a NaN branch was FEASIBLE there and
    INVALID on a linear model and in the C. Now one rule, scalar and batch."""
    for m in (model, spline_model):
        a = Allocator(m)
        r = a.allocate(0.1, 2.0, 15.0, branch=branch)
        assert r.status is Status.INVALID and (r.p1, r.p2) == (0.4, 0.4)
        b = a.allocate_batch([0.1, 0.1], [2.0, 2.0], [15.0, 15.0], branch=[branch, 0.0])
        assert list(b.status) == [Status.INVALID, a.allocate(0.1, 2.0, 15.0).status]


def test_raw_solve_runs_the_methods_own_box_solve(model):
    """raw_solve on ``exact`` is the compiled box QP itself; on a Python method its solve."""
    E, r = model.matrices(0.2)
    args = (E[0, 0], E[0, 1], E[1, 0], E[1, 1], r[0], r[1], 3.0, 25.0, 0.4, 6.0, 0.4, 6.0)
    a = Allocator(model)
    assert a.raw_solve(*args) == box_qp.pipeline_solve_weighted(a.params, 0.2, *args)


@pytest.mark.parametrize("method", ["nonlinear", "compiled"])
def test_raw_solve_refuses_a_method_without_a_box_solve(spline_model, method):
    """It used to run the linear exact QP for ``nonlinear`` silently and raise TypeError
    for ``compiled``."""
    from recopt.codegen import find_c_compiler

    if method == "compiled" and find_c_compiler() is None:
        pytest.skip("no C compiler")
    a = Allocator(spline_model, method=method)
    why = ("the C library is a whole pipeline" if method == "compiled"
           else "it solves the model nonlinear in pressure itself")
    with pytest.raises(ConfigurationError, match=f"raw_solve: method '{method}' has no box "
                       f"solve of its own to run on a given E and r \\({why}\\); allocate"
                       r"\(\) runs it. Methods with a box solve: exact, osqp"):
        a.raw_solve(1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.4, 6.0, 0.4, 6.0)


@pytest.mark.parametrize("method", list(METHODS))
def test_each_methods_capabilities_are_what_it_does(method, model_for, torque_map):
    """MethodInfo is the statement every list is derived from, so it is checked against
    the built method: the priorities it accepts, whether its batch is compiled, whether
    generate_c exports it."""
    from recopt.allocation import Kind
    from recopt.codegen import find_c_compiler, generate_c

    info = METHODS[method]
    if method == "compiled" and find_c_compiler() is None:
        pytest.skip("no C compiler")
    if info.backend:
        pytest.importorskip(info.backend)
    options = {"torque_map": torque_map} if "torque_map" in info.needs else None
    m = model_for(method)
    a = Allocator(m, method=method, options=options)
    assert (a.kind in (Kind.NUMBA, Kind.NATIVE)) == info.compiled_batch
    for priority in (None, "torque", "stiffness"):
        if priority in info.priorities:
            Allocator(m, method=method, priority=priority, options=options)
        else:
            with pytest.raises(ConfigurationError, match="is solved by methods"):
                Allocator(m, method=method, priority=priority, options=options)
    if info.exportable:
        header, source = generate_c(a)
        assert "_allocate(" in header and "_allocate(" in source
    else:
        with pytest.raises(ConfigurationError, match="export_c exports the"):
            generate_c(a)
