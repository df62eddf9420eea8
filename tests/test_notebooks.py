"""The notebooks run end to end (small sizes), so they cannot rot."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_the_three_notebooks():
    assert {p.stem for p in NOTEBOOKS} == {"feasibility_regions", "reproduce_paper",
                                           "allocation_tour"}


def test_notebooks_are_stored_with_current_outputs():
    """Stored executed (they read on the repository page), by notebooks/regenerate.py,
    whose stamp of the code cells must match the code: outputs from older code fail."""
    import importlib.util

    nbformat = pytest.importorskip("nbformat")
    spec = importlib.util.spec_from_file_location("regenerate", NOTEBOOKS[0].parent /
                                                  "regenerate.py")
    assert spec is not None and spec.loader is not None
    regenerate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(regenerate)
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert all(c.execution_count is not None for c in code), path.name
        assert any(c.outputs for c in code), path.name
        stamp = nb.metadata.get("recopt", {}).get("code_sha256")
        assert stamp == regenerate.code_hash(nb), (
            f"{path.name}: its outputs are older than its code; run "
            "python notebooks/regenerate.py")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("RECOPT_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()  # raises CellExecutionError with the failing cell's traceback
    assert os.environ["RECOPT_NOTEBOOK_QUICK"] == "1"
