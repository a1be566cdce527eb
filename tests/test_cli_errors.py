"""Every error a user can cause on the command line prints one line, ``sievemcl: error: ...``
naming what is wrong, and exits 2 (issue 15): never a traceback with exit code 1. The cases are
the bad inputs of issue 15's list that reach the CLI (a NaN pose, a bad covariance, a memory
bound, a non-UTF-8 parameter file, a huge PGM header, ...) and the output paths that are not
files."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl.cli import main


def room() -> sievemcl.OccupancyGrid:
    return walled_grid((40, 50), 0.1, np.s_[25:30, 10:16])


def write_log(path: Path, odom_jump: float | None = None) -> None:
    """Ten FLASER lines (exact ranges) from poses along x; ``odom_jump`` replaces the last
    line's odometry x (a corrupt odometry)."""
    grid = room()
    poses = np.column_stack([np.linspace(1.0, 2.0, 10), np.full(10, 2.0), np.zeros(10)])
    angles = -math.pi / 2 + np.arange(181) * (math.pi / 180)
    ranges = sievemcl.RayCaster(grid, "exact", max_range=20.0).cast(poses, angles)
    lines = []
    for i, (p, r) in enumerate(zip(poses, ranges, strict=True)):
        odom = p.copy()
        if odom_jump is not None and i == 9:
            odom[0] = odom_jump
        pose = " ".join(f"{v:.6f}" for v in p)
        odo = " ".join(f"{v:.6f}" for v in odom)
        fields = " ".join(f"{v:.4f}" for v in r)
        lines.append(f"FLASER 181 {fields} {pose} {odo} {0.1 * i:.3f} host {0.1 * i:.3f}")
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    room().to_yaml(tmp_path / "room.yaml")
    write_log(tmp_path / "run.log")
    write_log(tmp_path / "jump.log", odom_jump=1e300)
    (tmp_path / "latin1.yaml").write_bytes("min_particles: 100 # caf\xe9\n".encode("latin-1"))
    (tmp_path / "huge.pgm").write_bytes(b"P5\n100000 100000\n255\n" + bytes(64))
    (tmp_path / "huge.yaml").write_text(
        "image: huge.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "noimage.yaml").write_text(
        (tmp_path / "huge.yaml").read_text().replace("huge.pgm", "missing.pgm")
    )
    (tmp_path / "cut.log.gz").write_bytes(gzip.compress((tmp_path / "run.log").read_bytes())[:200])
    (tmp_path / "folder").mkdir()
    (tmp_path / "bad.tum").write_text("0 1 2 3\n")
    return {p.name: p for p in tmp_path.iterdir()} | {"dir": tmp_path}


def localize(f: dict[str, Path], *extra: str, log: str = "run.log") -> list[str]:
    return ["localize", str(f[log]), "--map", str(f["room.yaml"]), "--quiet", *extra]


# (name, argv builder, words the one line must contain)
CASES = [
    ("nan pose", lambda f: localize(f, "--pose", "nan", "0", "0"), "pose"),
    ("pose off the map", lambda f: localize(f, "--pose", "900", "2", "0"), "outside the map"),
    (
        "infinite pose std",
        lambda f: localize(f, "--pose", "1", "2", "0", "--pose-std", "1e300", "0.1"),
        "cov",
    ),
    (
        "particles over the bound",
        lambda f: localize(f, "--set", "max_particles=1000000000"),
        "max_particles",
    ),
    ("motion noise over the bound", lambda f: localize(f, "--set", "alpha1=1e308"), "alpha1"),
    ("seed past 64 bits", lambda f: localize(f, "--seed", str(2**70)), "seed"),
    (
        "non-UTF-8 parameter file",
        lambda f: localize(f, "--params", str(f["latin1.yaml"])),
        "latin1.yaml",
    ),
    (
        "missing parameter file",
        lambda f: localize(f, "--params", str(f["dir"] / "no.yaml")),
        "no.yaml",
    ),
    (
        "huge PGM header",
        lambda f: ["localize", str(f["run.log"]), "--map", str(f["huge.yaml"])],
        "huge.pgm",
    ),
    (
        "map image missing",
        lambda f: ["localize", str(f["run.log"]), "--map", str(f["noimage.yaml"])],
        "noimage.yaml",
    ),
    ("odometry jump of 1e300 m", lambda f: localize(f, log="jump.log"), "odometry moved"),
    ("truncated gzip log", lambda f: localize(f, log="cut.log.gz"), "cut.log.gz"),
    ("a bag that is text", lambda f: localize(f, "--format", "bag"), "run.log"),
    ("--out is a directory", lambda f: localize(f, "--out", str(f["folder"])), "directory"),
    (
        "--out in a missing folder",
        lambda f: localize(f, "--out", str(f["dir"] / "no" / "x.tum")),
        "x.tum",
    ),
    ("eval of a bad TUM file", lambda f: ["eval", str(f["bad.tum"]), str(f["bad.tum"])], "bad.tum"),
    (
        "simulate a log too big",
        lambda f: ["simulate", "paper-static", "--out", str(f["dir"] / "s1"), "--duration", "1e12"],
        "duration",
    ),
    (
        "simulate with no beams",
        lambda f: ["simulate", "paper-static", "--out", str(f["dir"] / "s2"), "--laser-beams", "0"],
        "beams",
    ),
    (
        "simulate a map too fine",
        lambda f: [
            "simulate",
            "paper-static",
            "--out",
            str(f["dir"] / "s3"),
            "--map-resolution",
            "1e-5",
        ],
        "map_resolution",
    ),
]


