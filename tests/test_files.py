"""Output files never destroy what a path points at (issue 15): symlinks are written through,
FIFOs and devices directly, other special files refused; modes follow the umask or the file
replaced; an interrupted write leaves the old file."""

from __future__ import annotations

import os
import socket
import stat
import subprocess
import threading
from pathlib import Path

import pytest

from sievemcl import ArgumentError
from sievemcl.files import (
    all_or_none,
    atomic_write,
    check_output,
    check_outputs,
    derived_path,
    write_text,
)


def test_regular_files_are_replaced_atomically_with_the_umask_mode(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        p = write_text(tmp_path / "a.txt", "one\n")
        assert stat.S_IMODE(p.stat().st_mode) == 0o640  # 0666 & ~0027, as open() would give
    finally:
        os.umask(old)
    # An existing file keeps its mode.
    p.chmod(0o604)
    write_text(p, "two\n")
    assert p.read_text() == "two\n" and stat.S_IMODE(p.stat().st_mode) == 0o604
    # An exception while writing leaves the old content and no temporary file behind.
    with pytest.raises(RuntimeError):
        atomic_write(p, lambda f: (f.write(b"partial"), (_ for _ in ()).throw(RuntimeError())))
    assert p.read_text() == "two\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.txt"]


def test_symlinks_are_written_through(tmp_path: Path) -> None:
    target = tmp_path / "real.tum"
    target.write_text("old\n")
    target.chmod(0o600)
    link = tmp_path / "link.tum"
    link.symlink_to(target)
    write_text(link, "new\n")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new\n" and stat.S_IMODE(target.stat().st_mode) == 0o600
    # A dangling link creates its target.
    dangling = tmp_path / "d.tum"
    dangling.symlink_to(tmp_path / "later.tum")
    write_text(dangling, "x\n")
    assert dangling.is_symlink() and (tmp_path / "later.tum").read_text() == "x\n"


def test_fifos_and_character_devices_are_written_directly(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    write_text(fifo, "through the pipe\n")
    reader.join(timeout=10)
    assert got == ["through the pipe\n"] and stat.S_ISFIFO(fifo.stat().st_mode)
    write_text("/dev/null", "gone\n")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    if Path("/dev/full").exists():
        # A full device: the write fails, the device stays a device (it used to be replaced by
        # a regular file when run as root).
        with pytest.raises(OSError):
            write_text("/dev/full", "x" * 100000)
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_other_special_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ArgumentError, match="directory"):
        write_text(tmp_path, "x")
    sock_path = tmp_path / "s.sock"
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        s.bind(str(sock_path))
        with pytest.raises(ArgumentError, match="socket"):
            write_text(sock_path, "x")
        assert stat.S_ISSOCK(sock_path.stat().st_mode)
    finally:
        s.close()


# --- issue 28: descriptors, streams and /dev -------------------------------------------------

_WRITE_THROUGH = """
import sys
from sievemcl.files import write_text
print("printed before", flush=True)
write_text(sys.argv[1], "written\\n")
print("printed after")
"""


def _through(path: str, stdout: int, **kw: object) -> subprocess.CompletedProcess[str]:
    import sys as _sys

    return subprocess.run(
        [_sys.executable, "-c", _WRITE_THROUGH, path],
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        timeout=60,
        **kw,  # type: ignore[arg-type]
    )


@pytest.mark.parametrize("name", ["/dev/stdout", "/dev/fd/1", "/proc/self/fd/1", "link"])
@pytest.mark.parametrize("mode", ["ab", "wb"])
def test_a_descriptor_path_is_written_through_the_descriptor(
    tmp_path: Path, name: str, mode: str
) -> None:
    """``--out /dev/stdout >> journal.txt`` renamed a new file over the journal (issue 28, 1):
    every name of this process's descriptor is written through it, in its mode, after what was
    printed before; the file is never replaced and nothing is made in /dev."""
    journal = tmp_path / "journal.txt"
    journal.write_text("earlier entry\n")
    ino = journal.stat().st_ino
    path = name
    if name == "link":
        (tmp_path / "out.tum").symlink_to("/dev/stdout")
        path = str(tmp_path / "out.tum")
    before = set(os.listdir("/dev"))
    with open(journal, mode) as f:
        r = _through(path, f.fileno())
    assert r.returncode == 0, r.stderr
    want = "printed before\nwritten\nprinted after\n"
    assert journal.read_text() == ("earlier entry\n" if mode == "ab" else "") + want
    assert journal.stat().st_ino == ino  # the same file, never renamed over
    assert set(os.listdir("/dev")) <= before
    assert os.path.islink("/dev/stdout")


