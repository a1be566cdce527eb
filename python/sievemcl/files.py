"""Writing output files without ever destroying what a path points at.

:func:`atomic_write` (and :class:`AtomicFile`, for a writer that streams) is what every writer
of sievemcl uses for a file the user names: maps, TUM trajectories, CSVs, JSON, reports, figures,
world files, Foxglove recordings. What a path names decides how it is written
(:func:`output_target`):

- a **regular file** (or a new path) is written to a temporary file beside it, flushed to disk
  and renamed over it, so a reader never sees half a file and an interrupted run leaves the old
  file intact; the new file gets the mode of the file it replaces, or that of a plain ``open()``
  (0666 less the umask) when there was none;
- a **symbolic link** is followed: its target is written by these same rules, and the link
  stays;
- a **descriptor of this process** (``/dev/stdout``, ``/dev/stderr``, ``/dev/fd/N``,
  ``/proc/self/fd/N``, a link to one) is written through that descriptor, where it stands and
  in its mode (``>> journal`` appends, ``> file`` keeps what was printed before), whatever it
  is open on: a file, a pipe, a terminal. It is never reopened (that would truncate the file)
  and never renamed over. A pipe whose reader has gone, or a descriptor not open for writing,
  is refused when checked, before any work;
- a **FIFO**, a **character device** (``/dev/null``, a terminal) or another process's
  descriptor is opened in place and written, as ``open(path, "w")`` would; a **Unix socket**
  is connected to and written;
- any **other special file** (a directory, a block device) is refused with an
  :class:`~sievemcl.errors.ArgumentError` naming the path, and so is a regular file in ``/dev``
  (on the file system of the device folder: ``/dev/shm`` is another one and allowed): no
  command leaves a regular file beside a device.

Outputs derived from another one (the CSV beside ``localize --out``, a map's image beside its
YAML) exist only beside a regular file or a new path: :func:`derived_path`.

Everything but a streaming :class:`AtomicFile` (``stream=True``) that goes to a stream (a
descriptor, a FIFO, a device, a socket) is held in memory and written at :meth:`commit
<AtomicFile.commit>`, so that inside :func:`all_or_none` a command that writes several files
either writes them all or, when one fails, none: the streams are written first, then the
regular files renamed into place.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import io
import os
import re
import select
import socket
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from sievemcl.errors import ArgumentError


def _umask() -> int:
    # No portable way to read the umask without setting it; set and restore at once.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: ``/proc/<pid>/fd/<n>`` (or a thread's ``/proc/<pid>/task/<tid>/fd/<n>``), once the folders
#: above are resolved (``/dev/fd`` and ``/proc/self`` are links to these).
_FD_PATH = re.compile(r"/proc/(\d+)(?:/task/\d+)?/fd/(\d+)")
#: Linux follows at most 40 links in a path.
_MAX_LINKS = 40


def _descriptor(path: Path) -> tuple[int, int] | None:
    """``(pid, fd)`` when ``path`` names a file descriptor through ``/proc`` (``/dev/stdout``,
    ``/dev/fd/1``, ``/proc/self/fd/1``, a link to one), following the links one at a time:
    ``os.path.realpath`` would follow the descriptor's own link to the file it is open on."""
    p = os.path.abspath(path)
    for _ in range(_MAX_LINKS):
        head, name = os.path.split(p)
        head = os.path.realpath(head)
        p = os.path.join(head, name)
        m = _FD_PATH.fullmatch(p)
        if m:
            return int(m[1]), int(m[2])
        try:
            if not os.path.islink(p):
                return None
            p = os.path.normpath(os.path.join(head, os.readlink(p)))
        except OSError:
            return None
    return None


def _kind_name(mode: int) -> str:
    return (
        "a directory" if stat.S_ISDIR(mode)
        else "a block device" if stat.S_ISBLK(mode)
        else "a socket" if stat.S_ISSOCK(mode)
        else "a FIFO" if stat.S_ISFIFO(mode)
        else "a character device" if stat.S_ISCHR(mode)
        else "a regular file" if stat.S_ISREG(mode)
        else "a special file"
    )  # fmt: skip


def in_device_folder(folder: str | os.PathLike[str]) -> bool:
    """Whether ``folder`` is ``/dev`` or below it on the same file system (``/dev/shm`` is a
    file system of its own): no output file or folder is made there."""
    real = os.path.realpath(folder)
    if real != "/dev" and not real.startswith("/dev/"):
        return False
    try:
        return os.stat(real).st_dev == os.stat("/dev").st_dev
    except OSError:
        return False


