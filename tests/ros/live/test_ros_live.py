"""The node live: the colcon-installed ``amcl`` driven as nav2's lifecycle manager drives it,
against a simulated robot.

Processes in one ROS domain: the node (``<prefix>/lib/sievemcl_ros/amcl``, found through the
ament index as launch_ros finds it, started with the command line that
``sievemcl_ros.bringup.localization_nodes``'s spec gives), the player (``sievemcl_ros.player``:
the simulator's run published as a robot's drivers would, with ``/clock``), and this test's
probe: nav2's lifecycle manager (lifecycle_msgs services, the bond at 10 Hz with nav2's
timeouts), subscriber, and publisher of the disturbances. The ground truth is the same seeded
run computed here: ``simulate`` is bit-for-bit reproducible.

What a pass shows: the node follows nav2's lifecycle, bond and interface, holds the pose within
0.25 m of the truth (nav2's own system test threshold) while tracking, after each reset and
after the clock jumps back, finds it again after ``reinitialize_global_localization`` in the
paper room, survives garbage and concurrent disturbances, fuses two lasers, resumes at its
saved pose after a restart, and stamps ``map → odom`` as nav2 does. These are seeded runs of
the paper room, not accuracy claims. The margins are from offline runs of these
configurations (no ROS): on seeds 1-8 the largest tracking error was 0.16 m; global
localisation at 2500 particles, called at 20, 22, 24 or 26 s on seeds 1-20, was within 0.25 m
from 8 s after the call on in 80 of 80 runs (at 2000 particles, 79 of 80: the room's
near-symmetry); the global set here is 3000, the ``global_max_particles`` the parameters set
(a map-sized set would be 14 000). Two 90° lasers facing opposite ways, seeds 1-3, 30 s: mean
error 0.010-0.011 m fused, 0.030-0.031 m front alone, 0.078-0.080 m rear alone.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rosharness
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from lifecycle_msgs.msg import Transition
from nav2_msgs.msg import ParticleCloud
from nav2_msgs.srv import SetInitialPose
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from rosharness import Nav2Manager, RosSession, argv_of, installed, wait_for
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from sievemcl import OccupancyGrid
from sievemcl_ros import node as amcl
from sievemcl_ros import player
from sievemcl_ros.bringup import localization_nodes
from sievemcl_ros.cdr import particle_cloud_from_cdr
from sievemcl_ros.saved_pose import read_saved_pose

ros = rosharness.ros
ros_bin = rosharness.ros_bin

START = 100.0  # stamp [s] of simulated time 0
DURATION = 48.0  # simulated seconds played
JUMP_AT, JUMP_BY = 40.0, 60.0  # the clock jumps back by 60 s at 40 s: stamps 80 s on
TOLERANCE = 0.25  # m, nav2's system test threshold
PLAYER_ARGS = ["--world", "paper-static", "--path", "figure8", "--seed", "1"]
# The probe's amcl_pose reader: nav2's QoS (reliable, transient local) with a deep history, so
# that every pose is recorded when the probe's executor falls behind on a loaded machine (a
# reader keeping the last 1, as nav2's writer does, keeps only the newest not yet taken).
RECORD_POSES = QoSProfile(
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def pose_of(msg: PoseWithCovarianceStamped) -> tuple[float, float, float]:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return p.x, p.y, math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def sim_ns(stamp: Any, jump: bool = True) -> int:
    """A stamp as simulated nanoseconds since the start of the run (stamps before ``START`` are
    the ones after the clock's jump back, ``JUMP_BY`` earlier)."""
    ns = amcl.stamp_ns(stamp) - int(round(START * 1e9))
    return ns + int(round(JUMP_BY * 1e9)) if ns < 0 and jump else ns


def t_of(stamp: Any) -> float:
    """A stamp as simulated seconds since the start of the run."""
    return sim_ns(stamp) * 1e-9


class Run:
    """The simulated run the player plays, for the truth at a stamp."""

    def __init__(self, duration: float, *extra: str) -> None:
        args = player.parse_args([*PLAYER_ARGS, *extra, "--duration", str(duration)])
        self.log = player.simulate(args)
        self.index = {int(round(t * 1e9)): i for i, t in enumerate(self.log.times)}

    def truth(self, stamp: Any) -> np.ndarray:
        return np.asarray(self.log.true_poses[self.index[sim_ns(stamp)]])

    def error(self, msg: PoseWithCovarianceStamped) -> float:
        x, y, _ = pose_of(msg)
        tx, ty, _ = self.truth(msg.header.stamp)
        return math.hypot(x - tx, y - ty)


def change_state(ros: RosSession, transition: int, node: str = "amcl") -> bool:
    return Nav2Manager(ros.probe, [node]).change_state(node, transition)


def state(ros: RosSession, node: str = "amcl") -> str:
    return Nav2Manager(ros.probe, [node]).state(node)


def set_params(ros: RosSession, node: str = "amcl", **values: Any) -> list[Any]:
    req = SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    )
    return list(ros.probe.call(SetParameters, f"/{node}/set_parameters", req).results)


