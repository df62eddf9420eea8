"""What argparse leaves loose, checked around its parsing: a misspelt command or option
named with the nearest right one, unknown arguments reported by the command they were
given to, and ``--option=--`` refused."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import NoReturn

from .parser import RecoptParser

__all__ = ["misspelt_first", "one_value_each", "unrecognized"]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def misspelt_first(parser: RecoptParser, argv: list[str]) -> None:
    """A mistyped command or option, named with the nearest right one before argparse
    parses: argparse would otherwise list the choices without a suggestion, or report a
    required option as missing when it was only misspelt (``--thetadeg 30``)."""
    import difflib

    commands = parser.commands
    command = next((a for a in argv if not a.startswith("-")), None)
    if command is None:
        return
    if command not in commands:
        close = difflib.get_close_matches(command, list(commands), n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]}?" if close else ""
        choices = ", ".join(map(repr, commands))
        parser.error(f"argument COMMAND: invalid choice: {command!r} (choose from {choices})"
                     f"{hint}")
    tokens = argv[argv.index(command) + 1:]
    rest = tokens[:tokens.index("--")] if "--" in tokens else tokens
    options = set(commands[command].options())
    unknown: list[str] = []
    for i, a in enumerate(rest):
        if a.startswith("--") and a.split("=", 1)[0] not in options:
            unknown.append(a)
            value = rest[i + 1] if "=" not in a and i + 1 < len(rest) else None
            if value is not None and (not value.startswith("-") or _is_number(value)):
                unknown.append(value)  # its value too, as argparse lists it
    if unknown:
        unrecognized(parser, command, unknown)


def one_value_each(parser: RecoptParser, args: argparse.Namespace) -> None:
    """Refuse ``--option=--``, which argparse (3.11) reads as the end of the options and so
    as an empty list of values, past the option's type check."""
    subparser = parser.commands[args.command]
    for action in subparser.arguments:
        if (action.option_strings and action.nargs is None
                and isinstance(getattr(args, action.dest, None), list)):
            subparser.error(f"argument {'/'.join(action.option_strings)}: expected one value")


def unrecognized(parser: RecoptParser, command: str, extra: Sequence[str]) -> NoReturn:
    """The sub-command's own error for arguments it does not know, with the nearest of its
    options for each misspelt one (the main parser would only say ``recopt: error``)."""
    import difflib

    subparser = parser.commands[command]
    options = subparser.options()
    hints = []
    for token in extra:
        name = token.split("=", 1)[0]
        if name.startswith("-") and name not in options:
            close = difflib.get_close_matches(name, options, n=1, cutoff=0.6)
            if close:
                hints.append(f"{close[0]} for {name}")
    message = f"unrecognized arguments: {' '.join(extra)}"
    if len(hints) == 1:
        message += f"; did you mean {hints[0].split(' for ')[0]}?"
    elif hints:
        message += f"; did you mean {', '.join(hints)}?"
    subparser.error(message)
