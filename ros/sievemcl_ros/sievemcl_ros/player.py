"""``python -m sievemcl_ros.player`` (``ros2 run sievemcl_ros player``): plays a simulated run
as a robot's drivers would.

Runs :func:`sievemcl.sim.simulate` and publishes, in simulated time:

- ``/clock`` (rosgraph_msgs/Clock) at every odometry sample, for nodes with ``use_sim_time``;
- ``/tf``: ``odom → base_link`` at the odometry rate (the simulator's odometry, identity at the
  start);
- ``/tf_static``: ``base_link → <laser>`` (transient local), each laser's mounting;
- ``/scan`` (sensor_msgs/LaserScan, sensor-data QoS) at the scan rate, frame ``<laser>``, and
  the same scans on ``/scan_<laser>``;
- ``/map`` (nav_msgs/OccupancyGrid, transient local): the localizer's map of the world;
- ``/ground_truth`` (geometry_msgs/PoseStamped, frame ``map``): the true pose at each scan.

Stamps are ``--start`` [s] plus the simulated time (time 0 means "latest" to tf, so the run
starts later). With ``--wait-for-scan-subscribers N`` the run starts once N subscribers listen
on ``/scan`` and the ``/scan_<laser>`` topics together (at most ``--wait-timeout`` seconds);
``--rate`` plays faster or slower than real time.

- ``--laser NAME:X:Y:YAW:FOV`` (repeatable; [m], [rad]): several lasers, each simulated with its
  mounting and field of view along the same run (the simulator's motion and odometry do not
  depend on the laser), published in turn at each scan time. Without it, one laser ``laser``
  with the simulator's defaults.
- ``--jump-back-at T --jump-back-by D`` [s]: from simulated time ``T`` on, every stamp (and
  ``/clock``) is ``D`` seconds earlier, as when a bag loops or a simulator's clock is reset;
  with ``--odom-restart`` the odometry restarts at the identity there too.

Needs rclpy (a ROS 2 environment).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from rclpy.qos import (
    qos_profile_sensor_data,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan as LaserScanMsg
from tf2_msgs.msg import TFMessage

from sievemcl import se2, sim
from sievemcl_ros.node import MAP_QOS
from sievemcl_ros.node import TF_QOS as NODE_TF_QOS

__all__ = ["main"]

# The node's: a map and a static transform latched (transient local), tf2_ros's /tf.
LATCHED, TF_QOS = MAP_QOS, NODE_TF_QOS


def _time(ns: int) -> Time:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _transform(stamp: Time, parent: str, child: str, x: float, y: float, yaw: float):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y = float(x), float(y)
    t.transform.rotation.z = math.sin(yaw / 2.0)
    t.transform.rotation.w = math.cos(yaw / 2.0)
    return t


def map_message(grid, stamp: Time, frame: str = "map") -> OccupancyGridMsg:
    """``grid`` (:class:`sievemcl.OccupancyGrid`) as a nav_msgs/OccupancyGrid."""
    m = OccupancyGridMsg()
    m.header.stamp = stamp
    m.header.frame_id = frame
    m.info.map_load_time = stamp
    m.info.resolution = float(grid.resolution)
    m.info.width, m.info.height = int(grid.width), int(grid.height)
    ox, oy, oyaw = grid.origin
    m.info.origin.position.x, m.info.origin.position.y = float(ox), float(oy)
    m.info.origin.orientation.z = math.sin(oyaw / 2.0)
    m.info.origin.orientation.w = math.cos(oyaw / 2.0)
    m.data = np.ascontiguousarray(grid.data, dtype=np.int8).ravel().tolist()
    return m


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m sievemcl_ros.player", description=__doc__)
    p.add_argument("--world", default="paper-static")
    p.add_argument("--path", default="figure8")
    p.add_argument("--duration", type=float, default=30.0, help="simulated seconds")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--odom-rate", type=float, default=50.0, help="Hz")
    p.add_argument("--scan-rate", type=float, default=10.0, help="Hz")
    p.add_argument("--beams", type=int, default=181)
    p.add_argument("--rate", type=float, default=1.0, help="playback speed (1 = real time)")
    p.add_argument("--start", type=float, default=100.0, help="stamp of simulated time 0 [s]")
    p.add_argument("--base-frame", default="base_link")
    p.add_argument("--odom-frame", default="odom")
    p.add_argument("--laser-frame", default="laser")
    p.add_argument(
        "--laser",
        action="append",
        default=[],
        metavar="NAME:X:Y:YAW:FOV",
        help="a laser's frame, mounting [m, m, rad] and field of view [rad] (repeatable)",
    )
    p.add_argument("--jump-back-at", type=float, default=None, help="simulated s")
    p.add_argument("--jump-back-by", type=float, default=0.0, help="s")
    p.add_argument("--odom-restart", action="store_true")
    p.add_argument("--wait-for-scan-subscribers", type=int, default=0)
    p.add_argument("--wait-timeout", type=float, default=60.0, help="wall seconds")
    return p.parse_args(argv)


def lasers(args: argparse.Namespace) -> list[tuple[str, dict[str, object]]]:
    """The lasers to play: (frame, the simulator's laser settings) each."""
    if not args.laser:
        return [(args.laser_frame, {})]
    out = []
    for spec in args.laser:
        parts = spec.split(":")
        if len(parts) != 5:
            raise SystemExit(f"--laser {spec!r}: expected NAME:X:Y:YAW:FOV")
        x, y, yaw, fov = (float(v) for v in parts[1:])
        out.append((parts[0], {"base_from_laser": (x, y, yaw), "laser_fov": fov}))
    return out


def simulate(args: argparse.Namespace, laser: dict[str, object] | None = None) -> sim.SimLog:
    """The run the player plays (also what a test compares against), with the laser settings
    ``laser`` (the simulator's defaults if ``None``)."""
    return sim.simulate(
        args.world,
        args.path,
        duration=args.duration,
        seed=args.seed,
        odom_rate=args.odom_rate,
        scan_rate=args.scan_rate,
        laser_beams=args.beams,
        **(laser or {}),
    )


def jump_ns(args: argparse.Namespace, t_ns: int) -> int:
    """How far [ns] the stamp of simulated time ``t_ns`` is set back (``--jump-back-*``)."""
    if args.jump_back_at is not None and t_ns >= int(round(args.jump_back_at * 1e9)):
        return int(round(args.jump_back_by * 1e9))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv if argv is None else argv)
    ros_args = rclpy.utilities.remove_ros_args(args_in)
    args = parse_args(ros_args[1:])
    runs = [(frame, simulate(args, laser)) for frame, laser in lasers(args)]
    log = runs[0][1]
    for frame, other in runs[1:]:
        if not np.array_equal(other.odom_stream, log.odom_stream):
            raise SystemExit(f"--laser {frame}: the simulated motion differs between lasers")
    rclpy.init(args=args_in)
    node = rclpy.create_node("sievemcl_player")
    pub_clock = node.create_publisher(Clock, "/clock", 10)
    pub_tf = node.create_publisher(TFMessage, "/tf", TF_QOS)
    pub_static = node.create_publisher(TFMessage, "/tf_static", LATCHED)
    pub_scan = node.create_publisher(LaserScanMsg, "/scan", qos_profile_sensor_data)
    pub_own = {
        frame: node.create_publisher(LaserScanMsg, f"/scan_{frame}", qos_profile_sensor_data)
        for frame, _ in runs
    }
    pub_map = node.create_publisher(OccupancyGridMsg, "/map", LATCHED)
    pub_truth = node.create_publisher(PoseStamped, "/ground_truth", 10)
    start_ns = int(round(args.start * 1e9))
    t0 = _time(start_ns)
    mounts = []
    for frame, run in runs:
        bx, by, byaw = run.base_from_laser
        mounts.append(_transform(t0, args.base_frame, frame, bx, by, byaw))
    pub_static.publish(TFMessage(transforms=mounts))
    pub_map.publish(map_message(log.map, t0))
    pub_clock.publish(Clock(clock=t0))
    log_ = node.get_logger()
    if args.wait_for_scan_subscribers > 0:
        deadline = time.monotonic() + args.wait_timeout

        def subscribers() -> int:
            own = sum(p.get_subscription_count() for p in pub_own.values())
            return pub_scan.get_subscription_count() + own

        while subscribers() < args.wait_for_scan_subscribers:
            if time.monotonic() > deadline:
                log_.error(f"no {args.wait_for_scan_subscribers} /scan subscribers in time")
                node.destroy_node()
                rclpy.try_shutdown()
                return 1
            time.sleep(0.05)
    log_.info(f"playing {log!r} from stamp {args.start} s")

    scan_times = np.round(log.times * 1e9).astype(np.int64)
    odom_times = np.round(log.odom_times * 1e9).astype(np.int64)
    odom = np.asarray(log.odom_stream, dtype=np.float64)
    if args.odom_restart and args.jump_back_at is not None:
        at = int(np.searchsorted(odom_times, int(round(args.jump_back_at * 1e9))))
        if at < len(odom):
            odom = odom.copy()
            odom[at:] = se2.between(odom[at], odom[at:])  # identity at the jump
    k = 0  # next scan
    wall0 = time.monotonic()
    try:
        for j, t_ns in enumerate(odom_times.tolist()):
            due = wall0 + (t_ns * 1e-9) / args.rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            stamp = _time(start_ns + t_ns - jump_ns(args, t_ns))
            pub_clock.publish(Clock(clock=stamp))
            x, y, yaw = odom[j]
            pub_tf.publish(
                TFMessage(
                    transforms=[_transform(stamp, args.odom_frame, args.base_frame, x, y, yaw)]
                )
            )
            while k < len(scan_times) and scan_times[k] <= t_ns:
                ts = int(scan_times[k])
                scan_stamp = _time(start_ns + ts - jump_ns(args, ts))
                for frame, run in runs:
                    s = LaserScanMsg()
                    s.header.stamp = scan_stamp
                    s.header.frame_id = frame
                    s.angle_min = float(run.angle_min)
                    s.angle_max = float(
                        run.angle_min + (run.ranges.shape[1] - 1) * run.angle_increment
                    )
                    s.angle_increment = float(run.angle_increment)
                    s.scan_time = 1.0 / args.scan_rate
                    s.range_min = float(run.range_min)
                    s.range_max = float(run.range_max)
                    s.ranges = run.ranges[k].astype(np.float32).tolist()
                    pub_scan.publish(s)
                    pub_own[frame].publish(s)
                tx, ty, tyaw = log.true_poses[k]
                g = PoseStamped()
                g.header.stamp = scan_stamp
                g.header.frame_id = "map"
                g.pose.position.x, g.pose.position.y = float(tx), float(ty)
                g.pose.orientation.z = math.sin(tyaw / 2.0)
                g.pose.orientation.w = math.cos(tyaw / 2.0)
                pub_truth.publish(g)
                k += 1
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
