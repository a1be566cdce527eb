"""The ``amcl`` lifecycle node: sievemcl as a drop-in replacement for nav2_amcl.

Imports rclpy and the message packages (``tf2_msgs``, ``nav2_msgs``, ``bond`` and
``diagnostic_msgs`` included), so it is importable only in a ROS 2 environment; the sievemcl
library never imports it. Run it as ``ros2 run sievemcl_ros amcl --ros-args --params-file
nav2_params.yaml`` (the colcon-installed executable), ``sievemcl-ros`` or ``python -m
sievemcl_ros`` with the same arguments. ``docs/ros2.md`` describes its interface.

Threads: the executor thread runs the callbacks (scans, transforms, maps, initial poses,
services, parameters, lifecycle transitions, the bond and the diagnostics) and only stores
what they bring; one update thread owns the filter and does the work in arrival order: maps,
initial poses, service requests, reconfigurations and time jumps first, then the scans. Each
laser (scan frame) has its own slot, where its latest scan replaces an older one not yet
started, and its own motion gate; the slot whose scan arrived first goes first. The filter
update releases the GIL, so the executor keeps taking transforms meanwhile.
"""

from __future__ import annotations

import collections
import faulthandler
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from bond.msg import Status as BondStatus
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
from nav2_msgs.msg import ParticleCloud
from nav2_msgs.srv import SetInitialPose
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockChange, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
    qos_profile_system_default,
)
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from sievemcl import Localizer, OccupancyGrid, se2
from sievemcl.errors import ConfigError, SievemclError
from sievemcl_ros import bond as bond_sm
from sievemcl_ros import diagnostics
from sievemcl_ros.cdr import bounded_cloud, particle_cloud_cdr
from sievemcl_ros.params import (
    FILTER_KEYS,
    NODE_KEYS,
    NodeSettings,
    ParameterSet,
    build,
    filter_defaults,
)
from sievemcl_ros.saved_pose import SavedPose, SavedPoseError, read_saved_pose, write_saved_pose
from sievemcl_ros.scan import scan_in_base
from sievemcl_ros.tf_buffer import (
    ExtrapolationError,
    Transform,
    TransformBuffer,
    TransformError,
    strip_slash,
)

__all__ = ["AmclNode", "main"]

# nav2_amcl's QoS (amcl_node.cpp) and tf2_ros's (qos.hpp).
MAP_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    reliability=ReliabilityPolicy.RELIABLE,
)
POSE_QOS = MAP_QOS
TF_QOS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    durability=DurabilityPolicy.VOLATILE,
    reliability=ReliabilityPolicy.RELIABLE,
)
TF_STATIC_QOS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    reliability=ReliabilityPolicy.RELIABLE,
)
# bondcpp's: the publisher keeps the last 5, the subscription the last 100 (reliable both).
BOND_PUB_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
BOND_SUB_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# diagnostic_updater's publisher (`/diagnostics`, keep last 10).
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

#: How often one kind of warning is logged at most [s] (nav2 throttles its own to 2 s).
WARN_PERIOD = 2.0
#: The period of `/diagnostics` [s] (diagnostic_updater's default).
DIAGNOSTICS_PERIOD = 1.0


