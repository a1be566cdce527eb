"""sievemcl.Config: keyword construction, ROS 1 / nav2 parameter files, validation, reporting."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

import sievemcl
from sievemcl import Config, ConfigError

DATA = Path(__file__).parent / "data" / "config"
DOCS = Path(__file__).parent.parent / "docs" / "config.md"


def test_defaults_are_nav2_except_where_documented():
    c = Config()
    assert c.pf_err == 0.05
    assert c.laser_model_type == "likelihood_field"
    assert c.robot_model_type == "diff-corrected"
    # The likelihood field reads z_hit and z_rand; z_short and z_max report the beam model's.
    assert (c.z_hit, c.z_rand) == (0.5, 0.5)
    assert (c.z_short, c.z_max) == (0.1, 0.05)
    assert [c.alpha1, c.alpha2, c.alpha3, c.alpha4, c.alpha5] == [0.2] * 5
    assert c.max_beams == 60
    # Ours (docs/config.md says why): a real quantile for pf_z; particle counts, update gates
    # and selective resampling from cost and data; a global set sized to the free area;
    # recovery by fit-gated global re-initialisation, augmented MCL off as in nav2.
    assert c.pf_z == 3.0
    assert (c.min_particles, c.max_particles) == (2000, 5000)
    assert (c.update_min_d, c.update_min_a) == (0.05, 0.05)
    assert c.selective_resampling and c.selective_resampling_threshold == 0.5
    assert (c.global_particles_per_m2, c.global_max_particles) == (200.0, 500_000)
    assert (c.recovery_alpha_slow, c.recovery_alpha_fast) == (0.0, 0.0)
    assert c.recovery_fit_threshold == 0.5
    assert c.unknown_keys == [] and c.ignored_keys == []


def test_keywords_and_synonyms():
    c = Config(min_particles=500, laser_model_type="beam")
    assert c.min_particles == 500 and c.laser_model_type == "beam"
    # The beam model's weights default to values that sum to 1.
    assert math.isclose(c.z_hit + c.z_short + c.z_max + c.z_rand, 1.0)
    c = Config(laser_z_hit=0.7, odom_alpha1=0.05, kld_z=0.99, odom_model_type="omni")
    assert (c.z_hit, c.alpha1, c.pf_z, c.robot_model_type) == (0.7, 0.05, 0.99, "omni")
    # Reading a synonym reads the same parameter.
    assert c.kld_z == c.pf_z and c.laser_z_hit == c.z_hit
    assert Config(robot_model_type="nav2_amcl::DifferentialMotionModel").robot_model_type == (
        "diff-corrected"
    )
    with pytest.raises(AttributeError):
        _ = c.no_such_parameter


def test_unknown_keys_warn_in_files_and_fail_as_keywords():
    # Parameter files carry other nodes' keys: reported, not fatal.
    with pytest.warns(UserWarning, match="frobnicate"):
        c = Config.from_pairs([("min_particles", 200), ("frobnicate", 3)], "f.yaml")
    assert c.unknown_keys == ["frobnicate"]
    # A keyword argument is a mistake: an error naming the nearest key.
    with pytest.raises(ConfigError, match="did you mean `min_particles`") as info:
        Config(min_partciles=10)
    assert info.value.key == "min_partciles"
    with pytest.raises(ConfigError, match="frobnicate"):
        Config(min_particles=200, frobnicate=3)
    with pytest.raises(ConfigError, match="did you mean `max_particles`"):
        Config().replace(max_particle=10)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = Config(use_sim_time=True)  # ROS plumbing no component reads: ignored, no warning
    assert c.ignored_keys == ["use_sim_time"]
    # The ROS node's own keys are the node's (ros/sievemcl_ros), unknown to the filter.
    with pytest.raises(ConfigError, match="base_frame_id"):
        Config(base_frame_id="base_link")


@pytest.mark.parametrize(
    ("fields", "key"),
    [
        ({"min_particles": -5}, "min_particles"),
        ({"min_particles": 900, "max_particles": 800}, "max_particles"),
        ({"pf_err": 0.0}, "pf_err"),
        ({"kld_z": -1.0}, "kld_z"),
        ({"laser_model_type": "sonar"}, "laser_model_type"),
        ({"odom_model_type": "tank"}, "odom_model_type"),
        ({"beam_selection": "lucky"}, "beam_selection"),
        ({"sieve_distance": -0.1}, "sieve_distance"),
        ({"sigma_hit": 0.0}, "sigma_hit"),
        ({"alpha3": -0.2}, "alpha3"),
        ({"do_beamskip": "maybe"}, "do_beamskip"),
        ({"min_particles": "many"}, "min_particles"),
        ({"max_beams": 1}, "max_beams"),
        ({"threads": -1}, "threads"),
        ({"raycast_method": "magic"}, "raycast_method"),
    ],
)
def test_invalid_values_raise_config_error_naming_the_key(fields, key):
    with pytest.raises(ConfigError, match=key) as info:
        Config(**fields)
    assert isinstance(info.value, ValueError)


def test_conflicting_synonyms():
    with pytest.raises(ConfigError, match="twice"):
        Config(z_hit=0.5, laser_z_hit=0.6)
    assert Config(z_hit=0.5, laser_z_hit=0.5).z_hit == 0.5


def test_ros1_flat_file():
    c = Config.from_yaml(DATA / "amcl_ros1.yaml")
    assert (c.min_particles, c.max_particles, c.pf_err, c.pf_z) == (100, 5000, 0.01, 0.99)
    assert c.resample_interval == 2 and c.max_beams == 30
    assert c.robot_model_type == "diff"  # ROS 1's original model, variance as std-dev
    assert (c.z_hit, c.z_short, c.z_rand) == (0.95, 0.1, 0.05)
    assert (c.recovery_alpha_slow, c.recovery_alpha_fast) == (0.0, 0.0)
    assert c.laser_max_range == -1.0
    # The node's keys (frames, topics, …) are no filter parameters: reported, not used.
    assert {"base_frame_id", "odom_frame_id", "transform_tolerance"} <= set(c.unknown_keys)
    assert "initial_pose_x" in c.ignored_keys and "gui_publish_rate" in c.ignored_keys
    assert c.source.endswith("amcl_ros1.yaml")


def test_ros1_file_under_node_name_reports_unknown_key():
    with pytest.warns(UserWarning, match="laser_topic"):
        c = Config.from_yaml(str(DATA / "amcl_ros1_node.yaml"))
    # laser_topic is no amcl key; base_frame_id is the ROS node's (ros/sievemcl_ros).
    assert c.unknown_keys == ["base_frame_id", "laser_topic"]
    assert c.laser_model_type == "beam" and c.z_hit == 0.8 and c.sigma_hit == 0.15
    assert c.robot_model_type == "omni-corrected" and c.alpha5 == 0.02
    assert (c.pf_err, c.pf_z) == (0.02, 2.33)


def test_nav2_file():
    c = Config.from_yaml(DATA / "nav2_params.yaml")
    assert c.robot_model_type == "nav2_amcl::OmniMotionModel"
    assert (c.min_particles, c.max_particles, c.pf_z) == (500, 2000, 0.99)
    assert c.beam_selection == "sieve" and c.sieve_distance == 0.5 and c.seed == 7
    assert {"base_frame_id", "initial_pose.x", "initial_pose.yaw"} <= set(c.unknown_keys)
    assert c.ignored_keys == ["use_sim_time"]


def test_file_errors_name_file_and_key(tmp_path):
    with pytest.raises(ConfigError, match=r"pf_err.*bad_value\.yaml"):
        Config.from_yaml(DATA / "bad_value.yaml")
    # ROS 1 amcl's beam weights sum to 1.15; amcl uses them as given, sievemcl divides them by
    # their sum, and says so in one warning line naming the file.
    with pytest.warns(UserWarning, match=r"beam_weights_bad\.yaml.*divided by their sum"):
        c = Config.from_yaml(DATA / "beam_weights_bad.yaml")
    assert len(c.warnings) == 1
    with pytest.raises(ConfigError, match="cannot read"):
        Config.from_yaml(tmp_path / "missing.yaml")
    bad = tmp_path / "broken.yaml"
    bad.write_text("amcl: [unclosed\n")
    with pytest.raises(ConfigError, match="broken.yaml"):
        Config.from_yaml(bad)
    other = tmp_path / "other.yaml"
    other.write_text("planner:\n  ros__parameters:\n    tolerance: 0.5\n")
    with pytest.raises(ConfigError, match="no amcl parameters"):
        Config.from_yaml(other)


def test_replace_and_to_dict_round_trip():
    c = Config(min_particles=100, laser_model_type="beam")
    d = c.replace(max_particles=700)
    assert (d.min_particles, d.max_particles, d.laser_model_type) == (100, 700, "beam")
    # Every key of to_dict() builds an equal config.
    assert Config(**c.to_dict()) == c
    with pytest.raises(ConfigError, match="max_particles"):
        c.replace(max_particles=50)


def test_every_parameter_is_documented():
    text = DOCS.read_text(encoding="utf-8")
    missing = [k for k in Config().to_dict() if f"`{k}`" not in text]
    assert not missing, f"docs/config.md lacks {missing}"
    # The tables are the core's key table, as generated (`make docs-config` regenerates them).
    from sievemcl.config import render_docs

    assert render_docs(text) == text, "docs/config.md is out of date: run `make docs-config`"


def test_exports():
    assert sievemcl.Config is Config
    assert {"Config", "Localizer", "Estimate", "kld_sample_bound"} <= set(sievemcl.__all__)


# --- issue 28: another node's parameters, duplicate keys, files that are not files -----------

NAV2_OTHER_NODES = """\
bt_navigator:
  ros__parameters:
    max_particles: 12345
    default_server_timeout: 20
