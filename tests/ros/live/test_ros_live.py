"""The node live: ``sievemcl-ros`` driven through its lifecycle against a simulated robot.

Three processes in one ROS domain: the node, the player (``python -m sievemcl.ros.player``,
the simulator's run published as a robot's drivers would, with ``/clock``), and this test's
probe (lifecycle and service client, subscriber, and publisher of the disturbances). The
ground truth is the same seeded run computed here: ``simulate`` is bit-for-bit reproducible.

What a pass shows: the node follows nav2_amcl's lifecycle and interface, holds the pose within
0.25 m of the truth (nav2's own system test threshold) while tracking and after each reset,
finds it again after ``reinitialize_global_localization`` in the paper room, survives garbage,
and stamps ``map → odom`` as nav2 does. It is one seeded run of the paper room, not an accuracy
claim. The margin is from offline runs of this configuration (no ROS): on seeds 1-8 the
largest tracking error was 0.16 m; global localisation at 2500 particles, called at 20, 22, 24
or 26 s on seeds 1-20, was within 0.25 m from 8 s after the call on in 80 of 80 runs (at 2000
particles, 79 of 80: the room's near-symmetry); the global set here is 3000, the
``global_max_particles`` the parameters set (a map-sized set would be 14 000).
"""

from __future__ import annotations

import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rosharness
from geometry_msgs.msg import PoseWithCovarianceStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav2_msgs.msg import ParticleCloud
from nav2_msgs.srv import SetInitialPose
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from rosharness import RosSession, wait_for
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from sievemcl import OccupancyGrid
from sievemcl.ros import node as amcl
from sievemcl.ros import player
from sievemcl.ros.cdr import particle_cloud_from_cdr

ros = rosharness.ros
ros_bin = rosharness.ros_bin

START = 100.0  # stamp [s] of simulated time 0
DURATION = 40.0  # simulated seconds played
TOLERANCE = 0.25  # m, nav2's system test threshold
PLAYER_ARGS = ["--world", "paper-static", "--path", "figure8", "--seed", "1"]


def pose_of(msg: PoseWithCovarianceStamped) -> tuple[float, float, float]:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return p.x, p.y, math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def t_of(stamp: Any) -> float:
    """A stamp as simulated seconds since the start of the run."""
    return amcl.stamp_ns(stamp) * 1e-9 - START


class Run:
    """The simulated run the player plays, for the truth at a stamp."""

    def __init__(self, duration: float) -> None:
        args = player.parse_args([*PLAYER_ARGS, "--duration", str(duration)])
        self.log = player.simulate(args)
        self.index = {int(round(t * 1e9)): i for i, t in enumerate(self.log.times)}

    def truth(self, stamp: Any) -> np.ndarray:
        ns = amcl.stamp_ns(stamp) - int(round(START * 1e9))
        return np.asarray(self.log.true_poses[self.index[ns]])

    def error(self, msg: PoseWithCovarianceStamped) -> float:
        x, y, _ = pose_of(msg)
        tx, ty, _ = self.truth(msg.header.stamp)
        return math.hypot(x - tx, y - ty)


def change_state(ros: RosSession, transition: int) -> bool:
    req = ChangeState.Request(transition=Transition(id=transition))
    return bool(ros.probe.call(ChangeState, "/amcl/change_state", req).success)


def state(ros: RosSession) -> str:
    return str(ros.probe.call(GetState, "/amcl/get_state", GetState.Request()).current_state.label)


def set_params(ros: RosSession, **values: Any) -> list[Any]:
    req = SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    )
    return list(ros.probe.call(SetParameters, "/amcl/set_parameters", req).results)


def get_params(ros: RosSession, *names: str) -> list[Any]:
    res = ros.probe.call(GetParameters, "/amcl/get_parameters", GetParameters.Request(names=names))
    return [parameter_value_to_python(v) for v in res.values]


