"""Every command's outputs follow ``sievemcl.files``' rules end to end (issue 28, points 1, 4, 5
and 6): ``--out /dev/stdout`` is written through the descriptor (``>> journal.txt`` keeps the
journal), nothing is made in ``/dev`` or beside a device, a closed pipe and an output that
cannot be written are refused before the first scan, and a command writes all its outputs or
none."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sievemcl.cli import main
from test_cli_localize import room, room_run, truth_path, write_carmen

_DEV_PROBE = "/dev/sievemcl-test-issue28"


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    """A map and a 12-scan CARMEN log of exact ranges in ``tmp_path``."""
    room_run(tmp_path, truth_path()[:12])
    return tmp_path


def localize_args(d: Path, out: str, *extra: str) -> list[str]:
    args = ["localize", str(d / "run.log"), "--map", str(d / "room.yaml"), "--out", out]
    args += ["--pose", "2.0", "3.5", "0.0", "--pose-std", "0.1", "0.05", "--seed", "1"]
    return [*args, "--set", "min_particles=200", "--set", "max_particles=300", *extra]


def cli(args: list[str], **kw: object) -> subprocess.CompletedProcess[str]:
    kw.setdefault("stderr", subprocess.PIPE)
    return subprocess.run(  # type: ignore[call-overload, no-any-return]
        [sys.executable, "-m", "sievemcl.cli", *args], text=True, timeout=300, **kw
    )


def dev_listing() -> set[str]:
    return set(os.listdir("/dev"))


@pytest.mark.parametrize("mode", ["ab", "wb"])
def test_localize_to_dev_stdout_keeps_the_journal_and_the_summary(run_dir: Path, mode: str) -> None:
    journal = run_dir / "journal.txt"
    journal.write_text("earlier entry\n")
    ino, before = journal.stat().st_ino, dev_listing()
    with open(journal, mode) as f:
        r = cli(localize_args(run_dir, "/dev/stdout"), stdout=f)
    assert r.returncode == 0, r.stderr
    text = journal.read_text()
    assert text.startswith("earlier entry\n") == (mode == "ab")
    assert "# timestamp tx ty tz qx qy qz qw\n" in text
    poses = [ln for ln in text.splitlines() if len(ln.split()) == 8 and ln[0].isdigit()]
    assert len(poses) == 12
    assert "12 scans" in text and "trajectory: /dev/stdout" in text  # the summary too
    assert "per-scan estimates: not written" in text
    assert journal.stat().st_ino == ino and dev_listing() <= before
    assert os.path.islink("/dev/stdout") and not os.path.lexists("/dev/stdout.csv")


def test_localize_through_a_pipe_and_refused_on_a_closed_one(run_dir: Path) -> None:
    r = cli(localize_args(run_dir, "/dev/stdout", "--quiet"), stdout=subprocess.PIPE)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("# timestamp") and "trajectory: /dev/stdout" in r.stdout
    rd, wr = os.pipe()
    os.close(rd)
    try:
        t0 = time.monotonic()
        r = cli(localize_args(run_dir, "/dev/stdout"), stdout=wr)
    finally:
        os.close(wr)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "reader has closed" in lines[0], lines
    assert time.monotonic() - t0 < 60


@pytest.mark.parametrize("out", ["/dev/null", "/proc/self/fd/2"])
def test_nothing_is_derived_beside_a_device(run_dir: Path, out: str) -> None:
    before = dev_listing()
    r = cli(localize_args(run_dir, out, "--quiet"), stdout=subprocess.PIPE)
    assert r.returncode == 0, r.stderr
    assert "per-scan estimates: not written" in r.stdout
    assert dev_listing() <= before and stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert not os.path.lexists("/dev/null.csv")


def test_a_new_file_in_dev_is_refused_by_every_command(
    run_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t = np.arange(5) * 0.1
    from sievemcl.io import write_tum

    write_tum(run_dir / "a.tum", t, np.column_stack([t, t, t]))
    runs = [
        localize_args(run_dir, _DEV_PROBE + ".tum"),
        localize_args(run_dir, str(run_dir / "x.tum"), "--plot", _DEV_PROBE + ".png"),
        ["eval", str(run_dir / "a.tum"), str(run_dir / "a.tum"), "--json", _DEV_PROBE],
        ["simulate", "paper-static", "--duration", "1", "--no-bag", "--out", _DEV_PROBE],
        ["simulate", "paper-static", "--duration", "1", "--no-bag", "--out", "/dev/null"],
        ["reproduce", "--out", _DEV_PROBE, "--no-figures"],
        ["bench", "--quick", "--no-peer", "--no-threads", "--json", _DEV_PROBE + ".json"],
    ]
    for args in runs:
        t0 = time.monotonic()
        assert main(args) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("sievemcl: error:"), (args, err)
        assert "/dev" in err[0], err
        assert time.monotonic() - t0 < 20, args  # refused before the work
        assert not any(os.path.lexists(_DEV_PROBE + s) for s in ("", ".tum", ".png", ".json"))
    assert not (run_dir / "x.tum").exists()
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_every_output_is_checked_before_the_first_scan(
    run_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A directory named q.csv: ``--out q.tum`` ran the whole log, wrote q.tum, then failed."""
    (run_dir / "q.csv").mkdir()
    (run_dir / "p.png").mkdir()
    d = run_dir
    cases = [
        (localize_args(d, str(d / "q.tum")), "CSV beside --out"),
        (localize_args(d, str(d / "r.tum"), "--plot", str(d / "p.png")), "--plot"),
        (localize_args(d, str(d / "s.tum"), "--plot", str(d / "s.tum")), "same"),
        (localize_args(d, str(d / "t.csv"), "--record", str(d / "t.estimates.csv")), "same"),
    ]
    for args, why in cases:
        assert main(args) == 2
        err = capsys.readouterr()
        assert why in err.err and "scans" not in err.out, err
    left = sorted(p.name for p in run_dir.iterdir())
    assert left == ["p.png", "q.csv", "room.pgm", "room.yaml", "run.log"]


