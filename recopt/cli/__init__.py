"""Command line: ``recopt demo | fit | allocate | feasibility | export-c | experiment |
bench``.

Every sub-command has ``--help``; options are never abbreviated. Exit status: 0 on
success (``allocate`` also when the allocation is not FEASIBLE: its status is in the JSON;
with ``--strict`` such an allocation exits 3); 2 for wrong arguments, unreadable or
invalid input files and unwritable outputs, each reported in one line on stderr
(``recopt COMMAND: error: ...``); 1 for an internal error (a bug in recopt), also one line,
never a traceback. Output paths are checked before any work starts (writable, not a
folder where a file is written, not one of the inputs); existing output files are refused
unless ``--force``. Warnings (e.g. a poor fit) are one line each on stderr (``recopt
COMMAND: warning: ...``). A reader that closes the pipe early (``recopt experiment list |
head -1``) ends the command quietly with status 0.

The package, one module per job: :mod:`.commands` assembles the parser from one module per
command (``demo_command``, ``fit_command``, ``allocate_command``, ``feasibility_command``,
``export_command``, ``experiment_command``, ``bench_command``; each adds its parser, runs
it and states what it writes); :mod:`.parser` is the parser class, :mod:`.arg_types` and
:mod:`.options` the values and options the commands share, :mod:`.strict_parsing` what
argparse leaves loose, :mod:`.outputs` the check of the outputs before any work,
:mod:`.text` how the commands print, :mod:`.exit_status` the statuses and
:mod:`.entry_point` :func:`main`, which maps what a command raises to them.
"""

from __future__ import annotations

from .bench_command import ALLOCATION_TITLE as ALLOCATION_TITLE
from .commands import build_parser as build_parser
from .entry_point import main
from .exit_status import EXIT_INTERNAL as EXIT_INTERNAL
from .exit_status import EXIT_NOT_FEASIBLE as EXIT_NOT_FEASIBLE
from .feasibility_command import MAX_LEVELS as MAX_LEVELS
from .fit_command import REPORT_FILES as REPORT_FILES

# ``main`` is the command's one entry point; the names re-exported above stay importable
# from here as before the package (the tests and docs/regenerate_cli.py read them)
__all__ = ["main"]