def _broken(fd: int) -> bool:
    """Whether writing ``fd`` can only fail: a pipe or socket whose other end has closed."""
    try:
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        events = poller.poll(0)
    except (OSError, ValueError):
        return False
    return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in events)


@dataclass(frozen=True)
class Target:
    """What an output path names, checked (:func:`output_target`).

    ``path``: as given. ``kind``: ``"file"`` (a regular file or a new one: written atomically,
    :attr:`file` is the file itself, a link's target), ``"descriptor"`` (this process's
    descriptor :attr:`fd`, written through it), ``"stream"`` (a FIFO, a character device or
    another process's descriptor: opened in place) or ``"socket"`` (a Unix socket: connected
    to). ``exists``: whether :attr:`file` exists (a regular file to be replaced).
    """

    path: Path
    kind: str
    file: Path
    fd: int | None = None
    exists: bool = False

    @property
    def regular(self) -> bool:
        """Whether the output is a regular file (new or replaced), written atomically."""
        return self.kind == "file"

    def describe(self) -> str:
        """What the path is, for messages."""
        if self.kind == "descriptor":
            return f"descriptor {self.fd}"
        if self.kind == "file":
            return "a regular file" if self.exists else "a new file"
        try:
            return _kind_name(os.stat(self.file).st_mode)
        except OSError:
            return self.kind


def _refuse(p: Path, why: str) -> ArgumentError:
    return ArgumentError(f"{p}: {why}; refusing to write an output file there")


def output_target(path: str | os.PathLike[str]) -> Target:
    """What ``path`` names as an output, by the rules of the module docstring; an
    :class:`~sievemcl.errors.ArgumentError` naming it when it cannot be written: a directory, a
    block device, a new file in a folder that does not exist or in ``/dev``, a descriptor that
    is not open for writing, a pipe whose reader has gone, a socket nobody listens on."""
    p = Path(path)
    if not str(path):
        raise ArgumentError("an output path is empty")
    fd_of = _descriptor(p)
    if fd_of is not None and fd_of[0] == os.getpid():
        fd = fd_of[1]
        try:
            flags = os_fcntl_flags(fd)
        except OSError:
            raise _refuse(p, f"descriptor {fd} is not open") from None
        if flags & os.O_ACCMODE not in (os.O_WRONLY, os.O_RDWR):
            raise _refuse(p, f"descriptor {fd} is open for reading only")
        if _broken(fd):
            raise _refuse(p, f"descriptor {fd} is a pipe whose reader has closed it")
        return Target(p, "descriptor", p, fd=fd)
    if fd_of is not None:  # another process's descriptor: open it in place, never rename
        return Target(p, "stream", p)
    target = Path(os.path.realpath(p)) if p.is_symlink() else p
    try:
        st: os.stat_result | None = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise ArgumentError(f"{p}: cannot check the output: {exc.strerror or exc}") from None
    if st is None:
        parent = target.parent if str(target.parent) else Path(".")
        if not parent.is_dir():
            raise ArgumentError(f"{p}: the folder {parent} does not exist")
        if in_device_folder(parent):
            raise _refuse(p, "a new regular file in /dev, the folder of devices")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise _refuse(p, f"the folder {parent} is not writable")
        return Target(p, "file", target)
    mode = st.st_mode
    if stat.S_ISREG(mode):
        parent = target.parent if str(target.parent) else Path(".")
        if in_device_folder(parent):
            raise _refuse(p, "a regular file in /dev, the folder of devices")
        return Target(p, "file", target, exists=True)
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        return Target(p, "stream", target)
    if stat.S_ISSOCK(mode):
        try:
            _connect(target).close()
        except OSError as exc:
            raise _refuse(p, f"is a socket that takes no connection ({exc.strerror})") from None
        return Target(p, "socket", target)
    raise _refuse(p, f"is {_kind_name(mode)}")


def os_fcntl_flags(fd: int) -> int:
    """The status flags of descriptor ``fd`` (``fcntl(F_GETFL)``); ``OSError`` if it is closed."""
    import fcntl

    return fcntl.fcntl(fd, fcntl.F_GETFL)


def _connect(path: Path) -> socket.socket:
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        s.connect(str(path))
    except BaseException:
        s.close()
        raise
    return s


