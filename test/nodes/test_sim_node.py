"""The sim node over real DDS: /clock faster than real time, odom, images, teleport, watchdog."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

pytestmark = pytest.mark.ros


def _stop(proc: subprocess.Popen[Any]) -> None:
    """Terminate a node process, killing it if it does not exit within 10 s."""
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


@pytest.fixture
def sim(ros_env: dict[str, str]) -> Iterator[subprocess.Popen[bytes]]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "sim", "--ros-args",
         "-p", "real_time_factor:=4.0", "-p", "initial_pose:=3.0,2.0,0.0",
         "-p", "physics_rate:=20.0"], env=ros_env)
    try:
        yield proc
    finally:
        _stop(proc)


def test_sim_node_topics_teleport_and_watchdog(ros_context: Any, sim: Any) -> None:
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image, JointState

    node = Node("sim_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got: dict[str, Any] = {"odom": None, "clock": None, "image": None, "truth": None}
    node.create_subscription(Odometry, "odom", lambda m: got.__setitem__("odom", m), 10)
    node.create_subscription(Clock, "/clock", lambda m: got.__setitem__("clock", m), 10)
    node.create_subscription(Image, "image", lambda m: got.__setitem__("image", m),
                             qos_profile_sensor_data)
    node.create_subscription(JointState, "truth_bearings",
                             lambda m: got.__setitem__("truth", m), 10)
    cmd = node.create_publisher(Twist, "cmd_vel", 10)
    set_params = node.create_client(SetParameters, "sim/set_parameters")

    def spin_until(done: Callable[[], bool], timeout: float, what: str,
                   drive: float | None = None) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            assert sim.poll() is None, "sim node died"
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            if drive is not None:
                twist = Twist()
                twist.linear.x = drive
                cmd.publish(twist)
            executor.spin_once(timeout_sec=0.02)

    def sim_time() -> float:
        c = got["clock"].clock
        return c.sec + 1e-9 * c.nanosec

    def xy() -> tuple[float, float]:
        p = got["odom"].pose.pose.position
        return p.x, p.y

    def teleport(value: str) -> Any:
        request = SetParameters.Request(parameters=[Parameter(
            name="teleport", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                  string_value=value))])
        spin_until(set_params.service_is_ready, 10.0, "sim/set_parameters")
        future = set_params.call_async(request)
        spin_until(future.done, 5.0, "set_parameters response")
        return future.result().results[0]

    try:
        spin_until(lambda: None not in (got["odom"], got["clock"], got["image"],
                                        got["truth"]), 20.0, "sim topics")
        image = got["image"]
        assert (image.width, image.height, image.encoding) == (1024, 256, "bgr8")
        assert sorted(got["truth"].name) == ["L1", "L2", "L3"]
        assert xy() == pytest.approx((3.0, 2.0), abs=1e-6)
        # simulated time runs faster than the wall clock
        wall0, sim0 = time.monotonic(), sim_time()
        spin_until(lambda: time.monotonic() - wall0 > 2.0, 5.0, "2 s")
        assert (sim_time() - sim0) / (time.monotonic() - wall0) > 1.5
        # driving forward at a commanded 1 m/s: the B21R limit of 0.30 m/s holds
        t0, x0 = sim_time(), xy()[0]
        spin_until(lambda: sim_time() - t0 > 3.0, 10.0, "3 s sim of driving", drive=1.0)
        t1, x1 = sim_time(), xy()[0]
        assert 0.1 < x1 - x0 <= 0.30 * (t1 - t0) + 0.02
        # no more commands: the watchdog stops the base within cmd_timeout + ramp
        t2 = sim_time()
        spin_until(lambda: sim_time() - t2 > 2.5, 10.0, "2.5 s sim idle")
        assert abs(got["odom"].twist.twist.linear.x) < 1e-9
        # teleport by parameter: goal names and x,y,yaw; bad values refused with a reason
        assert teleport("B").successful
        spin_until(lambda: math.dist(xy(), (10.0, 2.0)) < 1e-6, 5.0, "odom at B")
        assert teleport("4.5,6.5,1.0").successful
        spin_until(lambda: math.dist(xy(), (4.5, 6.5)) < 1e-6, 5.0, "odom at 4.5,6.5")
        refused = teleport("nowhere")
        assert not refused.successful and "teleport" in refused.reason
    finally:
        executor.shutdown()
        node.destroy_node()


def test_sim_node_catadioptric_ring_image(ros_context: Any, ros_env: dict[str, str]) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    proc = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "sim", "--ros-args",
         "-p", "camera_model:=catadioptric", "-p", "ring_size:=256"], env=ros_env)
    node = Node("ring_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got: list[Any] = []
    node.create_subscription(Image, "image", got.append, qos_profile_sensor_data)
    try:
        deadline = time.monotonic() + 20.0
        while not got:
            assert proc.poll() is None, "sim node died"
            assert time.monotonic() < deadline, "no ring image"
            executor.spin_once(timeout_sec=0.05)
        assert (got[0].width, got[0].height) == (256, 256)
        corner = bytes(got[0].data)[:3]
        assert corner == b"\x00\x00\x00"  # outside the mirror ring
    finally:
        executor.shutdown()
        node.destroy_node()
        _stop(proc)


def test_sim_node_scan_shows_walls_and_landmarks(ros_context: Any,
                                                 ros_env: dict[str, str]) -> None:
    """The scan is World.ranges from the pose: L3 0.85 m ahead, the south wall 2 m behind."""
    import numpy as np
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    from anglenav_ros.sim.world import load_lab_world

    proc = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "sim", "--ros-args",
         "-p", "real_time_factor:=4.0", "-p", "initial_pose:=6.0,2.0,1.5708",
         "-p", "physics_rate:=20.0", "-p", "width:=256", "-p", "height:=64"], env=ros_env)
    node = Node("scan_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    scans: list[Any] = []
    odoms: list[Any] = []
    node.create_subscription(LaserScan, "scan", scans.append, qos_profile_sensor_data)
    node.create_subscription(Odometry, "odom", odoms.append, 10)
    set_params = node.create_client(SetParameters, "sim/set_parameters")

    def spin_until(done: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            assert proc.poll() is None, "sim node died"
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            executor.spin_once(timeout_sec=0.02)

    def stamp(msg: Any) -> tuple[int, int]:
        return msg.header.stamp.sec, msg.header.stamp.nanosec

    try:
        spin_until(lambda: len(scans) >= 3 and len(odoms) >= 3, 20.0, "scan and odom")
        odom_at = {stamp(o): o for o in odoms}
        scan = next(s for s in scans if stamp(s) in odom_at)  # same stamp as the frame
        assert scan.header.frame_id == "base_link"
        assert len(scan.ranges) == 24 and scan.range_max == pytest.approx(3.0)
        assert scan.angle_min == pytest.approx(-math.pi)
        assert scan.angle_increment == pytest.approx(2 * math.pi / 24)
        pose = odom_at[stamp(scan)].pose.pose
        yaw = 2.0 * math.atan2(pose.orientation.z, pose.orientation.w)
        angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
        expected = load_lab_world().ranges(pose.position.x, pose.position.y, yaw, angles,
                                           3.0)
        ranges = np.array(scan.ranges)
        np.testing.assert_array_equal(np.isinf(ranges), np.isinf(expected))
        finite = np.isfinite(expected)
        np.testing.assert_allclose(ranges[finite], expected[finite], atol=1e-5)
        assert ranges[12] == pytest.approx(0.85, abs=1e-5)  # ahead: L3 at 1 m, r 0.15 m
        assert ranges[0] == pytest.approx(2.0, abs=1e-5)  # behind: the wall y = 0
        # scan_beams 0: no more scans
        request = SetParameters.Request(parameters=[Parameter(
            name="scan_beams", value=ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                    integer_value=0))])
        spin_until(set_params.service_is_ready, 10.0, "sim/set_parameters")
        future = set_params.call_async(request)
        spin_until(future.done, 5.0, "set_parameters response")
        assert future.result().results[0].successful
        executor.spin_once(timeout_sec=0.3)
        scans.clear()
        n = len(odoms)
        spin_until(lambda: len(odoms) >= n + 5, 10.0, "more frames")
        assert scans == []
    finally:
        executor.shutdown()
        node.destroy_node()
        _stop(proc)


def test_every_raw_frame_reaches_a_subscriber(ros_context: Any,
                                              ros_env: dict[str, str]) -> None:
    """Every 1024x256 bgr8 frame (786 KB) at 10 Hz arrives.

    The tests' environment and the sim select the packaged Fast DDS profile; without it
    most are lost (rmw_fastrtps's 512 KB shared-memory segment; ``bench delivery``
    measures both).
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image, JointState

    from anglenav_ros.common.dds_profile import PROFILE_VARS

    assert ros_env.get(PROFILE_VARS[0], "").endswith("fastdds_large_images.xml")
    proc = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "sim", "--ros-args",
         "-p", "real_time_factor:=1.0", "-p", "physics_rate:=20.0", "-p", "scan_beams:=0"],
        env=ros_env)
    node = Node("sim_delivery_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    images: list[int] = []
    truths: list[int] = []

    def stamp_ns(msg: Any) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    node.create_subscription(Image, "image", lambda m: images.append(stamp_ns(m)),
                             qos_profile_sensor_data)
    node.create_subscription(JointState, "truth_bearings",
                             lambda m: truths.append(stamp_ns(m)), 50)
    try:
        deadline = time.monotonic() + 20.0
        while not (images or len(truths) > 10):
            assert proc.poll() is None and time.monotonic() < deadline, "no sim frames"
            executor.spin_once(timeout_sec=0.05)
        start = time.monotonic()
        while time.monotonic() - start < 4.0:
            executor.spin_once(timeout_sec=0.05)
        window = [t for t in truths[1:-1] if t >= (images[0] if images else 0)]
        received = set(images)
        delivered = sum(t in received for t in window) / max(len(window), 1)
        assert len(window) >= 20
        assert delivered == 1.0, f"{delivered:.0%} of {len(window)} frames arrived"
    finally:
        executor.shutdown()
        node.destroy_node()
        _stop(proc)
