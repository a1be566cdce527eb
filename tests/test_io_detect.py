"""sievemcl.io.read_log: one entry point that sniffs CARMEN, Wean Hall and ROS bag logs."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from sievemcl import LogError
from sievemcl.io import read_carmen, read_log, read_wean_log, sniff_format
from test_io_carmen import TINY as CARMEN_LOG
from test_io_wean import TINY_LOG as WEAN_LOG


def test_sniffs_and_reads_like_the_format_reader(tmp_path: Path) -> None:
    carmen = tmp_path / "a.log"
    carmen.write_text(CARMEN_LOG)
    wean = tmp_path / "b.log"
    wean.write_text(WEAN_LOG)
    assert (sniff_format(carmen), sniff_format(wean)) == ("carmen", "wean")
    for path, direct in ((carmen, read_carmen), (wean, read_wean_log)):
        log = read_log(path)
        assert isinstance(log, sievemcl.io.RecordedLog)
        ref = direct(path)
        np.testing.assert_array_equal(log.ranges, ref.ranges)
        np.testing.assert_array_equal(log.odom_poses, ref.odom_poses)
        assert log.base_from_laser == ref.base_from_laser and log.source == str(path)
    # Keywords go to the reader; a named format skips the sniffing.
    assert read_log(carmen, name="run 1").name == "run 1"
    assert read_log(carmen, "carmen", laser="RLASER").meta["laser_message"] == "RLASER"


def test_gzip_by_name(tmp_path: Path) -> None:
    gz = tmp_path / "a.log.gz"
    gz.write_bytes(gzip.compress(WEAN_LOG.encode()))
    assert sniff_format(gz) == "wean" and len(read_log(gz)) == 2


def test_bags_by_path(tmp_path: Path) -> None:
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (tmp_path / "x.bag").write_bytes(b"#ROSBAG V2.0\n")
    assert sniff_format(folder) == "bag" and sniff_format(tmp_path / "x.bag") == "bag"
    # A folder without metadata.yaml is no bag, and a folder is no text log.
    with pytest.raises(LogError, match="cannot read"):
        sniff_format(tmp_path)


def test_errors_name_the_file(tmp_path: Path) -> None:
    junk = tmp_path / "junk.log"
    junk.write_text("# only a comment\n\nhello world\n")
    with pytest.raises(LogError, match=r"junk\.log: not a CARMEN log .* nor a Wean Hall log"):
        read_log(junk)
    with pytest.raises(LogError, match=r"missing\.log: file not found \(cannot read"):
        read_log(tmp_path / "missing.log")
    with pytest.raises(LogError, match=r"junk\.log: format 'csv': expected one of auto, carmen"):
        read_log(junk, "csv")
    wean = tmp_path / "b.log"
    wean.write_text(WEAN_LOG)
    with pytest.raises(LogError, match=r"b\.log"):  # the reader's own error
        read_log(wean, "carmen")
    with pytest.raises(TypeError, match="truth"):
        read_log(wean, truth="laser_pose")  # a CARMEN-only keyword
