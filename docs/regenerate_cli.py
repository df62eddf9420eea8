"""Rewrite the ``--help`` blocks of docs/cli.md from the live parser.

Run ``python docs/regenerate_cli.py`` after changing a command's options;
``tests/test_docs.py`` fails while a block differs from the parser's help.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

CLI_MD = Path(__file__).with_name("cli.md")
#: The help is formatted at this width, whatever the terminal (argparse reads COLUMNS).
WIDTH = "88"
BLOCK = re.compile(r"(<!-- help: (?P<cmd>[\w-]+) -->\n```text\n)(?P<body>.*?)(```\n)", re.S)


def help_text(command: str) -> str:
    """The ``recopt COMMAND --help`` text at :data:`WIDTH` columns."""
    from recopt.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = WIDTH
    try:
        parser = build_parser()
        if command == "recopt":
            return parser.format_help()
        return parser.commands[command].format_help()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def regenerate(text: str) -> str:
    """``text`` with every help block replaced by the live help."""
    return BLOCK.sub(lambda m: m.group(1) + help_text(m.group("cmd")) + m.group(4), text)


if __name__ == "__main__":
    from recopt._atomic import write_text

    write_text(CLI_MD, regenerate(CLI_MD.read_text(encoding="utf-8")), encoding="utf-8")
    print(f"wrote {CLI_MD}")
