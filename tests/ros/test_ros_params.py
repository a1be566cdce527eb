"""The node's parameter rules (sievemcl_ros.params), without ROS."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from sievemcl import Config, ConfigError
from sievemcl_ros import params
from sievemcl_ros.params import (
    FILTER_KEYS,
    NODE_KEYS,
    NodeSettings,
    build,
    filter_defaults,
)

DOCS = Path(__file__).resolve().parents[2] / "docs" / "ros2.md"

# nav2_amcl's parameters (Jazzy's amcl_node.cpp declares these), every one of them.
NAV2_AMCL = """
alpha1 alpha2 alpha3 alpha4 alpha5 base_frame_id beam_skip_distance beam_skip_error_threshold
beam_skip_threshold do_beamskip global_frame_id lambda_short laser_likelihood_max_dist
laser_max_range laser_min_range laser_model_type set_initial_pose initial_pose.x initial_pose.y
initial_pose.z initial_pose.yaw max_beams max_particles min_particles odom_frame_id pf_err pf_z
recovery_alpha_fast recovery_alpha_slow resample_interval robot_model_type save_pose_rate
sigma_hit tf_broadcast transform_tolerance update_min_a update_min_d z_hit z_max z_rand z_short
always_reset_initial_pose scan_topic map_topic first_map_only
""".split()
# nav2 main's (2026) additions, and nav2_util's bond parameters.
NAV2_MAIN = """
random_seed initialize_at_saved_pose saved_pose_filepath freespace_downsampling
bond_heartbeat_period
""".split()


def test_every_nav2_amcl_parameter_is_the_filters_or_the_nodes() -> None:
    for key in NAV2_AMCL + NAV2_MAIN:
        assert (key in FILTER_KEYS) != (key in NODE_KEYS), key


def test_the_core_knows_none_of_the_nodes_keys() -> None:
    # Declared once, in the node: the core neither reads them nor lists them as ROS plumbing.
    for key in NODE_KEYS.values():
        with pytest.warns(UserWarning, match=key.name):
            cfg = Config.from_pairs([(key.name, key.default)], "test")
        assert cfg.unknown_keys == [key.name] and cfg.ignored_keys == [], key.name


def test_node_settings_defaults_are_the_declared_ones() -> None:
    s = NodeSettings.from_values({})
    assert s == NodeSettings()
    for key in NODE_KEYS.values():
        assert getattr(s, key.attribute) == key.default, key.name
    assert s.initial_cov[2] == pytest.approx((math.pi / 12) ** 2)
    assert s.initial_pose == (0.0, 0.0, 0.0, 0.0)


def test_docs_table_is_generated_from_the_keys() -> None:
    text = DOCS.read_text(encoding="utf-8")
    assert params.markdown() in text, "docs/ros2.md: paste sievemcl_ros.params.markdown()"


def test_random_seed_is_the_filters_seed() -> None:
    assert build({"random_seed": -1}, explicit={"random_seed"}).config.seed == 0
    assert build({"random_seed": 42}, explicit={"random_seed"}).config.seed == 42
    ps = build({"random_seed": 42, "seed": 42}, explicit={"random_seed", "seed"})
    assert ps.config.seed == 42
    with pytest.raises(ConfigError, match="random_seed") as e:
        build({"random_seed": 42, "seed": 7}, explicit={"random_seed", "seed"})
    assert e.value.key == "random_seed"
    assert build({"seed": 7}, explicit={"seed"}).config.seed == 7


def test_freespace_downsampling_is_accepted_and_ignored() -> None:
    ps = build({"freespace_downsampling": True}, explicit={"freespace_downsampling"})
    assert ps.unknown_keys == () and "freespace_downsampling" in ps.ignored_keys


def test_only_what_the_user_set_reaches_the_filter() -> None:
    # Declared defaults (what `ros2 param get` shows) are the likelihood field's z_hit 0.5;
    # switching to the beam model must give the beam model's default, not 0.5.
    values = {**filter_defaults(), "laser_model_type": "beam"}
    ps = build(values, explicit={"laser_model_type"})
    assert ps.config.laser_model_type == "beam"
    assert ps.config.z_hit == Config(laser_model_type="beam").z_hit != 0.5
    ps = build({**values, "z_hit": 0.5}, explicit={"laser_model_type", "z_hit"})
    assert ps.config.z_hit == 0.5


def test_ros1_spellings_and_unknown_keys() -> None:
    ps = build(
        {
            "laser_z_hit": 0.9,
            "odom_alpha1": 0.05,
            "foo": 1,
            "use_sim_time": True,
            "start_type_description_service": True,
            "qos_overrides./tf.publisher.depth": 10,
            "bond_heartbeat_period": 0.1,
            "gui_publish_rate": 10.0,
        },
        explicit={"laser_z_hit", "odom_alpha1", "foo"},
    )
    assert (ps.config.z_hit, ps.config.alpha1) == (0.9, 0.05)
    assert ps.unknown_keys == ("foo",)
    assert {
        "use_sim_time",
        "start_type_description_service",
        "gui_publish_rate",
        "qos_overrides./tf.publisher.depth",
    } <= set(ps.ignored_keys)
    assert "bond_heartbeat_period" not in ps.ignored_keys  # the node's: it keeps the bond


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("max_particles", -5),
        ("laser_model_type", "bogus"),
        ("transform_tolerance", -1.0),
        ("transform_tolerance", "1.0"),
        ("base_frame_id", ""),
        ("base_frame_id", "/"),
        ("scan_topic", 3),
        ("tf_broadcast", "yes"),
        ("initial_pose.x", math.nan),
        ("initial_cov_aa", -0.1),
        ("save_pose_rate", True),
        ("random_seed", 1.5),
        ("saved_pose_filepath", 3),
        ("particle_cloud_max_poses", 0),
        ("autostart", "true"),
    ],
)
def test_bad_values_are_errors_naming_the_key_and_the_source(key: str, value: object) -> None:
    with pytest.raises(ConfigError) as e:
        build({key: value}, explicit={key}, source="parameters of /amcl")
    assert e.value.key == key
    assert f"`{key}`" in str(e.value) and "parameters of /amcl" in str(e.value)


def test_frames_lose_a_leading_slash_and_ints_are_numbers() -> None:
    s = NodeSettings.from_values(
        {"odom_frame_id": "/odom", "transform_tolerance": 2, "initial_pose.x": 1}
    )
    assert s.odom_frame_id == "odom"
    assert s.transform_tolerance == 2.0 and s.initial_pose[0] == 1.0
    assert s.initial_pose_x == 1.0
