"""Writing output files without ever destroying what a path points at.

:func:`atomic_write` (and :class:`AtomicFile`, for a writer that streams) is what every writer
of sievemcl uses for a file the user names: maps, TUM trajectories, CSVs, JSON, reports, figures,
world files, Foxglove recordings:

- a **regular file** (or a new path) is written to a temporary file beside it, flushed to disk
  and renamed over it, so a reader never sees half a file and an interrupted run leaves the old
  file intact; the new file gets the mode of the file it replaces, or that of a plain ``open()``
  (0666 less the umask) when there was none;
- a **symbolic link** is followed: its target is written atomically as above, and the link stays;
- a **FIFO** or a **character device** (``/dev/stdout``, ``/dev/null``, a terminal) is written
  directly, as ``open(path, "w")`` would;
- any **other special file** (a directory, a block device, a socket) is refused with an
  :class:`~sievemcl.errors.ArgumentError` naming the path.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from sievemcl.errors import ArgumentError


def _umask() -> int:
    # No portable way to read the umask without setting it; set and restore at once.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _refuse(p: Path, st: os.stat_result) -> None:
    """Raises the ArgumentError for a special file that is not a FIFO or a character device."""
    if stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode):
        return
    kind = (
        "a directory" if stat.S_ISDIR(st.st_mode)
        else "a block device" if stat.S_ISBLK(st.st_mode)
        else "a socket" if stat.S_ISSOCK(st.st_mode)
        else "a special file"
    )  # fmt: skip
    raise ArgumentError(f"{p}: is {kind}; refusing to write an output file there")


def check_output(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path` if :func:`atomic_write` can write it; else an
    :class:`~sievemcl.errors.ArgumentError` naming it: a directory, a block device or a socket,
    or a new file in a folder that does not exist. Commands call it before their work, so that
    a refused output costs nothing."""
    p = Path(path)
    target = Path(os.path.realpath(p)) if p.is_symlink() else p
    try:
        st = os.stat(target)
    except FileNotFoundError:
        parent = target.parent if str(target.parent) else Path(".")
        if not parent.is_dir():
            raise ArgumentError(f"{p}: the folder {parent} does not exist") from None
        return p
    if not stat.S_ISREG(st.st_mode):
        _refuse(p, st)
    return p


class AtomicFile:
    """An output file opened now and made visible at :meth:`commit`, by the rules of the module
    docstring: for writers that stream (a recording written frame by frame) rather than write
    at once (:func:`atomic_write`).

    ``AtomicFile(path, text=False)`` checks ``path`` and opens :attr:`file` (binary, or UTF-8
    text with ``text=True``): a temporary file beside the target for a regular file or a new
    path, the target itself for a FIFO or a character device. :meth:`commit` flushes it to disk
    and renames it over the target; :meth:`abort` drops it (the target is untouched; what was
    already written to a FIFO or a device stays written). As a context manager it commits on
    success and aborts on an exception. Raises :class:`~sievemcl.errors.ArgumentError` naming
    the path for a directory, a block device or a socket, ``OSError`` when the folder cannot be
    written.
    """

    def __init__(self, path: str | os.PathLike[str], *, text: bool = False) -> None:
        p = Path(path)
        #: The path as given, and the file written (a symbolic link's target).
        self.path = p
        self.target = Path(os.path.realpath(p)) if p.is_symlink() else p
        mode = "w" if text else "wb"
        enc = {"encoding": "utf-8", "newline": ""} if text else {}
        try:
            st = os.stat(self.target)
        except FileNotFoundError:
            st = None
        self._tmp: str | None = None
        if st is not None and not stat.S_ISREG(st.st_mode):
            _refuse(p, st)
            self.file: IO[Any] = open(self.target, mode, **enc)  # type: ignore[call-overload]  # noqa: SIM115
            return
        new_mode = stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask()
        parent = self.target.parent if str(self.target.parent) else Path(".")
        try:
            fd, self._tmp = tempfile.mkstemp(prefix="." + self.target.name + ".", dir=parent)
        except OSError as exc:  # named after the user's path, not the temporary file's
            raise OSError(exc.errno, exc.strerror, str(p)) from None
        try:
            os.fchmod(fd, new_mode)
            self.file = os.fdopen(fd, mode, **enc)  # type: ignore[call-overload]
        except BaseException:
            os.close(fd)
            Path(self._tmp).unlink(missing_ok=True)
            raise

    def commit(self) -> Path:
        """Finishes the file: the target now holds what was written. Returns the target."""
        if self._tmp is None:
            self.file.close()
            return self.target
        try:
            self.file.flush()
            os.fsync(self.file.fileno())
            self.file.close()
            os.replace(self._tmp, self.target)
        except BaseException:
            self.abort()
            raise
        self._tmp = None
        return self.target

    def abort(self) -> None:
        """Drops what was written (the target keeps its old contents)."""
        self.file.close()
        if self._tmp is not None:
            Path(self._tmp).unlink(missing_ok=True)
            self._tmp = None

    def __enter__(self) -> AtomicFile:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()


def atomic_write(
    path: str | os.PathLike[str], write: Callable[[IO[Any]], None], *, text: bool = False
) -> Path:
    """Writes ``path`` with ``write(f)`` (``f`` a binary file, or text with ``text=True``, UTF-8)
    by the rules of the module docstring; returns the path written (a link's target)."""
    with AtomicFile(path, text=text) as out:
        write(out.file)
    return out.target


def write_text(path: str | os.PathLike[str], content: str) -> Path:
    """:func:`atomic_write` of a whole text (UTF-8)."""
    return atomic_write(path, lambda f: f.write(content), text=True)


__all__ = ["AtomicFile", "atomic_write", "check_output", "write_text"]