def test_eval_checks_its_outputs_first_and_writes_json_to_a_descriptor(tmp_path: Path) -> None:
    from sievemcl.io import write_tum

    t = np.arange(30) * 0.1
    write_tum(tmp_path / "a.tum", t, np.column_stack([t, np.zeros(30), np.zeros(30)]))
    a = str(tmp_path / "a.tum")
    r = cli(["eval", a, a, "--json", "/dev/stdout", "--quiet"], stdout=subprocess.PIPE)
    assert r.returncode == 0, r.stderr
    assert r.stdout.lstrip().startswith("{") and '"ape_trans"' in r.stdout
    (tmp_path / "j").mkdir()
    r = cli(["eval", a, a, "--json", str(tmp_path / "j"), "--plot", str(tmp_path / "e.png")])
    assert r.returncode == 2 and "--json" in r.stderr and not (tmp_path / "e.png").exists()


def long_run(d: Path) -> list[str]:
    """A 1200-scan log: long enough to be interrupted in its run."""
    s = np.linspace(0.0, 3.0, 1200)
    poses = np.column_stack([2.0 + 2.0 * np.sin(s / 2), 3.5 + 2.0 * (1 - np.cos(s / 2)), s / 2])
    write_carmen(d / "long.log", room(), poses)
    args = ["localize", str(d / "long.log"), "--map", str(d / "room.yaml")]
    return [*args, "--pose", "2.0", "3.5", "0.0", "--pose-std", "0.1", "0.05"]


def test_ctrl_c_is_one_line_and_leaves_no_output(run_dir: Path) -> None:
    """Ctrl-C printed a 14-line traceback without --debug (issue 28, 12)."""
    import signal

    out = run_dir / "est.tum"
    p = subprocess.Popen(
        [sys.executable, "-m", "sievemcl.cli", *long_run(run_dir), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A suite started in the background (`pytest &` in a script) runs with SIGINT
        # ignored, and the CLI would inherit that; a terminal's Ctrl-C finds the default.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert p.stdout is not None
    first = p.stdout.readline()  # the reader's first note: the run starts next
    assert "note:" in first, first
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err.strip().splitlines() == ["sievemcl: interrupted"], err
    assert not out.exists() and not out.with_suffix(".csv").exists()


def test_a_reader_that_goes_away_mid_run_is_one_line(run_dir: Path) -> None:
    p = subprocess.Popen(
        [sys.executable, "-m", "sievemcl.cli", *long_run(run_dir), "--out", "/dev/stdout"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stdout is not None and p.stderr is not None
    assert "note:" in p.stdout.readline()
    p.stdout.close()  # as `| head -1` does
    err = p.stderr.read()
    p.wait(timeout=120)
    assert p.returncode == 2, err
    lines = err.strip().splitlines()
    # A broken pipe while writing, or, when the reader is gone before the output is opened
    # (a loaded machine), the refusal to write into a closed pipe: one line either way.
    assert len(lines) == 1, err
    assert "broken pipe" in lines[0] or "reader has closed it" in lines[0], err
