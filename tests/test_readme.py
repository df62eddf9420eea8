"""Every Python block of the README and of the docs/ pages runs as written (in a folder
where `recopt demo` has run, as the Quickstart says)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCKS = [(page.relative_to(ROOT).as_posix(), i, code) for page in PAGES
          for i, code in enumerate(re.findall(r"```python\n(.*?)```",
                                              page.read_text(encoding="utf-8"), re.S))]


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory, model):
    """What `recopt demo` leaves in the working folder (the model file the blocks read)."""
    root = tmp_path_factory.mktemp("readme")
    (root / "recopt-demo").mkdir()
    model.save(root / "recopt-demo" / "model.json")
    return root


def test_the_readme_has_its_complete_example():
    assert [b for b in BLOCKS if b[0] == "README.md"], "the README lost its example"


@pytest.mark.parametrize("page, index, code", BLOCKS, ids=[f"{p}:{i}" for p, i, _ in BLOCKS])
def test_block_runs(page, index, code, demo_folder, monkeypatch):
    monkeypatch.chdir(demo_folder)
    exec(compile(code, f"{page} block {index}", "exec"), {"__name__": "readme"})