controller_server:
  ros__parameters:
    controller_frequency: 20.0
"""


def test_another_nodes_parameters_are_refused_naming_the_nodes(tmp_path: Path) -> None:
    """A nav2 file with `max_particles` under `bt_navigator` only set it, with an "unknown
    parameter" warning (issue 28, 7): the amcl node's section is read, or the one named."""
    p = tmp_path / "nav2.yaml"
    p.write_text(NAV2_OTHER_NODES)
    with pytest.raises(ConfigError, match=r"nav2\.yaml.*no node `amcl`.*bt_navigator"):
        Config.from_yaml(p)
    # The node named (`-r __node:=...`, `--params-node`) is read; only its section.
    c = Config.from_yaml(p, node="bt_navigator")
    assert c.max_particles == 12345 and c.unknown_keys == ["default_server_timeout"]
    with pytest.raises(ConfigError, match="no node `my_amcl`"):
        Config.from_yaml(p, node="my_amcl")
    # A ROS 1 file under another node's name is no amcl file either.
    ros1 = tmp_path / "ros1.yaml"
    ros1.write_text("move_base:\n  max_particles: 500\n")
    with pytest.raises(ConfigError, match="no node `amcl`.*move_base"):
        Config.from_yaml(ros1)


def test_the_amcl_node_among_others_and_nav2_wildcards(tmp_path: Path) -> None:
    p = tmp_path / "nav2.yaml"
    p.write_text(
        "/**:\n  ros__parameters:\n    use_sim_time: true\n    max_particles: 4000\n"
        + NAV2_OTHER_NODES
        + "amcl:\n  ros__parameters:\n    min_particles: 300\n"
    )
    c = Config.from_yaml(p)
    # The wildcard's keys apply to every node, amcl's own section over them.
    assert (c.min_particles, c.max_particles) == (300, 4000) and c.unknown_keys == []
    p.write_text(p.read_text() + "robot1:\n  amcl:\n    ros__parameters:\n      min_particles: 9\n")
    with pytest.raises(ConfigError, match=r"several nodes `amcl` \(amcl, robot1/amcl\)"):
        Config.from_yaml(p)
    assert Config.from_yaml(p, node="robot1/amcl").min_particles == 9
    # `/robot1/amcl:` spells the same node.
    q = tmp_path / "ns.yaml"
    q.write_text("/robot1/amcl:\n  ros__parameters:\n    min_particles: 11\n")
    assert Config.from_yaml(q, node="amcl").min_particles == 11