def get_params(ros: RosSession, *names: str) -> list[Any]:
    res = ros.probe.call(GetParameters, "/amcl/get_parameters", GetParameters.Request(names=names))
    return [parameter_value_to_python(v) for v in res.values]


def amcl_argv(params: Path, namespace: str = "", **overrides: Any) -> list[str]:
    """The colcon-installed node's command line as the launch file's spec gives it; in
    ``namespace``, without the launch file's tf remapping (the node shares the robot's
    root ``/tf``)."""
    spec = localization_nodes(params_file=str(params), map_yaml="", use_sim_time=True)[1]
    assert (spec.package, spec.executable, spec.name) == ("sievemcl_ros", "amcl", "amcl")
    if namespace:
        spec = dataclasses.replace(spec, remappings=[])
    argv = argv_of(spec, installed(spec.executable))
    if namespace:
        argv += ["-r", f"__ns:={namespace}"]
    for k, v in overrides.items():
        argv += ["-p", f"{k}:={v}"]
    return argv


def start_player(ros: RosSession, duration: float, *extra: str, subscribers: int = 1) -> Any:
    return ros.start(
        "player",
        [
            str(installed("player")),
            *PLAYER_ARGS,
            *extra,
            "--duration",
            str(duration),
            "--start",
            str(START),
            "--wait-for-scan-subscribers",
            str(subscribers),
            "--wait-timeout",
            "30",
        ],
    )


def diagnostics_of(
    rec: Any, since: float = 0.0, node: str = "/amcl"
) -> list[tuple[int, str, dict[str, str]]]:
    """The statuses of the node ``node`` on /diagnostics: (level, message, values)."""
    out = []
    for m in rec.messages(since):
        for st in m.status:
            if st.hardware_id == node:
                out.append((st.level[0], st.message, {kv.key: kv.value for kv in st.values}))
    return out


def write_params(path: Path, node: str = "amcl", **extra: Any) -> Path:
    """A nav2 parameter file for the node ``node`` (its fully qualified name, without the
    leading ``/``, as nav2's RewrittenYaml roots a namespaced node's keys). The saved pose
    goes beside the file unless given: not to nav2's default, shared by every test."""
    extra.setdefault("saved_pose_filepath", str(path.with_suffix(".saved_pose")))
    lines = [f"{node}:", "  ros__parameters:"]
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


