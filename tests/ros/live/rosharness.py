"""The harness of the live ROS 2 tests: real rclpy, real Fast DDS, separate processes.

They run in the ROS environment (``make ros-check``: ``.venv-ros`` inside ``unshare -n``, a
private network namespace with only the loopback interface up, and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), so that no packet can leave this machine. Each
test gets its own ``ROS_DOMAIN_ID``. Every wait is bounded; every process a test starts is
stopped at teardown (SIGINT, then SIGKILL after 10 s), and its log is printed, so that a
failing test shows what the node said.

Outside that environment the tests are skipped with the reason (and fail in CI, as the other
missing test requirements do): ``make check`` runs them through ``make ros-check``.
"""

from __future__ import annotations

import itertools
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from conftest import missing

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)

try:
    import rclpy  # noqa: F401
except ImportError as exc:  # the plain test environment: make ros-check runs these
    missing(f"the live ROS tests need rclpy (make ros-check builds .venv-ros and runs them): {exc}")

if [name for _, name in socket.if_nameindex()] != ["lo"]:
    missing(
        "the live ROS tests run only in a private network namespace with loopback alone "
        "(make ros-check runs them inside unshare -n)"
    )

import rclpy.context  # noqa: E402
from bond.msg import Status  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

BIN = Path(sys.executable).parent


def installed(executable: str, package: str = "sievemcl_ros") -> Path:
    """A colcon-installed executable, found as launch_ros's ``Node(package, executable)`` and
    ``ros2 run`` find it: ``<prefix>/lib/<package>/<executable>``, the prefix from the ament
    index (``make ros-check`` sources the install's ``setup.sh``)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    except ImportError as exc:
        missing(f"the live ROS tests need ament_index_python (make ros-check): {exc}")
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        missing(
            f"{package} is not colcon-installed here (make ros-check builds it and sources "
            ".venv-ros/colcon/install/setup.sh)"
        )
    path = Path(prefix) / "lib" / package / executable
    if not os.access(path, os.X_OK):
        missing(f"{path} is not an executable")
    return path


_domains = itertools.count(int(os.environ.get("SIEVEMCL_ROS_DOMAIN_BASE", "40")))


class Proc:
    """A process of a test, its stdout and stderr in one log file."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log: Path) -> None:
        self.name = name
        self.log_path = log
        self._file = open(log, "wb")  # noqa: SIM115 (closed in stop)
        self.popen = subprocess.Popen(
            argv, env=env, stdout=self._file, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
        )

    def log(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Stops the process (``sig``; after ``timeout`` s SIGABRT, after 3 more SIGKILL); its
        exit code."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                # SIGABRT first: a Python process with faulthandler prints its threads' stacks.
                self.popen.send_signal(signal.SIGABRT)
                try:
                    self.popen.wait(3.0)
                except subprocess.TimeoutExpired:
                    self.popen.kill()
                    self.popen.wait(5.0)
        self._file.close()
        return self.popen.returncode


class Recorder:
    """The messages of one subscription, with their wall arrival times (monotonic)."""

    def __init__(self) -> None:
        self.items: list[tuple[float, Any]] = []
        self._lock = threading.Lock()

    def __call__(self, msg: Any) -> None:
        with self._lock:
            self.items.append((time.monotonic(), msg))

    def messages(self, since: float = 0.0) -> list[Any]:
        with self._lock:
            return [m for t, m in self.items if t >= since]


class Probe:
    """The test's own ROS participant: subscriptions, publishers, service and lifecycle
    clients, spun by an executor in a background thread."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # the context was shut down under the spin: done
            pass

    def subscribe(
        self, topic: str, msg_type: Any, qos: QoSProfile | int, raw: bool = False
    ) -> Recorder:
        """Records a topic's messages (``raw``: their serialised bytes)."""
        rec = Recorder()
        self.node.create_subscription(msg_type, topic, rec, qos, raw=raw)
        return rec

    def publisher(self, topic: str, msg_type: Any, qos: QoSProfile | int) -> Any:
        return self.node.create_publisher(msg_type, topic, qos)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 20.0) -> Any:
        """Calls a service (waiting up to ``timeout`` s for it to appear and to answer)."""
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"service {name} not found"
            future = client.call_async(request)
            deadline = time.monotonic() + timeout
            while not future.done():
                assert time.monotonic() < deadline, f"service {name} did not answer"
                time.sleep(0.01)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)


def wait_for(cond: Callable[[], Any], timeout: float, what: str, period: float = 0.05) -> Any:
    """Polls ``cond`` until it returns something true (returned) or ``timeout`` s pass
    (an AssertionError saying ``what`` was awaited)."""
    deadline = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(period)


# nav2_lifecycle_manager's bond parameters (lifecycle_manager.cpp): heartbeat period 0.1 s,
# heartbeat timeout `bond_timeout` (4 s), formation awaited for half of that.
MANAGER_HEARTBEAT = 0.1
BOND_TIMEOUT = 4.0


