"""Regression tests of the bugs the fuzz targets (tests/fuzz_targets.py) and issue 15's probes
found in the second round: each failed before its fix with a builtin exception, a non-finite
estimate, an endless loop or an error that did not name the user's file or key."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl import ArgumentError, ConfigError, LogError, MapError


def room(resolution: float = 0.1, origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> object:
    return walled_grid((20, 20), resolution, origin=origin)


def test_a_grid_beyond_a_million_km_is_a_map_error() -> None:
    # Localizing on these gave an infinite, then NaN, covariance.
    with pytest.raises(MapError) as e:
        room(resolution=1e300)
    assert e.value.field == "resolution"
    with pytest.raises(MapError) as e:
        room(origin=(1e308, 0.0, 0.0))
    assert e.value.field == "origin"
    room(origin=(500_000.0, 5_000_000.0, 0.0))  # UTM coordinates are fine


@pytest.mark.parametrize(
    "kw",
    [
        {"robot_model_type": "stationary", "stationary_translation_stddev": 1e308},
        {"robot_model_type": "omni", "alpha5": 1e308},
        {"alpha3": 1e308},
    ],
)
def test_motion_noise_is_bounded(kw: dict[str, object]) -> None:
    # These gave a NaN pose or an infinite covariance after one update.
    with pytest.raises(ConfigError) as e:
        sievemcl.Config(**kw)
    key = [k for k in kw if k != "robot_model_type"][0]
    assert e.value.key == key and "10⁶" in str(e.value)


def test_an_initial_spread_beyond_any_map_is_refused() -> None:
    loc = sievemcl.Localizer(room(), sievemcl.Config(max_particles=100, min_particles=50))
    with pytest.raises(ArgumentError) as e:
        loc.init_pose((1.0, 1.0, 0.0), np.diag([1e300, 1e300, 0.1]))
    assert e.value.field == "cov"


def test_integers_past_64_bits_get_the_keys_range_error() -> None:
    # They were "unsupported value of type int"; a seed up to 2^64 - 1 is valid.
    assert sievemcl.Config(seed=2**64 - 1) == sievemcl.Config(seed=-1)
    for key in ("seed", "min_particles", "threads"):
        with pytest.raises(ConfigError) as e:
            sievemcl.Config(**{key: 2**70})
        assert e.value.key == key and "64-bit range" in str(e.value)


def test_a_truncated_or_corrupt_gzip_log_is_a_log_error(tmp_path: Path) -> None:
    # sniff_format (read_log's format detection) raised EOFError and zlib.error.
    text = b"FLASER 3 1.0 1.0 1.0 0 0 0 0 0 0 0.1 host 0.1\n" * 50
    cut = tmp_path / "cut.log.gz"
    cut.write_bytes(gzip.compress(text)[:30])
    bad = tmp_path / "bad.log.gz"
    z = bytearray(gzip.compress(text))
    z[20] ^= 0xFF
    bad.write_bytes(bytes(z))
    for p in (cut, bad):
        with pytest.raises(LogError, match=p.name):
            sievemcl.io.read_log(p)


def test_a_missing_map_image_names_the_yaml(tmp_path: Path) -> None:
    y = tmp_path / "m.yaml"
    y.write_text(
        "image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    with pytest.raises(MapError, match="m.yaml.*gone.pgm"):
        sievemcl.OccupancyGrid.from_yaml(y)


def test_simulator_sizes_are_bounded_with_the_bytes() -> None:
    with pytest.raises(ConfigError) as e:
        sievemcl.sim.simulate("paper-static", duration=1e12)
    assert e.value.key == "duration" and "bytes" in str(e.value)
    with pytest.raises(ConfigError) as e:
        sievemcl.sim.simulate("paper-static", duration=1.0, map_resolution=1e-5)
    assert e.value.key == "map_resolution" and "bytes" in str(e.value)
    with pytest.raises(ConfigError) as e:
        sievemcl.sim.simulate("paper-static", duration=1.0, laser_beams=1 << 30)
    assert "beams" in str(e.value)


def test_a_wean_map_header_over_the_cell_limit_is_refused_before_allocating(
    tmp_path: Path,
) -> None:
    # numpy raised MemoryError ("Unable to allocate 74.5 GiB") for this header.
    p = tmp_path / "big.dat"
    p.write_text("robot_specifications->resolution 10\nglobal_map[0]: 100000 100000\n0.5 0.5\n")
    with pytest.raises(MapError, match="big.dat.*bytes"):
        sievemcl.io.read_wean_map(p)


def test_yaml_alias_bombs_and_deep_nesting_are_errors(tmp_path: Path) -> None:
    # An alias bomb made Config.from_yaml flatten 2^26 keys (it never finished); PyYAML raises
    # RecursionError on deep nesting, in every YAML reader.
    lines = ["l0: &l0 {min_particles: 100}"]
    lines += [f"l{i}: &l{i} {{a: *l{i - 1}, b: *l{i - 1}}}" for i in range(1, 26)]
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join([*lines, "min_particles: 100", "x: *l25"]) + "\n")
    with pytest.raises(ConfigError, match="bomb.yaml.*parameters"):
        sievemcl.Config.from_yaml(bomb)
    deep = "x: " + "[" * 20000 + "]" * 20000 + "\n"
    for name, read, err in (
        ("params.yaml", sievemcl.Config.from_yaml, ConfigError),
        ("map.yaml", sievemcl.OccupancyGrid.from_yaml, MapError),
        ("world.yaml", sievemcl.sim.load_world, sievemcl.WorldError),
    ):
        p = tmp_path / name
        p.write_text("min_particles: 100\n" + deep)
        with pytest.raises(err, match=f"{name}.*nested too deeply"):
            read(p)


def test_numbers_past_float_range_in_yaml_are_errors(tmp_path: Path) -> None:
    # math.isfinite(10**400) raised OverflowError in the map YAML reader.
    y = tmp_path / "m.yaml"
    y.write_text(
        f"image: m.pgm\nresolution: 1{'0' * 400}\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    with pytest.raises(MapError, match="resolution"):
        sievemcl.OccupancyGrid.from_yaml(y)
    w = tmp_path / "path.yaml"
    w.write_text(f"waypoints: [[0, 0], [1{'0' * 400}, 1]]\n")
    with pytest.raises(ConfigError, match="waypoints"):
        sievemcl.sim.simulate("paper-static", path=w, duration=1.0)


def test_non_utf8_world_and_path_files_are_errors(tmp_path: Path) -> None:
    # UnicodeDecodeError, not a SievemclError.
    w = tmp_path / "w.yaml"
    w.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(sievemcl.WorldError, match="w.yaml.*UTF-8"):
        sievemcl.sim.load_world(w)
    p = tmp_path / "p.txt"
    p.write_bytes("0 0 # caf\xe9\n1 1\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="p.txt.*UTF-8"):
        sievemcl.sim.simulate("paper-static", path=p, duration=1.0)


def test_eval_takes_equal_timestamps_and_refuses_overflowing_paths(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # write_tum and read_tum accept equal times (a log may stamp two scans alike), but
    # evaluate() raised ValueError "times must be strictly increasing": a traceback in eval.
    from sievemcl.cli import main
    from sievemcl.io import write_tum

    t = np.repeat(np.arange(10) * 0.5, 2)
    poses = np.column_stack([t, np.zeros(20), np.zeros(20)])
    write_tum(tmp_path / "dup.tum", t, poses)
    assert main(["eval", str(tmp_path / "dup.tum"), str(tmp_path / "dup.tum"), "--quiet"]) == 0
    ev = sievemcl.evaluation.evaluate(t, poses, t, poses)
    assert ev.times.size == 10  # one pair per time: the earlier pose of the two
    # Positions of 1e300 m: the travelled distance overflows; an error, not a ValueError.
    write_tum(tmp_path / "far.tum", t, np.full((20, 3), 1e300))
    far = str(tmp_path / "far.tum")
    assert main(["eval", far, far, "--align"]) == 2
    # (numpy's overflow warnings come first, one line each)
    assert capsys.readouterr().err.splitlines()[-1].startswith("sievemcl: error: values")


def test_an_unwritable_output_names_the_users_path(tmp_path: Path) -> None:
    # The OSError named the temporary file (".x.json.t3temgji") instead.
    from sievemcl.files import write_text

    # Since issue 28 the folder is checked first: an ArgumentError naming the path and folder.
    with pytest.raises(sievemcl.ArgumentError, match=r"missing/x\.json: the folder .* not exist"):
        write_text(tmp_path / "missing" / "x.json", "{}")
