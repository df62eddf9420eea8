"""The exit statuses of the ``recopt`` command, and the help text that lists them."""

from __future__ import annotations

__all__ = ["EXIT_CODES", "EXIT_INTERNAL", "EXIT_NOT_FEASIBLE"]

#: ``allocate --strict``: the allocation was computed but is not FEASIBLE.
EXIT_NOT_FEASIBLE = 3
#: An exception the command does not expect: a bug, reported in one line.
EXIT_INTERNAL = 1
#: The statuses as the main ``--help`` lists them (its epilog).
EXIT_CODES = ("exit status: 0 success; 2 wrong arguments, invalid input files or "
              "unwritable outputs (one line on stderr); 3 'allocate --strict' with an "
              "allocation that is not FEASIBLE; 1 an internal error (a bug: one line, "
              "please report it)")
