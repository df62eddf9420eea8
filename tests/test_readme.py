"""Every Python block of the README runs as written (in a folder where `recopt demo` has
run, as its Quickstart says)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory, model):
    """What `recopt demo` leaves in the working folder (the model file the blocks read)."""
    root = tmp_path_factory.mktemp("readme")
    (root / "recopt-demo").mkdir()
    model.save(root / "recopt-demo" / "model.json")
    return root


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, demo_folder, monkeypatch):
    monkeypatch.chdir(demo_folder)
    exec(compile(BLOCKS[index], f"README.md block {index}", "exec"), {"__name__": "readme"})
