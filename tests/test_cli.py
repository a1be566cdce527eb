"""The ``sievemcl`` command as a whole: --version, one-line warnings and errors, and the same
rule for an existing ``--out`` folder in every command that writes one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import sievemcl
from sievemcl.cli import build_parser, main
from test_cli_localize import room_run, truth_path


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"sievemcl {sievemcl.__version__}\n"
    # `python -m sievemcl.cli` is the same command.
    done = subprocess.run(
        [sys.executable, "-m", "sievemcl.cli", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0 and done.stdout == f"sievemcl {sievemcl.__version__}\n"


def test_commands_in_help_order() -> None:
    help_text = build_parser().format_help()
    assert help_text.index("reproduce") < help_text.index("localize") < help_text.index("simulate")


def _localize_args(tmp_path: Path) -> list[str]:
    log = room_run(tmp_path, truth_path()[:5])
    params = tmp_path / "amcl.yaml"
    params.write_text("min_particles: 100\nbogus_key: 1\n")
    args = ["localize", str(log), "--map", str(tmp_path / "room.yaml"), "--params", str(params)]
    start = ["--pose", "2.0", "3.5", "0.0", "--pose-std", "0.1", "0.05"]
    return [*args, *start, "--out", str(tmp_path / "x.tum"), "--quiet"]


def test_warnings_print_one_clean_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(_localize_args(tmp_path)) == 0
    err = capsys.readouterr().err
    # An unknown key in a parameter file is a warning of sievemcl.Config; the command prints it
    # as one line, not Python's `file:line: UserWarning: ...` and the source line.
    params = tmp_path / "amcl.yaml"
    assert err.splitlines() == [
        f"sievemcl: warning: sievemcl.Config: unknown parameter(s) in {params}, ignored: bogus_key"
    ]


def test_a_misspelt_set_key_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = [*_localize_args(tmp_path), "--set", "min_partciles=10"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("sievemcl: error: ") and "did you mean `min_particles`" in err


def test_debug_keeps_pythons_warnings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.warns(UserWarning, match="bogus_key"):
        assert main(["--debug", *_localize_args(tmp_path)]) == 0
    assert "sievemcl: warning" not in capsys.readouterr().err


@pytest.mark.parametrize(
    "command",
    [["reproduce", "--quick"], ["simulate", "paper-empty", "--no-bag", "--no-png"]],
    ids=["reproduce", "simulate"],
)
def test_an_existing_out_folder_must_be_empty(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str]
) -> None:
    # A folder with a file in it, and a file: refused, one line, exit 2, before any work
    # (the check comes first, so the quick sweep never starts) and nothing written.
    full = tmp_path / "full"
    full.mkdir()
    (full / "old.txt").write_text("an earlier run\n")
    a_file = tmp_path / "a.txt"
    a_file.write_text("x\n")
    for out in (full, a_file):
        assert main([*command, "--out", str(out)]) == 2
        captured = capsys.readouterr()
        assert (
            captured.err == f"sievemcl: error: --out: {out} exists and is not an empty directory\n"
        )
        assert captured.out == ""
    assert [p.name for p in full.iterdir()] == ["old.txt"]


def test_out_rule_is_in_both_helps() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in ("reproduce", "simulate"):
        text = " ".join(sub.choices[name].format_help().split())  # type: ignore[union-attr]
        assert "created; if it exists, it must be an empty directory" in text, name
