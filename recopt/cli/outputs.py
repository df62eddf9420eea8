"""The check, before any work, that a command can write its outputs.

Each command states what it reads and writes as an :class:`OutputPlan`, from its arguments
alone; :func:`check_outputs` refuses a plan that would overwrite an input, write one file
twice, replace an existing file without ``--force`` or write where nothing can be created.
The argument types of :mod:`.arg_types` check single paths as argparse reads them, with
:func:`nearest_existing` and the wording of :data:`IS_A_FOLDER` and :data:`NOT_A_FOLDER`.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RecoptError

__all__ = ["IS_A_FOLDER", "NOT_A_FOLDER", "OutputPlan", "check_outputs", "nearest_existing"]

#: Why a file cannot be written: ``{0}`` (the path as shown) is a folder.
IS_A_FOLDER = "{0} is a folder, expected a file name"
#: Why nothing can be written into ``{0}``: ``{1}``, the nearest existing path, is a file.
NOT_A_FOLDER = "cannot write into {0}: {1} exists and is not a folder"


@dataclass
class OutputPlan:
    """What a command would read and write, known from its arguments alone."""

    #: Every file it writes.
    files: list[Path] = field(default_factory=list)
    #: Folders it writes into (created if missing).
    folders: list[Path] = field(default_factory=list)
    #: Folders of many outputs: refused without --force if they hold anything.
    whole: list[Path] = field(default_factory=list)
    #: Files it reads.
    inputs: list[Path] = field(default_factory=list)


def nearest_existing(path: Path) -> Path:
    """``path`` itself if it exists, else its nearest existing parent (else the root of the
    path, which need not exist: a relative path from a removed working folder)."""
    return next(p for p in (path, *path.parents) if p.exists() or p == p.parent)


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same inode (hard and symbolic links
    included) or, if one does not exist yet, the same resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _unwritable(folder: Path) -> str | None:
    """Why files cannot be written into ``folder`` (created if missing), or None.

    Permissions alone do not tell (root passes every permission check, and /proc or a
    read-only mount refuse anyway): a file, or for a missing folder a folder, is created
    there and removed again."""
    import tempfile

    existing = nearest_existing(folder)
    if not existing.is_dir():
        return NOT_A_FOLDER.format(f"'{folder}'", f"'{existing}'")
    try:
        if existing == folder:
            fd, probe = tempfile.mkstemp(prefix=".recopt-probe-", dir=folder)
            os.close(fd)
            os.unlink(probe)
        else:
            os.rmdir(tempfile.mkdtemp(prefix=".recopt-probe-", dir=existing))
    except OSError as e:
        what = (f"a file cannot be created there ({e.strerror or e})" if existing == folder
                else f"no folder can be created in '{existing}' ({e.strerror or e})")
        return f"cannot write into '{folder}': {what}"
    return None


def check_outputs(args: argparse.Namespace) -> str | None:
    """Why the command cannot write its outputs, or None; run before any work.

    ``args.plan(args)`` is the command's :class:`OutputPlan`; a RecoptError it raises (an
    output name that cannot be used) is the reason.
    """
    try:
        plan: OutputPlan = args.plan(args)
    except RecoptError as e:
        return str(e)
    force = getattr(args, "force", False)
    named: dict[str, Path] = {}
    for f in plan.files:
        for i in plan.inputs:
            if _same_file(f, i):
                return (f"the output {f} is the input {i}: refusing to overwrite it (with "
                        "--force too); write it under another name")
        key = os.path.realpath(f)
        if key in named:
            return f"the outputs {named[key]} and {f} are the same file"
        named[key] = f
    folders = list(plan.folders)
    for f in plan.files:
        if f.is_dir():
            return IS_A_FOLDER.format(f"'{f}'")
        if f.exists() and not f.is_file():  # a device such as /dev/null: written in place
            if not os.access(f, os.W_OK):
                return f"cannot write '{f}': permission denied"
            continue
        if f.is_file() and not force:
            return f"{f} exists; pass --force to overwrite"
        if f.parent not in folders:
            folders.append(f.parent)
    for d in plan.whole:
        if d.is_dir() and any(d.iterdir()) and not force:
            return f"{d}/ already holds files; pass --force to overwrite"
    for d in folders:
        reason = _unwritable(d)
        if reason is not None:
            return reason
    return None