def write_params(path: Path, **extra: Any) -> Path:
    lines = ["amcl:", "  ros__parameters:"]
    for k, v in extra.items():
        lines.append(f"    {k}: {v}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def pose_msg(x: float, y: float, yaw: float, var: float, stamp: Any) -> PoseWithCovarianceStamped:
    m = PoseWithCovarianceStamped()
    m.header.frame_id = "map"
    m.header.stamp = stamp
    m.pose.pose.position.x, m.pose.pose.position.y = float(x), float(y)
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    cov = [0.0] * 36
    cov[0] = cov[7] = var
    cov[35] = var / 4
    m.pose.covariance = cov
    return m


def test_node_tracks_resets_relocalizes_and_follows_its_lifecycle(
    ros: RosSession, ros_bin: Path
) -> None:
    run = Run(DURATION)
    x0, y0, yaw0 = (float(v) for v in run.log.true_poses[0])
    params = write_params(
        ros.tmp / "nav2_params.yaml",
        use_sim_time="true",
        base_frame_id="base_link",
        laser_model_type="beam",
        beam_selection="sieve",
        # A global set is sized to the map (200 per m² of free space, 14 000 here), capped by
        # our `global_max_particles`: 3000 keeps the clouds small and their size known.
        max_particles=3000,
        global_max_particles=3000,
        set_initial_pose="true",
        initial_pose=f"{{x: {x0!r}, y: {y0!r}, yaw: {yaw0!r}}}",
        transform_tolerance=0.3,
        save_pose_rate=0.5,
        some_unknown_key=3,
    )
    node = ros.start(
        "node",
        [
            str(ros_bin / "sievemcl-ros"),
            "--ros-args",
            "-r",
            "__node:=amcl",
            "--params-file",
            str(params),
        ],
    )
    probe = ros.probe
    poses = probe.subscribe("/amcl_pose", PoseWithCovarianceStamped, amcl.POSE_QOS)
    tfs = probe.subscribe("/tf", TFMessage, amcl.TF_QOS)
    # Raw bytes, decoded with numpy when checked: deserialising thousands of particles per
    # cloud in this Python process would starve the probe on a loaded machine.
    clouds = probe.subscribe("/particle_cloud", ParticleCloud, qos_profile_sensor_data, raw=True)
    clock = probe.subscribe("/clock", Clock, 10)

    # nav2's lifecycle: the node waits unconfigured until a manager drives it.
    assert state(ros) == "unconfigured"
    assert change_state(ros, Transition.TRANSITION_CONFIGURE)
    assert state(ros) == "inactive"
    assert "unknown parameter `some_unknown_key` ignored" in node.log()
    assert change_state(ros, Transition.TRANSITION_ACTIVATE)
    assert state(ros) == "active"

    ros.start(
        "player",
        [
            sys.executable,
            "-m",
            "sievemcl.ros.player",
            *PLAYER_ARGS,
            "--duration",
            str(DURATION),
            "--start",
            str(START),
            "--wait-for-scan-subscribers",
            "1",
            "--wait-timeout",
            "30",
        ],
    )

    def now() -> float:
        msgs = clock.messages()
        return t_of(msgs[-1].clock) if msgs else -1.0

    def at(t: float) -> None:
        wait_for(lambda: now() >= t, 60.0, f"simulated time {t} s")

    def max_error(msgs: list[PoseWithCovarianceStamped]) -> float:
        return max(run.error(m) for m in msgs)

    def worst(msgs: list[PoseWithCovarianceStamped]) -> str:
        """The poses beyond the tolerance, for the failure message."""
        bad = [(round(t_of(m.header.stamp), 2), round(run.error(m), 3)) for m in msgs]
        return f"(t, error) beyond {TOLERANCE} m: {[b for b in bad if b[1] > TOLERANCE]}"

    def poses_in(t0: float, t1: float) -> list[PoseWithCovarianceStamped]:
        return [m for m in poses.messages() if t0 <= t_of(m.header.stamp) < t1]

    scan_pub = probe.publisher("/scan", LaserScanMsg, qos_profile_sensor_data)

    # --- garbage scans: wrong length, NaN angle, an unknown frame --------------------
    at(4.0)
    good = run.log  # the scan layout the garbage imitates

    def garbage(**kw: Any) -> LaserScanMsg:
        s = LaserScanMsg()
        s.header.stamp = clock.messages()[-1].clock
        s.header.frame_id = kw.pop("frame", "laser")
        s.angle_min = kw.pop("angle_min", float(good.angle_min))
        s.angle_increment = float(good.angle_increment)
        s.angle_max = float(good.angle_min + 180 * good.angle_increment)
        s.range_min, s.range_max = float(good.range_min), float(good.range_max)
        s.ranges = kw.pop("ranges", [2.0] * 181)
        return s

    # Between the real scans (every 0.1 s): the node takes the latest scan, so one published
    # just before a real one would be replaced unseen. Three of each kind.
    kinds = (dict(ranges=[2.0] * 10), dict(angle_min=float("nan")), dict(frame="nowhere"))
    for k, kind in enumerate(kinds):
        for j in range(3):
            at(4.05 + 0.2 * (3 * k + j))
            scan_pub.publish(garbage(**kind))

    # --- run-time parameters: one rejected with the key named, one taking effect ------
    at(6.0)
    (bad,) = set_params(ros, max_particles=-5)
    assert not bad.successful and "max_particles" in bad.reason
    (ok,) = set_params(ros, transform_tolerance=0.45)
    assert ok.successful, ok.reason
    t_tolerance = now()
    (ok,) = set_params(ros, max_particles=2500)  # a filter parameter: re-initialised
    assert ok.successful, ok.reason
    t_particles = time.monotonic()

    # --- a new map re-initialises the filter around the last pose ----------------------
    at(9.0)
    map_pub = probe.publisher("/map", amcl.OccupancyGridMsg, amcl.MAP_QOS)
    map_pub.publish(player.map_message(run.log.map, clock.messages()[-1].clock))

    # --- initialpose resets the filter -----------------------------------------------
    at(13.0)
    stamp = clock.messages()[-1].clock
    i = int(np.searchsorted(run.log.times, t_of(stamp)))
    tx, ty, tyaw = run.log.true_poses[min(i, len(run.log) - 1)]
    offset = np.array([0.8, 0.6])
    t_reset = t_of(stamp)
    initial_pub = probe.publisher("initialpose", PoseWithCovarianceStamped, 10)
    wait_for(lambda: initial_pub.get_subscription_count() > 0, 10.0, "initialpose subscriber")
    # nav2's initialpose subscription is best effort (system default QoS with Fast DDS): three
    # copies, each one a reset to the same pose.
    for _ in range(3):
        initial_pub.publish(pose_msg(tx + offset[0], ty + offset[1], tyaw, 0.0025, stamp))
        time.sleep(0.03)

    # --- the set_initial_pose service puts it back ------------------------------------
    at(16.0)
    stamp = clock.messages()[-1].clock
    t_set = t_of(stamp)
    i = int(np.searchsorted(run.log.times, t_of(stamp)))
    tx, ty, tyaw = run.log.true_poses[min(i, len(run.log) - 1)]
    probe.call(
        SetInitialPose,
        "/set_initial_pose",
        SetInitialPose.Request(pose=pose_msg(tx, ty, tyaw, 0.01, stamp)),
    )
    probe.call(Empty, "/request_nomotion_update", Empty.Request())

    # --- global localisation from a uniform spread -----------------------------------
    at(24.0)
    t_global = now()
    t_global_wall = time.monotonic()
    probe.call(Empty, "/reinitialize_global_localization", Empty.Request())

    # --- deactivate: the node goes quiet ---------------------------------------------
    at(37.0)
    assert change_state(ros, Transition.TRANSITION_DEACTIVATE)
    t_deactivated = time.monotonic()
    assert state(ros) == "inactive"
    time.sleep(1.5)
    assert node.alive(), "the node died"

    # Tracking from the initial pose in the parameters, and after each reset.
    tracked = poses_in(1.0, t_reset)
    assert len(tracked) >= 20, f"only {len(tracked)} poses while tracking"
    assert max_error(tracked) <= TOLERANCE, worst(tracked)

    # The garbage was skipped with a warning each, and the node kept publishing.
    log = node.log()
    assert "invalid laser scan `ranges`" in log
    assert "invalid laser scan `angle_min`" in log
    assert "no transform from its frame 'nowhere'" in log
    assert len(poses_in(4.5, 9.0)) >= 5

    # The run-time change of max_particles re-initialised the filter, which kept tracking.
    assert "parameters ['max_particles'] changed: filter re-initialised" in log
    # The beam model's caster, picked by `raycast_method: auto`, is named in the log.
    assert "ray caster: " in log and "auto" in log
    sizes = [
        len(particle_cloud_from_cdr(c)[3])
        for t, c in clouds.items
        if t_particles + 0.5 < t < t_global_wall
    ]
    # The new cap holds while tracking (KLD-sampling between min_particles, 2000, and 2500); a
    # fit-gated global reset (the default recovery, when the garbage scans or the map change
    # drop the fit) adds a global set of up to global_max_particles to the current particles
    # (2000 + 3000 = 5000 was seen; docs/config.md, deviation 5), which KLD-sampling then
    # shrinks back.
    assert sizes and min(sizes) <= 2500 and 2500 in sizes, sorted(set(sizes))

    # The new map: re-initialised around the last pose, still tracking (checked above).
    assert "new map: filter re-initialised around the last pose" in log

    # initialpose: the first estimate after it sits at the given pose, not at the truth.
    # Scans stamped up to a few tenths after the message may be processed before it arrives:
    # the first pose from 0.3 s on is the first one surely after the reset.
    after = poses_in(t_reset + 0.3, t_set)
    assert after, "no pose after the initialpose reset"
    first = after[0]
    truth = run.truth(first.header.stamp)
    x, y, _ = pose_of(first)
    assert math.hypot(x - truth[0] - offset[0], y - truth[1] - offset[1]) <= 0.3
    assert math.hypot(x - truth[0], y - truth[1]) >= 0.6

    # set_initial_pose: back on the truth and tracking.
    back = poses_in(t_set + 1.0, t_global - 0.3)  # scans before a call may be processed after
    assert len(back) >= 10
    assert max_error(back) <= TOLERANCE, worst(back)

    # reinitialize_global_localization: the particles spread over the room, then the pose
    # is found again.
    # The cloud published at the reset: the global set, at least max_particles (2500) and at
    # most global_max_particles, over the free space of the 12 m x 9 m room. (Clouds of
    # updates in flight may arrive first.)
    spreads = []
    for t, c in clouds.items:
        if t >= t_global_wall:
            xy = particle_cloud_from_cdr(c)[3][:, :2]
            spreads.append((len(xy), *xy.std(axis=0)))
    assert any(n >= 2500 and sx > 2.0 and sy > 1.5 for n, sx, sy in spreads), spreads[:5]
    found = poses_in(t_global + 8.0, 37.0)
    assert len(found) >= 10
    assert max_error(found) <= TOLERANCE, worst(found)

    # map -> odom on /tf: post-dated by transform_tolerance past its scan's stamp, and
    # composing with the odometry at that scan to the published pose.
    map_odom = [
        (t, tr)
        for t, m in tfs.items
        for tr in m.transforms
        if tr.header.frame_id == "map" and tr.child_frame_id == "odom"
    ]
    assert len(map_odom) >= 100
    # Scan stamps are whole tenths of a second: a stamp minus 0.3 s or minus 0.45 s is one,
    # never both, which tells which tolerance it was post-dated by.
    start_ns = int(round(START * 1e9))
    by_stamp = {amcl.stamp_ns(m.header.stamp): m for m in poses.messages()}
    checked = 0
    used = []
    for _, tr in map_odom:
        ns = amcl.stamp_ns(tr.header.stamp) - start_ns
        tol = [d for d in (300_000_000, 450_000_000) if ns - d in run.index]
        assert len(tol) == 1, f"map -> odom stamp {ns} ns is no scan stamp + tolerance"
        scan_ns = ns - tol[0]
        used.append((scan_ns * 1e-9, tol[0]))
        if scan_ns + start_ns in by_stamp:
            odom = run.log.odom_poses[run.index[scan_ns]]
            r = tr.transform.rotation
            map_from_odom = amcl.Transform(
                (tr.transform.translation.x, tr.transform.translation.y, 0.0),
                (r.x, r.y, r.z, r.w),
            )
            composed = map_from_odom.compose(amcl.Transform.from_pose2(*odom)).pose2()
            published = pose_of(by_stamp[scan_ns + start_ns])
            assert np.allclose(composed[:2], published[:2], atol=1e-6)
            checked += 1
    assert checked >= 50
    # The run-time change took effect: 0.3 s before it, 0.45 s from shortly after.
    assert all(d == 300_000_000 for t, d in used if t < t_tolerance - 0.2)
    assert all(d == 450_000_000 for t, d in used if t > t_tolerance + 1.0)
    assert any(d == 450_000_000 for _, d in used)

    # Deactivated: nothing published any more (after the transition's in-flight scan).
    quiet = t_deactivated + 0.3
    assert not poses.messages(since=quiet)
    assert not [m for m in tfs.messages(since=quiet) if m.transforms[0].child_frame_id == "odom"]

    # Cleanup saves the last pose into initial_pose.* (nav2's on_cleanup), then unconfigured.
    last = pose_of(poses.messages()[-1])
    assert change_state(ros, Transition.TRANSITION_CLEANUP)
    assert state(ros) == "unconfigured"
    saved = get_params(ros, "initial_pose.x", "initial_pose.y", "initial_pose.yaw")
    assert np.allclose(saved, last, atol=1e-9)

    # SIGINT: a clean exit.
    assert node.stop(signal.SIGINT) == 0


def test_bad_parameter_file_fails_configure_naming_the_key(ros: RosSession, ros_bin: Path) -> None:
    params = write_params(
        ros.tmp / "bad.yaml", max_particles=-5, laser_model_type="likelihood_field"
    )
    node = ros.start(
        "node",
        [
            str(ros_bin / "python"),
            "-m",
            "sievemcl.ros",
            "--ros-args",
            "-r",
            "__node:=amcl",
            "--params-file",
            str(params),
        ],
    )
    assert state(ros) == "unconfigured"
    assert not change_state(ros, Transition.TRANSITION_CONFIGURE)
    assert state(ros) == "unconfigured"
    wait_for(lambda: "configure failed" in node.log(), 5.0, "the configure error in the log")
    assert "`max_particles`" in node.log()
    assert node.alive()

    # Fixed at run time (checked even while unconfigured), then configure succeeds.
    (ok,) = set_params(ros, max_particles=2800)  # >= min_particles, 2000
    assert ok.successful, ok.reason
    (bad,) = set_params(ros, min_particles=0)
    assert not bad.successful and "min_particles" in bad.reason
    assert change_state(ros, Transition.TRANSITION_CONFIGURE)
    assert state(ros) == "inactive"

    # nav2_amcl's QoS on its topics (waiting for discovery of the new endpoints).
    graph = ros.probe.node

    def qos(kind: str, topic: str) -> list[tuple[str, str]]:
        get = graph.get_publishers_info_by_topic if kind == "pub" else None
        get = get or graph.get_subscriptions_info_by_topic
        info = wait_for(lambda: get(topic), 10.0, f"the node's {kind} on {topic}")
        return [(i.qos_profile.reliability.name, i.qos_profile.durability.name) for i in info]

    assert qos("pub", "/amcl_pose") == [("RELIABLE", "TRANSIENT_LOCAL")]
    assert qos("pub", "/particle_cloud") == [("BEST_EFFORT", "VOLATILE")]
    assert qos("sub", "/scan") == [("BEST_EFFORT", "VOLATILE")]
    assert qos("sub", "/map") == [("RELIABLE", "TRANSIENT_LOCAL")]
    # SystemDefaultsQoS, as nav2's: with Fast DDS a reader's default is best effort.
    assert qos("sub", "/initialpose") == [("BEST_EFFORT", "VOLATILE")]

    # A run-time topic change moves the subscription.
    (ok,) = set_params(ros, scan_topic="scan_front")
    assert ok.successful, ok.reason
    assert qos("sub", "/scan_front") == [("BEST_EFFORT", "VOLATILE")]
    wait_for(lambda: not graph.get_subscriptions_info_by_topic("/scan"), 10.0, "/scan dropped")

    # first_map_only: the first map is used, the next one ignored.
    (ok,) = set_params(ros, first_map_only=True)
    assert ok.successful, ok.reason
    grid = OccupancyGrid(np.zeros((20, 30), dtype=np.int8), 0.1, (0.0, 0.0, 0.0))
    map_pub = ros.probe.publisher("/map", amcl.OccupancyGridMsg, amcl.MAP_QOS)
    stamp = ros.probe.node.get_clock().now().to_msg()
    map_pub.publish(player.map_message(grid, stamp))
    wait_for(lambda: "Received a 30 X 20 map" in node.log(), 10.0, "the first map")
    map_pub.publish(player.map_message(grid, stamp))
    wait_for(lambda: "map ignored (first_map_only)" in node.log(), 10.0, "the second map")
    assert node.log().count("Received a 30 X 20 map") == 1
    assert node.stop(signal.SIGTERM) == 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(pytest.main([__file__, "-v"]))
