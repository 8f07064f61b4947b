"""The tracker node over real DDS: images in, bearings out with the image's stamp."""

from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

pytestmark = pytest.mark.ros

DEG = math.pi / 180


@pytest.fixture(scope="module")
def lab_frame():
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world
    from anglenav_ros.vision.camera import CylindricalCamera

    renderer = Renderer(load_lab_world(), CylindricalCamera(1024, 256), seed=2)
    return renderer.render(6.0, 1.2, 1.4)


class Harness:
    """The node under test, a peer node publishing images and collecting bearings."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import CompressedImage, Image, JointState

        from anglenav_ros.nodes.tracker_node import TrackerNode

        self.node = TrackerNode(context=context)
        self.peer = rclpy.create_node("tracker_test_peer", context=context)
        self.raw = self.peer.create_publisher(Image, "image", qos_profile_sensor_data)
        self.compressed = self.peer.create_publisher(CompressedImage, "image/compressed",
                                                     qos_profile_sensor_data)
        self.received: list[JointState] = []
        self.debug: list[Image] = []
        self.peer.create_subscription(JointState, "bearings", self.received.append, 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.peer)
        self.spin_until(lambda: self.raw.get_subscription_count() > 0
                        and self.compressed.get_subscription_count() > 0)

    def spin_until(self, done, timeout: float = 5.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def publish_until(self, publisher, msgs, done, timeout: float = 8.0) -> bool:
        """Publish ``msgs`` (again every 0.5 s: sensor-data QoS is best effort) until done."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for msg in msgs:
                publisher.publish(msg)
            if self.spin_until(done, timeout=0.5):
                return True
        return done()

    def image_msg(self, image: np.ndarray, sec: int, nanosec: int, encoding: str = "bgr8"):
        from sensor_msgs.msg import Image

        msg = Image(height=image.shape[0], width=image.shape[1], encoding=encoding,
                    step=image.shape[1] * (image.shape[2] if image.ndim == 3 else 1),
                    data=image.tobytes())
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = "camera"
        return msg

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    yield h
    h.close()


def _check_bearings(msg, truth) -> None:
    assert list(msg.name) == ["L1", "L2", "L3"]
    assert len(msg.velocity) == len(msg.name)  # velocity = apparent width, one per landmark
    for name, position, effort, width in zip(msg.name, msg.position, msg.effort,
                                             msg.velocity):
        assert abs(math.remainder(position - truth[name].bearing, 2 * math.pi)) < 0.1 * DEG
        assert 0.0 <= effort <= 1.0
        assert width == pytest.approx(2.0 * truth[name].angular_radius, rel=0.15)


def test_raw_and_compressed_images_give_stamped_bearings(harness, lab_frame) -> None:
    from sensor_msgs.msg import CompressedImage

    first = harness.image_msg(lab_frame.image, 1700000000, 123456789)
    assert harness.publish_until(harness.raw, [first], lambda: len(harness.received) >= 1)
    msg = harness.received[0]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1700000000, 123456789)
    assert msg.header.frame_id == "camera"
    _check_bearings(msg, lab_frame.truth)
    rgb = cv2.cvtColor(lab_frame.image, cv2.COLOR_BGR2RGB)
    harness.received.clear()
    second = harness.image_msg(rgb, 1700000000, 223456789, encoding="rgb8")
    assert harness.publish_until(harness.raw, [second], lambda: len(harness.received) >= 1)
    assert harness.received[-1].header.stamp.nanosec == 223456789
    _check_bearings(harness.received[-1], lab_frame.truth)
    ok, jpeg = cv2.imencode(".jpg", lab_frame.image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    compressed = CompressedImage(format="jpeg", data=jpeg.tobytes())
    compressed.header.stamp.sec, compressed.header.stamp.nanosec = 1700000001, 5
    harness.received.clear()
    assert harness.publish_until(harness.compressed, [compressed],
                                 lambda: len(harness.received) >= 1)
    msg = harness.received[-1]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1700000001, 5)
    _check_bearings(msg, lab_frame.truth)


