"""Package-level promises: light import, curated namespace, typed errors."""

from __future__ import annotations

import subprocess
import sys

import recopt


def test_import_recopt_does_not_import_heavy_backends():
    code = ("import sys, recopt; heavy = [m for m in ('cvxpy', 'osqp', 'matplotlib', 'numba') "
            "if m in sys.modules]; print(','.join(heavy))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == ""


def test_public_names_are_exported():
    for name in recopt.__all__:
        assert hasattr(recopt, name), name
    assert callable(recopt.fit) and callable(recopt.virtual_srec)


def test_errors_also_inherit_the_builtin_a_caller_would_catch():
    assert issubclass(recopt.TorqueMapError, ValueError)
    assert issubclass(recopt.ModelFileError, recopt.ModelError)
    assert issubclass(recopt.BackendUnavailableError, ImportError)
    assert issubclass(recopt.ExtrapolationWarning, recopt.RecoptWarning)
