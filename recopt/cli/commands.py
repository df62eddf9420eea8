"""The ``recopt`` parser, assembled from every command module in the order ``--help``
lists them; each module adds its own parser (``add_parser``) with the function that runs
it and the :class:`~.outputs.OutputPlan` of what it writes."""

from __future__ import annotations

from . import (
    allocate_command,
    bench_command,
    demo_command,
    experiment_command,
    export_command,
    feasibility_command,
    fit_command,
)
from .exit_status import EXIT_CODES
from .parser import RecoptParser

__all__ = ["COMMAND_MODULES", "build_parser"]

#: The command modules, in the order of the commands in ``recopt --help``.
COMMAND_MODULES = (demo_command, fit_command, allocate_command, feasibility_command,
                   export_command, experiment_command, bench_command)


def build_parser() -> RecoptParser:
    """The argument parser of the ``recopt`` command."""
    from .._version import __version__

    parser = RecoptParser(prog="recopt", description="Torque and stiffness allocation for "
                          "pneumatic REC actuators: rig data → fitted model → chamber "
                          "pressures.", epilog=EXIT_CODES)
    parser.add_argument("--version", action="version", version=f"recopt {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND",
                                     parser_class=RecoptParser)
    commands.required = True
    for module in COMMAND_MODULES:
        module.add_parser(commands)
    return parser
