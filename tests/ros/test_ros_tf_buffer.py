"""The transform buffer (sievemcl_ros.tf_buffer), without ROS.

Cross-checks: chains against sievemcl.se2's planar composition and against 4×4 homogeneous
matrices built here with numpy (an independent implementation of the same maths).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from sievemcl import se2
from sievemcl_ros.tf_buffer import (
    ConnectivityError,
    ExtrapolationError,
    Transform,
    TransformBuffer,
    UnknownFrameError,
    slerp,
)

S = 1_000_000_000  # ns per s


def planar(
    buf: TransformBuffer,
    parent: str,
    child: str,
    t: int,
    x: float,
    y: float,
    yaw: float,
    static: bool = False,
) -> None:
    tf = Transform.from_pose2(x, y, yaw)
    buf.set_transform(parent, child, t, tf.translation, tf.rotation, static=static)


def matrix(tf: Transform) -> np.ndarray:
    x, y, z, w = tf.rotation
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = tf.translation
    return m


def random_transform(rng: np.random.Generator) -> Transform:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return Transform(tuple(rng.uniform(-3, 3, size=3)), tuple(q))  # type: ignore[arg-type]


def test_interpolation_is_linear_in_translation_and_slerp_in_rotation() -> None:
    buf = TransformBuffer()
    planar(buf, "odom", "base", 10 * S, 0.0, 0.0, 0.0)
    planar(buf, "odom", "base", 12 * S, 2.0, -4.0, 1.0)
    for w in (0.0, 0.25, 0.5, 0.9, 1.0):
        x, y, yaw = buf.lookup("odom", "base", 10 * S + int(w * 2 * S)).pose2()
        # A rotation about one axis: slerp turns the angle linearly.
        assert (x, y) == pytest.approx((2.0 * w, -4.0 * w), abs=1e-12)
        assert yaw == pytest.approx(1.0 * w, abs=1e-12)


def test_a_sample_time_gives_the_sample_exactly() -> None:
    buf = TransformBuffer()
    planar(buf, "odom", "base", 1 * S, 0.1, 0.2, 0.3)
    planar(buf, "odom", "base", 2 * S, 0.7, 0.9, -2.0)
    want = Transform.from_pose2(0.7, 0.9, -2.0)
    assert buf.lookup("odom", "base", 2 * S) == want


def test_slerp_takes_the_shorter_arc_and_keeps_unit_norm() -> None:
    a = Transform.from_pose2(0, 0, math.pi - 0.1).rotation
    b = Transform.from_pose2(0, 0, -math.pi + 0.1).rotation  # 0.2 rad away across ±π
    mid = Transform(rotation=slerp(a, b, 0.5))
    assert abs(abs(mid.yaw) - math.pi) < 1e-12
    assert sum(v * v for v in mid.rotation) == pytest.approx(1.0, abs=1e-12)


def test_planar_chains_agree_with_se2() -> None:
    buf = TransformBuffer()
    map_odom, odom_base = (1.0, -2.0, 0.4), (3.0, 1.5, -2.9)
    base_laser, base_camera = (0.2, 0.05, math.pi), (-0.1, 0.3, 0.7)
    planar(buf, "map", "odom", 5 * S, *map_odom)
    planar(buf, "odom", "base_link", 5 * S, *odom_base)
    planar(buf, "base_link", "laser", 0, *base_laser, static=True)
    planar(buf, "/base_link", "/camera", 0, *base_camera, static=True)  # ROS 1 style names
    map_laser = se2.compose(se2.compose(map_odom, odom_base), base_laser)
    assert buf.lookup("map", "laser", 5 * S).pose2() == pytest.approx(tuple(map_laser), abs=1e-12)
    laser_map = se2.inverse(map_laser)
    assert buf.lookup("laser", "map", 5 * S).pose2() == pytest.approx(tuple(laser_map), abs=1e-12)
    # Siblings: through their common parent.
    laser_camera = se2.compose(se2.inverse(base_laser), base_camera)
    got = buf.lookup("laser", "camera", 5 * S).pose2()
    assert got == pytest.approx(tuple(laser_camera), abs=1e-12)
    assert buf.lookup("base_link", "base_link").pose2() == (0.0, 0.0, 0.0)


def test_3d_chains_agree_with_homogeneous_matrices() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        a, b, c = (random_transform(rng) for _ in range(3))
        buf = TransformBuffer()
        for parent, child, tf in (("w", "a", a), ("a", "b", b), ("w", "c", c)):
            buf.set_transform(parent, child, 3 * S, tf.translation, tf.rotation)
        want = np.linalg.inv(matrix(c)) @ matrix(a) @ matrix(b)  # c_from_b
        got = matrix(buf.lookup("c", "b", 3 * S))
        assert np.allclose(got, want, atol=1e-12)
        p = tuple(rng.normal(size=3))
        assert np.allclose(buf.lookup("c", "b", 3 * S).apply(p), (want @ [*p, 1.0])[:3])


def test_extrapolation_is_an_error_saying_which_way_and_when() -> None:
    buf = TransformBuffer()
    planar(buf, "odom", "base", 10 * S, 0, 0, 0)
    planar(buf, "odom", "base", 11 * S, 1, 0, 0)
    with pytest.raises(ExtrapolationError, match="into the future") as e:
        buf.lookup("odom", "base", 11 * S + 1)
    assert e.value.future and e.value.requested_ns == 11 * S + 1 and e.value.data_ns == 11 * S
    assert (e.value.parent, e.value.child) == ("odom", "base")
    with pytest.raises(ExtrapolationError, match="into the past") as e:
        buf.lookup("base", "odom", 10 * S - 1)
    assert not e.value.future and e.value.data_ns == 10 * S


def test_one_sample_holds_only_at_its_time() -> None:
    buf = TransformBuffer()
    planar(buf, "odom", "base", 10 * S, 1, 2, 3)
    assert buf.lookup("odom", "base", 10 * S).pose2()[0] == pytest.approx(1.0)
    with pytest.raises(ExtrapolationError):
        buf.lookup("odom", "base", 10 * S + 1)
    assert buf.can_transform("odom", "base", 0)


def test_time_zero_is_the_latest_common_time_of_the_chain() -> None:
    buf = TransformBuffer()
    for t in (1, 2, 3, 4, 5):
        planar(buf, "map", "odom", t * S, float(t), 0, 0)
    for t in (1, 2, 3, 4, 5, 6, 7):
        planar(buf, "odom", "base", t * S, 0, float(t), 0)
    planar(buf, "base", "laser", 0, 0.1, 0, 0, static=True)
    tf, t = buf.lookup_stamped("map", "laser", 0)
    assert t == 5 * S
    assert tf.pose2() == pytest.approx((5.1, 5.0, 0.0))
    assert buf.lookup_stamped("base", "laser", 0)[1] == 0  # static only


def test_earliest_is_the_latest_oldest_sample_of_the_chain() -> None:
    buf = TransformBuffer(cache_time=3.0)
    for t in (2, 3, 4):
        planar(buf, "map", "odom", t * S, float(t), 0, 0)
    for t in range(1, 8):
        planar(buf, "odom", "base", t * S, 0, float(t), 0)
    planar(buf, "base", "laser", 0, 0.1, 0, 0, static=True)
    assert buf.earliest("odom", "base") == 4 * S  # 1-3 s left the 3 s cache
    assert buf.earliest("map", "laser") == 4 * S
    assert buf.earliest("laser", "map") == 4 * S
    assert buf.earliest("base", "laser") == 0  # static only
    assert buf.lookup("map", "laser", buf.earliest("map", "laser")).pose2()[0] == 4.1
    with pytest.raises(UnknownFrameError):
        buf.earliest("map", "nowhere")


def test_unknown_frames_and_separate_trees() -> None:
    buf = TransformBuffer()
    planar(buf, "map", "odom", S, 0, 0, 0)
    planar(buf, "world", "sensor", S, 0, 0, 0)
    with pytest.raises(UnknownFrameError, match='"nowhere"'):
        buf.lookup("map", "nowhere", S)
    with pytest.raises(ConnectivityError):
        buf.lookup("map", "sensor", S)


def test_old_samples_leave_the_cache() -> None:
    buf = TransformBuffer(cache_time=2.0)
    for t in range(10):
        planar(buf, "odom", "base", t * S, float(t), 0, 0)
    assert buf.lookup("odom", "base", 7 * S).pose2()[0] == pytest.approx(7.0)
    with pytest.raises(ExtrapolationError, match="past"):
        buf.lookup("odom", "base", 6 * S)


def test_out_of_order_samples_are_sorted_and_a_repeated_stamp_replaces() -> None:
    buf = TransformBuffer()
    planar(buf, "odom", "base", 3 * S, 3, 0, 0)
    planar(buf, "odom", "base", 1 * S, 1, 0, 0)
    planar(buf, "odom", "base", 2 * S, 9, 0, 0)
    planar(buf, "odom", "base", 2 * S, 2, 0, 0)
    xs = [buf.lookup("odom", "base", t).pose2()[0] for t in (S, S + S // 2, 2 * S, 3 * S)]
    assert xs == pytest.approx([1.0, 1.5, 2.0, 3.0])


def test_time_travel_gives_the_motion_between_two_stamps() -> None:
    buf = TransformBuffer()
    then, now = (1.0, 2.0, 0.3), (2.5, 2.2, 1.1)
    planar(buf, "odom", "base", 4 * S, *then)
    planar(buf, "odom", "base", 6 * S, *now)
    # base at 4 s from base at the latest time, through odom (nav2's handleInitialPose).
    moved = buf.lookup_full("base", 4 * S, "base", 0, "odom").pose2()
    assert moved == pytest.approx(tuple(se2.between(then, now)), abs=1e-12)


def test_wait_for_returns_when_the_data_arrives_and_times_out_otherwise() -> None:
    buf = TransformBuffer()
    planar(buf, "odom", "base", 1 * S, 0, 0, 0)

    def later() -> None:
        time.sleep(0.1)
        planar(buf, "odom", "base", 2 * S, 1, 0, 0)

    th = threading.Thread(target=later)
    th.start()
    t0 = time.monotonic()
    got = buf.wait_for("odom", "base", 2 * S, timeout=5.0)
    th.join()
    assert got.pose2()[0] == pytest.approx(1.0)
    assert time.monotonic() - t0 < 4.0
    t0 = time.monotonic()
    with pytest.raises(ExtrapolationError):
        buf.wait_for("odom", "base", 3 * S, timeout=0.2)
    assert 0.15 < time.monotonic() - t0 < 3.0
    with pytest.raises(ExtrapolationError):  # the past is not waited for
        buf.wait_for("odom", "base", 0 * S + 1, timeout=10.0)


def test_bad_transforms_are_refused() -> None:
    buf = TransformBuffer()
    with pytest.raises(ValueError, match="not finite"):
        buf.set_transform("a", "b", 0, (math.nan, 0, 0), (0, 0, 0, 1))
    with pytest.raises(ValueError, match="quaternion"):
        buf.set_transform("a", "b", 0, (0, 0, 0), (0, 0, 0, 0))
    with pytest.raises(ValueError, match="own parent"):
        buf.set_transform("a", "/a", 0, (0, 0, 0), (0, 0, 0, 1))
    with pytest.raises(ValueError, match="cache_time"):
        TransformBuffer(cache_time=0.0)
    # A quaternion off unit norm is normalised.
    buf.set_transform("a", "b", 0, (0, 0, 0), (0, 0, 0, 2.0))
    assert buf.lookup("a", "b", 0).rotation == (0.0, 0.0, 0.0, 1.0)
