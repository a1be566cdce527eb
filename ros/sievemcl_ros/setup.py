"""The ament_python package ``sievemcl_ros``: ``colcon build`` installs it (docs/ros2.md)."""

from glob import glob

from setuptools import setup

PACKAGE = "sievemcl_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*_launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="sievemcl as a ROS 2 node: a drop-in replacement for nav2_amcl",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # nav2_amcl's executable name, so that a launch file changes only the package.
            "amcl = sievemcl_ros:main",
            "sievemcl-ros = sievemcl_ros:main",
            "player = sievemcl_ros.player:main",
        ],
    },
)
