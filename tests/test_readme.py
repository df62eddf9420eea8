"""Every Python block of the README and of the docs/ pages runs as written (in a folder
where `recopt demo` has run, as the Quickstart says)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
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


def _own_rig_block() -> str:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    found = re.search(r"## Your own rig, end to end\n.*?```bash\n(.*?)```", readme, re.S)
    assert found, "the README lost its own-rig walkthrough"
    return found.group(1)


def test_the_own_rig_walkthrough_runs_as_written(tmp_path):
    """The walkthrough's shell block, run by bash in an empty folder: CSV → fit → report →
    allocate → export-c → a C program that must meet the demand (its exit status)."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) on PATH: step 5 of the walkthrough compiles C")
    # the venv's console script, as after `pip install .`
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent),
                                                 os.environ.get("PATH", "")]))
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", _own_rig_block()], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    for name in ("my_model.json", "my_report/residuals.png", "my_c/act1.h", "my_controller"):
        assert (tmp_path / name).exists(), name
    assert '"status": "feasible"' in done.stdout
    assert done.stdout.rstrip().endswith("status 0")
