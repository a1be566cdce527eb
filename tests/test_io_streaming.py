"""The log readers stream (issue 28, points 11 and 13): a gzip log is decompressed only as far
as ``first`` scans need (300 MB decompressed reached 4.7 GB before ``--first`` applied), a line
is bounded, what is not a regular file is refused with a clear error (``localize /dev/zero``
read until memory ran out), and a UTF-8 byte-order mark no longer drops the first record."""

from __future__ import annotations

import gzip
import os
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from sievemcl import LogError, MapError
from sievemcl.io import read_carmen, read_log, read_tum, read_wean_log, read_wean_map
from sievemcl.io.log import MAX_LINE_BYTES


def flaser(i: int) -> str:
    t = 0.1 * i
    return f"FLASER 3 1.0 2.0 3.0 {t} 0.0 0.0 {t} 0.0 0.0 {100 + t:.2f} host {t:.2f}\n"


def wean(i: int) -> str:
    ranges = " ".join(["150"] * 180)
    return f"L {10 * i} 0 0 {10 * i + 25} 0 0 {ranges} {0.1 * i:.2f}\n"


def corrupt_tail_gzip(
    path: Path, head: str, tail_bytes: int = 200_000, pad_line: str = "# padding\n"
) -> None:
    """A gzip stream whose first records are fine, followed by 8 MiB of padding lines
    (``pad_line``: Wean logs have no comments), and whose rest is corrupt: a reader that
    decompresses it all fails; one that stops after the records it needs (and the chunk it
    decompresses at a time) does not."""
    comp = zlib.compressobj(9, zlib.DEFLATED, 31)
    pad = pad_line * ((8 << 20) // len(pad_line))
    data = comp.compress((head + pad).encode()) + comp.flush(zlib.Z_SYNC_FLUSH)
    rng = np.random.default_rng(1)
    path.write_bytes(data + rng.integers(0, 256, tail_bytes, dtype=np.uint8).tobytes())


@pytest.mark.parametrize("fmt", ["carmen", "wean"])
def test_first_scans_read_without_decompressing_the_rest(tmp_path: Path, fmt: str) -> None:
    p = tmp_path / f"run.{fmt}.log.gz"
    head = "".join((flaser if fmt == "carmen" else wean)(i) for i in range(20))
    corrupt_tail_gzip(p, head, pad_line="# padding\n" if fmt == "carmen" else "O 0 0 0 9.9\n")
    reader = read_carmen if fmt == "carmen" else read_wean_log
    with pytest.raises(LogError, match="gzip"):
        reader(p)  # the whole stream: its corrupt part is reached
    log = reader(p, first=5)
    assert len(log) == 5
    np.testing.assert_allclose(log.times, log.times[0] + 0.1 * np.arange(5), atol=1e-9)
    assert len(read_log(p, first=7)) == 7  # sniffed, then read as far as needed
    with pytest.raises(LogError, match="first"):
        reader(p, first=0)


def test_localize_first_reads_only_what_it_needs(tmp_path: Path) -> None:
    from sievemcl.cli import main
    from test_cli_localize import room, truth_path, write_carmen

    grid = room()
    grid.to_yaml(tmp_path / "room.yaml")
    write_carmen(tmp_path / "plain.log", grid, truth_path())
    p = tmp_path / "run.log.gz"
    corrupt_tail_gzip(p, (tmp_path / "plain.log").read_text())
    args = ["localize", str(p), "--map", str(tmp_path / "room.yaml"), "--first", "20"]
    args += ["--pose", "2.0", "3.5", "0.0", "--out", str(tmp_path / "est.tum"), "--quiet"]
    assert main([*args, "--set", "min_particles=200", "--set", "max_particles=300"]) == 0
    assert len(read_tum(tmp_path / "est.tum")[0]) == 20


# The peak is VmHWM, this process's own: ru_maxrss keeps the high-water mark of the memory
# the process was forked or vforked from (Linux carries it across exec), so under a pytest
# process that had grown to 270 MB the test failed.
_PEAK = """
import sys
from sievemcl.io import read_log
try:
    log = read_log(sys.argv[1], first=int(sys.argv[2]) if sys.argv[2] != "-" else None)
    print("scans", len(log))
except Exception as e:
    print(type(e).__name__, str(e)[:200])
with open("/proc/self/status") as f:
    hwm = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
print("peak_mib", hwm // 1024)
"""


def test_a_gzip_bomb_stays_small(tmp_path: Path) -> None:
    """256 MiB decompressed from 250 kB: 20 records and a line of zeros without an end. Read
    with ``first`` it stops at the records; read whole, the line's bound stops it; neither
    holds much more than the bound in memory."""
    p = tmp_path / "bomb.log.gz"
    with gzip.open(p, "wb", compresslevel=9) as f:
        f.write("".join(flaser(i) for i in range(20)).encode())
        block = b"0" * (1 << 20)
        for _ in range(256):
            f.write(block)
    assert p.stat().st_size < 2 << 20
    for first, want in (("10", "scans 10"), ("-", "longer than")):
        r = subprocess.run(
            [sys.executable, "-c", _PEAK, str(p), first],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert want in r.stdout, (r.stdout, r.stderr)
        peak = int(r.stdout.split("peak_mib")[1])
        assert peak < 200 + 3 * MAX_LINE_BYTES / 2**20, r.stdout


def test_a_byte_order_mark_keeps_the_first_record(tmp_path: Path) -> None:
    text = "".join(flaser(i) for i in range(4))
    for name, raw in (
        ("bom.log", b"\xef\xbb\xbf" + text.encode()),
        ("bom.log.gz", gzip.compress(b"\xef\xbb\xbf" + text.encode())),
    ):
        p = tmp_path / name
        p.write_bytes(raw)
        for log in (read_carmen(p), read_log(p)):
            assert len(log) == 4 and log.times[0] == pytest.approx(100.0)
            assert any("byte-order mark" in n for n in log.notes), log.notes
    p = tmp_path / "bom.tum"
    p.write_bytes(b"\xef\xbb\xbf" + b"0.0 1 2 0 0 0 0 1\n1.0 2 2 0 0 0 0 1\n")
    assert len(read_tum(p)[0]) == 2
    p = tmp_path / "bom_wean.log"
    p.write_bytes(b"\xef\xbb\xbf" + "".join(wean(i) for i in range(3)).encode())
    assert len(read_wean_log(p)) == 3


def test_what_is_not_a_regular_file_is_refused(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.log"
    os.mkfifo(fifo)
    for p, what in (("/dev/zero", "character device"), (fifo, "FIFO"), (tmp_path, "directory")):
        for read in (read_log, read_carmen, read_wean_log, read_tum):
            with pytest.raises(LogError, match=f"is a {what}.*expected a regular file"):
                read(p)
        with pytest.raises(MapError, match=f"is a {what}"):
            read_wean_map(p)
    with pytest.raises(LogError, match="not found"):
        read_log(tmp_path / "missing.log")


def test_localize_dev_zero_is_one_line(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "sievemcl.cli", "localize", "/dev/zero", "--out", "/dev/null"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "character device" in lines[0], r.stderr