def stamp_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def set_stamp(stamp: Any, ns: int) -> None:
    """Writes ``ns`` [ns, >= 0] into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def _transform_of(msg_tf: Any) -> Transform:
    t, r = msg_tf.translation, msg_tf.rotation
    return Transform((t.x, t.y, t.z), (r.x, r.y, r.z, r.w))


def _pose_transform(pose: Any) -> Transform:
    p, q = pose.position, pose.orientation
    return Transform((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


@dataclass
class _Scan:
    msg: Any
    frame: str
    arrival_ns: int  # time.perf_counter_ns() when the callback got it
    deadline: float  # time.monotonic() after which it is dropped if its transforms lack
    picked_ns: int = 0  # time.perf_counter_ns() when the update thread took it up
    cpu_ns: int = 0  # time.process_time_ns() when the update thread began this attempt
    waiting: bool = False  # its odometry has not arrived yet: retried when transforms come


class _Throttle:
    """At most one log line per key and period; the next one says how many were held back."""

    def __init__(self, period: float) -> None:
        self.period = period
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self._lock = threading.Lock()

    def __call__(self, key: str, log: Callable[[str], Any], message: str) -> None:
        now = time.monotonic()
        with self._lock:
            last = self._last.get(key)
            if last is not None and now - last < self.period:
                self._held[key] = self._held.get(key, 0) + 1
                return
            held = self._held.pop(key, 0)
            self._last[key] = now
        if held:
            message += f" ({held} more like this in the last {self.period:g} s)"
        log(message)


def _moved(last: tuple[float, float, float], now: tuple[float, float, float], config: Any) -> bool:
    """The filter's motion gate between two odometry poses: translated more than
    ``update_min_d`` or turned more than ``update_min_a``."""
    dx, dy, dyaw = se2.between(last, now).tolist()
    return math.hypot(dx, dy) > config.update_min_d or abs(dyaw) > config.update_min_a


class AmclNode(LifecycleNode):
    """nav2_amcl's interface over :class:`sievemcl.Localizer` (see the module docstring and
    ``docs/ros2.md``)."""

    def __init__(self, node_name: str = "amcl", **kwargs: Any) -> None:
        super().__init__(node_name, automatically_declare_parameters_from_overrides=True, **kwargs)
        # What the user set: the overrides (parameter file, -p) and, later, run-time changes.
        self._explicit = set(self._all_parameter_names())
        declared = set(self._explicit)
        for key in NODE_KEYS.values():
            if key.name not in declared:
                self.declare_parameter(
                    key.name, key.default, ParameterDescriptor(description=key.doc)
                )
        canonical_set = {FILTER_KEYS[n] for n in declared if n in FILTER_KEYS}
        for name, default in filter_defaults().items():
            if name not in canonical_set:
                self.declare_parameter(
                    name,
                    default,
                    ParameterDescriptor(
                        description="sievemcl filter parameter (docs/config.md)",
                        dynamic_typing=True,
                    ),
                )
        self._source = f"parameters of {self.get_fully_qualified_name()}"
        self._throttle = _Throttle(WARN_PERIOD)
        self._timing_path = os.environ.get("SIEVEMCL_ROS_TIMING")
        # Per published transform: scan stamp, arrival, pick-up by the update thread, publication
        # [ns of perf_counter], whether the filter updated, and the CPU time [ns] the process
        # (all its threads: the filter's pool too) used from pick-up to publication
        # (ros/latency_bench.py reads them).
        self._timing: list[tuple[int, int, int, int, int, int]] = []

        # Executor side: settings, the entities, the parameter staging, the bond.
        self._settings = NodeSettings()
        self._config: Any = None
        self._configured = False
        self._active = False
        self._internal_set = False
        self._staged: tuple[ParameterSet, set[str]] | None = None
        self._entities: list[Any] = []
        self._lifecycle_pubs: list[Any] = []
        self._scan_sub: Any = None
        self._map_sub: Any = None
        self._save_timer: Any = None
        self._pose_pub: Any = None
        self._cloud_pub: Any = None
        self._tf_pub: Any = None
        self._bond_pub: Any = None
        self._bond: bond_sm.Bond | None = None
        self._bond_timer: Any = None
        self._diag_pub: Any = None
        self._diag_timer: Any = None
        self._jump_handle: Any = None
        self._tf = TransformBuffer()

        # Shared with the update thread, under self._cv.
        self._cv = threading.Condition()
        self._commands: list[tuple[str, Any]] = []
        self._scans: dict[str, _Scan] = {}  # one slot per laser frame
        self._tf_dirty = False
        self._stop = False
        self._worker: threading.Thread | None = None

        # Update thread side (the filter), kept across cleanup like nav2's last pose.
        self._grid: OccupancyGrid | None = None
        self._loc: Localizer | None = None
        self._filter_config: Any = None
        self._known = False  # nav2's initial_pose_is_known_
        self._last_pose: tuple[float, float, float] | None = None
        self._last_stamp = 0  # [ns] when _last_pose held; 0: unknown
        self._last_cov = np.diag([0.25, 0.25, (math.pi / 12.0) ** 2])
        self._pending_pose: tuple[Transform, np.ndarray, int] | None = None
        self._publish_next = False
        self._map_to_odom: Transform | None = None
        self._lasers: dict[str, Transform] = {}
        self._gates: dict[str, tuple[float, float, float]] = {}  # odometry at a laser's update
        # The odometry the filter sees: the tf odometry through `_odom_offset`, which a jump
        # back in time re-anchors so that the filter's odometry goes on where it was.
        self._odom_offset = Transform()
        self._reanchor = False
        self._last_fed: tuple[float, float, float] | None = None
        # A pose set on a filter that no scan has updated yet, and the odometry stamp [ns] it
        # holds at (0: no odometry then): the first scan carries it forward to its own stamp
        # (`_carry_forward`), so that the motion until the first update is not lost.
        self._anchor: tuple[int, tuple[float, float, float], np.ndarray] | None = None
        self._loc_fed = False
        self._map_received = False
        # Health (written by the update thread, read by the diagnostics timer).
        self._last_est: Any = None
        self._update_ms: collections.deque[float] = collections.deque(maxlen=50)
        self._scans_received = 0
        self._scans_used = 0
        self._last_used: float | None = None  # time.monotonic()
        self._laser_updates: collections.Counter[str] = collections.Counter()
        self._clouds_sent = 0
        #: time.monotonic() when a filter build began, None when none runs.
        self._building_since: float | None = None

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.get_logger().info("Creating (sievemcl); waiting to be configured")
        # The node's timers run on the steady clock, as nav2's wall timers: with use_sim_time a
        # timer on ROS time stops when /clock does, and the bond must not.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._autostart_timer: Any = None
        if self.get_parameter("autostart").value is True:
            self._autostart_timer = self._timer(0.0, self._autostart)

    def _timer(self, period: float, callback: Callable[[], None]) -> Any:
        return self.create_timer(period, callback, clock=self._steady)

    # --- parameters --------------------------------------------------------------------

    def _all_parameter_names(self) -> list[str]:
        return list(self.list_parameters([], 0).names)

    def _parameter_values(self) -> dict[str, Any]:
        return {n: self.get_parameter(n).value for n in self._all_parameter_names()}

    def _read_parameters(self) -> ParameterSet:
        return build(self._parameter_values(), self._explicit, self._source)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        if self._internal_set:
            return SetParametersResult(successful=True)
        values = self._parameter_values()
        names = set()
        for p in params:
            if p.type_ == Parameter.Type.NOT_SET:
                return SetParametersResult(
                    successful=False, reason=f"{p.name}: parameters cannot be undeclared"
                )
            values[p.name] = p.value
            names.add(p.name)
        try:
            staged = build(values, self._explicit | names, self._source)
        except ConfigError as e:
            return SetParametersResult(successful=False, reason=str(e))
        self._staged = (staged, names)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        staged, self._staged = self._staged, None
        if staged is None or self._internal_set:
            return
        ps, names = staged
        self._explicit |= names
        old = self._settings
        self._settings = ps.settings
        if not self._configured:
            return  # read again at configure
        if ps.config != self._config:
            self._config = ps.config
            self._enqueue("reconfigure", ps.config)
            self.get_logger().info(f"parameters {sorted(names)} changed: filter re-initialised")
        if (old.base_frame_id, old.odom_frame_id) != (
            ps.settings.base_frame_id,
            ps.settings.odom_frame_id,
        ):
            self._enqueue("frames", None)
        if old.scan_topic != ps.settings.scan_topic:
            self._subscribe_scan()
        if old.map_topic != ps.settings.map_topic:
            self._subscribe_map()
        if old.save_pose_rate != ps.settings.save_pose_rate and self._active:
            self._start_save_timer()

    def _set_own(self, values: dict[str, float]) -> None:
        """Sets node parameters from inside (the saved pose), past the checks."""
        self._internal_set = True
        try:
            self.set_parameters([Parameter(k, value=float(v)) for k, v in values.items()])
        except Exception as e:  # a parameter file that gave them another type
            self._throttle("save", self.get_logger().warning, f"cannot save the pose: {e}")
        finally:
            self._internal_set = False

    # --- lifecycle ---------------------------------------------------------------------

    def _autostart(self) -> None:
        """``autostart``: configure and activate without a lifecycle manager."""
        if self._autostart_timer is not None:
            self.destroy_timer(self._autostart_timer)
            self._autostart_timer = None
        self.get_logger().info("autostart: configuring and activating")
        if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        log = self.get_logger()
        log.info("Configuring")
        try:
            ps = self._read_parameters()
        except ConfigError as e:
            log.error(f"configure failed: {e}")
            return TransitionCallbackReturn.FAILURE
        for key in ps.unknown_keys:
            log.warning(
                f"unknown parameter `{key}` ignored (neither a nav2_amcl nor a sievemcl key)"
            )
        for line in ps.config.warnings:
            log.warning(line)
        self._config, self._settings = ps.config, ps.settings
        s = ps.settings
        with self._cv:
            self._stop = False
            self._commands = [("reconfigure", ps.config)]
            self._scans = {}
        if s.always_reset_initial_pose:
            self._known = False
            self._last_pose = None
        self._tf = TransformBuffer()
        self._entities = [
            self.create_subscription(TFMessage, "/tf", self._on_tf, TF_QOS),
            self.create_subscription(TFMessage, "/tf_static", self._on_tf_static, TF_STATIC_QOS),
            self.create_subscription(
                PoseWithCovarianceStamped,
                "initialpose",
                self._on_initial_pose,
                qos_profile_system_default,
            ),
            self.create_subscription(BondStatus, bond_sm.TOPIC, self._on_bond, BOND_SUB_QOS),
            self.create_service(
                Empty, "reinitialize_global_localization", self._on_global_localization
            ),
            self.create_service(Empty, "request_nomotion_update", self._on_nomotion_update),
            self.create_service(SetInitialPose, "set_initial_pose", self._on_set_initial_pose),
        ]
        self._tf_pub = self.create_publisher(TFMessage, "/tf", TF_QOS)
        self._bond_pub = self.create_publisher(BondStatus, bond_sm.TOPIC, BOND_PUB_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self._pose_pub = self.create_lifecycle_publisher(
            PoseWithCovarianceStamped, "amcl_pose", POSE_QOS
        )
        self._cloud_pub = self.create_lifecycle_publisher(
            ParticleCloud, "particle_cloud", qos_profile_sensor_data
        )
        self._lifecycle_pubs = [self._pose_pub, self._cloud_pub]
        # tf2_ros's buffer clears itself on a jump back in time (and on a change of time
        # source); so does this node's, and the filter's odometry with it.
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(
                min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=True
            ),
            post_callback=self._on_time_jump,
        )
        self._map_received = False
        self._subscribe_map()
        self._subscribe_scan()
        self._worker = threading.Thread(target=self._run, name="sievemcl-update", daemon=True)
        self._worker.start()
        self._configured = True
        log.info(
            f"configured: {ps.config.laser_model_type}, {ps.config.min_particles}-"
            f"{ps.config.max_particles} particles, seed {ps.config.seed}; frames "
            f"{s.global_frame_id} -> {s.odom_frame_id} -> {s.base_frame_id}; scan on "
            f"{self._scan_sub.topic_name}, map on {self._map_sub.topic_name}"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        log = self.get_logger()
        log.info("Activating")
        ret = super().on_activate(state)  # activates the lifecycle publishers
        self._active = True
        self._scans_received = self._scans_used = 0
        self._last_used = None
        self._laser_updates = collections.Counter()
        self._clouds_sent = 0
        s = self._settings
        initial = self._initial_pose_on_activation()
        if initial is not None:
            x, y, z, yaw = initial
            cxx, cyy, caa = s.initial_cov
            pose = Transform((x, y, z), Transform.from_pose2(0.0, 0.0, yaw).rotation)
            # Stamp 0: no odometry to integrate since (nav2 stamps it now()).
            self._enqueue("initial_pose", (pose, np.diag([cxx, cyy, caa]), 0, s.global_frame_id))
        else:
            self._enqueue("activated", None)
        self._start_save_timer()
        self._start_bond()
        self._diag_timer = self._timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        return ret

    def _initial_pose_on_activation(self) -> tuple[float, float, float, float] | None:
        """``set_initial_pose`` (first, as nav2's parameters take priority), else the saved
        pose with ``initialize_at_saved_pose``; ``None`` for neither."""
        s = self._settings
        if s.set_initial_pose:
            return s.initial_pose
        if not s.initialize_at_saved_pose:
            return None
        log = self.get_logger()
        try:
            saved = read_saved_pose(s.saved_pose_filepath)
        except SavedPoseError as e:
            log.warning(f"initialize_at_saved_pose: {e}; waiting for an initial pose")
            return None
        if saved.frame_id and saved.frame_id != s.global_frame_id:
            log.warning(
                f"initialize_at_saved_pose: the saved pose is in frame {saved.frame_id!r}, not "
                f"{s.global_frame_id!r}: ignored"
            )
            return None
        log.info(
            f"initialize_at_saved_pose: starting at ({saved.x:.3f}, {saved.y:.3f}, "
            f"{saved.yaw:.3f}) from {s.saved_pose_filepath}"
        )
        return (saved.x, saved.y, saved.z, saved.yaw)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().info("Deactivating")
        self._active = False
        for timer in (self._save_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._save_timer = self._diag_timer = None
        self._break_bond()
        self._save_pose()
        self._write_timing()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().info("Cleaning up")
        self._teardown()
        self._save_pose()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().info("Shutting down")
        self._active = False
        self._break_bond()
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        self._stop_worker()
        if self._jump_handle is not None:
            self._jump_handle.unregister()
            self._jump_handle = None
        for e in self._entities:
            if hasattr(e, "topic_name"):
                self.destroy_subscription(e)
            else:
                self.destroy_service(e)
        self._entities = []
        for sub in (self._scan_sub, self._map_sub):
            if sub is not None:
                self.destroy_subscription(sub)
        self._scan_sub = self._map_sub = None
        for pub in self._lifecycle_pubs:
            self.destroy_lifecycle_publisher(pub)
        self._lifecycle_pubs = []
        self._pose_pub = self._cloud_pub = None
        for timer in (self._save_timer, self._bond_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._save_timer = self._bond_timer = self._diag_timer = None
        self._bond = None
        for pub in (self._tf_pub, self._bond_pub, self._diag_pub):
            if pub is not None:
                self.destroy_publisher(pub)
        self._tf_pub = self._bond_pub = self._diag_pub = None
        self._tf.clear()
        self._grid = self._loc = None
        self._filter_config = None
        self._map_to_odom = None
        self._lasers.clear()
        self._gates.clear()
        self._configured = False

    def _subscribe_scan(self) -> None:
        if self._scan_sub is not None:
            self.destroy_subscription(self._scan_sub)
        self._scan_sub = self.create_subscription(
            LaserScanMsg, self._settings.scan_topic, self._on_scan, qos_profile_sensor_data
        )

    def _subscribe_map(self) -> None:
        if self._map_sub is not None:
            self.destroy_subscription(self._map_sub)
        self._map_sub = self.create_subscription(
            OccupancyGridMsg, self._settings.map_topic, self._on_map, MAP_QOS
        )

    def _start_save_timer(self) -> None:
        if self._save_timer is not None:
            self.destroy_timer(self._save_timer)
            self._save_timer = None
        rate = self._settings.save_pose_rate
        if rate > 0 and self._active:
            self._save_timer = self._timer(1.0 / rate, self._save_pose)

    def _save_pose(self) -> None:
        """nav2's save_pose_rate: the last pose into initial_pose.* and initial_cov_*, and into
        the saved-pose file, so that a node restarted with set_initial_pose or
        initialize_at_saved_pose resumes there."""
        pose = self._last_pose
        if pose is None:
            return
        cov = self._last_cov
        self._set_own(
            {
                "initial_pose.x": pose[0],
                "initial_pose.y": pose[1],
                "initial_pose.yaw": pose[2],
                "initial_cov_xx": cov[0, 0],
                "initial_cov_yy": cov[1, 1],
                "initial_cov_aa": cov[2, 2],
            }
        )
        s = self._settings
        if s.saved_pose_filepath:
            saved = SavedPose(
                pose[0],
                pose[1],
                s.initial_pose_z,
                pose[2],
                s.global_frame_id,
                self.get_clock().now().nanoseconds,
            )
            try:
                write_saved_pose(s.saved_pose_filepath, saved)
            except OSError as e:
                self._throttle(
                    "save-file",
                    self.get_logger().warning,
                    f"cannot write the saved pose to {s.saved_pose_filepath}: {e}",
                )

    # --- the bond with nav2's lifecycle manager -----------------------------------------

    def _start_bond(self) -> None:
        """nav2_util's createBond: topic ``bond``, id the node's name, heartbeat period
        ``bond_heartbeat_period``, timeout 4 s; ≤ 0 s: no bond."""
        s = self._settings
        if s.bond_heartbeat_period <= 0 or self._bond_pub is None:
            return
        self.get_logger().info(f"Creating bond ({self.get_name()}) to lifecycle manager.")
        self._bond = bond_sm.Bond(
            self.get_name(),
            heartbeat_period=s.bond_heartbeat_period,
            disable_heartbeat_timeout=s.bond_disable_heartbeat_timeout,
        )
        self._bond.start(time.monotonic())
        if self._bond_timer is not None:
            self.destroy_timer(self._bond_timer)
        self._bond_timer = self._timer(s.bond_heartbeat_period, self._bond_tick)
        self._bond_tick()

    def _break_bond(self) -> None:
        """nav2_util's destroyBond: ``active = false`` now, then every heartbeat period until
        the manager acknowledges (or bondcpp's disconnect timeout, 2 s)."""
        b = self._bond
        if b is None:
            return
        self.get_logger().info(f"Destroying bond ({self.get_name()}) to lifecycle manager.")
        if b.die(time.monotonic()):
            self._publish_bond(False)

    def _publish_bond(self, active: bool) -> None:
        b, pub = self._bond, self._bond_pub
        if b is None or pub is None:
            return
        m = BondStatus()
        m.header.stamp = self.get_clock().now().to_msg()
        m.id = b.bond_id
        m.instance_id = b.instance_id
        m.active = active
        m.heartbeat_timeout = float(b.heartbeat_timeout)
        m.heartbeat_period = float(b.heartbeat_period)
        pub.publish(m)

    def _bond_tick(self) -> None:
        b = self._bond
        if b is None:
            return
        was = b.state
        what = b.tick(time.monotonic())
        if what is not None:
            self._publish_bond(what)
        self._bond_changed(was)
        if b.broken and self._bond_timer is not None:
            self.destroy_timer(self._bond_timer)
            self._bond_timer = None

    def _on_bond(self, msg: Any) -> None:
        b = self._bond
        if b is None:
            return
        was = b.state
        b.on_status(msg.id, msg.instance_id, msg.active, time.monotonic())
        if b.tick(time.monotonic()) is False and b.broken:  # the acknowledgement of a break
            self._publish_bond(False)
        self._bond_changed(was)

    def _bond_changed(self, was: bond_sm.BondState) -> None:
        b = self._bond
        if b is None or b.state is was:
            return
        log = self.get_logger()
        if b.state is bond_sm.BondState.ALIVE:
            log.info("bond with the lifecycle manager formed")
        elif b.state is bond_sm.BondState.DEAD:
            (log.info if not self._active else log.warning)(f"bond broken: {b.reason}")

    # --- executor callbacks: store and hand over ---------------------------------------

    def _enqueue(self, what: str, arg: Any) -> None:
        with self._cv:
            self._commands.append((what, arg))
            self._cv.notify()

    def _on_tf_message(self, msg: Any, static: bool) -> None:
        for t in msg.transforms:
            try:
                tf = _transform_of(t.transform)
                self._tf.set_transform(
                    t.header.frame_id,
                    t.child_frame_id,
                    stamp_ns(t.header.stamp),
                    tf.translation,
                    tf.rotation,
                    static=static,
                )
            except ValueError as e:
                self._throttle("tf", self.get_logger().warning, f"transform ignored: {e}")
        with self._cv:
            if any(s.waiting for s in self._scans.values()):
                self._tf_dirty = True
                self._cv.notify()

    def _on_tf(self, msg: Any) -> None:
        self._on_tf_message(msg, False)

    def _on_tf_static(self, msg: Any) -> None:
        self._on_tf_message(msg, True)

    def _on_time_jump(self, jump: TimeJump) -> None:
        back = jump.delta.nanoseconds < 0
        if not back and jump.clock_change not in (
            ClockChange.ROS_TIME_ACTIVATED,
            ClockChange.ROS_TIME_DEACTIVATED,
        ):
            return
        what = (
            f"jump back in time of {-jump.delta.nanoseconds * 1e-9:.3f} s"
            if back
            else f"time source change ({jump.clock_change.name})"
        )
        self.get_logger().warning(
            f"Detected {what}: clearing the transform buffer and the filter's odometry"
        )
        self._tf.clear(keep_static=True)
        with self._cv:
            self._scans.clear()  # stamped on the old clock
        self._enqueue("time_jump", None)

    def _on_scan(self, msg: Any) -> None:
        arrival = time.perf_counter_ns()
        if not self._active:
            return
        self._scans_received += 1
        deadline = time.monotonic() + self._settings.transform_tolerance
        frame = strip_slash(msg.header.frame_id)
        with self._cv:
            self._scans[frame] = _Scan(msg, frame, arrival, deadline)
            self._cv.notify()

    def _on_map(self, msg: Any) -> None:
        self._enqueue("map", msg)

    def _pose_command(self, msg: Any) -> None:
        c = msg.pose.covariance
        cov = np.array([[c[0], c[1], 0.0], [c[6], c[7], 0.0], [0.0, 0.0, c[35]]])
        self._enqueue(
            "initial_pose",
            (_pose_transform(msg.pose.pose), cov, stamp_ns(msg.header.stamp), msg.header.frame_id),
        )

    def _on_initial_pose(self, msg: Any) -> None:
        self.get_logger().info("initial pose received")
        self._pose_command(msg)

    def _on_set_initial_pose(self, request: Any, response: Any) -> Any:
        self.get_logger().info("initial pose received (set_initial_pose service)")
        self._pose_command(request.pose)
        return response

    def _on_global_localization(self, request: Any, response: Any) -> Any:
        self.get_logger().info("Initializing with uniform distribution")
        self._enqueue("global", None)
        return response

    def _on_nomotion_update(self, request: Any, response: Any) -> Any:
        self.get_logger().info("Requesting no-motion update")
        self._enqueue("nomotion", None)
        return response

    # --- the update thread -------------------------------------------------------------

    def _stop_worker(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify()
        if self._worker is not None:
            self._worker.join(timeout=5.0)
            if self._worker.is_alive():
                self.get_logger().error("the update thread did not stop within 5 s")
            self._worker = None

    def _next_scan(self) -> _Scan | None:
        """The slot to process now, under ``self._cv``: of the scans that are ready (new, or
        waiting for odometry when transforms came or their deadline passed), the one that
        arrived first; ``None`` for none."""
        now = time.monotonic()
        ready = [
            s for s in self._scans.values() if not s.waiting or self._tf_dirty or now >= s.deadline
        ]
        if not ready:
            return None
        scan = min(ready, key=lambda s: s.arrival_ns)
        del self._scans[scan.frame]
        return scan

    def _run(self) -> None:
        while True:
            with self._cv:
                while True:
                    if self._stop:
                        return
                    if self._commands:
                        break
                    scan = self._next_scan()
                    if scan is not None:
                        break
                    waits = [s.deadline for s in self._scans.values() if s.waiting]
                    self._cv.wait(max(0.0, min(waits) - time.monotonic()) if waits else None)
                commands, self._commands = self._commands, []
                if commands:
                    scan = None
                else:
                    self._tf_dirty = False
            for what, arg in commands:
                try:
                    self._do(what, arg)
                except Exception as e:  # never let one bad request stop the updates
                    self.get_logger().error(f"{what} failed: {type(e).__name__}: {e}")
            if scan is None:
                continue
            if not scan.picked_ns:
                scan.picked_ns = time.perf_counter_ns()
            scan.cpu_ns = time.process_time_ns()
            try:
                retry = self._process_scan(scan)
            except Exception as e:
                retry = False
                self._throttle(
                    "scan-error",
                    self.get_logger().error,
                    f"scan skipped: {type(e).__name__}: {e}",
                )
            if retry:
                with self._cv:
                    scan.waiting = True
                    self._scans.setdefault(scan.frame, scan)  # unless a newer one came

    def _do(self, what: str, arg: Any) -> None:
        if what == "map":
            self._handle_map(arg)
        elif what == "initial_pose":
            self._handle_initial_pose(*arg)
        elif what == "reconfigure":
            self._filter_config = arg
            if self._grid is not None:
                self._make_filter("parameters changed")
        elif what == "frames":
            self._lasers.clear()
        elif what == "activated":
            if self._pending_pose is not None:
                pose, cov, stamp = self._pending_pose
                self._handle_initial_pose(pose, cov, stamp, self._settings.global_frame_id)
        elif what == "global":
            if self._loc is None:
                self.get_logger().warning("global localization requested before a map arrived")
                return
            self._loc.init_global()
            self._gates.clear()
            self._last_est = None
            self._anchor = None
            self._known = True
            self._publish_next = True
            self._publish_cloud()
            self.get_logger().info("Global initialisation done!")
        elif what == "nomotion":
            if self._loc is not None:
                self._loc.force_update()
                self._gates.clear()
        elif what == "time_jump":
            # Stamps from before the jump mean nothing on the new clock. The filter keeps its
            # particles; its odometry goes on from where it was (`_fed_odometry`).
            self._reanchor = True
            self._last_stamp = 0
            self._anchor = None
            if self._pending_pose is not None:
                pose, cov, _ = self._pending_pose
                self._pending_pose = (pose, cov, 0)

    def _make_filter(self, why: str) -> None:
        assert self._grid is not None
        # The build releases the GIL: the executor thread keeps the services, the bond and
        # /diagnostics (which says "building") going meanwhile.
        self._building_since = time.monotonic()
        try:
            self._loc = Localizer(self._grid, self._filter_config)
        finally:
            self._building_since = None
        self._loc_fed = False
        self._anchor = None
        self._map_to_odom = None
        self._last_est = None
        self._gates.clear()
        if self._pending_pose is not None and self._active:
            pose, cov, stamp = self._pending_pose
            self._handle_initial_pose(pose, cov, stamp, self._settings.global_frame_id)
        elif self._known and self._last_pose is not None:
            # Where the last pose has gone since, by odometry (it may be a few updates old).
            moved, now = self._odometry_since(self._last_stamp)
            x, y, yaw = Transform.from_pose2(*self._last_pose).compose(moved).pose2()
            self._loc.init_pose((x, y, yaw), self._last_cov)
            self._anchor = (now or self._newest_odometry(), (x, y, yaw), np.asarray(self._last_cov))
            self._last_pose, self._last_stamp = (x, y, yaw), now
            self._publish_next = True
            self.get_logger().info(
                f"{why}: filter re-initialised around the last pose ({x:.3f}, {y:.3f}, {yaw:.3f})"
            )
        else:
            self._known = False

    def _odometry_since(self, stamp: int, warn: bool = False) -> tuple[Transform, int]:
        """The base's motion from ``stamp`` [ns] to the newest odometry, by tf through the odom
        frame, and the newest odometry's stamp (identity and ``stamp`` if either is unknown;
        a warning if ``warn``)."""
        s = self._settings
        if stamp == 0:
            return Transform(), 0
        try:
            now = self._tf.lookup_stamped(s.odom_frame_id, s.base_frame_id, 0)[1]
            moved = self._tf.lookup_full(
                s.base_frame_id, stamp, s.base_frame_id, now, s.odom_frame_id
            )
        except TransformError as e:
            if warn:
                self.get_logger().warning(f"Failed to transform initial pose in time ({e})")
            return Transform(), stamp
        return moved, now

    def _handle_map(self, msg: Any) -> None:
        log = self.get_logger()
        s = self._settings
        if s.first_map_only and self._map_received:
            log.info("map ignored (first_map_only)")
            return
        info = msg.info
        log.info(f"Received a {info.width} X {info.height} map @ {info.resolution:.3f} m/pix")
        if strip_slash(msg.header.frame_id) != s.global_frame_id:
            log.warning(
                f"Frame_id of map received: '{msg.header.frame_id}' doesn't match "
                f"global_frame_id: '{s.global_frame_id}'"
            )
        data = np.asarray(msg.data, dtype=np.int8)
        if data.size != info.width * info.height or data.size == 0:
            log.error(
                f"map ignored: {data.size} cells, but width x height is "
                f"{info.width} x {info.height}"
            )
            return
        origin = _pose_transform(info.origin)
        try:
            grid = OccupancyGrid(
                data.reshape(info.height, info.width),
                float(info.resolution),
                (origin.translation[0], origin.translation[1], origin.yaw),
            )
        except SievemclError as e:
            log.error(f"map ignored: {e}")
            return
        self._grid = grid
        self._map_received = True
        self._lasers.clear()
        self._make_filter("new map")

    def _handle_initial_pose(
        self, pose: Transform, cov: np.ndarray, stamp: int, frame_id: str
    ) -> None:
        log = self.get_logger()
        s = self._settings
        frame = strip_slash(frame_id)
        if not frame:
            log.warning(
                "Received initial pose with empty frame_id. You should always supply a frame_id."
            )
            return
        if frame != s.global_frame_id:
            log.warning(
                f'Ignoring initial pose in frame "{frame}"; initial poses must be in the '
                f'global frame, "{s.global_frame_id}"'
            )
            return
        if not np.isfinite(cov).all() or not all(
            math.isfinite(v) for v in pose.translation + pose.rotation
        ):
            log.warning("Ignoring initial pose: not finite")
            return
        if not self._active or self._loc is None:
            self._pending_pose = (pose, cov, stamp)
            if not self._active:
                log.warning(
                    "Received initial pose request, but AMCL is not yet in the active state"
                )
            else:
                log.info("initial pose kept until a map arrives")
            return
        # A pose given for a past stamp: add the odometry since (nav2's handleInitialPose).
        moved, now = self._odometry_since(stamp, warn=self._map_to_odom is not None)
        x, y, yaw = pose.compose(moved).pose2()
        try:
            self._loc.init_pose((x, y, yaw), cov)
        except SievemclError as e:
            log.warning(f"Ignoring initial pose: {e}")
            return
        self._gates.clear()
        self._pending_pose = None
        self._known = True
        self._last_est = None  # the old particles' estimate: /diagnostics waits for a new one
        if not self._loc_fed:
            # A filter that has seen no odometry yet starts its odometry at its first scan:
            # the pose is carried there from the newest odometry now (nav2 loses that motion).
            self._anchor = (now or self._newest_odometry(), (x, y, yaw), cov)
        self._publish_next = True
        self._last_pose, self._last_cov, self._last_stamp = (x, y, yaw), cov, now
        log.info(f"Setting pose: {x:.3f} {y:.3f} {yaw:.3f}")
        self._publish_cloud()

    def _newest_odometry(self) -> int:
        """The stamp [ns] of the newest odometry (0: none yet)."""
        s = self._settings
        try:
            return self._tf.lookup_stamped(s.odom_frame_id, s.base_frame_id, 0)[1]
        except TransformError:
            return 0

    def _carry_forward(self, stamp: int) -> None:
        """Moves a pose set on a filter that no scan has updated yet (``self._anchor``) by the
        odometry from the stamp it holds at to ``stamp`` [ns], the first scan's: the filter's
        odometry starts at its first update, and a scan picked up late (a slow start, a
        starved machine) would otherwise lose the motion in between. A pose set before any
        odometry arrived holds where the odometry begins (the oldest sample kept)."""
        assert self._anchor is not None and self._loc is not None
        held_at, pose, cov = self._anchor
        self._anchor = None
        s = self._settings
        try:
            if held_at == 0:
                held_at = self._tf.earliest(s.odom_frame_id, s.base_frame_id)
            if held_at == 0 or held_at == stamp:
                return
            moved = self._tf.lookup_full(
                s.base_frame_id, held_at, s.base_frame_id, stamp, s.odom_frame_id
            )
        except TransformError:
            return  # older than the buffer: as nav2, the pose holds at the first scan
        dx, dy, dyaw = moved.pose2()
        if math.hypot(dx, dy) < 1e-6 and abs(dyaw) < 1e-6:
            return
        x, y, yaw = Transform.from_pose2(*pose).compose(moved).pose2()
        self._loc.init_pose((x, y, yaw), cov)
        later = (stamp - held_at) * 1e-9
        self.get_logger().info(
            f"initial pose carried by the odometry to the first scan, {later:.2f} s on: "
            f"({x:.3f}, {y:.3f}, {yaw:.3f})"
        )

    def _fed_odometry(self, odom_from_base: Transform) -> tuple[float, float, float]:
        """The odometry pose the filter sees for ``odom_from_base`` (from tf). After a jump
        back in time the offset is re-anchored so that the filter's odometry continues from
        its last pose: a simulator or bag whose odometry restarted moves nothing across the
        jump (the motion in between, one scan period, is lost)."""
        if self._reanchor:
            self._reanchor = False
            if self._last_fed is not None:
                self._odom_offset = Transform.from_pose2(*self._last_fed).compose(
                    odom_from_base.inverse()
                )
        fed = self._odom_offset.compose(odom_from_base).pose2()
        self._last_fed = fed
        return fed

    def _process_scan(self, scan: _Scan) -> bool:
        """One scan through the filter; True when it should be retried (its odometry has not
        arrived yet, and its deadline has not passed)."""
        log = self.get_logger()
        warn = log.warning
        if not self._active:  # deactivated since the scan arrived: as if it had not
            return False
        if self._loc is None:
            self._throttle("map", warn, "Waiting for map....")
            return False
        s = self._settings
        msg = scan.msg
        frame = scan.frame
        stamp = stamp_ns(msg.header.stamp)
        base_from_laser = self._lasers.get(frame)
        if base_from_laser is None:
            try:
                base_from_laser = self._tf.lookup(s.base_frame_id, frame, 0)
            except TransformError as e:
                self._throttle(
                    f"laser:{frame}",
                    warn,
                    f"scan skipped: no transform from its frame {frame!r} to "
                    f"{s.base_frame_id!r}: {e}",
                )
                return False
            self._lasers[frame] = base_from_laser
            log.info(f"laser {frame!r} at {base_from_laser.pose2()} in {s.base_frame_id!r}")
        try:
            odom_from_base = self._tf.lookup(s.odom_frame_id, s.base_frame_id, stamp)
        except ExtrapolationError as e:
            if e.future and time.monotonic() < scan.deadline:
                return True
            self._throttle("odom", warn, f"scan skipped: no odometry at its stamp: {e}")
            return False
        except TransformError as e:
            self._throttle("odom", warn, f"scan skipped: no odometry at its stamp: {e}")
            return False
        try:
            laser_scan = scan_in_base(
                np.asarray(msg.ranges, dtype=np.float32),
                msg.angle_min,
                msg.angle_max,
                msg.angle_increment,
                msg.range_min,
                msg.range_max,
                base_from_laser,
            )
        except SievemclError as e:
            self._throttle(f"malformed:{e.field}", warn, f"malformed scan skipped: {e}")
            return False
        if not self._known:
            self._throttle(
                "unknown-pose",
                warn,
                "AMCL cannot publish a pose or update the transform. Please set the initial "
                "pose...",
            )
            return False
        odom_pose = self._fed_odometry(odom_from_base)
        loc = self._loc
        if self._anchor is not None:
            self._carry_forward(stamp)
        # Each laser has its own motion gate (nav2_amcl's lasers_update_): a laser's scan
        # updates the filter once per update_min_d / update_min_a of motion since that laser
        # last did, whichever laser updated in between. With one laser this is the core's gate.
        last = self._gates.get(frame)
        if last is None or _moved(last, odom_pose, self._filter_config or self._config):
            loc.force_update()
        built = loc.raycaster is not None
        t0 = time.perf_counter()
        est = loc.update(odom_pose, laser_scan)
        self._loc_fed = True
        if est.updated:
            self._update_ms.append((time.perf_counter() - t0) * 1e3)
            self._gates[frame] = odom_pose
            self._laser_updates[frame] += 1
        self._last_est = est
        self._scans_used += 1
        self._last_used = time.monotonic()
        if not built and loc.raycaster is not None:
            # The first update built the ray caster (`raycast_method: auto`): which, and why.
            log.info(f"ray caster: {loc.raycaster}")
        publish = est.updated or self._publish_next
        if publish:
            pose = est.pose
            cov = np.asarray(est.covariance)
            if not (all(math.isfinite(v) for v in pose) and np.isfinite(cov).all()):
                self._throttle("nan", warn, "AMCL covariance or pose is NaN: pose not published")
                publish = False
            else:
                self._publish_next = False
                self._map_to_odom = Transform.from_pose2(*pose).compose(odom_from_base.inverse())
        if not self._active:
            return False
        if s.tf_broadcast and self._map_to_odom is not None:
            self._publish_tf(stamp + int(round(s.transform_tolerance * 1e9)))
            published = time.perf_counter_ns()
            if self._timing_path:
                cpu = time.process_time_ns() - scan.cpu_ns
                self._timing.append(
                    (stamp, scan.arrival_ns, scan.picked_ns, published, int(est.updated), cpu)
                )
        if publish:
            # nav2's last_published_pose_: what a reset, a new map and the saved pose use.
            self._last_pose, self._last_cov = est.pose, np.asarray(est.covariance)
            self._last_stamp = stamp
            self._publish_pose(msg.header.stamp)
            self._publish_cloud()
        return False

    # --- publishing --------------------------------------------------------------------

    def _publish_tf(self, stamp: int) -> None:
        s = self._settings
        m = self._map_to_odom
        assert m is not None and self._tf_pub is not None
        t = TransformStamped()
        set_stamp(t.header.stamp, stamp)
        t.header.frame_id = s.global_frame_id
        t.child_frame_id = s.odom_frame_id
        tr, q = t.transform.translation, t.transform.rotation
        tr.x, tr.y, tr.z = m.translation
        q.x, q.y, q.z, q.w = m.rotation
        self._tf_pub.publish(TFMessage(transforms=[t]))

    def _publish_pose(self, stamp: Any) -> None:
        assert self._last_pose is not None and self._pose_pub is not None
        x, y, yaw = self._last_pose
        c = self._last_cov
        p = PoseWithCovarianceStamped()
        p.header.stamp = stamp
        p.header.frame_id = self._settings.global_frame_id
        p.pose.pose.position.x, p.pose.pose.position.y = float(x), float(y)
        p.pose.pose.orientation.z = math.sin(yaw / 2.0)
        p.pose.pose.orientation.w = math.cos(yaw / 2.0)
        cov = [0.0] * 36
        # nav2's layout: the x-y block and the yaw variance of the whole particle set.
        cov[0], cov[1], cov[6], cov[7] = c[0, 0], c[0, 1], c[1, 0], c[1, 1]
        cov[35] = c[2, 2]
        p.pose.covariance = [float(v) for v in cov]
        self._pose_pub.publish(p)

    def _publish_cloud(self) -> None:
        """The particles, stamped now() as nav2 stamps them; after every filter update, and
        at once after a reset (initial pose, global localisation), so that the reset shows.
        Only while someone subscribes, and at most ``particle_cloud_max_poses`` of them
        (:func:`sievemcl_ros.cdr.bounded_cloud`)."""
        pub = self._cloud_pub
        if pub is None or self._loc is None or not self._active:
            return
        if pub.get_subscription_count() == 0:
            return
        poses, weights = bounded_cloud(
            self._loc.particles, self._loc.weights, self._settings.particle_cloud_max_poses
        )
        # Serialised with numpy: rclpy's conversion of 2000 Particle objects costs tens of
        # milliseconds (sievemcl_ros/cdr.py).
        sec, nanosec = divmod(self.get_clock().now().nanoseconds, 1_000_000_000)
        pub.publish(
            particle_cloud_cdr(sec, nanosec, self._settings.global_frame_id, poses, weights)
        )
        self._clouds_sent += 1

    def _publish_diagnostics(self) -> None:
        pub = self._diag_pub
        if pub is None:
            return
        cfg = self._filter_config or self._config
        last_used = self._last_used
        building = self._building_since
        h = diagnostics.health(
            active=self._active,
            has_map=self._grid is not None,
            pose_known=self._known,
            est=self._last_est,
            update_ms=list(self._update_ms),
            scans_received=self._scans_received,
            scans_used=self._scans_used,
            since_used=None if last_used is None else time.monotonic() - last_used,
            fit_threshold=float(cfg.recovery_fit_threshold) if cfg is not None else 0.0,
            lasers=dict(self._laser_updates),
            clouds_sent=self._clouds_sent,
            building=None if building is None else time.monotonic() - building,
        )
        status = DiagnosticStatus()
        status.level = bytes([h.level])
        status.name = f"{self.get_name()}: localization"
        status.message = h.message
        status.hardware_id = self.get_fully_qualified_name()
        status.values = [KeyValue(key=k, value=v) for k, v in h.values]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        pub.publish(array)

    def _write_timing(self) -> None:
        if not self._timing_path or not self._timing:
            return
        with open(self._timing_path, "a", encoding="utf-8") as f:
            for row in self._timing:
                f.write(",".join(str(v) for v in row) + "\n")
        self._timing = []

    def close(self) -> None:
        """Stops the update thread and writes the timing records (before destroy_node)."""
        self._active = False
        self._stop_worker()
        self._write_timing()


def main(argv: Sequence[str] | None = None) -> int:
    """``amcl [--ros-args ...]``: runs the node until SIGINT or SIGTERM.

    Composition (nav2's ``use_composition``) cannot load it: it is a Python node, not a C++
    component; the launch files refuse it with that message (docs/ros2.md).
    """
    args = list(sys.argv if argv is None else argv)
    faulthandler.enable()  # a fatal signal prints every thread's stack to stderr
    # rclpy's own SIGINT/SIGTERM handlers shut the context down from inside the handler while
    # the executor waits on it, and rclpy on Jazzy then aborts now and then (a SIGTERM in one of
    # three runs of the live tests, 2026-12-15; ros2/rclpy#1453). Instead a signal sets a flag
    # that the spin loop checks between waits of at most 0.1 s; callbacks still run as soon as
    # they are ready.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = AmclNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        if stop.is_set():
            node.get_logger().info("Shutting down (signal)")
    except (KeyboardInterrupt, ExternalShutdownException):
        node.get_logger().info("Shutting down (signal)")
    finally:
        node.close()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
