"""Latency of the ROS node: a scan's arrival to the ``map → odom`` publication.

``make ros-bench`` runs it (inside ``unshare -n``, in ``.venv-ros``). Set-up: the player plays
the paper room (figure-8, 1 m/s, 181-beam scans at 10 Hz, odometry at 50 Hz) in real time;
the node runs 2000 particles (``min_particles = max_particles``, so KLD-sampling does not
change the count), the likelihood field with the default beam selection (the sieve, then
amcl's stride of ``max_beams`` 60 over what it kept), and ``update_min_d`` =
``update_min_a`` = 0 so that every scan is a full filter update (the worst case; with nav2's
gates most scans only republish the transform).

Figures, each over every scan of the run after the first second:

- **node**: the node's own clock, from the scan callback's entry to the return of the
  ``/tf`` publish (``SIEVEMCL_ROS_TIMING`` makes the node record them);
- **end to end**: this process's clock, from its own receipt of the scan to its receipt of the
  node's ``map → odom`` for that scan (adds one DDS hop back);
- **bare update**: ``Localizer.update`` on the same scans in this process, no ROS: the
  baseline, so that the ratio node / bare is the cost of the ROS side;
- **hand-over**: from the scan callback's entry to the update thread's pick-up, and **CPU**:
  the CPU time the node's process (all threads) used from pick-up to publication. On a machine
  whose cores are taken by others, the wall-clock figures above it are mostly waiting for a
  core; the CPU time says what the node itself spends.

Runs without and with a ``particle_cloud`` subscriber (taking the serialised bytes, so that
this process does not spend the time of deserialising 2000 particles), each idle and, with
``--load spin`` or ``both``, with another process spinning on one core (a busy loop pinned to
CPU 0; the node may use every core): issue 25's target is median <= 5 ms and p99 <= 15 ms from
scan to ``map → odom`` in both. The figures are printed side by side with the CPU's name; the
machine may be shared: the load average is printed with them.

The node is the colcon-installed one (``lib/sievemcl_ros/amcl``, through the ament index, as
``ros2 run`` finds it): ``make ros-bench`` sources ``.venv-ros/colcon/install/setup.sh``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
import rclpy.context
from ament_index_python.packages import get_package_prefix
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from nav2_msgs.msg import ParticleCloud
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan as LaserScanMsg
from tf2_msgs.msg import TFMessage

import sievemcl
from sievemcl_ros import node as amcl
from sievemcl_ros import player

PREFIX = Path(get_package_prefix("sievemcl_ros")) / "lib" / "sievemcl_ros"
START = 100.0
TOLERANCE = 0.2  # s
PARTICLES = 2000
BEAMS = 60


def params_file(path: Path, pose: np.ndarray) -> Path:
    x, y, yaw = (float(v) for v in pose)
    path.write_text(
        "amcl:\n  ros__parameters:\n"
        "    use_sim_time: true\n    base_frame_id: base_link\n"
        "    laser_model_type: likelihood_field\n"
        f"    min_particles: {PARTICLES}\n    max_particles: {PARTICLES}\n"
        f"    max_beams: {BEAMS}\n    update_min_d: 0.0\n    update_min_a: 0.0\n"
        "    bond_heartbeat_period: 0.0\n"
        f"    transform_tolerance: {TOLERANCE}\n    save_pose_rate: 0.0\n"
        f"    set_initial_pose: true\n    initial_pose: {{x: {x}, y: {y}, yaw: {yaw}}}\n",
        encoding="utf-8",
    )
    return path


def stats(ms: np.ndarray) -> str:
    return (
        f"median {np.median(ms):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms, "
        f"max {ms.max():.2f} ms (n = {len(ms)})"
    )


def bare_update_ms(log: sievemcl.sim.SimLog, start: int) -> np.ndarray:
    cfg = sievemcl.Config(
        laser_model_type="likelihood_field",
        min_particles=PARTICLES,
        max_particles=PARTICLES,
        max_beams=BEAMS,
        update_min_d=0.0,
        update_min_a=0.0,
    )
    loc = sievemcl.Localizer(log.map, cfg)
    loc.init_pose(log.true_poses[0], np.diag([0.25, 0.25, (math.pi / 12) ** 2]))
    out = []
    for i in range(len(log)):
        scan = log.scan(i)
        t0 = time.perf_counter_ns()
        loc.update(log.odom_poses[i], scan)
        if i >= start:
            out.append((time.perf_counter_ns() - t0) * 1e-6)
    return np.array(out)


def one_run(args: argparse.Namespace, domain: int, cloud: bool, tmp: Path) -> dict[str, np.ndarray]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    pargs = [
        "--world",
        "paper-static",
        "--path",
        "figure8",
        "--seed",
        "1",
        "--duration",
        str(args.duration),
        "--start",
        str(START),
    ]
    log = player.simulate(player.parse_args(pargs))
    timing = tmp / f"timing-{domain}.csv"
    env_node = dict(env, SIEVEMCL_ROS_TIMING=str(timing))
    node_log = open(tmp / f"node-{domain}.log", "wb")  # noqa: SIM115
    node = subprocess.Popen(
        [
            str(args.node),
            "--ros-args",
            "-r",
            "__node:=amcl",
            "--params-file",
            str(params_file(tmp / "params.yaml", log.true_poses[0])),
        ],
        env=env_node,
        stdout=node_log,
        stderr=subprocess.STDOUT,
    )
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain)
    probe = rclpy.create_node("bench", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe)
    scans: dict[int, int] = {}
    tfs: dict[int, int] = {}
    lock = threading.Lock()

    def on_scan(m: LaserScanMsg) -> None:
        t = time.perf_counter_ns()
        with lock:
            scans[amcl.stamp_ns(m.header.stamp)] = t

    def on_tf(m: TFMessage) -> None:
        t = time.perf_counter_ns()
        for tr in m.transforms:
            if tr.child_frame_id == "odom":
                with lock:
                    tfs[amcl.stamp_ns(tr.header.stamp) - int(TOLERANCE * 1e9)] = t

    probe.create_subscription(LaserScanMsg, "/scan", on_scan, qos_profile_sensor_data)
    probe.create_subscription(TFMessage, "/tf", on_tf, amcl.TF_QOS)
    if cloud:
        # Raw: deserialising 2000 particles in this Python process would slow the probe.
        probe.create_subscription(
            ParticleCloud, "/particle_cloud", lambda m: None, qos_profile_sensor_data, raw=True
        )
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    play = None
    try:
        client = probe.create_client(ChangeState, "/amcl/change_state")
        assert client.wait_for_service(timeout_sec=30.0), "the node did not come up"
        for tid in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            f = client.call_async(ChangeState.Request(transition=Transition(id=tid)))
            deadline = time.monotonic() + 20.0
            while not f.done():
                assert time.monotonic() < deadline, "no lifecycle answer"
                time.sleep(0.01)
            assert f.result().success, f"transition {tid} failed"
        play = subprocess.Popen(
            [
                str(PREFIX / "player"),
                *pargs,
                "--wait-for-scan-subscribers",
                "2",
                "--wait-timeout",
                "30",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        play.wait(timeout=args.duration * 3 + 60)
        time.sleep(1.0)
        f = client.call_async(
            ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))
        )
        deadline = time.monotonic() + 20.0
        while not f.done() and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        if play is not None and play.poll() is None:
            play.kill()
        node.send_signal(signal.SIGINT)
        try:
            node.wait(10)
        except subprocess.TimeoutExpired:
            node.kill()
        node_log.close()
        stop.set()
        th.join(5.0)
        ex.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)
    rows = np.loadtxt(timing, delimiter=",", dtype=np.int64, ndmin=2)
    start_ns = int(round(START * 1e9))
    first = rows[:, 0] >= start_ns + 1_000_000_000
    node_ms = (rows[first, 3] - rows[first, 1]) * 1e-6
    wake_ms = (rows[first, 2] - rows[first, 1]) * 1e-6
    cpu_ms = rows[first, 5] * 1e-6
    e2e = [(tfs[s] - scans[s]) * 1e-6 for s in rows[first, 0].tolist() if s in tfs and s in scans]
    return {
        "node": node_ms,
        "wake": wake_ms,
        "cpu": cpu_ms,
        "e2e": np.array(e2e),
        "updated": rows[first, 4],
        "log": log,
    }


def spinner() -> subprocess.Popen[bytes]:
    """Another process spinning on one core: a busy loop pinned to CPU 0."""
    code = "import os\nos.sched_setaffinity(0, {0})\nwhile True:\n    pass\n"
    return subprocess.Popen([sys.executable, "-c", code])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run")
    p.add_argument(
        "--node",
        type=Path,
        default=PREFIX / "amcl",
        help="the node's executable (default: the colcon-installed amcl), to compare builds",
    )
    p.add_argument("--cloud", choices=("off", "on", "both"), default="both")
    p.add_argument(
        "--load",
        choices=("none", "spin", "both"),
        default="both",
        help="idle, with another process spinning on one core, or both (default)",
    )
    args = p.parse_args()
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in open("/proc/cpuinfo")
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    print(f"# ROS node latency, {time.strftime('%Y-%m-%d %H:%M')} UTC")
    print(
        f"machine: {os.cpu_count()} cores, {cpu}; Python {platform.python_version()}, "
        f"sievemcl {sievemcl.__version__}"
    )
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(
        f"set-up: {PARTICLES} particles, likelihood_field, the default beams (the sieve, then "
        f"amcl's stride of max_beams {BEAMS}, of 181), every "
        f"scan updated, 10 Hz, {args.duration:g} s per run; node {args.node}"
    )
    loads = {"none": [False], "spin": [True], "both": [False, True]}[args.load]
    results = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        domain = 61
        for loaded in loads:
            spin = spinner() if loaded else None
            try:
                for cloud in {"off": [False], "on": [True], "both": [False, True]}[args.cloud]:
                    results[loaded, cloud] = one_run(args, domain, cloud, tmp)
                    domain += 1
            finally:
                if spin is not None:
                    spin.kill()
                    spin.wait()
        bare = bare_update_ms(next(iter(results.values()))["log"], 10)
    print(
        "\n| load | particle_cloud | node median | node p99 | node max | end-to-end median "
        "| end-to-end p99 | node CPU median | node CPU p99 | updates | node / bare |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ok = True
    for (loaded, cloud), r in results.items():
        node, e2e, cpu = r["node"], r["e2e"], r["cpu"]
        median, p99 = float(np.median(node)), float(np.percentile(node, 99))
        ok &= median <= 5.0 and p99 <= 15.0
        print(
            f"| {'one core spinning' if loaded else 'idle'} | "
            f"{'subscribed' if cloud else 'none'} | {median:.2f} ms | {p99:.2f} ms | "
            f"{node.max():.2f} ms | {np.median(e2e):.2f} ms | {np.percentile(e2e, 99):.2f} ms | "
            f"{np.median(cpu):.2f} ms | {np.percentile(cpu, 99):.2f} ms | "
            f"{int(r['updated'].sum())}/{len(r['updated'])} | "
            f"{median / np.median(bare):.2f} |"
        )
    for (loaded, cloud), r in results.items():
        label = f"{'one core spinning' if loaded else 'idle'}, cloud {'on' if cloud else 'off'}"
        print(f"- {label}: hand-over to the update thread {stats(r['wake'])}")
    print(f"\nbare Localizer.update, same scans, no ROS: {stats(bare)}")
    print(
        "target (issue 25: median <= 5 ms, p99 <= 15 ms, scan -> map->odom in the node): "
        + ("met in every run" if ok else "NOT met in every run")
    )
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