def test_node_under_nav2s_lifecycle_manager_tracks_jumps_relocalizes_and_resumes(
    ros: RosSession,
) -> None:
    run = Run(DURATION)
    x0, y0, yaw0 = (float(v) for v in run.log.true_poses[0])
    saved = ros.tmp / "saved_pose"
    params = write_params(
        ros.tmp / "nav2_params.yaml",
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
        saved_pose_filepath=str(saved),
        random_seed=3,
        freespace_downsampling="true",
        some_unknown_key=3,
    )
    node = ros.start("node", amcl_argv(params))
    probe = ros.probe
    poses = probe.subscribe("/amcl_pose", PoseWithCovarianceStamped, RECORD_POSES)
    tfs = probe.subscribe("/tf", TFMessage, amcl.TF_QOS)
    # Raw bytes, decoded with numpy when checked: deserialising thousands of particles per
    # cloud in this Python process would starve the probe on a loaded machine.
    clouds = probe.subscribe("/particle_cloud", ParticleCloud, qos_profile_sensor_data, raw=True)
    clock = probe.subscribe("/clock", Clock, 10)
    diags = probe.subscribe("/diagnostics", DiagnosticArray, 10)

    # nav2's lifecycle manager: the node waits unconfigured until it configures and activates
    # it, and then holds a bond with it at 10 Hz.
    manager = Nav2Manager(probe, ["amcl"])
    assert manager.state("amcl") == "unconfigured"
    manager.startup()
    t_up = time.monotonic()
    log = node.log()
    assert "unknown parameter `some_unknown_key` ignored" in log
    assert "freespace_downsampling" not in log  # accepted silently
    assert "seed 3" in log  # random_seed is the filter's seed

    start_player(
        ros,
        DURATION,
        "--jump-back-at",
        str(JUMP_AT),
        "--jump-back-by",
        str(JUMP_BY),
        "--odom-restart",
    )

    def now() -> float:
        msgs = clock.messages()
        return t_of(msgs[-1].clock) if msgs else -1.0

    def at(t: float) -> None:
        wait_for(lambda: now() >= t, 60.0, f"simulated time {t} s")
        manager.check_bonds()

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

    # Between the real scans (every 0.1 s): the node takes each laser's latest scan, so one
    # published just before a real one would be replaced unseen. Three of each kind.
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

    # --- the clock jumps back by 60 s at 40 s, the odometry restarts -------------------
    at(JUMP_AT - 0.5)
    t_before_jump = time.monotonic()
    at(JUMP_AT + 5.0)  # simulated time across the jump (t_of maps the new stamps back)

    # --- deactivate: the node goes quiet and breaks the bond ---------------------------
    at(DURATION - 1.0)
    t_deactivating = time.monotonic()
    bond = manager.deactivate("amcl")
    t_deactivated = time.monotonic()
    wait_for(lambda: bond.broken(), 3.0, "the node's active = false on the bond")
    assert bond.broken() == "the node sent active = false"
    # The bond held at 10 Hz from activation to deactivation (nav2's heartbeat period 0.1 s;
    # a heartbeat whose period passed while the node's executor was busy is skipped, as
    # rclcpp's timers skip it: the bound leaves room for a loaded machine).
    rate = bond.heartbeat_rate(t_up + 0.5, t_deactivating)
    assert 8.0 <= rate <= 11.0, f"{rate:.1f} heartbeats/s"
    time.sleep(1.5)
    assert node.alive(), "the node died"

    # Tracking from the initial pose in the parameters, and after each reset.
    tracked = poses_in(1.0, t_reset)
    assert len(tracked) >= 20, f"only {len(tracked)} poses while tracking"
    assert max_error(tracked) <= TOLERANCE, worst(tracked)

    # The garbage was skipped with a warning each, and the node kept publishing.
    log = node.log()
    assert "invalid laser scan `ranges`" in log
    assert "`angle_min`: must be finite" in log  # the core's check (sensor/scan.rs)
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
    # shrinks back. No cloud is larger than particle_cloud_max_poses (5000).
    assert sizes and min(sizes) <= 2500 and 2500 in sizes and max(sizes) <= 5000, sorted(set(sizes))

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
    found = poses_in(t_global + 8.0, JUMP_AT)
    assert len(found) >= 10
    assert max_error(found) <= TOLERANCE, worst(found)

    # The clock jumped back: the buffer and the filter's odometry were cleared, and the node
    # resumed within a second of the new clock, still on the truth.
    assert "Detected jump back in time of " in log
    map_odom = [
        (t, tr)
        for t, m in tfs.items
        for tr in m.transforms
        if tr.header.frame_id == "map" and tr.child_frame_id == "odom"
    ]
    post = [
        tr
        for t, tr in map_odom
        if t > t_before_jump and amcl.stamp_ns(tr.header.stamp) < START * 1e9
    ]
    assert post, "no map -> odom on the new clock"
    # The first post-jump map -> odom: its scan (stamp minus the 0.45 s tolerance) within 1 s
    # of the jump.
    first_scan = min(t_of(tr.header.stamp) for tr in post) - 0.45
    assert first_scan < JUMP_AT + 1.0, f"resumed at {first_scan:.2f} s, the jump was at {JUMP_AT} s"
    resumed = poses_in(JUMP_AT + 1.0, DURATION)
    assert len(resumed) >= 10, f"only {len(resumed)} poses after the jump"
    assert max_error(resumed) <= TOLERANCE, worst(resumed)

    # map -> odom on /tf: post-dated by transform_tolerance past its scan's stamp, and
    # composing with the odometry at that scan to the published pose (before the jump: the
    # odometry restarted there).
    assert len(map_odom) >= 100
    # Scan stamps are whole tenths of a second: a stamp minus 0.3 s or minus 0.45 s is one,
    # never both, which tells which tolerance it was post-dated by.
    by_stamp = {amcl.stamp_ns(m.header.stamp): m for m in poses.messages()}
    checked = 0
    used = []
    for _, tr in map_odom:
        ns = sim_ns(tr.header.stamp, jump=False)
        if ns < 0:
            continue
        tol = [d for d in (300_000_000, 450_000_000) if ns - d in run.index]
        assert len(tol) == 1, f"map -> odom stamp {ns} ns is no scan stamp + tolerance"
        scan_ns = ns - tol[0]
        used.append((scan_ns * 1e-9, tol[0]))
        key = scan_ns + int(round(START * 1e9))
        if key in by_stamp:
            odom = run.log.odom_poses[run.index[scan_ns]]
            r = tr.transform.rotation
            map_from_odom = amcl.Transform(
                (tr.transform.translation.x, tr.transform.translation.y, 0.0),
                (r.x, r.y, r.z, r.w),
            )
            composed = map_from_odom.compose(amcl.Transform.from_pose2(*odom)).pose2()
            published = pose_of(by_stamp[key])
            assert np.allclose(composed[:2], published[:2], atol=1e-6)
            checked += 1
    assert checked >= 50
    # The run-time change took effect: 0.3 s before it, 0.45 s from shortly after.
    assert all(d == 300_000_000 for t, d in used if t < t_tolerance - 0.2)
    assert all(d == 450_000_000 for t, d in used if t > t_tolerance + 1.0)
    assert any(d == 450_000_000 for _, d in used)

    # /diagnostics, once a second while active: localized while tracking, with the figures.
    tracking = [d for d in diagnostics_of(diags) if d[0] == 0]
    assert len(tracking) >= 5, diagnostics_of(diags)[:5]
    level, message, values = tracking[0]
    assert message == "localized" and values["converged"] == "true"
    assert values["ambiguous"] == "false" and float(values["fit"]) > 0.3
    assert int(values["particles"]) >= 2000 and float(values["update time [ms]"]) > 0
    assert values["lasers"].startswith("laser: ")
    # particle_cloud is sent while subscribed (this probe is).
    assert int(diagnostics_of(diags)[-1][2]["particle clouds sent"]) > 0

    # Deactivated: nothing published any more (after the transition's in-flight scan).
    quiet = t_deactivated + 0.3
    assert not poses.messages(since=quiet)
    assert not [m for m in tfs.messages(since=quiet) if m.transforms[0].child_frame_id == "odom"]

    # Cleanup saves the last pose into initial_pose.* (nav2's on_cleanup) and the saved-pose
    # file, then unconfigured.
    last = pose_of(poses.messages()[-1])
    assert change_state(ros, Transition.TRANSITION_CLEANUP)
    assert state(ros) == "unconfigured"
    saved_params = get_params(ros, "initial_pose.x", "initial_pose.y", "initial_pose.yaw")
    assert np.allclose(saved_params, last, atol=1e-9)
    in_file = read_saved_pose(saved)
    assert np.allclose((in_file.x, in_file.y, in_file.yaw), last, atol=1e-9)
    assert in_file.frame_id == "map"

    # SIGINT: a clean exit.
    assert node.stop(signal.SIGINT) == 0

    # A restart with initialize_at_saved_pose (and autostart, no manager) resumes there: the
    # filter is set at the saved pose once the map (the probe's, transient local) arrives.
    restart = ros.start(
        "restarted",
        amcl_argv(
            write_params(
                ros.tmp / "restart.yaml",
                base_frame_id="base_link",
                initialize_at_saved_pose="true",
                saved_pose_filepath=str(saved),
                autostart="true",
                bond_heartbeat_period=0.0,
            )
        ),
    )
    line = wait_for(
        lambda: [ln for ln in restart.log().splitlines() if "Setting pose: " in ln],
        30.0,
        "the restarted node's initial pose",
    )[0]
    assert "initialize_at_saved_pose: starting at" in restart.log()
    set_at = [float(v) for v in line.split("Setting pose: ")[1].split()[:3]]
    assert np.allclose(set_at, (in_file.x, in_file.y, in_file.yaw), atol=2e-3)
    assert state(ros) == "active"
    assert restart.stop(signal.SIGINT) == 0


