"""Package-level promises: light import, curated namespace, typed errors."""

from __future__ import annotations

import subprocess
import sys

import recopt

HEAVY = ("casadi", "scipy", "cvxpy", "osqp", "daqp", "quadprog", "proxsuite", "matplotlib",
         "dask", "tqdm", "numba")


def _loaded_after(code: str) -> set[str]:
    """Top-level and scipy sub-packages a fresh interpreter has imported after ``code``."""
    probe = (code + "\nimport sys\nprint(' '.join(sorted({m if m.startswith('scipy.') else "
             "m.split('.')[0] for m in sys.modules if m.split('.')[0] in "
             f"{HEAVY!r}}})))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       check=True)
    return set(r.stdout.split())


def test_import_recopt_imports_no_heavy_dependency():
    assert _loaded_after("import recopt") == set()


def test_load_and_allocate_need_no_casadi_scipy_or_solvers(tmp_path, model):
    """A controller that loads a model file and allocates: no CasADi, no solvers, no
    plotting; scipy only as far as numba's own compiler imports it (the same modules as
    compiling any function with numba)."""
    path = model.save(tmp_path / "m.json")
    load = f"import recopt\nm = recopt.RECModel.load({str(path)!r})\n"
    assert _loaded_after(load) == set()
    exact = _loaded_after(load + "a = recopt.Allocator(m)\na.allocate(0.3, 1.0, 20.0)\n"
                          "a.allocate_batch([0.3], 1.0, 20.0)")
    numba_alone = _loaded_after("import numba\nnumba.njit(lambda x: x + 1.0)(1.0)")
    assert "numba" in exact and exact <= numba_alone | {"numba"}


def test_public_names_are_exported():
    for name in recopt.__all__:
        assert hasattr(recopt, name), name
    assert callable(recopt.fit) and callable(recopt.virtual_srec)


def test_errors_also_inherit_the_builtin_a_caller_would_catch():
    assert issubclass(recopt.TorqueMapError, ValueError)
    assert issubclass(recopt.ModelFileError, recopt.ModelError)
    assert issubclass(recopt.BackendUnavailableError, ImportError)
    assert issubclass(recopt.ExtrapolationWarning, recopt.RecoptWarning)
