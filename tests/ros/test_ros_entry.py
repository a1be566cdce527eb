"""The library never needs ROS, and knows nothing of the ROS package; the ROS package's plain
modules need no ROS either; ``sievemcl-ros`` without ROS says what is missing."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[2] / "ros" / "sievemcl_ros"
# The modules that need rclpy (the node, the player) or run the node when imported.
ROS_ONLY = ("sievemcl_ros.node", "sievemcl_ros.player", "sievemcl_ros.__main__")
PLAIN = (
    "sievemcl_ros",
    "sievemcl_ros.params",
    "sievemcl_ros.tf_buffer",
    "sievemcl_ros.scan",
    "sievemcl_ros.bond",
    "sievemcl_ros.diagnostics",
    "sievemcl_ros.saved_pose",
    "sievemcl_ros.cdr",
    "sievemcl_ros.bringup",
)


def run(code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PACKAGE_ROOT), *sys.path])}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)


def test_no_module_of_the_library_imports_rclpy_or_the_ros_package() -> None:
    code = """
import importlib, pkgutil, sys
import sievemcl
skipped = []
for m in pkgutil.walk_packages(sievemcl.__path__, "sievemcl."):
    if m.name.endswith(".__main__"):
        continue
    try:
        importlib.import_module(m.name)
    except ImportError as e:  # an optional extra (matplotlib, rosbags, dask) not installed
        assert not (e.name or "").startswith("sievemcl"), e
        skipped.append(m.name)
names = ("rclpy", "rclpy.node", "tf2_msgs", "nav2_msgs", "bond", "sievemcl_ros")
print(sorted(n for n in names if n in sys.modules))
"""
    done = run(code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_the_ros_packages_plain_modules_import_without_ros() -> None:
    code = f"""
import importlib, sys
for name in {PLAIN!r}:
    importlib.import_module(name)
print(sorted(n for n in ("rclpy", "rclpy.node", "tf2_msgs", "nav2_msgs") if n in sys.modules))
"""
    done = run(code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
    # Every module of the package is either plain or one of the ROS ones.
    modules = {f"sievemcl_ros.{p.stem}" for p in (PACKAGE_ROOT / "sievemcl_ros").glob("*.py")}
    assert modules - {"sievemcl_ros.__init__"} == set(PLAIN[1:]) | set(ROS_ONLY)


def test_sievemcl_ros_without_rclpy_says_what_is_missing() -> None:
    if importlib.util.find_spec("rclpy") is not None:
        pytest.skip("rclpy is installed here: the live tests run the node itself")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PACKAGE_ROOT), *sys.path])}
    done = subprocess.run(
        [sys.executable, "-m", "sievemcl_ros", "--ros-args", "-r", "__node:=amcl"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert done.returncode == 2
    assert "sievemcl-ros: error: the node needs ROS 2 Jazzy's rclpy" in done.stderr
    assert "Traceback" not in done.stderr