def test_bad_parameter_file_fails_configure_naming_the_key(ros: RosSession, ros_bin: Path) -> None:
    # `python -m sievemcl_ros`, the installed package's other entry point.
    params = write_params(
        ros.tmp / "bad.yaml", max_particles=-5, laser_model_type="likelihood_field"
    )
    node = ros.start(
        "node",
        [
            str(ros_bin / "python"),
            "-m",
            "sievemcl_ros",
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


def test_two_lasers_facing_opposite_ways_are_fused(ros: RosSession) -> None:
    """Two 90° lasers on one robot, one facing forward, one backward, both on ``/scan`` with
    their own frames (nav2's layout for several lasers). Three nodes see the same run: the
    fused one (both lasers on ``/scan``), and one per laser (its own topic, ``/scan_front`` or
    ``/scan_rear``); neither laser alone localizes as well as both together."""
    duration = 30.0
    lasers = ["--laser", "front:0.1:0.0:0.0:1.5708", "--laser", "rear:-0.1:0.0:3.14159:1.5708"]
    run = Run(duration, *lasers)
    x0, y0, yaw0 = (float(v) for v in run.log.true_poses[0])
    common = dict(
        base_frame_id="base_link",
        set_initial_pose="true",
        initial_pose=f"{{x: {x0!r}, y: {y0!r}, yaw: {yaw0!r}}}",
        random_seed=0,
    )
    fused = ros.start("fused", amcl_argv(write_params(ros.tmp / "fused.yaml", **common)))
    alone = {}
    for name in ("front", "rear"):
        argv = amcl_argv(
            write_params(
                ros.tmp / f"{name}.yaml",
                f"{name}/amcl",
                **common,
                scan_topic=f"/scan_{name}",
                map_topic="/map",
                tf_broadcast="false",
                autostart="true",
                bond_heartbeat_period=0.0,
            ),
            namespace=f"/{name}",
        )
        alone[name] = ros.start(name, argv)
    probe = ros.probe
    poses = {
        "fused": probe.subscribe("/amcl_pose", PoseWithCovarianceStamped, RECORD_POSES),
        "front": probe.subscribe("/front/amcl_pose", PoseWithCovarianceStamped, RECORD_POSES),
        "rear": probe.subscribe("/rear/amcl_pose", PoseWithCovarianceStamped, RECORD_POSES),
    }
    diags = probe.subscribe("/diagnostics", DiagnosticArray, 10)
    manager = Nav2Manager(probe, ["amcl"])
    manager.startup()
    for name in ("front", "rear"):  # autostart: active without a manager
        wait_for(lambda n=name: state(ros, f"{n}/amcl") == "active", 20.0, f"{name} active")
    start_player(ros, duration, *lasers, subscribers=3)
    clock = probe.subscribe("/clock", Clock, 10)
    wait_for(
        lambda: clock.messages() and t_of(clock.messages()[-1].clock) >= duration - 0.5,
        duration * 2 + 30,
        "the end of the run",
    )
    manager.check_bonds()
    time.sleep(0.5)

    def errors(name: str) -> np.ndarray:
        msgs = [m for m in poses[name].messages() if t_of(m.header.stamp) >= 3.0]
        assert len(msgs) >= 50, f"{name}: only {len(msgs)} poses"
        return np.array([run.error(m) for m in msgs])

    e = {name: errors(name) for name in poses}
    summary = {k: (round(float(v.mean()), 3), round(float(v.max()), 3)) for k, v in e.items()}
    print(f"errors (mean, max) [m]: {summary}")
    assert e["fused"].max() <= TOLERANCE, summary
    # Offline (docs at the top) the fused mean error is a third of the better laser's alone.
    assert e["fused"].mean() < 0.7 * min(e["front"].mean(), e["rear"].mean()), summary
    # Both lasers updated the fused filter, each through its own gate.
    lasers_used = [d[2]["lasers"] for d in diagnostics_of(diags) if d[2].get("lasers")]
    counts = dict(kv.split(": ") for kv in lasers_used[-1].split(", "))
    assert set(counts) == {"front", "rear"} and min(int(n) for n in counts.values()) >= 50, counts
    # No one subscribes particle_cloud here: none was built or sent.
    for node in ("/amcl", "/front/amcl", "/rear/amcl"):
        last = diagnostics_of(diags, node=node)[-1][2]
        assert last["particle clouds sent"] == "0", (node, last)
    for p in (fused, *alone.values()):
        assert p.alive()


def test_concurrent_faults_neither_crash_nor_stall_the_node(ros: RosSession) -> None:
    """While the filter updates: initial poses in a burst, parameter changes, new maps, and a
    burst of scans. After each, the node still answers its lifecycle services, publishes
    ``map → odom`` for the newest scans, and says on ``/diagnostics`` that it uses them."""
    duration = 34.0
    run = Run(duration)
    x0, y0, yaw0 = (float(v) for v in run.log.true_poses[0])
    params = write_params(
        ros.tmp / "params.yaml",
        base_frame_id="base_link",
        set_initial_pose="true",
        initial_pose=f"{{x: {x0!r}, y: {y0!r}, yaw: {yaw0!r}}}",
        transform_tolerance=0.3,
    )
    node = ros.start("node", amcl_argv(params))
    probe = ros.probe
    poses = probe.subscribe("/amcl_pose", PoseWithCovarianceStamped, RECORD_POSES)
    tfs = probe.subscribe("/tf", TFMessage, amcl.TF_QOS)
    diags = probe.subscribe("/diagnostics", DiagnosticArray, 10)
    clock = probe.subscribe("/clock", Clock, 10)
    manager = Nav2Manager(probe, ["amcl"])
    manager.startup()
    start_player(ros, duration)
    initial_pub = probe.publisher("initialpose", PoseWithCovarianceStamped, 10)
    map_pub = probe.publisher("/map", amcl.OccupancyGridMsg, amcl.MAP_QOS)
    scan_pub = probe.publisher("/scan", LaserScanMsg, qos_profile_sensor_data)
    last_scan = probe.subscribe("/scan", LaserScanMsg, qos_profile_sensor_data)

    def now() -> float:
        msgs = clock.messages()
        return t_of(msgs[-1].clock) if msgs else -1.0

    def at(t: float) -> None:
        wait_for(lambda: now() >= t, 60.0, f"simulated time {t} s")

    def truth_now() -> tuple[Any, np.ndarray]:
        stamp = clock.messages()[-1].clock
        i = int(np.searchsorted(run.log.times, t_of(stamp)))
        return stamp, run.log.true_poses[min(i, len(run.log) - 1)]

    def alive_and_current(what: str) -> None:
        """The node answers, and map -> odom follows the newest scans within 2 s."""
        assert node.alive(), f"the node died after {what}"
        t0 = time.monotonic()
        assert manager.state("amcl") == "active", what
        assert time.monotonic() - t0 < 5.0, f"get_state took long after {what}"
        manager.check_bonds()
        since = time.monotonic()
        target = now() + 0.5

        def fresh() -> bool:
            return any(
                t_of(tr.header.stamp) - 0.3 >= target
                for m in tfs.messages(since)
                for tr in m.transforms
                if tr.child_frame_id == "odom"
            )

        wait_for(fresh, 5.0, f"map -> odom for scans after {what}")

    at(3.0)
    alive_and_current("the start")

    # An initialpose burst at 50 Hz for a second while updates run: each one a reset.
    for _ in range(50):
        stamp, (tx, ty, tyaw) = truth_now()
        initial_pub.publish(pose_msg(tx, ty, tyaw, 0.01, stamp))
        time.sleep(0.02)
    alive_and_current("an initialpose burst")

    # Parameter changes during updates: a filter key (the filter is rebuilt), back and forth.
    at(8.0)
    for n in (2200, 2400, 2000, 2600, 2000):
        (ok,) = set_params(ros, max_particles=n)
        assert ok.successful, ok.reason
        time.sleep(0.15)
    alive_and_current("parameter changes")

    # New maps mid-run, twice in a row: the filter is rebuilt around the last pose.
    at(12.0)
    for _ in range(2):
        map_pub.publish(player.map_message(run.log.map, clock.messages()[-1].clock))
        time.sleep(0.05)
    alive_and_current("new maps")

    # A scan burst: 300 copies of the latest scan as fast as they go.
    at(16.0)
    latest = last_scan.messages()[-1]
    for _ in range(300):
        scan_pub.publish(latest)
    alive_and_current("a scan burst")

    # Settled: tracking again, and the diagnostics say the scans are used.
    at(26.0)
    t_check = time.monotonic()
    at(32.0)
    settled = [m for m in poses.messages() if 26.0 <= t_of(m.header.stamp) < 32.0]
    assert len(settled) >= 10
    worst = max(run.error(m) for m in settled)
    assert worst <= TOLERANCE, f"{worst:.3f} m after the faults"
    recent = diagnostics_of(diags, since=t_check)
    assert recent and all(level != 2 for level, _, _ in recent), recent
    log = node.log()
    assert "Traceback" not in log and "failed:" not in log
    assert log.count("new map: filter re-initialised around the last pose") >= 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(pytest.main([__file__, "-v"]))
