"""Every public name has a numpydoc docstring, every parameter is documented, and every
physical quantity says its unit (as python-control checks its docstrings)."""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

#: The public namespaces: their ``__all__`` is the API.
NAMESPACES = ("recopt", "recopt.allocation", "recopt.model", "recopt.data",
              "recopt.feasibility", "recopt.plant", "recopt.sim", "recopt.codegen",
              "recopt.units")
#: Parameter names that carry a physical quantity, and the units their description may
#: name (any one of them).
UNITS = r"(rad|deg|N·m|N m|bar|\bs\b|ms|1/\(N·m|N·m/rad|N·m/deg|/s\b|Hz|°)"
PHYSICAL = {"theta", "thetas", "p1", "p2", "p_min", "p_max", "tau_d", "K_d", "torque",
            "stiffness", "torque_d", "stiffness_d", "pressure", "dt", "rate_limit",
            "deflection", "supply", "supplies", "p_prev", "theta_range", "time"}


def _public() -> list[tuple[str, object]]:
    seen, out = set(), []
    for ns in NAMESPACES:
        mod = importlib.import_module(ns)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or id(obj) in seen:
                continue
            seen.add(id(obj))
            out.append((f"{ns}.{name}", obj))
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if (not attr.startswith("_") and inspect.isfunction(member)
                            and member.__module__.startswith("recopt")):
                        out.append((f"{ns}.{name}.{attr}", member))
    return out


PUBLIC = _public()


@pytest.mark.parametrize(("name", "obj"), PUBLIC, ids=[n for n, _ in PUBLIC])
def test_public_names_have_docstrings_with_documented_parameters(name, obj):
    doc = inspect.getdoc(obj)
    assert doc and len(doc) > 20, f"{name} has no docstring"
    if not inspect.isfunction(obj):
        return
    params = [p for p in inspect.signature(obj).parameters.values()
              if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL,
                                                                  p.VAR_KEYWORD)]
    if len(params) <= 1 and "Parameters" not in doc:
        return  # a one-argument function may say it in a sentence
    assert "Parameters\n----------" in doc, f"{name}: no numpydoc Parameters section"
    section = doc.split("Parameters\n----------", 1)[1].split("\n\n", 1)[0]
    entries = _entries(doc)
    for p in params:
        assert p.name in entries, f"{name}: parameter {p.name!r} is not documented"
        if p.name in PHYSICAL:
            assert re.search(UNITS, entries[p.name]), \
                f"{name}: parameter {p.name!r} does not say its unit: {entries[p.name]!r}"
    assert section


def _entries(doc: str) -> dict[str, str]:
    """Parameter name → its header line and description (numpydoc; 'a, b : type' allowed)."""
    body = doc.split("Parameters\n----------", 1)[1]
    body = re.split(r"\n(Returns|Raises|Yields|Notes|Examples|See Also|Attributes)\n-+", body)[0]
    out: dict[str, str] = {}
    current: list[str] = []
    text = ""
    for line in body.splitlines():
        if line and not line.startswith(" ") and (" : " in line or re.match(r"^\w+(, \w+)*$",
                                                                             line)):
            for n in current:
                out[n] = text
            current = [n.strip() for n in line.split(" : ")[0].split(",")]
            text = line
        else:
            text += "\n" + line
    for n in current:
        out[n] = text
    return out
