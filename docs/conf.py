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