@pytest.mark.parametrize(("name", "argv", "words"), CASES, ids=[c[0] for c in CASES])
def test_a_user_error_is_one_line_and_exit_2(
    name: str, argv: object, words: str, files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    args = argv(files)  # type: ignore[operator]
    if args[0] == "localize" and "--out" not in args:
        args += ["--out", str(files["dir"] / "out.tum")]
    assert main(args) == 2, name
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("sievemcl: error:") and words in err, err
    assert "Traceback" not in captured.err + captured.out
    assert not (files["dir"] / "out.tum").exists()


def test_out_is_checked_before_the_run(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A refused ``--out`` costs nothing: the log is not even localized."""
    import sievemcl.experiments

    def no_run(*args: object, **kwargs: object) -> None:
        raise AssertionError("the run started although --out is refused")

    monkeypatch.setattr(sievemcl.experiments, "run_log", no_run)
    assert main(localize(files, "--out", str(files["folder"]))) == 2
    assert "directory" in capsys.readouterr().err


def test_out_of_memory_is_one_line(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """An input larger than the machine's memory (a whole log is read at once) is one line and
    exit 2, not a traceback. The real MemoryError is numpy's, raised while reading."""

    def huge(*args: object, **kwargs: object) -> None:
        np.empty((1 << 30, 1 << 20))  # 8 PiB: numpy raises MemoryError at once

    monkeypatch.setattr(sievemcl.io, "read_log", huge)
    assert main(localize(files, "--out", str(files["dir"] / "o.tum"))) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sievemcl: error: out of memory") and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("item", ["max_particles=", "max_particles= ", "max_particles=null"])
def test_a_set_without_a_value_says_so(
    item: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--set max_particles=`` said "NoneType" (issue 28, 12)."""
    write_log(tmp_path / "run.log")
    args = ["localize", str(tmp_path / "run.log"), "--out", str(tmp_path / "o.tum"), "--set", item]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "max_particles" in err[0] and "no value" in err[0], err
    assert "NoneType" not in err[0]


@pytest.mark.parametrize("std", ["1e9", "10", "1e300"])
def test_a_pose_spread_beyond_the_map_names_the_option(
    std: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An initial covariance of diag(1e18, 1e18, 0.1), which the docs allowed, gave an
    estimate 4e8 m away with a covariance of 3.6e-15 (issue 28, 14); the room here is 5 × 4 m
    (a diagonal of 6.4 m)."""
    write_log(tmp_path / "run.log")
    room().to_yaml(tmp_path / "room.yaml")
    out = tmp_path / "o.tum"
    args = ["localize", str(tmp_path / "run.log"), "--map", str(tmp_path / "room.yaml")]
    args += ["--pose", "1.0", "2.0", "0.0", "--pose-std", std, "0.1", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--pose-std {float(std):g} 0.1" in err[0], err
    assert not out.exists()
    if std != "1e300":  # 1e300² is infinite: "must be finite"
        assert "diagonal" in err[0] and "init_global" in err[0], err


@pytest.mark.parametrize("truth, what", [("/dev/zero", "character device"), (".", "directory")])
def test_a_truth_that_is_not_a_regular_file_says_what_it_is(
    truth: str, what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--truth /dev/zero`` read "no such file exists" (a neighbour of issue 28, 12: an image
    that is a directory or /dev/zero read "not found")."""
    write_log(tmp_path / "run.log")
    room().to_yaml(tmp_path / "room.yaml")
    args = ["localize", str(tmp_path / "run.log"), "--map", str(tmp_path / "room.yaml")]
    args += ["--truth", str(tmp_path) if truth == "." else truth, "--out", str(tmp_path / "o.tum")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--truth" in err[0] and f"is a {what}" in err[0], err
    assert "no such file" not in err[0] and not (tmp_path / "o.tum").exists()