def test_a_pipe_is_written_and_a_closed_one_refused_before_any_work(tmp_path: Path) -> None:
    """``--out /dev/stdout | cat`` failed after the whole run (issue 28, 5): a pipe is written
    in place; one whose reader has gone is refused when checked."""
    r = _through("/dev/stdout", subprocess.PIPE)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "printed before\nwritten\nprinted after\n"
    rd, wr = os.pipe()
    os.close(rd)
    try:
        code = "import sys; from sievemcl.files import check_output; check_output(sys.argv[1])"
        import sys as _sys

        for path in ("/dev/stdout", "/proc/self/fd/1"):
            p = subprocess.run(
                [_sys.executable, "-c", code, path],
                stdout=wr,
                stderr=subprocess.PIPE,
                text=True,
                timeout=60,
            )
            assert p.returncode != 0 and "ArgumentError" in p.stderr, p.stderr
            assert "reader has closed" in p.stderr
    finally:
        os.close(wr)


def test_a_descriptor_open_for_reading_or_closed_is_refused(tmp_path: Path) -> None:
    src = tmp_path / "in.txt"
    src.write_text("input\n")
    code = "import sys; from sievemcl.files import check_output; check_output(sys.argv[1])"
    import sys as _sys

    with open(src, "rb") as f:
        r = subprocess.run(
            [_sys.executable, "-c", code, "/dev/stdin"],
            stdin=f,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert "open for reading only" in r.stderr, r.stderr
    assert src.read_text() == "input\n"
    with pytest.raises(ArgumentError, match="not open"):
        check_output("/proc/self/fd/987")


def test_nothing_regular_is_made_in_dev_nor_beside_a_stream(tmp_path: Path) -> None:
    """``--out /dev/null`` made ``/dev/null.csv`` (issue 28, 4): no regular file is created in
    /dev, and nothing is derived beside a descriptor, a FIFO or a device."""
    for p in ("/dev/sievemcl-test-output.tum", "/dev/null.csv"):
        with pytest.raises(ArgumentError, match="/dev"):
            check_output(p)
        assert not os.path.lexists(p)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for p in ("/dev/null", "/dev/stdout", "/proc/self/fd/2", str(fifo)):
        assert derived_path(p, "x.csv") is None, p
    assert derived_path(tmp_path / "est.tum", "est.csv") == tmp_path / "est.csv"
    if os.path.isdir("/dev/shm") and not _in_dev_fs("/dev/shm"):
        # /dev/shm is a file system of its own, for files.
        assert derived_path("/dev/shm/x.tum", "x.csv") == Path("/dev/shm/x.csv")


def _in_dev_fs(p: str) -> bool:
    return os.stat(p).st_dev == os.stat("/dev").st_dev


def test_a_socket_is_written_in_place_or_refused_before_any_work(tmp_path: Path) -> None:
    path = tmp_path / "s.sock"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        server.bind(str(path))
        with pytest.raises(ArgumentError, match="socket"):
            check_output(path)  # bound, not listening
        server.listen(4)
        got: list[bytes] = []

        def serve() -> None:
            for _ in range(2):  # the check's connection, then the write's
                conn, _ = server.accept()
                with conn:
                    chunks = []
                    while chunk := conn.recv(4096):
                        chunks.append(chunk)
                    got.append(b"".join(chunks))

        t = threading.Thread(target=serve)
        t.start()
        write_text(path, "to the socket\n")
        t.join(timeout=10)
        assert got[-1] == b"to the socket\n" and stat.S_ISSOCK(path.stat().st_mode)
    finally:
        server.close()


def test_all_or_none_writes_every_output_or_none(tmp_path: Path) -> None:
    """With a directory where a derived output goes, ``localize`` wrote its trajectory, then
    failed (issue 28, 6): inside ``all_or_none`` a failure anywhere leaves every old file."""
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    with pytest.raises(RuntimeError), all_or_none():
        write_text(a, "new a")
        assert a.read_text() == "old a"  # not yet
        atomic_write(b, lambda f: (_ for _ in ()).throw(RuntimeError("fails")))
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    if Path("/dev/full").exists():
        # A stream that cannot be written: the regular files stay as they were.
        with pytest.raises(OSError), all_or_none():
            write_text(a, "new a")
            write_text("/dev/full", "x" * 100000)
        assert a.read_text() == "old a"
    with all_or_none():
        write_text(a, "new a")
        write_text(b, "new b")
    assert (a.read_text(), b.read_text()) == ("new a", "new b")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_two_options_naming_one_file_are_refused(tmp_path: Path) -> None:
    (tmp_path / "t.tum").symlink_to(tmp_path / "x.tum")
    with pytest.raises(ArgumentError, match="--plot: .* same file as --out"):
        check_outputs({"--out": tmp_path / "x.tum", "--plot": tmp_path / "t.tum"})
    got = check_outputs({"--out": "/dev/null", "--plot": "/dev/null", "--record": None})
    assert sorted(got) == ["--out", "--plot"]