class ManagerBond:
    """The lifecycle manager's end of a bond, written from bondcpp's protocol (not from the
    node's ``sievemcl_ros.bond``, which it checks): topic ``bond``, id the node's name, a
    heartbeat every 0.1 s; formed at the node's first ``active`` status, broken when the
    node's heartbeats stop for ``BOND_TIMEOUT`` or it sends ``active = false``."""

    def __init__(self, probe: Probe, node_name: str) -> None:
        self.probe = probe
        self.id = node_name
        self.instance_id = str(uuid.uuid4())
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.heard = Recorder()  # the node's statuses
        self._sub = probe.node.create_subscription(Status, "bond", self._on_status, qos)
        self._pub = probe.node.create_publisher(
            Status, "bond", QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        )
        self.active = True
        self._timer = probe.node.create_timer(MANAGER_HEARTBEAT, self._beat)

    def _on_status(self, msg: Any) -> None:
        if msg.id == self.id and msg.instance_id != self.instance_id:
            self.heard(msg)

    def _beat(self) -> None:
        m = Status(id=self.id, instance_id=self.instance_id, active=self.active)
        m.heartbeat_timeout, m.heartbeat_period = BOND_TIMEOUT, MANAGER_HEARTBEAT
        self._pub.publish(m)

    def formed(self) -> bool:
        return any(m.active for m in self.heard.messages())

    def broken(self) -> str:
        """Why the bond is broken ("" while it holds)."""
        items = list(self.heard.items)
        if any(not m.active for _, m in items):
            return "the node sent active = false"
        if items and time.monotonic() - items[-1][0] > BOND_TIMEOUT:
            return f"no heartbeat from the node for {BOND_TIMEOUT} s"
        return ""

    def heartbeat_rate(self, since: float, until: float) -> float:
        """The node's heartbeats per second over a wall-clock window."""
        n = sum(1 for t, m in self.heard.items if since <= t < until and m.active)
        return n / (until - since)

    def close(self) -> None:
        """The manager drops the bond (bondcpp's destructor breaks it: active = false)."""
        self.active = False
        self._beat()
        self.probe.node.destroy_timer(self._timer)


class Nav2Manager:
    """Drives nodes as nav2's lifecycle manager does (``lifecycle_manager.cpp``'s startup):
    for each node configure, then activate, through ``<node>/change_state``, each checked by
    ``<node>/get_state``; after each activation a bond, which must form within half of
    ``bond_timeout``; while the system is up, a broken bond is a failure."""

    def __init__(self, probe: Probe, node_names: list[str]) -> None:
        self.probe = probe
        self.node_names = node_names
        self.bonds: dict[str, ManagerBond] = {}

    def change_state(self, node: str, transition: int) -> bool:
        req = ChangeState.Request(transition=Transition(id=transition))
        return bool(self.probe.call(ChangeState, f"/{node}/change_state", req).success)

    def state(self, node: str) -> str:
        res = self.probe.call(GetState, f"/{node}/get_state", GetState.Request())
        return str(res.current_state.label)

    def startup(self) -> None:
        for node in self.node_names:
            assert self.change_state(node, Transition.TRANSITION_CONFIGURE), f"configure {node}"
            assert self.state(node) == "inactive"
        for node in self.node_names:
            assert self.change_state(node, Transition.TRANSITION_ACTIVATE), f"activate {node}"
            assert self.state(node) == "active"
            bond = ManagerBond(self.probe, node)
            self.bonds[node] = bond
            wait_for(
                bond.formed,
                BOND_TIMEOUT / 2,
                f"Server {node} was unable to be reached by bond (nav2's startup would abort)",
            )

    def check_bonds(self) -> None:
        for node, bond in self.bonds.items():
            why = bond.broken()
            assert not why, f"CRITICAL FAILURE: SERVER {node} IS DOWN: {why}"

    def deactivate(self, node: str) -> ManagerBond:
        """nav2's deactivation: the transition, then the manager's bond erased."""
        assert self.change_state(node, Transition.TRANSITION_DEACTIVATE), f"deactivate {node}"
        assert self.state(node) == "inactive"
        bond = self.bonds.pop(node)
        bond.close()
        return bond


class RosSession:
    """One test's ROS world: a domain, its processes and the probe."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.domain = next(_domains)
        self.env = dict(os.environ)
        self.env.update(
            ROS_DOMAIN_ID=str(self.domain),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            PYTHONUNBUFFERED="1",
            RCUTILS_LOGGING_BUFFERED_STREAM="0",
        )
        self.procs: list[Proc] = []
        self.probe = Probe(self.domain)

    def start(self, name: str, argv: list[str], env: dict[str, str] | None = None) -> Proc:
        p = Proc(name, argv, {**self.env, **(env or {})}, self.tmp / f"{name}.log")
        self.procs.append(p)
        return p

    def close(self) -> None:
        try:
            self.probe.close()
        finally:
            for p in self.procs:
                p.stop()
                tail = "\n".join(p.log().splitlines()[-60:])
                print(f"--- {p.name} (exit {p.popen.returncode}), last lines:\n{tail}")


def argv_of(spec: Any, executable: Path, params_file: str | None = None) -> list[str]:
    """The command line that launch_ros makes of a ``sievemcl_ros.bringup.NodeSpec``: the
    node's name, its parameter files (``--params-file``) and values (``-p``), its arguments.
    ``params_file`` replaces the spec's first parameter file (the test's own)."""
    argv = [str(executable), "--ros-args", "-r", f"__node:={spec.name}"]
    for p in spec.parameters:
        if isinstance(p, str):
            argv += ["--params-file", params_file or p]
        else:
            for k, v in p.items():
                value = str(v).lower() if isinstance(v, bool) else str(v)
                argv += ["-p", f"{k}:={value}"]
    for a, b in spec.remappings:
        argv += ["-r", f"{a}:={b}"]
    extra = list(spec.arguments)
    if extra[:1] == ["--ros-args"]:
        extra = extra[1:]
    return argv + extra


@pytest.fixture
def ros(tmp_path: Path) -> Iterator[RosSession]:
    """A fresh ROS domain for the test, torn down (processes stopped) even on failure."""
    session = RosSession(tmp_path)
    try:
        yield session
    finally:
        session.close()


@pytest.fixture
def ros_bin() -> Path:
    """The ROS environment's bin folder (``sievemcl-ros`` and its Python)."""
    return BIN
