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


@pytest.fixture
def sim(ros_env: dict[str, str]) -> Iterator[subprocess.Popen[bytes]]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "sim", "--ros-args",
         "-p", "real_time_factor:=4.0", "-p", "initial_pose:=3.0,2.0,0.0",
         "-p", "physics_rate:=20.0"], env=ros_env)
    try:
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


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
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
