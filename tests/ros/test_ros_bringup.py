"""What the launch files start (sievemcl_ros.bringup) and the ament package's layout, without
ROS: ``launch`` is not on PyPI, so the launch file itself is compiled here and its choices are
``localization_nodes``'s, which the live tests also start."""

from __future__ import annotations

import ast
import configparser
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sievemcl_ros.bringup import (
    COMPOSITION_REFUSED,
    CompositionRefused,
    localization_nodes,
    parse_bool,
)

PACKAGE = Path(__file__).resolve().parents[2] / "ros" / "sievemcl_ros"


def test_nav2s_localization_nodes_with_sievemcls_amcl_and_the_bond_kept() -> None:
    nodes = localization_nodes(params_file="/p.yaml", map_yaml="/m.yaml", use_sim_time=True)
    assert [(n.package, n.executable, n.name) for n in nodes] == [
        ("nav2_map_server", "map_server", "map_server"),
        ("sievemcl_ros", "amcl", "amcl"),
        ("nav2_lifecycle_manager", "lifecycle_manager", "lifecycle_manager_localization"),
    ]
    amcl = nodes[1]
    assert amcl.parameters == ["/p.yaml", {"use_sim_time": True}]
    assert ("/tf", "tf") in amcl.remappings
    manager = nodes[2].parameters[0]
    assert manager["node_names"] == ["map_server", "amcl"]
    assert manager["bond_timeout"] == 4.0  # nav2's default: crash detection stays on
    assert nodes[0].parameters[1]["yaml_filename"] == "/m.yaml"


def test_composition_is_refused_with_the_reason() -> None:
    with pytest.raises(CompositionRefused) as e:
        localization_nodes(params_file="/p.yaml", map_yaml="", use_composition=True)
    assert str(e.value) == COMPOSITION_REFUSED
    assert "use_composition:=False" in COMPOSITION_REFUSED and "Python" in COMPOSITION_REFUSED


def test_launch_booleans() -> None:
    assert parse_bool("True", "x") and parse_bool("1", "x") and not parse_bool("false", "x")
    with pytest.raises(ValueError, match="use_sim_time"):
        parse_bool("yes please", "use_sim_time")


def test_the_launch_file_compiles_and_takes_nav2s_arguments() -> None:
    path = PACKAGE / "launch" / "localization_launch.py"
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    compile(tree, str(path), "exec")
    names = {
        e.elts[0].value
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "ARGUMENTS"
        for e in node.value.elts  # type: ignore[attr-defined]
    }
    nav2 = {"namespace", "map", "use_sim_time", "autostart", "params_file", "use_composition"}
    assert nav2 | {"container_name", "use_respawn", "log_level"} == names


def test_ament_python_package_layout() -> None:
    xml = ET.parse(PACKAGE / "package.xml").getroot()
    assert xml.findtext("name") == "sievemcl_ros"
    assert xml.find("export/build_type").text == "ament_python"  # type: ignore[union-attr]
    assert (PACKAGE / "resource" / "sievemcl_ros").is_file()
    cfg = configparser.ConfigParser()
    cfg.read(PACKAGE / "setup.cfg")
    assert cfg["install"]["install_scripts"] == "$base/lib/sievemcl_ros"
    setup = (PACKAGE / "setup.py").read_text(encoding="utf-8")
    assert '"amcl = sievemcl_ros:main"' in setup
    # The interface packages PyPI lacks are for the test environment, not for colcon.
    assert (PACKAGE.parent / "interfaces" / "COLCON_IGNORE").is_file()
