"""Every writer of a file the user names follows ``sievemcl.files``' rules (issue 15): a symbolic
link is written through and stays a link, a new file gets the umask's mode, a character device
is written directly, a directory is refused; and a command checks ``--out`` before its work.

Covered here, beyond maps and TUM files (tests/test_files.py): the Foxglove recorder (it renamed
its temporary file over the path: a link, a FIFO or a device was replaced), figures
(``plot_run``), world files, the reproduction's CSV / JSON / npz / report outputs, and the JSON of
``sievemcl eval``."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import require_module, walled_grid
from sievemcl import ArgumentError
from sievemcl.files import AtomicFile, check_output


def grid() -> sievemcl.OccupancyGrid:
    return walled_grid((20, 30), 0.1)


def linked(tmp_path: Path, name: str) -> tuple[Path, Path]:
    """A link ``name`` to an existing file ``real_<name>`` of mode 0640."""
    target = tmp_path / f"real_{name}"
    target.write_bytes(b"old")
    target.chmod(0o640)
    link = tmp_path / name
    link.symlink_to(target)
    return link, target


def written_through(link: Path, target: Path) -> None:
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_bytes() != b"old" and target.stat().st_size > 0
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert not [p for p in link.parent.iterdir() if p.name.startswith(".")], "temporary left"


def test_the_recorder_writes_through_links_and_to_devices(tmp_path: Path) -> None:
    require_module("mcap", "viz")
    from sievemcl.viz.record import RunRecorder

    link, target = linked(tmp_path, "run.mcap")
    scan = sievemcl.LaserScan(np.full(10, 1.0), -1.0, 0.2, 0.0, 5.0)
    with RunRecorder(link, grid()) as rec:
        rec.add(0.0, (1.0, 1.0, 0.0), scan=scan)
    written_through(link, target)
    assert target.read_bytes()[:8] == b"\x89MCAP0\r\n"
    # A character device is written directly and stays a device.
    with RunRecorder("/dev/null", grid()) as rec:
        rec.add(0.0, (1.0, 1.0, 0.0))
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    # A new file gets the umask's mode (it was 0666 less the umask already; still so).
    old = os.umask(0o077)
    try:
        with RunRecorder(tmp_path / "new.mcap", grid()):
            pass
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "new.mcap").stat().st_mode) == 0o600
    with pytest.raises(ArgumentError, match="directory"):
        RunRecorder(tmp_path, grid())


def test_figures_and_world_files_write_through_links(tmp_path: Path) -> None:
    require_module("matplotlib", "plot")
    from sievemcl.viz.plots import plot_run

    link, target = linked(tmp_path, "run.png")
    poses = np.column_stack([np.linspace(0.5, 2.5, 20), np.full(20, 1.0), np.zeros(20)])
    plot_run(link, grid(), poses, truth=poses)
    written_through(link, target)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    link, target = linked(tmp_path, "world.yaml")
    sievemcl.sim.load_world("paper-static").to_yaml(link)
    written_through(link, target)


def test_the_reproduction_outputs_are_atomic(tmp_path: Path) -> None:
    """The CSV, JSON, npz and report writers of ``write_outputs`` go through atomic_write: a
    link in the output folder is written through."""
    from sievemcl.experiments import outputs

    link, target = linked(tmp_path, "runs.csv")
    rows = [{k: 1.0 for k in outputs._RUN_COLUMNS}]
    outputs._write_csv(link, rows, outputs._RUN_COLUMNS)
    written_through(link, target)
    assert target.read_text().splitlines()[0].split(",") == list(outputs._RUN_COLUMNS)


def test_eval_json_writes_through_a_link(tmp_path: Path) -> None:
    from sievemcl.cli import main
    from sievemcl.io import write_tum

    t = np.arange(20) * 0.1
    poses = np.column_stack([t, np.zeros(20), np.zeros(20)])
    write_tum(tmp_path / "a.tum", t, poses)
    link, target = linked(tmp_path, "ev.json")
    args = ["eval", str(tmp_path / "a.tum"), str(tmp_path / "a.tum"), "--json", str(link)]
    assert main(args) == 0
    written_through(link, target)
    assert "ape" in json.dumps(json.loads(target.read_text())).lower()


def test_check_output_refuses_before_any_work(tmp_path: Path) -> None:
    assert check_output(tmp_path / "new.tum") == tmp_path / "new.tum"
    assert check_output("/dev/null") == Path("/dev/null")
    with pytest.raises(ArgumentError, match="directory"):
        check_output(tmp_path)
    with pytest.raises(ArgumentError, match="does not exist"):
        check_output(tmp_path / "missing" / "x.tum")
    # An AtomicFile that is aborted leaves the old file and nothing else.
    p = tmp_path / "keep.txt"
    p.write_text("old")
    out = AtomicFile(p, text=True)
    out.file.write("new")
    out.abort()
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["keep.txt"]


def test_a_bag_never_replaces_anything(tmp_path: Path) -> None:
    """A ROS 2 bag is a folder: rosbags' writer refuses an existing path, a LogError."""
    require_module("rosbags", "bag")
    from sievemcl.io.rosbag2 import write_bag

    sim = sievemcl.sim.simulate("paper-static", duration=0.5, seed=1)
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "keep.txt").write_text("keep")
    link, target = linked(tmp_path, "bag")
    for p in (tmp_path / "old", link):
        with pytest.raises(sievemcl.LogError, match="exists"):
            write_bag(sim, p)
    assert (tmp_path / "old" / "keep.txt").read_text() == "keep"
    assert link.is_symlink() and target.read_bytes() == b"old"
