"""Writing a file the user may already have without ever losing it.

Every file recopt writes for its user (models, torque maps, C exports, figures, reports,
experiment outputs) goes through here: the new content is written to a temporary file in
the target's own folder, flushed and ``fsync``-ed, and only then moved over the target with
one :func:`os.replace`. Whatever fails before that (a value that cannot be encoded, a full
disk, a plotting error, Ctrl-C) leaves the old file byte for byte as it was and removes the
temporary file. The new file keeps the old one's permission bits; a new file gets the
permissions :func:`open` would give it (``0666`` less the umask).

Two things differ from :func:`open` on purpose: a symbolic link stays a link (the file it
points to is replaced), and a target that is not a regular file (``/dev/null``, a FIFO) is
written directly, because replacing a device node by a file would be worse than a partial
write. A second hard link to the old file keeps the old content.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["atomic_open", "save_figure", "write_bytes", "write_text", "write_texts"]

#: Temporary files are named ``.<target name>.<random>.tmp`` beside the target.
TEMP_SUFFIX = ".tmp"
#: Longest part of the target's name copied into the temporary file's (NAME_MAX is 255).
_NAME_CHARS = 200


def _target(path: str | os.PathLike[str]) -> Path:
    """The file to replace: for a symbolic link, the file it points to."""
    p = Path(path)
    return Path(os.path.realpath(p)) if p.is_symlink() else p


def _umask() -> int:
    """The process's umask, read without changing it where the system allows (setting it,
    even for an instant, would affect files other threads create meanwhile)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _new_mode(target: Path) -> int | None:
    """Permission bits for the new file, or None if ``target`` is not a regular file and
    must be written in place."""
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return 0o666 & ~_umask()
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(target))
    if not stat.S_ISREG(st.st_mode):
        return None
    return stat.S_IMODE(st.st_mode)


def _sync_folder(folder: Path) -> None:
    """Make the rename itself durable; not every file system can sync a folder."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


#: A temporary file written, flushed and synced, and the file it is to replace.
_Staged = tuple[str, Path]


@contextlib.contextmanager
def _staged(path: str | os.PathLike[str], mode: str, encoding: str, newline: str | None,
            staged: list[_Staged]) -> Iterator[IO[Any]]:
    """A handle on a temporary file beside ``path``. When the block ends normally the file
    is flushed, synced and closed, and appended to ``staged`` for :func:`_commit`; when the
    block raises, it is removed. A target that is not a regular file (a device, a FIFO) is
    written in place and nothing is staged."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open: mode must be 'w' or 'wb', got {mode!r}")
    binary = mode == "wb"
    target = _target(path)
    perm = _new_mode(target)
    if perm is None:
        with open(target, mode, encoding=None if binary else encoding,
                  newline=None if binary else newline) as fh:
            yield fh
        return
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name[:_NAME_CHARS]}.",
                               suffix=TEMP_SUFFIX)
    try:
        os.fchmod(fd, perm)  # mkstemp creates 0600
        fh = os.fdopen(fd, mode, encoding=None if binary else encoding,
                       newline=None if binary else newline)
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    try:
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException as e:
        _discard([(tmp, target)])
        if isinstance(e, OSError) and e.filename is None:
            e.filename = str(path)  # a full disk names the file the user asked for
        raise
    staged.append((tmp, target))


def _discard(staged: list[_Staged]) -> None:
    for tmp, _ in staged:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _commit(staged: list[_Staged]) -> None:
    """Move every staged file over its target, then make the renames durable."""
    for i, (tmp, target) in enumerate(staged):
        try:
            os.replace(tmp, target)
        except BaseException:
            _discard(staged[i:])
            raise
    for folder in {target.parent for _, target in staged}:
        _sync_folder(folder)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", *,
                encoding: str = "utf-8", newline: str | None = None) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it is replaced only when the block succeeds.

    Parameters
    ----------
    path : path
        The file to write; its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    encoding : str
        Text encoding (text mode only).
    newline : str, optional
        As for :func:`open` (``""`` for the :mod:`csv` module; text mode only).

    Yields
    ------
    file object
        A handle on the temporary file. When the block ends normally its content is
        flushed, synced and moved over ``path``; when the block raises, the temporary file
        is removed, ``path`` is left as it was and the exception propagates.
    """
    staged: list[_Staged] = []
    with _staged(path, mode, encoding, newline, staged) as fh:
        yield fh
    _commit(staged)


def write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Replace ``path``'s content by ``text`` atomically (see :func:`atomic_open`).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path``'s content by ``data`` atomically (see :func:`atomic_open`).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_texts(files: Mapping[Path, str], encoding: str = "utf-8") -> list[Path]:
    """Write several files that belong together (a C header and its source): every one is
    written, flushed and synced before any is replaced, so a failure while writing (a full
    disk at any file's last buffer) leaves all the old files.

    Parameters
    ----------
    files : mapping
        Path to text.
    encoding : str
        Text encoding.

    Returns
    -------
    list of pathlib.Path
        The paths, in the mapping's order.
    """
    staged: list[_Staged] = []
    try:
        for path, text in files.items():
            with _staged(path, "w", encoding, None, staged) as fh:
                fh.write(text)
    except BaseException:
        _discard(staged)
        raise
    _commit(staged)  # only once every file is complete on disk
    return list(files)


def save_figure(fig: Figure, path: str | os.PathLike[str], **savefig: Any) -> Path:
    """``fig.savefig(path, **savefig)``, atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : path
        Target file; its suffix names the format (``.png``, ``.pdf``, ``.svg``, ...). With no
        suffix, matplotlib's default format is used and its suffix appended, as
        :meth:`~matplotlib.figure.Figure.savefig` does.
    **savefig
        Passed to :meth:`~matplotlib.figure.Figure.savefig` (``dpi``, ``format``, ...).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    target = Path(path)
    fmt = savefig.pop("format", None) or target.suffix[1:].lower()
    if not fmt:
        import matplotlib

        fmt = str(matplotlib.rcParams["savefig.format"])
        target = target.with_name(f"{target.name.rstrip('.')}.{fmt}")
    with atomic_open(target, "wb") as fh:
        fig.savefig(fh, format=fmt, **savefig)
    return target