def check_output(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it can be written as an output
    (:func:`output_target`); else an :class:`~sievemcl.errors.ArgumentError` naming it.
    Commands call it before their work, so that a refused output costs nothing."""
    return output_target(path).path


def derived_path(path: str | os.PathLike[str], name: str) -> Path | None:
    """The file ``name`` beside the output ``path`` (the CSV beside ``localize --out``), or None
    when ``path`` is not a regular file or a new path (a descriptor, a FIFO, a device, or a path
    no output may be written to, which :func:`output_target` reports): nothing is made beside
    those."""
    try:
        t = output_target(path)
    except ArgumentError:
        return None
    if not t.regular:
        return None
    return Path(path).with_name(name)


def check_outputs(outputs: Mapping[str, str | os.PathLike[str] | None]) -> dict[str, Target]:
    """Checks every output of a command before its work: ``{what: path}`` (``what`` names the
    option, for messages; None paths are skipped) → ``{what: Target}``. Raises an
    :class:`~sievemcl.errors.ArgumentError` naming the option and the path for any that cannot
    be written (:func:`output_target`), or when two options name one regular file."""
    targets: dict[str, Target] = {}
    seen: dict[str, str] = {}
    for what, path in outputs.items():
        if path is None:
            continue
        try:
            t = output_target(path)
        except ArgumentError as exc:
            raise ArgumentError(f"{what}: {exc}") from None
        if t.regular:
            key = os.path.realpath(t.file)
            if key in seen:
                raise ArgumentError(
                    f"{what}: {path} is the same file as {seen[key]}'s; give each its own"
                )
            seen[key] = what
        targets[what] = t
    return targets


# Inside `all_or_none`: the files whose commit waits for the block's end.
_PENDING: contextvars.ContextVar[list[AtomicFile] | None] = contextvars.ContextVar(
    "sievemcl_files_pending", default=None
)


@contextlib.contextmanager
def all_or_none() -> Iterator[None]:
    """Makes every :class:`AtomicFile` committed inside the block (so every
    :func:`atomic_write`) wait for the block's end: then the streams are written, and the
    regular files renamed into place, in the order they were committed. If the block raises,
    or a stream cannot be written, every file still waiting is dropped (the old files stay) and
    the error goes on."""
    outer = _PENDING.get()
    if outer is not None:  # nested: the outer block decides
        yield
        return
    pending: list[AtomicFile] = []
    token = _PENDING.set(pending)
    try:
        yield
    except BaseException:
        _PENDING.reset(token)
        for f in pending:
            f.abort()
        raise
    _PENDING.reset(token)
    try:
        for f in [f for f in pending if not f.target_info.regular]:
            f._finish()
        for f in [f for f in pending if f.target_info.regular]:
            f._finish()
    except BaseException:
        for f in pending:
            f.abort()
        raise


class AtomicFile:
    """An output file opened now and made visible at :meth:`commit`, by the rules of the module
    docstring: for writers that stream (a recording written frame by frame) rather than write
    at once (:func:`atomic_write`).

    ``AtomicFile(path, text=False, stream=False)`` checks ``path`` (:func:`output_target`) and
    opens :attr:`file` (binary, or UTF-8 text with ``text=True``): a temporary file beside the
    target for a regular file or a new path; for a descriptor, a FIFO, a device or a socket a
    buffer in memory written there at :meth:`commit`, or with ``stream=True`` the target itself
    (what is written goes there at once). :meth:`commit` flushes it to disk and renames it
    over the target (inside :func:`all_or_none`: at the block's end); :meth:`abort` drops it
    (the target is untouched; what a streaming file already wrote stays written). As a context
    manager it commits on success and aborts on an exception. Raises
    :class:`~sievemcl.errors.ArgumentError` naming the path when it cannot be written,
    ``OSError`` when the folder cannot be written.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, text: bool = False, stream: bool = False
    ) -> None:
        t = output_target(path)
        #: The path as given, and the file written (a symbolic link's target).
        self.path = t.path
        self.target = t.file
        #: What the path names (:class:`Target`).
        self.target_info = t
        self._text = text
        self._tmp: str | None = None
        self._buffer: io.BytesIO | None = None
        self._done = False
        enc = {"encoding": "utf-8", "newline": ""} if text else {}
        if not t.regular:
            if stream:
                raw = self._open_stream()
                self.file: IO[Any] = io.TextIOWrapper(raw, **enc) if text else raw  # type: ignore[arg-type]
            else:
                self._buffer = io.BytesIO()
                self.file = (
                    io.TextIOWrapper(self._buffer, **enc) if text else self._buffer  # type: ignore[arg-type]
                )
            return
        mode = "w" if text else "wb"
        try:
            new_mode = stat.S_IMODE(os.stat(self.target).st_mode)
        except FileNotFoundError:
            new_mode = 0o666 & ~_umask()
        parent = self.target.parent if str(self.target.parent) else Path(".")
        try:
            fd, self._tmp = tempfile.mkstemp(prefix="." + self.target.name + ".", dir=parent)
        except OSError as exc:  # named after the user's path, not the temporary file's
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        try:
            os.fchmod(fd, new_mode)
            self.file = os.fdopen(fd, mode, **enc)  # type: ignore[call-overload]
        except BaseException:
            os.close(fd)
            Path(self._tmp).unlink(missing_ok=True)
            raise

    def _open_stream(self) -> IO[bytes]:
        """The target opened for writing where it stands (never truncated by reopening a
        descriptor): a duplicate of this process's descriptor, the FIFO or device itself, or a
        connection to the socket."""
        t = self.target_info
        if t.kind == "descriptor":
            assert t.fd is not None
            for std in (sys.stdout, sys.stderr):
                # What Python printed there before comes first.
                with contextlib.suppress(Exception):
                    if std is not None and std.fileno() == t.fd:
                        std.flush()
            return os.fdopen(os.dup(t.fd), "wb")
        if t.kind == "socket":
            return _connect(t.file).makefile("wb")
        # O_APPEND keeps another process's descriptor on a regular file from being cut; a FIFO
        # or a device ignores it.
        fd = os.open(t.file, os.O_WRONLY | os.O_APPEND if t.kind == "stream" else os.O_WRONLY)
        return os.fdopen(fd, "wb")

    def commit(self) -> Path:
        """Finishes the file: the target now holds what was written (inside
        :func:`all_or_none`, at the block's end). Returns the target."""
        pending = _PENDING.get()
        if pending is not None and not self._done:
            if self not in pending:
                pending.append(self)
            return self.target
        self._finish()
        return self.target

    def _finish(self) -> None:
        if self._done:
            return
        try:
            if self._buffer is not None:
                self.file.flush()
                data = self._buffer.getvalue()
                with self._open_stream() as out:
                    out.write(data)
                self._buffer = None
            elif self._tmp is None:
                self.file.close()
            else:
                self.file.flush()
                os.fsync(self.file.fileno())
                self.file.close()
                os.replace(self._tmp, self.target)
                self._tmp = None
        except BaseException:
            self.abort()
            raise
        self._done = True

    def abort(self) -> None:
        """Drops what was written (the target keeps its old contents)."""
        self._done = True
        self._buffer = None
        with contextlib.suppress(OSError, ValueError):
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


# --- input files ------------------------------------------------------------------------------

#: The largest text file a reader takes whole: a map YAML, a parameter file, a world or waypoint
#: file (4 MiB; nav2's full parameter file is about 15 kB, a map YAML 200 B). Logs are streamed.
MAX_TEXT_FILE_BYTES = 4 << 20


def input_file(
    path: str | os.PathLike[str], error: type[Exception] = ArgumentError, what: str = "file"
) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it names a regular file (through links); else
    ``error`` naming it and saying what it is: not found, a directory, a FIFO, a character
    device (``/dev/zero`` reads for ever), a socket. ``what`` names the file in messages
    ("map YAML", "image"). Readers call it before opening a file they read whole."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"{p}: file not found (cannot read the {what})") from None
    except OSError as exc:
        raise error(f"{p}: cannot read the {what}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = _kind_name(st.st_mode)
        raise error(f"{p}: is {kind}, cannot read it as the {what} (expected a regular file)")
    return p


def read_input_text(
    path: str | os.PathLike[str],
    error: type[Exception] = ArgumentError,
    what: str = "file",
    max_bytes: int = MAX_TEXT_FILE_BYTES,
) -> str:
    """The UTF-8 text of the regular file ``path`` (a byte-order mark dropped), at most
    ``max_bytes``; ``error`` naming the file otherwise (:func:`input_file`, larger than the
    bound, unreadable, not UTF-8)."""
    p = input_file(path, error, what)
    try:
        with open(p, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"{p}: cannot read the {what}: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise error(
            f"{p}: larger than {max_bytes} bytes, the most a {what} may be (it is read whole)"
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not UTF-8 text (byte {exc.start}): {exc.reason}") from None


def is_broken_pipe(exc: BaseException) -> bool:
    """Whether ``exc`` is a write to a pipe or socket whose reader has gone."""
    return isinstance(exc, BrokenPipeError) or (
        isinstance(exc, OSError) and exc.errno in (errno.EPIPE, errno.ECONNRESET)
    )


__all__ = [
    "MAX_TEXT_FILE_BYTES",
    "AtomicFile",
    "Target",
    "all_or_none",
    "atomic_write",
    "check_output",
    "check_outputs",
    "derived_path",
    "in_device_folder",
    "input_file",
    "output_target",
    "read_input_text",
    "write_text",
]