@pytest.mark.parametrize(
    "text, key, lines",
    [
        ("min_particles: 100\nmax_particles: 900\nmin_particles: 500\n", "min_particles", (1, 3)),
        (
            "amcl:\n  ros__parameters:\n    max_particles: 900\n    z_hit: 0.5\n"
            "    max_particles: 90\n",
            "max_particles",
            (3, 5),
        ),
        ("amcl:\n  ros__parameters: {}\namcl:\n  ros__parameters: {}\n", "amcl", (1, 3)),
    ],
)
def test_duplicate_keys_in_a_parameter_file_are_refused(
    tmp_path: Path, text: str, key: str, lines: tuple[int, int]
) -> None:
    """`resolution: 0.05` then `resolution: 5` loaded a 5 m grid (issue 28, 8): YAML's last
    key won. A key given twice in one mapping is an error naming it and both lines."""
    p = tmp_path / "dup.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=rf"dup\.yaml.*`{key}`.*lines? {lines[0]} and {lines[1]}"):
        Config.from_yaml(p)
    # A merge key (`<<: *base`) overridden by the mapping's own key is YAML, not a duplicate.
    base = "base: &b {min_particles: 100, max_particles: 900}\n"
    p.write_text(base + "amcl:\n  <<: *b\n  min_particles: 200\n")
    c = Config.from_yaml(p)
    assert (c.min_particles, c.max_particles) == (200, 900)


def test_a_parameter_file_that_is_not_a_regular_file_or_too_large(tmp_path: Path) -> None:
    """A parameter file at /dev/zero read until memory ran out (issue 28, 13)."""
    import os

    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    for path, what in (("/dev/zero", "character device"), (fifo, "FIFO"), (tmp_path, "directory")):
        with pytest.raises(ConfigError, match=f"{what}.*expected a regular file"):
            Config.from_yaml(path)
    link = tmp_path / "link.yaml"
    link.symlink_to("/dev/zero")
    with pytest.raises(ConfigError, match="character device"):
        Config.from_yaml(link)
    from sievemcl.files import MAX_TEXT_FILE_BYTES

    big = tmp_path / "big.yaml"
    with open(big, "w") as f:
        f.write("min_particles: 100\n")
        f.write("# padding\n" * (MAX_TEXT_FILE_BYTES // 10 + 1))
    with pytest.raises(ConfigError, match=f"larger than.*{MAX_TEXT_FILE_BYTES}"):
        Config.from_yaml(big)


def test_localize_reads_the_node_named_by_params_node(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sievemcl.cli import main

    p = tmp_path / "nav2.yaml"
    p.write_text(NAV2_OTHER_NODES)
    args = ["localize", str(tmp_path / "none.log"), "--params", str(p), "--out", "/dev/null"]
    assert main(args) == 2
    assert "no node `amcl`" in capsys.readouterr().err
