"""The documentation says what the code does: the CLI reference is the parser's help, the
CSV excerpt is a real map, the quoted messages are the real messages. (The pages' Python
blocks run in test_readme.py; CI builds the pages with Sphinx, warnings as errors.)"""

from __future__ import annotations

import csv
import importlib.util
import re
import sys
from pathlib import Path

import pytest

import recopt

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _text_blocks(page: str) -> list[str]:
    return re.findall(r"```text\n(.*?)```", (DOCS / page).read_text(encoding="utf-8"), re.S)


def test_the_cli_reference_is_the_parsers_help():
    spec = importlib.util.spec_from_file_location("regenerate_cli", DOCS / "regenerate_cli.py")
    regen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(regen)
    text = (DOCS / "cli.md").read_text(encoding="utf-8")
    commands = [m.group("cmd") for m in regen.BLOCK.finditer(text)]
    assert commands == ["recopt", "demo", "fit", "allocate", "feasibility", "export-c",
                        "experiment", "bench"]
    if sys.version_info[:2] <= (3, 12):  # argparse's layout changed in 3.13 (and colour)
        assert regen.regenerate(text) == text, (
            "docs/cli.md differs from the commands' --help: run python docs/regenerate_cli.py")
    else:  # every option of every command is documented
        for cmd in commands:
            for option in re.findall(r"--[\w-]+", regen.help_text(cmd)):
                assert option in text, (cmd, option)


def test_the_csv_excerpt_is_the_demo_map(tmp_path, torque_map):
    """The excerpt's rows are rows of the map `recopt demo` writes (the rig at seed 0)."""
    path = torque_map.to_csv(tmp_path / "torque_map.csv")
    written = path.read_text(encoding="utf-8").splitlines()
    excerpt = _text_blocks("csv-format.md")[0].splitlines()
    assert excerpt[0] == written[0]  # the header
    missing = [line for line in excerpt[1:] if line not in written]
    assert not missing and len(excerpt) >= 6, missing


def test_the_quoted_messages_are_the_real_ones(tmp_path, torque_map, monkeypatch):
    monkeypatch.chdir(tmp_path)  # messages name the file as it was given: rig.csv
    quoted = _text_blocks("csv-format.md")
    rows = list(csv.DictReader(torque_map.to_csv(tmp_path / "m.csv").open(encoding="utf-8")))
    bad = [dict(r) for r in rows]
    bad[5]["pressure_bar"] = "-0.2"
    _write(Path("rig.csv"), bad)
    with pytest.raises(recopt.TorqueMapError) as err:
        recopt.TorqueMap.from_csv("rig.csv")
    assert str(err.value) == quoted[1].strip()
    for r in rows:  # chamber 1 left as the raw joint torque
        if r["chamber"] == "1":
            r["torque_nm"] = repr(-float(r["torque_nm"]))
    _write(Path("rig.csv"), rows)
    with pytest.raises(recopt.TorqueMapError) as err:
        recopt.fit(recopt.TorqueMap.from_csv("rig.csv"))
    assert str(err.value) == quoted[2].strip()


def _write(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def test_the_html_build_has_a_root_index(tmp_path):
    """The built HTML opens at its root: docs/conf.py's build-finished hook writes an
    index.html there that leads to the start page (root_doc) the build writes."""
    from types import SimpleNamespace

    spec = importlib.util.spec_from_file_location("docs_conf", DOCS / "conf.py")
    conf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(conf)
    hooks = []
    conf.setup(SimpleNamespace(connect=lambda event, fn: hooks.append((event, fn))))
    assert [event for event, _ in hooks] == ["build-finished"]
    hooks[0][1](SimpleNamespace(builder=SimpleNamespace(format="html"), outdir=tmp_path), None)
    index = (tmp_path / "index.html").read_text(encoding="utf-8")
    assert f'url={conf.root_doc}.html"' in index and f'href="{conf.root_doc}.html"' in index


def test_every_promise_of_the_safety_page_names_a_test_that_exists():
    """docs/safety.md states only promises a test checks: every bullet and every paragraph
    that opens with a bold promise names a test (``file.py::test_name``, or ``::test_name``
    for the file named last), and every test it names exists."""
    text = (DOCS / "safety.md").read_text(encoding="utf-8")
    tests = ROOT / "tests"
    named, current = [], None
    for file, name in re.findall(r"`(test_\w+\.py)?::(test_\w+)`", text):
        current = file or current
        assert current, f"::{name} on docs/safety.md names no file before it"
        named.append((current, name))
    missing = [f"{f}::{n}" for f, n in named
               if not re.search(rf"^def {n}\(", (tests / f).read_text(encoding="utf-8"), re.M)]
    assert not missing, f"docs/safety.md names tests that do not exist: {missing}"
    body = text.split("\n## ", 1)[1]
    promises = [p for p in re.split(r"\n(?=- )|\n\n", body)
                if p.startswith(("- ", "**")) and not p.rstrip().endswith(":")]  # not lead-ins
    unchecked = [p[:80] for p in promises if "::test_" not in p]
    assert not unchecked and len(promises) >= 20, unchecked


def test_the_methods_table_lists_the_registered_methods():
    """docs/allocation.md's table of methods names each method of the registry once, and
    no other (the registry is the one list; the page follows it)."""
    from recopt.allocation import METHODS

    text = (ROOT / "docs" / "allocation.md").read_text(encoding="utf-8")
    table = text[text.index("| method | what it is |"):]
    table = table[: table.index("\n\n")]
    named = [name for row in table.splitlines()[2:]
             for name in re.findall(r"`(\w+)`", row.split("|")[1])]
    assert sorted(named) == sorted(METHODS)