def test_bad_frames_are_dropped_and_the_node_keeps_going(harness, lab_frame) -> None:
    from sensor_msgs.msg import CompressedImage

    image = lab_frame.image
    bad = harness.image_msg(image, 1, 0, encoding="yuv422")  # unknown encoding
    short = harness.image_msg(image, 2, 0)
    short.data = short.data[:1000]  # fewer bytes than step * height
    small = harness.image_msg(np.ascontiguousarray(image[::2, ::2]), 3, 0)  # wrong size
    ok, jpeg = cv2.imencode(".jpg", image)
    corrupt = CompressedImage(format="jpeg", data=jpeg.tobytes()[: len(jpeg) // 2])
    garbage = CompressedImage(format="png", data=b"\x00\x01 not an image")
    problems: list[str] = []
    drop = harness.node._drop
    harness.node._drop = lambda problem: (problems.append(problem), drop(problem))
    reasons = ("unsupported image encoding 'yuv422'", "needs 786432", "expects 1024x256",
               "('jpeg', ", "neither JPEG nor PNG")

    def all_seen() -> bool:
        text = "\n".join(problems)
        return all(reason in text for reason in reasons)

    harness.publish_until(harness.raw, [bad, short, small], lambda: False, timeout=1.0)
    assert harness.publish_until(harness.compressed, [corrupt, garbage], all_seen), problems
    assert harness.received == []
    assert harness.node._dropped == len(problems) >= 5
    good = harness.image_msg(image, 4, 0)
    assert harness.publish_until(harness.raw, [good], lambda: len(harness.received) >= 1)
    _check_bearings(harness.received[0], lab_frame.truth)


def test_debug_image_only_while_subscribed(harness, lab_frame) -> None:
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    first = harness.image_msg(lab_frame.image, 5, 0)
    assert harness.publish_until(harness.raw, [first], lambda: len(harness.received) >= 1)
    assert harness.node._debug.get_subscription_count() == 0  # nothing drawn so far
    debug: list[Image] = []
    harness.peer.create_subscription(Image, "debug_image", debug.append,
                                     qos_profile_sensor_data)
    assert harness.spin_until(lambda: harness.node._debug.get_subscription_count() > 0)
    second = harness.image_msg(lab_frame.image, 6, 0)
    assert harness.publish_until(harness.raw, [second], lambda: len(debug) >= 1)
    assert (debug[0].width, debug[0].height, debug[0].encoding) == (1024, 256, "bgr8")
    assert debug[0].header.stamp.sec == 6


def test_parameters_are_validated(harness) -> None:
    from rclpy.parameter import Parameter

    node = harness.node
    results = node.set_parameters([Parameter("camera.direction", value=2)])
    assert not results[0].successful
    results = node.set_parameters([Parameter("landmarks.L1.covariance",
                                             value=[1e-3, 2e-3, 1e-3])])
    assert not results[0].successful and "positive definite" in results[0].reason
    results = node.set_parameters([Parameter("landmark_ids", value=["L1", "L7"])])
    assert not results[0].successful and "L7" in results[0].reason
    results = node.set_parameters([Parameter("camera.model", value="fisheye")])
    assert not results[0].successful
    results = node.set_parameters([Parameter("tracking.gate_margin", value=0.1)])
    assert results[0].successful
    results = node.set_parameters([Parameter("marker_length", value=-1.0)])
    assert not results[0].successful  # outside the descriptor's range
    results = node.set_parameters([Parameter("diagnostic_period", value=5.0)])
    assert not results[0].successful  # read-only
    descriptor = node.describe_parameter("camera.width")
    assert "width" in descriptor.description and descriptor.integer_range


def test_node_process_with_params_file_and_remap(ros_env, lab_frame, tmp_path) -> None:
    """``python -m anglenav_ros tracker --ros-args --params-file config/tracker.yaml``."""
    import subprocess
    import sys

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image, JointState

    from anglenav_ros.vision.tracker import default_config_path

    process = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "tracker", "--ros-args", "--params-file",
         str(default_config_path()), "-r", "image:=/cam/image", "-r", "__ns:=/robot"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = Context()
    rclpy.init(context=context)
    try:
        peer = rclpy.create_node("tracker_process_peer", context=context)
        publisher = peer.create_publisher(Image, "/cam/image", qos_profile_sensor_data)
        received: list[JointState] = []
        peer.create_subscription(JointState, "/robot/bearings", received.append, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(peer)
        image = lab_frame.image
        msg = Image(height=256, width=1024, encoding="bgr8", step=3072, data=image.tobytes())
        msg.header.stamp.sec = 42
        end = time.monotonic() + 15.0
        while not received and time.monotonic() < end and process.poll() is None:
            if publisher.get_subscription_count() > 0:
                publisher.publish(msg)
            executor.spin_once(timeout_sec=0.2)
        assert received, "no bearings from the node process"
        assert received[0].header.stamp.sec == 42
        assert list(received[0].name) == ["L1", "L2", "L3"]
        executor.shutdown()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        process.terminate()
        output = process.communicate(timeout=10)[0]
    assert "Traceback" not in output, output


def test_markers_and_diagnostics(harness, lab_frame) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from visualization_msgs.msg import Marker, MarkerArray

    markers: list[MarkerArray] = []
    diagnostics: list[DiagnosticArray] = []
    harness.peer.create_subscription(MarkerArray, "markers", markers.append, 10)
    harness.peer.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    frame = harness.image_msg(lab_frame.image, 7, 0)
    assert harness.publish_until(harness.raw, [frame], lambda: len(markers) >= 1)
    arrows = markers[-1].markers
    assert [m.action for m in arrows] == [Marker.ADD] * 3
    for marker, ident in zip(arrows, ("L1", "L2", "L3")):
        end = marker.points[1]
        bearing = math.atan2(end.y, end.x)
        assert abs(math.remainder(bearing - lab_frame.truth[ident].bearing, 2 * math.pi)) \
            < 0.1 * DEG
        assert marker.header.frame_id == "base_link" and marker.header.stamp.sec == 7
    assert harness.publish_until(harness.raw, [frame], lambda: any(
        s.values and dict((v.key, v.value) for v in s.values).get("visible_landmarks")
        == "L1,L2,L3" for d in diagnostics for s in d.status), timeout=6.0)
    status = diagnostics[-1].status[0]
    values = {v.key: v.value for v in status.values}
    assert status.name == "anglenav_ros: tracker"
    assert float(values["rate_hz"]) >= 0.0 and int(values["frames"]) >= 1
