"""ROS 1 and ROS 2 bags (sievemcl.io.bag.read): read without ROS, through rosbags.

What these tests prove:

- Round trip: a simulator log written by our ROS 2 writer (sqlite3 and mcap) reads back with
  the same ranges, stamps, odometry, ground truth and mounting pose (from /tf_static).
- Hand-made bags (written here with rosbags' writers, ROS 1 and ROS 2) check what the writer
  cannot produce: odometry interpolated between samples (yaw across ±π), scans outside the
  odometry's span dropped, scans out of order sorted, a tf chain composed, ROS 1 frame ids
  with a leading slash, PoseStamped ground truth, and every error path.
- The shared real ROS 1 bag (ccny demo.bag, an old bag rosbags alone cannot open) reads in full.
- End to end: the localizer tracks the round-tripped bag within 0.3 m of the truth.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sievemcl
from conftest import require_module
from sievemcl import LogError
from sievemcl.experiments import run_log
from sievemcl.io import RecordedLog, read_bag
from sievemcl.io.rosbag2 import DEFAULT_START_TIME, write_bag

require_module("rosbags", "bag")

T0 = 1_700_000_000


@pytest.fixture(scope="module")
def sim() -> sievemcl.sim.SimLog:
    return sievemcl.sim.simulate("paper-static", path="figure8", duration=5.0, seed=1)


@pytest.fixture(scope="module")
def sim_bag(sim: sievemcl.sim.SimLog, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_bag(sim, tmp_path_factory.mktemp("rt") / "bag")


# --- a tiny bag writer for hand-made bags -----------------------------------------------------


class Bag:
    """Messages for a hand-made bag: ``(topic, msgtype, t [s after T0], fields)``."""

    def __init__(self) -> None:
        self.msgs: list[tuple[str, str, float, dict[str, Any]]] = []

    def scan(
        self,
        t: float,
        ranges: Sequence[float] = (1.0, 2.0, 3.0),
        *,
        frame: str = "laser",
        angle_min: float = -0.5,
        angle_increment: float = 0.5,
        range_max: float = 10.0,
        topic: str = "/scan",
        angle_max: float | None = None,
    ) -> None:
        self.msgs.append(
            (
                topic,
                "sensor_msgs/msg/LaserScan",
                t,
                dict(
                    frame=frame,
                    angle_min=angle_min,
                    angle_increment=angle_increment,
                    range_max=range_max,
                    ranges=ranges,
                    angle_max=angle_max,
                ),
            )
        )

    def odom(
        self,
        t: float,
        pose: tuple[float, float, float],
        *,
        topic: str = "/odom",
        frame: str = "odom",
        child: str = "base_link",
        msgtype: str = "nav_msgs/msg/Odometry",
    ) -> None:
        self.msgs.append((topic, msgtype, t, dict(frame=frame, child=child, pose=pose)))

    def tf(
        self, t: float, parent: str, child: str, xyz: Sequence[float], rpy: Sequence[float]
    ) -> None:
        topic = "/tf_static" if math.isnan(t) else "/tf"
        msg = dict(parent=parent, child=child, xyz=xyz, rpy=rpy)
        self.msgs.append((topic, "tf2_msgs/msg/TFMessage", 0.0 if math.isnan(t) else t, msg))

    def write(self, path: Path, ros: int = 2) -> Path:
        from rosbags.typesys import Stores, get_typestore

        ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
        if ros == 1:  # rosbags' Noetic store has no tf2_msgs
            from rosbags.typesys import get_types_from_msg

            tf_def = "geometry_msgs/TransformStamped[] transforms"
            ts.register(get_types_from_msg(tf_def, "tf2_msgs/msg/TFMessage"))
        T = ts.types

        def stamp(t: float) -> Any:
            ns = T0 * 10**9 + int(round(t * 1e9))
            return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

        def header(t: float, frame: str) -> Any:
            kw = dict(seq=0) if ros == 1 else {}
            return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=frame, **kw)

        def quat(r: float, p: float, y: float) -> Any:
            cr, sr, cp, sp = math.cos(r / 2), math.sin(r / 2), math.cos(p / 2), math.sin(p / 2)
            cy, sy = math.cos(y / 2), math.sin(y / 2)
            return T["geometry_msgs/msg/Quaternion"](
                x=sr * cp * cy - cr * sp * sy,
                y=cr * sp * cy + sr * cp * sy,
                z=cr * cp * sy - sr * sp * cy,
                w=cr * cp * cy + sr * sp * sy,
            )

        def pose(p: Sequence[float]) -> Any:
            return T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=0.0),
                orientation=quat(0.0, 0.0, p[2]),
            )

        def build(msgtype: str, t: float, f: dict[str, Any]) -> Any:
            if msgtype == "sensor_msgs/msg/LaserScan":
                r = np.asarray(f["ranges"], dtype=np.float32)
                return T[msgtype](
                    header=header(t, f["frame"]),
                    angle_min=f["angle_min"],
                    angle_max=f["angle_min"] + (len(r) - 1) * f["angle_increment"]
                    if f["angle_max"] is None
                    else f["angle_max"],
                    angle_increment=f["angle_increment"],
                    time_increment=0.0,
                    scan_time=0.1,
                    range_min=0.1,
                    range_max=f["range_max"],
                    ranges=r,
                    intensities=np.zeros(0, dtype=np.float32),
                )
            if msgtype == "nav_msgs/msg/Odometry":
                cov = np.zeros(36)
                vec = T["geometry_msgs/msg/Vector3"]
                return T[msgtype](
                    header=header(t, f["frame"]),
                    child_frame_id=f["child"],
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=pose(f["pose"]), covariance=cov
                    ),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](
                            linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
                        ),
                        covariance=cov,
                    ),
                )
            if msgtype == "geometry_msgs/msg/PoseStamped":
                return T[msgtype](header=header(t, f["frame"]), pose=pose(f["pose"]))
            x, y, z = f["xyz"]
            tfm = T["geometry_msgs/msg/TransformStamped"](
                header=header(t, f["parent"]),
                child_frame_id=f["child"],
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                    rotation=quat(*f["rpy"]),
                ),
            )
            return T[msgtype](transforms=[tfm])

        types = {topic: msgtype for topic, msgtype, _, _ in self.msgs}
        # Record times never decrease (a recorder's clock); stamps are the messages' own.
        record, last = [], -1
        for _, _, t, _ in self.msgs:
            last = max(last + 1, T0 * 10**9 + int(round(t * 1e9)))
            record.append(last)
        if ros == 1:
            from rosbags.rosbag1 import Writer as Writer1

            with Writer1(path) as w:
                conns = {k: w.add_connection(k, m, typestore=ts) for k, m in types.items()}
                for (topic, msgtype, t, f), rec in zip(self.msgs, record, strict=True):
                    raw = ts.serialize_ros1(build(msgtype, t, f), msgtype)
                    w.write(conns[topic], rec, raw)
        else:
            from rosbags.rosbag2 import Writer as Writer2

            with Writer2(path, version=8) as w:
                conns = {k: w.add_connection(k, m, typestore=ts) for k, m in types.items()}
                for (topic, msgtype, t, f), rec in zip(self.msgs, record, strict=True):
                    raw = ts.serialize_cdr(build(msgtype, t, f), msgtype)
                    w.write(conns[topic], rec, raw)
        return path


# --- round trip with our writer ---------------------------------------------------------------


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_round_trip_of_our_writer(sim: sievemcl.sim.SimLog, tmp_path: Path, storage: str) -> None:
    bag = write_bag(sim, tmp_path / "bag", storage=storage)
    log = read_bag(bag, truth_topic="/ground_truth")
    assert isinstance(log, RecordedLog)
    assert log.meta["ros_version"] == 2 and log.meta["scan_topic"] == "/scan"
    assert log.meta["odom_topic"] == "/odom"  # /ground_truth is the truth, not a candidate
    assert len(log) == len(sim.times) and log.beams == sim.ranges.shape[1]
    np.testing.assert_array_equal(log.ranges, np.asarray(sim.ranges, dtype=np.float32))
    # Absolute stamps: the writer's start time + sim time, to the nanosecond of the stamp.
    np.testing.assert_allclose(log.times, DEFAULT_START_TIME + sim.times, rtol=0, atol=1e-6)
    assert log.angle_min == pytest.approx(sim.angle_min, abs=1e-7)  # float32 in the message
    assert log.angle_increment == pytest.approx(sim.angle_increment, abs=1e-8)
    assert log.range_min == pytest.approx(sim.range_min) and log.range_max == pytest.approx(
        sim.range_max
    )
    # The writer writes /odom at the odometry rate, and scan stamps coincide with odometry
    # samples, so the interpolated pose is the sample (float64 in the message).
    np.testing.assert_allclose(log.odom_poses, sim.odom_poses, atol=1e-9)
    np.testing.assert_allclose(log.true_poses, sim.true_poses, atol=1e-9)
    np.testing.assert_allclose(log.base_from_laser, sim.base_from_laser, atol=1e-12)
    np.testing.assert_allclose(log.odom_stream, sim.odom_stream, atol=1e-9)
    assert log.notes == () and log.name == "bag" and log.source == str(bag)


def test_round_trip_interpolates_a_faster_odometry(tmp_path: Path) -> None:
    # Odometry at 50 Hz, scans at 10 Hz: each scan still has an odometry sample at its stamp.
    sim = sievemcl.sim.simulate(
        "paper-static", path="figure8", duration=3.0, seed=2, odom_rate=50.0, scan_rate=10.0
    )
    log = read_bag(write_bag(sim, tmp_path / "bag"), truth_topic="/ground_truth")
    assert len(log.odom_times) == len(sim.odom_times) > len(log)
    np.testing.assert_allclose(log.odom_poses, sim.odom_poses, atol=1e-9)
    np.testing.assert_allclose(log.true_poses, sim.true_poses, atol=1e-9)


def test_default_odom_choice_is_noted(sim_bag: Path) -> None:
    log = read_bag(sim_bag)  # /odom and /ground_truth are both Odometry: /odom wins
    assert log.meta["odom_topic"] == "/odom" and not log.has_truth
    assert any("several odom topics" in n and "/odom" in n for n in log.notes)
    # Ask for the other one: the ground truth as odometry.
    log = read_bag(sim_bag, odom_topic="/ground_truth", base_from_laser=(0.0, 0.0, 0.0))
    assert log.meta["odom_topic"] == "/ground_truth" and log.base_from_laser == (0.0, 0.0, 0.0)


def test_tf_false_and_explicit_mounting(sim_bag: Path) -> None:
    log = read_bag(sim_bag, tf=False)
    assert log.base_from_laser == (0.0, 0.0, 0.0) and any("tf=False" in n for n in log.notes)
    log = read_bag(sim_bag, base_from_laser=(0.2, 0.1, 0.3), name="mine")
    assert log.base_from_laser == pytest.approx((0.2, 0.1, 0.3)) and log.name == "mine"


def test_localizes_the_round_tripped_bag(sim: sievemcl.sim.SimLog, sim_bag: Path) -> None:
    log = read_bag(sim_bag, truth_topic="/ground_truth").with_map(sim.map)
    x, y, yaw = (float(v) for v in log.true_poses[0])
    # An update at every scan (the default 0.25 m gating leaves 19 updates in this 5 s log).
    cfg = {"seed": 1, "update_min_d": 0.05, "update_min_a": 0.05}
    res = run_log(log, cfg, init=((x, y, yaw), np.diag([0.1**2, 0.1**2, 0.05**2])))
    assert len(res.times) == len(log) and np.isfinite(res.estimates).all()
    assert res.updated.all()
    # The simulator's noisy odometry and laser: the filter ends within 0.3 m of the truth.
    assert res.translation_errors[-1] < 0.3, res.translation_errors[-1]


# --- hand-made bags ---------------------------------------------------------------------------


@pytest.mark.parametrize("ros", [1, 2])
def test_interpolation_drop_and_tf_chain(tmp_path: Path, ros: int) -> None:
    b = Bag()
    b.tf(math.nan, "base_link", "mount", (0.2, 0.0, 0.5), (0.0, 0.0, math.pi / 2))
    b.tf(math.nan, "mount", "laser", (0.1, 0.0, 0.0), (0.0, 0.0, 0.25))
    b.scan(0.5)  # before the odometry: dropped
    b.odom(1.0, (0.0, 0.0, 3.0))
    b.scan(1.25)
    b.odom(2.0, (1.0, 2.0, -3.0))  # yaw crosses ±π: the short way is +0.283 rad
    b.scan(2.0)
    b.scan(2.5)  # after: dropped
    log = read_bag(b.write(tmp_path / ("x.bag" if ros == 1 else "x"), ros))
    assert log.meta["ros_version"] == ros
    assert len(log) == 2
    assert any("dropped 2 of 4 scans" in n for n in log.notes)
    np.testing.assert_allclose(log.times, [T0 + 1.25, T0 + 2.0], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(log.meta["bag_index"], [1, 2])
    short = 2 * math.pi - 6.0
    expect_yaw = math.remainder(3.0 + 0.25 * short, 2 * math.pi)
    np.testing.assert_allclose(log.odom_poses[0], [0.25, 0.5, expect_yaw], atol=1e-9)
    np.testing.assert_allclose(log.odom_poses[1], [1.0, 2.0, -3.0], atol=1e-9)
    # base_from_mount ∘ mount_from_laser: (0.2, 0) + R(π/2)(0.1, 0) = (0.2, 0.1), yaw π/2 + 0.25.
    assert log.base_from_laser == pytest.approx((0.2, 0.1, math.pi / 2 + 0.25), abs=1e-9)
    np.testing.assert_allclose(log.angles, [-0.5, 0.0, 0.5], atol=1e-7)
    assert log.odom_times.shape == (2,) and not log.has_truth


def test_ros1_slash_frames_static_on_tf_and_pose_truth(tmp_path: Path) -> None:
    b = Bag()
    for k in range(3):  # ROS 1 static_transform_publisher repeats the transform on /tf
        b.tf(0.1 * k, "/base_link", "/laser", (0.3, -0.1, 0.2), (0.0, 0.0, 0.1))
        b.tf(0.1 * k, "/odom", "/base_link", (0.1 * k, 0.0, 0.0), (0.0, 0.0, 0.0))  # moves
    b.odom(0.0, (0.0, 0.0, 0.0), frame="/odom", child="/base_link")
    b.odom(1.0, (1.0, 0.0, 0.0), frame="/odom", child="/base_link")
    b.odom(0.0, (5.0, 5.0, 1.0), topic="/truth", msgtype="geometry_msgs/msg/PoseStamped")
    b.odom(0.4, (6.0, 5.0, 1.0), topic="/truth", msgtype="geometry_msgs/msg/PoseStamped")
    b.scan(0.2, frame="/laser")
    b.scan(0.8, frame="/laser")
    log = read_bag(b.write(tmp_path / "slash.bag", 1), truth_topic="/truth")
    assert log.meta["base_frame"] == "base_link" and log.meta["laser_frame"] == "laser"
    assert log.base_from_laser == pytest.approx((0.3, -0.1, 0.1), abs=1e-9)
    np.testing.assert_allclose(log.odom_poses[:, 0], [0.2, 0.8], atol=1e-9)
    np.testing.assert_allclose(log.true_poses[0], [5.5, 5.0, 1.0], atol=1e-9)
    assert np.isnan(log.true_poses[1]).all()  # after the truth's last message
    assert any("1 scans outside the time span of /truth" in n for n in log.notes)


def test_out_of_order_scans_are_sorted(tmp_path: Path) -> None:
    b = Bag()
    b.scan(0.2, (2.0, 2.0, 2.0))
    b.scan(0.1, (1.0, 1.0, 1.0))  # recorded later, stamped earlier
    b.scan(0.3, (3.0, 3.0, 3.0))
    log = read_bag(b.write(tmp_path / "b"))
    np.testing.assert_allclose(log.times - T0, [0.1, 0.2, 0.3], atol=1e-6)
    np.testing.assert_array_equal(log.ranges[:, 0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(log.meta["bag_index"], [1, 0, 2])
    assert any("out of stamp order" in n for n in log.notes)
    assert any("stationary" in n for n in log.notes)
    assert any("no static transform" in n for n in log.notes)
    np.testing.assert_array_equal(log.odom_poses, np.zeros((3, 3)))


def test_tilted_laser_is_noted(tmp_path: Path) -> None:
    b = Bag()
    b.tf(math.nan, "base_link", "laser", (0.0, 0.0, 0.0), (0.0, 0.3, 0.0))
    b.scan(0.0)
    log = read_bag(b.write(tmp_path / "b"))
    assert any("tilted 0.300 rad" in n for n in log.notes)


# --- the shared real ROS 1 bag ----------------------------------------------------------------


def test_ccny_demo_bag(shared_file: Callable[[str], Path]) -> None:
    bag = shared_file("ccny_scan_tools_demo/demo.bag")
    log = read_bag(bag)
    # SOURCES.md: 360 LaserScan on /scan, 681 beams, 240°, 5.6 m, no odometry.
    assert len(log) == 360 and log.beams == 681
    assert log.meta["ros_version"] == 1 and log.meta["scan_topic"] == "/scan"
    # 240° nominal (a Hokuyo URG-04LX): the first to the last beam span 239.06°, centred.
    span = log.angle_increment * (log.beams - 1)
    assert math.degrees(span) == pytest.approx(240.0, abs=1.0)
    assert log.angle_min == pytest.approx(-span / 2, abs=1e-6)
    assert log.range_max == pytest.approx(5.6) and log.range_min == pytest.approx(0.02)
    assert any("no odometry" in n for n in log.notes)
    assert not log.odom_poses.any() and not log.has_truth
    assert (np.diff(log.times) > 0).all() and log.times[0] > 1e9  # epoch seconds (2010)
    assert np.nanmax(log.ranges) <= log.range_max


# --- errors -----------------------------------------------------------------------------------


def test_missing_bag(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"nope\.bag: file not found"):
        read_bag(tmp_path / "nope.bag")


def test_truncated_ros1_bag(shared_file: Callable[[str], Path], tmp_path: Path) -> None:
    raw = shared_file("ccny_scan_tools_demo/demo.bag").read_bytes()
    for cut in (len(raw) // 2, len(raw) - 100, 20):
        bad = tmp_path / f"cut{cut}.bag"
        bad.write_bytes(raw[:cut])
        with pytest.raises(LogError, match=rf"cut{cut}\.bag"):
            read_bag(bad)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_truncated_or_corrupt_ros2_bag(
    sim: sievemcl.sim.SimLog, tmp_path: Path, storage: str
) -> None:
    bag = write_bag(sim, tmp_path / "bag", storage=storage)
    (data,) = [p for p in bag.iterdir() if p.name != "metadata.yaml"]
    raw = data.read_bytes()
    data.write_bytes(raw[: len(raw) // 3])
    with pytest.raises(LogError, match=str(bag)):
        read_bag(bag)
    data.write_bytes(b"\0" * 1000)
    with pytest.raises(LogError, match=str(bag)):
        read_bag(bag)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    with pytest.raises(LogError, match=str(bag)):
        read_bag(bag)


def test_not_a_bag(tmp_path: Path) -> None:
    (tmp_path / "junk.bag").write_text("hello\n")
    with pytest.raises(LogError, match=r"junk\.bag"):
        read_bag(tmp_path / "junk.bag")
    (tmp_path / "empty").mkdir()
    with pytest.raises(LogError, match="empty"):
        read_bag(tmp_path / "empty")


def test_no_scan_topic(tmp_path: Path) -> None:
    b = Bag()
    b.odom(0.0, (0.0, 0.0, 0.0))
    with pytest.raises(LogError, match=r"no sensor_msgs/msg/LaserScan topic.*/odom"):
        read_bag(b.write(tmp_path / "b"))


def test_unknown_or_ambiguous_topics(sim_bag: Path, tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"no topic '/laser'.*/scan \(sensor_msgs"):
        read_bag(sim_bag, scan_topic="/laser")
    with pytest.raises(LogError, match=r"'/odom' has type nav_msgs/msg/Odometry"):
        read_bag(sim_bag, scan_topic="/odom")
    with pytest.raises(LogError, match=r"'/scan' has type sensor_msgs"):
        read_bag(sim_bag, truth_topic="/scan")
    with pytest.raises(LogError, match=r"no topic '/gt'"):
        read_bag(sim_bag, truth_topic="/gt")
    b = Bag()
    b.scan(0.0)
    b.scan(0.0, topic="/scan2")
    b.odom(0.0, (0, 0, 0), topic="/wheel")
    b.odom(0.0, (0, 0, 0), topic="/ekf")
    with pytest.raises(LogError, match=r"several .*LaserScan topics \(/scan, /scan2\)"):
        read_bag(b.write(tmp_path / "b"))
    with pytest.raises(LogError, match=r"several .*Odometry topics \(/ekf, /wheel\)"):
        read_bag(tmp_path / "b", scan_topic="/scan2")
    assert len(read_bag(tmp_path / "b", scan_topic="/scan2", odom_topic="/ekf")) == 1


def test_several_geometries_each_scan_keeps_its_own(tmp_path: Path) -> None:
    b = Bag()
    b.scan(0.0)
    b.scan(0.1, ranges=(1.0, 2.0), angle_min=-0.25)
    b.scan(0.2, angle_increment=0.4, range_max=9.0)
    b.scan(0.3)
    b.odom(0.0, (0.0, 0.0, 0.0))
    b.odom(0.3, (0.3, 0.0, 0.0))
    log = read_bag(b.write(tmp_path / "b"))
    assert [g.beams for g in log.scan_geometries] == [3, 2, 3]
    assert log.geometry_index.tolist() == [0, 1, 2, 0]
    assert any("3 scan geometries, each scan keeps its own" in n for n in log.notes)
    # The scalar fields: scan 0's geometry, the largest range_max of all.
    assert (log.angle_min, log.angle_increment, log.range_max) == (-0.5, 0.5, 10.0)
    s1, s2 = log.scan(1), log.scan(2)
    assert len(s1) == 2 and s1.angle_min == -0.25 and s1.ranges.tolist() == [1.0, 2.0]
    assert s2.angles.tolist() == pytest.approx([-0.5, -0.1, 0.3])
    assert s2.range_max == 9.0 and log.scan(-1).angle_increment == 0.5
    assert np.isnan(log.ranges[1, 2])  # the padding after scan 1's two beams
    part = log.subset(1, 3)
    assert part.geometry_index.tolist() == [1, 2] and len(part.scan(0)) == 2
    # One geometry: the plain form, as before.
    one = Bag()
    one.scan(0.0)
    one.scan(0.1)
    plain = read_bag(one.write(tmp_path / "one"))
    assert plain.scan_geometries == () and plain.geometry_index.size == 0


def test_robotlaser1_style_bag_localizes_with_each_scans_geometry(tmp_path: Path) -> None:
    # A converted ROBOTLASER1 log: 181 beams from −90° by 1°, then 180 beams from −89.75°,
    # −89.5° and −89.25°, in turn. The simulator's 721 beams by 0.25° hold all four.
    sim = sievemcl.sim.simulate(
        "paper-static", path="figure8", duration=30.0, seed=4, laser_fov=math.pi,
        laser_beams=721, base_from_laser=(0.0, 0.0, 0.0),
    )  # fmt: skip
    b = Bag()
    step = math.radians(1.0)
    for i, t in enumerate(sim.times):
        k = i % 4
        b.scan(
            float(t), ranges=sim.ranges[i, k::4].tolist(), range_max=float(sim.range_max),
            angle_min=float(sim.angle_min + k * sim.angle_increment), angle_increment=step,
        )  # fmt: skip
        b.odom(float(t), tuple(sim.odom_poses[i]))
    b.odom(float(sim.times[-1]) + 0.01, tuple(sim.odom_poses[-1]))
    log = read_bag(b.write(tmp_path / "rl1"), tf=False)
    assert [g.beams for g in log.scan_geometries] == [181, 180, 180, 180]
    assert [round(math.degrees(g.angle_min), 4) for g in log.scan_geometries] == [
        -90.0, -89.75, -89.5, -89.25,
    ]  # fmt: skip
    assert log.geometry_index.tolist() == [i % 4 for i in range(len(sim.times))]
    np.testing.assert_array_equal(log.scan(5).ranges, sim.ranges[5, 1::4])
    # The message's angles are float32.
    np.testing.assert_allclose(
        log.scan(5).angles, sim.angle_min + sim.angle_increment * np.arange(721)[1::4], atol=1e-6
    )
    truth = dataclasses.replace(log, true_poses=sim.true_poses)
    res = run_log(
        truth,
        {"seed": 1, "laser_model_type": "beam"},
        init=(tuple(sim.true_poses[0]), np.diag([0.01, 0.01, 0.005])),
        grid=sim.map,
    )
    assert float(np.median(res.translation_errors)) < 0.08
    assert float(res.rotation_errors.max()) < 0.1
    # Read as one geometry (scan 0's for every scan, what a reader that ignored the others
    # would do), the beams of the other scans point 0.25–0.75° off: the heading is biased.
    one = dataclasses.replace(truth, scan_geometries=(), geometry_index=np.zeros(0, np.int64))
    res_one = run_log(
        one,
        {"seed": 1, "laser_model_type": "beam"},
        init=(tuple(sim.true_poses[0]), np.diag([0.01, 0.01, 0.005])),
        grid=sim.map,
    )

    def bias(r: Any) -> float:
        return float(np.mean(sievemcl.se2.angle_diff(r.estimates[:, 2], r.truth[:, 2])))

    assert abs(bias(res)) < 0.5 * abs(bias(res_one)), (bias(res), bias(res_one))


def test_no_scan_inside_the_odometry(tmp_path: Path) -> None:
    b = Bag()
    b.scan(0.0)
    b.odom(1.0, (0, 0, 0))
    b.odom(2.0, (0, 0, 0))
    with pytest.raises(LogError, match=r"no scan of /scan .* lies in the time span of /odom"):
        read_bag(b.write(tmp_path / "b"))


def test_importing_io_does_not_import_rosbags() -> None:
    import subprocess
    import sys

    code = "import sys, sievemcl.io; assert not any(m.startswith('rosbags') for m in sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_missing_rosbags_says_how_to_install(
    monkeypatch: pytest.MonkeyPatch, sim_bag: Path
) -> None:
    import sys

    for mod in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # makes `import rosbags…` fail
    with pytest.raises(LogError, match=r"pip install 'sievemcl\[bag\]'"):
        read_bag(sim_bag)


def test_negative_ranges_are_errors_and_minus_inf_is_too_close(tmp_path: Path) -> None:
    # REP-117: −inf is "too close" (an invalid beam), +inf "no return" (max range); a negative
    # finite range is corrupt, as in the CARMEN and Wean Hall readers.
    b = Bag()
    b.scan(0.0)
    b.scan(0.1, ranges=(1.0, -math.inf, math.inf))
    log = read_bag(b.write(tmp_path / "ok"))
    scan = log.scan(1)
    assert list(scan.valid) == [True, False, False] and list(scan.max_range) == [False, False, True]
    b = Bag()
    b.scan(0.0)
    b.scan(0.1, ranges=(1.0, -0.5, 2.0))
    with pytest.raises(LogError, match=r"scan message 1: field `ranges\[1\]`.*negative"):
        read_bag(b.write(tmp_path / "bad"))


def test_recorded_log_checks_its_geometries() -> None:
    from sievemcl.io import ScanGeometry

    g = (ScanGeometry(-1.0, 1.0, 0.0, 5.0, 3), ScanGeometry(-0.5, 1.0, 0.0, 5.0, 2))
    ranges = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, np.nan]], dtype=np.float32)
    kw = dict(times=[0.0, 1.0], odom_poses=np.zeros((2, 3)), angle_min=0.0,
              angle_increment=0.1, range_min=0.0, range_max=1.0)  # fmt: skip
    log = RecordedLog(ranges=ranges, scan_geometries=g, geometry_index=[0, 1], **kw)  # type: ignore[arg-type]
    assert (log.angle_min, log.range_max) == (-1.0, 5.0)
    assert len(log.scan(1)) == 2 and log.geometries == g
    with pytest.raises(LogError, match=r"`ranges`: scan 1 has 2 beams: the columns after"):
        RecordedLog(ranges=np.ones((2, 3)), scan_geometries=g, geometry_index=[0, 1], **kw)  # type: ignore[arg-type]
    with pytest.raises(LogError, match=r"`geometry_index`: scan 1: 2 is not an index"):
        RecordedLog(ranges=ranges, scan_geometries=g, geometry_index=[0, 2], **kw)  # type: ignore[arg-type]
    with pytest.raises(LogError, match=r"`geometry_index`: expected shape \(T,\)"):
        RecordedLog(ranges=ranges, scan_geometries=g, geometry_index=[0], **kw)  # type: ignore[arg-type]
    with pytest.raises(LogError, match=r"entry 1: beams 4 not in 1..3"):
        RecordedLog(ranges=ranges, scan_geometries=(g[0], g[1]._replace(beams=4)),  # type: ignore[arg-type]
                    geometry_index=[0, 1], **kw)  # fmt: skip
    with pytest.raises(LogError, match=r"angle_increment"):
        RecordedLog(ranges=ranges, scan_geometries=(g[0], g[1]._replace(angle_increment=0.0)),  # type: ignore[arg-type]
                    geometry_index=[0, 1], **kw)  # fmt: skip


# --- issue 28 ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "angle_min, angle_increment, angle_max, ok",
    [
        (math.pi / 2, math.pi / 180, -math.pi / 2, False),  # the issue's: reversed limits
        (-math.pi / 2, math.pi / 180, math.pi / 2, True),
        (math.pi / 2, -math.pi / 180, -math.pi / 2, True),  # clockwise, as some drivers
        (-math.pi / 2, math.pi / 180, math.pi / 2 + math.pi / 180, True),  # one beam past
        (-math.pi / 2, math.pi / 360, math.pi / 2, False),  # half the increment
        (-math.pi / 2, math.pi / 180, 3 * math.pi / 2, False),  # a turn too far
    ],
)
def test_scan_angles_must_agree_with_angle_max(
    tmp_path: Path, angle_min: float, angle_increment: float, angle_max: float, ok: bool
) -> None:
    """angle_min = +π/2, angle_max = −π/2 and a positive increment passed without a note and
    the run failed (issue 28, 9): angle_min + (n − 1)·angle_increment must be angle_max, within
    one increment (drivers that count the end beam apart)."""
    b = Bag()
    for k in range(3):
        b.scan(0.1 * k, [2.0] * 181, angle_min=angle_min, angle_increment=angle_increment,
               angle_max=angle_max)  # fmt: skip
    path = b.write(tmp_path / "b")
    if ok:
        assert len(read_bag(path)) == 3
        return
    with pytest.raises(LogError, match=r"scan message 0: field `angle_max`.*angle_min \+ \(n"):
        read_bag(path)


def test_a_later_scan_with_another_angle_max_is_refused(tmp_path: Path) -> None:
    b = Bag()
    b.scan(0.0)
    b.scan(0.1, angle_max=-0.5)
    with pytest.raises(LogError, match=r"scan message 1: field `angle_max`"):
        read_bag(b.write(tmp_path / "b"))


@pytest.mark.parametrize("field", ["angle_min", "angle_increment", "range_max"])
def test_a_nan_geometry_names_the_field_and_what_is_wrong(tmp_path: Path, field: str) -> None:
    """A NaN scan geometry read "is nan, the first scan's is nan" (issue 28, 12)."""
    b = Bag()
    b.scan(0.0, **{field: math.nan})
    b.scan(0.1, **{field: math.nan})
    with pytest.raises(LogError) as info:
        read_bag(b.write(tmp_path / "b"))
    msg = str(info.value)
    assert f"scan message 0: field `{field}`" in msg and "finite" in msg, msg
    assert "the first scan's" not in msg


def test_a_hole_in_the_odometry_is_said_and_not_interpolated(tmp_path: Path) -> None:
    """A 40 s hole in /odom was interpolated silently (issue 28, 10): the scans inside it have
    no odometry; they are dropped with a note, and the motion across the hole is left whole,
    one step for the filter, as a robot whose odometry stopped would give it."""
    b = Bag()
    for k in range(601):  # scans at 10 Hz for 60 s
        b.scan(0.1 * k)
    for k in range(601):  # odometry at 10 Hz, moving 0.1 m/s, but nothing in (10 s, 50 s)
        t = 0.1 * k
        if 10.0 < t < 50.0 - 1e-9:
            continue
        b.odom(t, (0.1 * t, 0.0, 0.0))
    log = read_bag(b.write(tmp_path / "b"))
    holes = [n for n in log.notes if "hole" in n]
    assert len(holes) == 1 and "40.0 s" in holes[0] and "/odom" in holes[0], log.notes
    t = log.times - log.times[0]
    assert not ((t > 10.0 + 1e-6) & (t < 50.0 - 1e-6)).any()
    assert len(log) == 601 - 399  # the scans at 10.0 and 50.0 s have odometry
    np.testing.assert_allclose(log.odom_poses[:, 0], 0.1 * t, atol=1e-6)  # t: 1e-7 s steps
    assert log.meta["odom_gaps"] == [pytest.approx((T0 + 10.0, T0 + 50.0))]
    # Ordinary jitter in the odometry's rate is no hole.
    b = Bag()
    for k in range(50):
        b.scan(0.1 * k)
        b.odom(0.1 * k + (0.04 if k % 7 == 0 else 0.0), (0.0, 0.0, 0.0))
    assert not [n for n in read_bag(b.write(tmp_path / "c")).notes if "hole" in n]
    # Gaps of a few seconds, as the SLAM benchmark's intel log has 268 of (1-3 s), are
    # interpolated as tf would: dropping their scans lost 2 % of that log.
    b = Bag()
    for k in range(300):
        b.scan(0.1 * k)
        if k % 40 >= 30:  # 3 s without odometry every 4 s
            continue
        b.odom(0.1 * k, (0.01 * k, 0.0, 0.0))
    short = read_bag(b.write(tmp_path / "d"))
    assert len(short) == 300 and not [n for n in short.notes if "hole" in n], short.notes
    # Many holes: the note lists five and counts the rest.
    b = Bag()
    for k in range(1200):
        b.scan(0.1 * k)
        if k % 100 < 30:  # 3 s of odometry, then 7 s without: 11 holes between stamps
            b.odom(0.1 * k, (0.0, 0.0, 0.0))
    notes = [n for n in read_bag(b.write(tmp_path / "e")).notes if "hole" in n]
    assert len(notes) == 1 and notes[0].count(" s (") == 5 and "and 6 more" in notes[0], notes


def test_the_filter_survives_a_hole_in_the_odometry(tmp_path: Path) -> None:
    """A gap the filter must survive (issue 28, 10): 70 s of the simulator's figure-8 with no
    odometry from 10 s to 50 s (the robot drove about 8 m meanwhile). The scans inside are
    dropped, the filter takes the motion across the hole as one step, and localizes again: it
    is within 0.3 m of the truth over the last 10 s (0.13 m here; 1.4-2 m just after the hole,
    below 0.35 m 2 s later, with seeds 1, 2 and 3)."""
    sim = sievemcl.sim.simulate("paper-static", path="figure8", duration=70.0, seed=1)
    b = Bag()
    for t, r in zip(sim.times, sim.ranges, strict=True):
        b.scan(float(t), [float(v) for v in r], angle_min=sim.angle_min,
               angle_increment=sim.angle_increment, range_max=sim.range_max)  # fmt: skip
    for t, odom, truth in zip(sim.odom_times, sim.odom_stream, sim.true_stream, strict=True):
        if not 10.0 < t < 50.0:
            b.odom(float(t), (float(odom[0]), float(odom[1]), float(odom[2])))
        b.odom(float(t), (float(truth[0]), float(truth[1]), float(truth[2])), topic="/truth")
    bag = b.write(tmp_path / "hole.bag", ros=1)
    log = read_bag(bag, odom_topic="/odom", truth_topic="/truth").with_map(sim.map)
    assert any("hole" in n and "40.0 s" in n for n in log.notes), log.notes
    x, y, yaw = (float(v) for v in log.true_poses[0])
    res = run_log(log, {"seed": 1}, init=((x, y, yaw), np.diag([0.1**2, 0.1**2, 0.05**2])))
    t = log.times - log.times[0]
    assert np.isfinite(res.estimates).all()
    assert res.translation_errors[t < 10.0].max() < 0.3
    assert res.translation_errors[t > 60.0].max() < 0.3, res.translation_errors[t > 50.0]


def test_a_ros2_bag_folder_holds_regular_files_only(sim_bag: Path, tmp_path: Path) -> None:
    """A neighbour of issue 28, 13 (a map YAML linking to /dev/zero read until memory ran out):
    a bag folder whose metadata.yaml links to /dev/zero, whose storage is a FIFO, or whose
    metadata is past the bound is refused, naming the file and what it is."""
    import os
    import shutil

    from sievemcl.files import MAX_TEXT_FILE_BYTES

    def copy(name: str) -> Path:
        return Path(shutil.copytree(sim_bag, tmp_path / name))

    bag = copy("zero")
    (bag / "metadata.yaml").unlink()
    (bag / "metadata.yaml").symlink_to("/dev/zero")
    with pytest.raises(LogError, match=r"metadata\.yaml: is a character device"):
        read_bag(bag)
    bag = copy("fifo")
    (storage,) = [p for p in bag.iterdir() if p.name != "metadata.yaml"]
    storage.unlink()
    os.mkfifo(storage)
    with pytest.raises(LogError, match=rf"{storage.name}: is a FIFO"):
        read_bag(bag)
    bag = copy("big")
    with open(bag / "metadata.yaml", "a") as f:
        f.write("#" * (MAX_TEXT_FILE_BYTES + 1))
    with pytest.raises(LogError, match=r"metadata\.yaml: larger than"):
        read_bag(bag)
    assert len(read_bag(sim_bag)) > 0
