"""Sphinx configuration: the Markdown pages of docs/ (and the README) with MyST, and the
API reference from the numpydoc docstrings.

Build (CI does, with warnings as errors)::

    pip install '.[docs]'
    sphinx-build -W --keep-going -b html -c docs . docs/_build/html

The source directory is the repository root, so that the README and the pages link to each
other, to figures and to benchmark results with the same relative paths that work on the
repository page; ``include_patterns`` keeps the build to the documentation.
"""

from __future__ import annotations

import recopt

project = "recopt"
author = "the recopt developers"
copyright = "2026, the recopt developers (MIT licence)"
release = recopt.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc"]
root_doc = "docs/index"
include_patterns = ["README.md", "docs/*.md", "benchmarks/results/*.md",
                    "benchmarks/results/experiments/*.md"]
exclude_patterns = ["docs/_build", ".ci-venv", "**/.ipynb_checkpoints"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}

myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters sections say the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

html_theme = "alabaster"
html_title = f"recopt {release}"

# The source root is the repository, so the pages land under docs/ in the output; a root
# index.html sends a browser opening the build folder to the documentation's start page.
ROOT_INDEX = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>recopt documentation</title>
<meta http-equiv="refresh" content="0; url=docs/index.html">
<link rel="canonical" href="docs/index.html"></head>
<body><p><a href="docs/index.html">recopt documentation</a></p></body></html>
"""


def write_root_index(app, exception) -> None:  # type: ignore[no-untyped-def]
    """Sphinx ``build-finished`` hook: write ``index.html`` at the HTML output's root."""
    if exception is None and app.builder.format == "html":
        from pathlib import Path

        (Path(app.outdir) / "index.html").write_text(ROOT_INDEX, encoding="utf-8")


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("build-finished", write_root_index)
