"""The family × feature matrix (recopt.features): every cell run — a feature marked as
running for a family runs, a refused one raises its stated reason — and docs/features.md
is the matrix."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from recopt.errors import BackendUnavailableError, RecoptError
from recopt.features import FAMILIES, Workbench, feature_matrix, matrix_table

ROWS = feature_matrix()


@pytest.fixture(scope="module")
def workbench(tmp_path_factory) -> Workbench:
    return Workbench.build(tmp_path_factory.mktemp("features"))


def test_every_registered_feature_has_a_row():
    """The rows come from the registries: every fit argument, method, study, precision and
    CLI command appears (the generators raise for one without a row)."""
    import inspect

    from recopt.allocation import METHODS
    from recopt.codegen import PRECISIONS
    from recopt.model import fit

    names = {f.name for f in ROWS}
    for arg in inspect.signature(fit).parameters:
        if arg != "torque_map":
            assert f"fit({arg}=…)" in names
    for method in METHODS:
        assert f"method={method!r}" in names
    for precision in PRECISIONS:
        assert f"export_c(precision={precision!r})" in names
    assert len(names) == len(ROWS)  # one row each
    assert all(set(f.refused) <= set(FAMILIES) for f in ROWS)


@pytest.mark.parametrize("feature", ROWS, ids=lambda f: f"{f.area}:{f.name}")
@pytest.mark.parametrize("family", FAMILIES)
def test_the_cell_runs_or_is_refused_with_its_reason(workbench, feature, family):
    if feature.runs_for(family):
        try:
            feature.probe(workbench, family)
        except BackendUnavailableError as e:
            pytest.skip(str(e))
        except RecoptError as e:
            if "C compiler" in str(e) and shutil.which("cc") is None:
                pytest.skip(str(e))
            raise
    else:
        with pytest.raises(RecoptError, match=_literal(feature.refused[family])):
            feature.probe(workbench, family)


def _literal(text: str) -> str:
    import re

    return re.escape(text)


def test_the_docs_page_is_the_matrix():
    page = Path(__file__).resolve().parents[1] / "docs" / "features.md"
    assert matrix_table() in page.read_text(encoding="utf-8"), (
        "docs/features.md is stale: run python docs/regenerate_features.py")
