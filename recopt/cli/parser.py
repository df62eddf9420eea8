"""The argument parser class of ``recopt`` and of each of its commands.

:class:`RecoptParser` records what argparse keeps private: the options it was given
(:attr:`~RecoptParser.arguments`) and its commands (:attr:`~RecoptParser.commands`), which
:mod:`.strict_parsing` and ``docs/regenerate_cli.py`` read.
"""

from __future__ import annotations

import argparse
from typing import Any, NoReturn, Protocol

__all__ = ["Commands", "RecoptParser"]


class RecoptParser(argparse.ArgumentParser):
    """No abbreviations (``--stiffness`` must not mean ``--stiffness-nm-per-deg``: a 57×
    unit error); errors in one line."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["allow_abbrev"] = False
        #: Every argument added, ``-h/--help`` first, in order.
        self.arguments: list[argparse.Action] = []
        #: Command name → its parser, once :meth:`add_subparsers` was called.
        self.commands: dict[str, RecoptParser] = {}
        super().__init__(*args, **kwargs)

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:
        action = super().add_argument(*args, **kwargs)
        self.arguments.append(action)
        return action

    def add_subparsers(self, **kwargs: Any) -> Any:
        action = super().add_subparsers(**kwargs)
        self.commands = action.choices
        return action

    def options(self) -> list[str]:
        """Every option string (``-h``, ``--help``, ...), in the order they were added."""
        return [o for action in self.arguments for o in action.option_strings]

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


class Commands(Protocol):
    """What :meth:`RecoptParser.add_subparsers` returns, as a command module uses it."""

    def add_parser(self, name: str, **kwargs: Any) -> RecoptParser:
        """A new command's parser."""
        ...
