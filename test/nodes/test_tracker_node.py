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

    def __init__(self, context, transport: str = "raw", wait: bool = True,
                 **node_kwargs) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import CompressedImage, Image, JointState

        from anglenav_ros.nodes.tracker_node import TrackerNode

        overrides = [Parameter("transport", value=transport),
                     *node_kwargs.pop("parameter_overrides", [])]
        self.node = TrackerNode(context=context, parameter_overrides=overrides, **node_kwargs)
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
        chosen = self.raw if transport == "raw" else self.compressed
        if wait:
            assert self.spin_until(lambda: chosen.get_subscription_count() > 0)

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


@pytest.fixture
def compressed_harness(ros_context):
    h = Harness(ros_context, transport="compressed")
    yield h
    h.close()


def _jpeg_msg(image, sec: int, nanosec: int = 0, quality: int = 90):
    from sensor_msgs.msg import CompressedImage

    ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    msg = CompressedImage(format="jpeg", data=jpeg.tobytes())
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = "camera"
    return msg


def test_raw_images_give_stamped_bearings_in_the_base_frame(harness, lab_frame) -> None:
    first = harness.image_msg(lab_frame.image, 1700000000, 123456789)
    assert harness.publish_until(harness.raw, [first], lambda: len(harness.received) >= 1)
    msg = harness.received[0]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1700000000, 123456789)
    assert msg.header.frame_id == "base_link"  # values are base-frame bearings
    _check_bearings(msg, lab_frame.truth)
    rgb = cv2.cvtColor(lab_frame.image, cv2.COLOR_BGR2RGB)
    harness.received.clear()
    second = harness.image_msg(rgb, 1700000000, 223456789, encoding="rgb8")
    assert harness.publish_until(harness.raw, [second], lambda: len(harness.received) >= 1)
    assert harness.received[-1].header.stamp.nanosec == 223456789
    _check_bearings(harness.received[-1], lab_frame.truth)


def test_compressed_transport_and_base_frame_parameter(ros_context, lab_frame) -> None:
    from rclpy.parameter import Parameter

    h = Harness(ros_context, transport="compressed",
                parameter_overrides=[Parameter("base_frame", value="b21_base")])
    try:
        msg = _jpeg_msg(lab_frame.image, 1700000001, 5)
        assert h.publish_until(h.compressed, [msg], lambda: len(h.received) >= 1)
        out = h.received[-1]
        assert (out.header.stamp.sec, out.header.stamp.nanosec) == (1700000001, 5)
        assert out.header.frame_id == "b21_base"
        _check_bearings(out, lab_frame.truth)
    finally:
        h.close()


@pytest.mark.parametrize("transport", ["raw", "compressed"])
def test_fed_both_transports_each_frame_is_tracked_once(ros_context, lab_frame,
                                                        transport: str) -> None:
    """A camera offering image and image/compressed: only the chosen one is tracked."""
    h = Harness(ros_context, transport=transport)
    try:
        assert h.node.get_name() == "tracker"
        topics = {t for t, _ in h.peer.get_topic_names_and_types()}
        wanted = "/image" if transport == "raw" else "/image/compressed"
        other = "/image/compressed" if transport == "raw" else "/image"
        assert h.spin_until(lambda: len(h.peer.get_subscriptions_info_by_topic(wanted)) == 1)
        assert h.peer.get_subscriptions_info_by_topic(other) == [], topics
        stamps = []
        for k in range(12):
            raw = h.image_msg(lab_frame.image, 100 + k, 0)
            jpeg = _jpeg_msg(lab_frame.image, 100 + k, 0)
            h.raw.publish(raw)
            h.compressed.publish(jpeg)
            stamps.append(100 + k)
            h.spin_until(lambda: False, timeout=0.1)
        h.spin_until(lambda: len(h.received) >= len(stamps), timeout=5.0)
        h.spin_until(lambda: False, timeout=0.5)  # any duplicate would arrive by now
        seen = [m.header.stamp.sec for m in h.received]
        assert sorted(seen) == sorted(set(seen)), f"a frame tracked twice: {seen}"
        assert len(seen) >= 10 and set(seen) <= set(stamps)
    finally:
        h.close()


def test_image_topic_follows_the_remapped_base_name(ros_context) -> None:
    h = Harness(ros_context, transport="compressed", wait=False,
                cli_args=["--ros-args", "-r", "image:=/cam/pano"])
    try:
        assert h.node._image_topic == "/cam/pano/compressed"
        assert h.spin_until(lambda: len(
            h.peer.get_subscriptions_info_by_topic("/cam/pano/compressed")) == 1)
        assert h.peer.get_subscriptions_info_by_topic("/cam/pano") == []
        assert h.peer.get_subscriptions_info_by_topic("/image/compressed") == []
    finally:
        h.close()


def test_bad_raw_frames_are_dropped_and_the_node_keeps_going(harness, lab_frame) -> None:
    image = lab_frame.image
    bad = harness.image_msg(image, 1, 0, encoding="yuv422")  # unknown encoding
    short = harness.image_msg(image, 2, 0)
    short.data = short.data[:1000]  # fewer bytes than step * height
    small = harness.image_msg(np.ascontiguousarray(image[::2, ::2]), 3, 0)  # wrong size
    wrong_step = harness.image_msg(image, 4, 0)
    wrong_step.step = 3 * 1024 + 16  # step and data length do not match
    labelled = harness.image_msg(image, 5, 0, encoding="rgba8")  # bgr8 data, rgba8 label
    problems: list[str] = []
    drop = harness.node._drop
    harness.node._drop = lambda problem: (problems.append(problem), drop(problem))
    reasons = ("unsupported image encoding 'yuv422'", "has 1000 bytes", "expects 1024x256",
               "step 3088 needs 790528", "step 3072 is smaller than a rgba8 row")

    def all_seen() -> bool:
        text = "\n".join(problems)
        return all(reason in text for reason in reasons)

    assert harness.publish_until(harness.raw, [bad, short, small, wrong_step, labelled],
                                 all_seen), sorted(set(problems))
    assert harness.received == []
    assert harness.node._dropped == len(problems) >= 5
    good = harness.image_msg(image, 6, 0)
    assert harness.publish_until(harness.raw, [good], lambda: len(harness.received) >= 1)
    _check_bearings(harness.received[0], lab_frame.truth)


def _png_bomb() -> bytes:
    """About 1 MB of PNG whose header declares 20000 x 20000 RGB pixels (1.2 GB)."""
    import struct
    import zlib

    def chunk(kind: bytes, payload: bytes) -> bytes:
        return (struct.pack(">I", len(payload)) + kind + payload
                + struct.pack(">I", zlib.crc32(kind + payload)))

    header = struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0)
    data = zlib.compress(np.random.default_rng(0).bytes(1 << 20), 1)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", data)
            + chunk(b"IEND", b""))


def test_hostile_compressed_images_are_refused_and_the_next_frame_tracked(
        compressed_harness, lab_frame) -> None:
    """Decompression bomb, truncated JPEG with an end marker, corrupt data, garbage."""
    from sensor_msgs.msg import CompressedImage

    h = compressed_harness
    bomb = CompressedImage(format="png", data=_png_bomb())
    assert len(bomb.data) > 1_000_000
    jpeg = _jpeg_msg(lab_frame.image, 1).data
    truncated = CompressedImage(format="jpeg",
                                data=bytes(jpeg[:int(len(jpeg) * 0.6)]) + b"\xff\xd9")
    damaged = bytearray(jpeg)
    rng = np.random.default_rng(1)
    for index in rng.integers(1000, len(jpeg) - 10, 20):  # bytes overwritten at random
        damaged[index] = int(rng.integers(0, 256))
    corrupt = CompressedImage(format="jpeg", data=bytes(damaged))
    garbage = CompressedImage(format="png", data=b"\x00\x01 not an image")
    problems: list[str] = []
    drop = h.node._drop
    h.node._drop = lambda problem: (problems.append(problem), drop(problem))
    for msg, reason in ((bomb, "declares 20000x20000 pixels, the camera model expects "
                               "1024x256: not decoded"),
                        (truncated, "premature end of data segment"),
                        (corrupt, "corrupt JPEG"),
                        (garbage, "neither JPEG nor PNG")):
        problems.clear()
        assert h.publish_until(h.compressed, [msg], lambda: bool(problems)), reason
        assert reason in problems[-1], problems[-1]
        good = _jpeg_msg(lab_frame.image, 50 + len(h.received))
        count = len(h.received)
        h.compressed.publish(good)  # the very next frame is tracked
        assert h.spin_until(lambda n=count: len(h.received) > n, timeout=3.0), problems
        _check_bearings(h.received[-1], lab_frame.truth)
    assert h.node._dropped >= 4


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
    assert debug[0].header.stamp.sec == 6
    # What the tracker sees: annotate_frame's sheet, the frame with its band and
    # detections drawn over the unwrapped panorama and the colour models' class maps.
    from anglenav_ros.vision.annotate import annotate_frame
    from anglenav_ros.vision.tracker import BlobTracker

    tracker = BlobTracker(harness.node._config)
    sheet = annotate_frame(tracker, lab_frame.image, tracker.process(lab_frame.image, 6.0))
    assert sheet.shape[0] > 256
    assert (debug[0].width, debug[0].height, debug[0].encoding) == \
        (1024, sheet.shape[0], "bgr8")
    got = np.frombuffer(bytes(debug[0].data), np.uint8).reshape(sheet.shape)
    top = got[:256]
    assert not np.array_equal(top, lab_frame.image)  # band and rays drawn on the frame
    assert np.array_equal(got[256:], sheet[256:])  # panorama and class maps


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
    results = node.set_parameters([Parameter("autostart", value=False)])
    assert not results[0].successful  # read-only
    results = node.set_parameters([Parameter("transport", value="theora")])
    assert not results[0].successful and "raw" in results[0].reason
    results = node.set_parameters([Parameter("base_frame", value="")])
    assert not results[0].successful and "base_frame" in results[0].reason
    results = node.set_parameters([Parameter("base_frame", value="/base_link")])
    assert not results[0].successful and "leading slash" in results[0].reason
    results = node.set_parameters([Parameter("diagnostic_updater.period", value=0.01)])
    assert not results[0].successful  # outside the descriptor's range
    descriptor = node.describe_parameter("camera.width")
    assert "width" in descriptor.description and descriptor.integer_range
    assert node.describe_parameter("qos_overrides./image.subscription.reliability").read_only


def test_accepted_changes_are_applied(harness, lab_frame) -> None:
    """Validated in the set callback, applied after it: tracker, transport, frame."""
    from rclpy.parameter import Parameter

    node = harness.node
    assert node.set_parameters([Parameter("tracking.gate_margin", value=0.1)])[0].successful
    assert node._config.tracking.gate_margin != 0.1  # not applied by the validation
    assert node.set_parameters([Parameter("base_frame", value="robot_base")])[0].successful
    frame = harness.image_msg(lab_frame.image, 8, 0)
    assert harness.publish_until(harness.raw, [frame], lambda: len(harness.received) >= 1)
    assert harness.received[-1].header.frame_id == "robot_base"
    assert node._config.tracking.gate_margin == 0.1  # swapped in with that frame
    assert node.set_parameters([Parameter("transport", value="compressed")])[0].successful
    assert harness.spin_until(
        lambda: harness.compressed.get_subscription_count() == 1
        and harness.raw.get_subscription_count() == 0)
    harness.received.clear()
    assert harness.publish_until(harness.compressed, [_jpeg_msg(lab_frame.image, 9)],
                                 lambda: len(harness.received) >= 1)
    assert harness.received[-1].header.stamp.sec == 9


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


def test_node_process_driven_by_a_lifecycle_manager_fed_both_transports(
        ros_env, lab_frame) -> None:
    """The executable as a lifecycle manager runs it: autostart off, services, one transport."""
    import subprocess
    import sys

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CompressedImage, Image, JointState

    from anglenav_ros.vision.tracker import default_config_path

    process = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "tracker", "--ros-args", "--params-file",
         str(default_config_path()), "-p", "autostart:=false", "-p", "transport:=compressed",
         "-r", "image:=/cam/image", "-r", "__ns:=/robot"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = Context()
    rclpy.init(context=context)
    try:
        peer = rclpy.create_node("lifecycle_manager_like", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(peer)

        def spin_until(done, timeout: float = 15.0) -> bool:
            end = time.monotonic() + timeout
            while not done() and time.monotonic() < end and process.poll() is None:
                executor.spin_once(timeout_sec=0.05)
            return done()

        def change(transition: int) -> bool:
            assert spin_until(client.service_is_ready)
            future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
            assert spin_until(future.done)
            return bool(future.result().success)

        raw = peer.create_publisher(Image, "/cam/image", qos_profile_sensor_data)
        compressed = peer.create_publisher(CompressedImage, "/cam/image/compressed",
                                           qos_profile_sensor_data)
        received: list[JointState] = []
        diagnostics: list[DiagnosticArray] = []
        peer.create_subscription(JointState, "/robot/bearings", received.append, 50)
        peer.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
        client = peer.create_client(ChangeState, "/robot/tracker/change_state")
        assert change(Transition.TRANSITION_CONFIGURE)
        assert raw.get_subscription_count() == compressed.get_subscription_count() == 0
        assert change(Transition.TRANSITION_ACTIVATE)
        assert spin_until(lambda: compressed.get_subscription_count() == 1)
        assert raw.get_subscription_count() == 0
        ok, jpeg = cv2.imencode(".jpg", lab_frame.image)
        for k in range(20):
            frame = Image(height=256, width=1024, encoding="bgr8", step=3072,
                          data=lab_frame.image.tobytes())
            frame.header.stamp.sec = 300 + k
            packed = CompressedImage(format="jpeg", data=jpeg.tobytes())
            packed.header.stamp.sec = 300 + k
            raw.publish(frame)
            compressed.publish(packed)
            spin_until(lambda: False, timeout=0.1)
        assert spin_until(lambda: any(s.name == "robot/tracker: image input"
                                      for d in diagnostics for s in d.status), timeout=5.0)
        seen = [m.header.stamp.sec for m in received]
        assert len(seen) >= 15 and len(seen) == len(set(seen)), seen  # each frame once
        assert all(m.header.frame_id == "base_link" for m in received)
        assert change(Transition.TRANSITION_DEACTIVATE)
        assert spin_until(lambda: compressed.get_subscription_count() == 0)
        executor.shutdown()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        process.terminate()
        output = process.communicate(timeout=10)[0]
    assert "Traceback" not in output, output
    assert "active: compressed images on /cam/image/compressed" in output, output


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
    names = [s.name for s in diagnostics[-1].status]
    assert names == ["tracker: image input", "tracker: landmarks"]
    image_input, landmarks = diagnostics[-1].status
    assert landmarks.message == "all landmarks visible"
    values = {v.key: v.value for v in image_input.values}
    assert values["topic"] == "/image" and values["transport"] == "raw"
    assert int(values["frames_received"]) >= 1
    assert values["fastdds_profile"].endswith("fastdds_large_images.xml")


def _change_state(h: Harness, client, transition: int) -> bool:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    # generous: on a loaded machine service discovery can take seconds
    assert h.spin_until(client.service_is_ready, timeout=15.0)
    future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
    assert h.spin_until(future.done, timeout=15.0)
    return bool(future.result().success)


def _state(h: Harness, client) -> str:
    from lifecycle_msgs.srv import GetState

    assert h.spin_until(client.service_is_ready, timeout=15.0)
    future = client.call_async(GetState.Request())
    assert h.spin_until(future.done, timeout=15.0)
    return str(future.result().current_state.label)


def test_lifecycle_driven_through_its_services(ros_context, lab_frame) -> None:
    """autostart:=false waits unconfigured; the lifecycle_msgs services drive it."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rclpy.parameter import Parameter

    h = Harness(ros_context, wait=False,
                parameter_overrides=[Parameter("autostart", value=False)])
    try:
        change = h.peer.create_client(ChangeState, "tracker/change_state")
        get = h.peer.create_client(GetState, "tracker/get_state")
        assert _state(h, get) == "unconfigured"
        assert h.peer.get_subscriptions_info_by_topic("/image") == []
        assert _change_state(h, change, Transition.TRANSITION_CONFIGURE)
        assert _state(h, get) == "inactive"
        frame = h.image_msg(lab_frame.image, 10, 0)
        h.publish_until(h.raw, [frame], lambda: False, timeout=1.0)
        assert h.received == [] and h.raw.get_subscription_count() == 0
        assert _change_state(h, change, Transition.TRANSITION_ACTIVATE)
        assert _state(h, get) == "active"
        assert h.spin_until(lambda: h.raw.get_subscription_count() == 1)
        assert h.publish_until(h.raw, [frame], lambda: len(h.received) >= 1)
        assert _change_state(h, change, Transition.TRANSITION_DEACTIVATE)
        assert h.spin_until(lambda: h.raw.get_subscription_count() == 0)
        count = len(h.received)
        h.publish_until(h.raw, [h.image_msg(lab_frame.image, 11, 0)], lambda: False,
                        timeout=1.0)
        assert len(h.received) == count  # inactive: nothing tracked, nothing published
        assert _change_state(h, change, Transition.TRANSITION_CLEANUP)
        assert _state(h, get) == "unconfigured" and h.node._tracker is None
        assert _change_state(h, change, Transition.TRANSITION_CONFIGURE)
        assert _change_state(h, change, Transition.TRANSITION_ACTIVATE)
        assert h.publish_until(h.raw, [h.image_msg(lab_frame.image, 12, 0)],
                               lambda: len(h.received) > count)
        assert _change_state(h, change, Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert _state(h, get) == "finalized"
        assert h.spin_until(lambda: h.raw.get_subscription_count() == 0)
    finally:
        h.close()


def test_configure_fails_cleanly_on_a_bad_config(ros_context) -> None:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rclpy.parameter import Parameter

    h = Harness(ros_context, wait=False, parameter_overrides=[
        Parameter("autostart", value=False),
        Parameter("landmarks.L1.covariance", value=[1e-3, 2e-3, 1e-3])])
    try:
        change = h.peer.create_client(ChangeState, "tracker/change_state")
        assert not _change_state(h, change, Transition.TRANSITION_CONFIGURE)
        assert _state(h, h.peer.create_client(GetState, "tracker/get_state")) \
            == "unconfigured"
    finally:
        h.close()


def test_diagnostics_rate_from_the_sim_clock_and_missing_frames(ros_context,
                                                                lab_frame) -> None:
    """use_sim_time: the rate is per simulated second; stamp gaps count as missing."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    h = Harness(ros_context, parameter_overrides=[
        Parameter("use_sim_time", value=True),
        Parameter("diagnostic_updater.period", value=0.3)])
    try:
        clock = h.peer.create_publisher(Clock, "/clock", 10)
        diagnostics: list[DiagnosticArray] = []
        h.peer.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
        warnings: list[str] = []
        logger = h.node.get_logger()
        warn = logger.warning
        logger.warning = lambda text, **kw: (warnings.append(text), warn(text, **kw))
        sim = 1000.0

        def tick(frames: list[int], per_frame: float) -> None:
            nonlocal sim
            for k in frames:
                sim += per_frame
                stamp = Clock()
                stamp.clock.sec, stamp.clock.nanosec = int(sim), int((sim % 1) * 1e9)
                clock.publish(stamp)
                frame = h.image_msg(lab_frame.image, 0, 0,
                                    encoding="yuv422" if k == 10 else "bgr8")
                t = 1000.0 + 0.1 * k  # the camera's stamps: 10 Hz
                frame.header.stamp.sec, frame.header.stamp.nanosec = int(t), \
                    int(round((t % 1) * 1e9))
                h.raw.publish(frame)
                h.spin_until(lambda: False, timeout=0.08)

        # 10 Hz in simulated time, whatever the wall clock does
        tick(list(range(20)), 0.1)
        h.spin_until(lambda: False, timeout=0.5)
        tick(list(range(20, 40)), 0.1)

        def latest(name: str) -> DiagnosticStatus | None:
            found = [s for d in diagnostics for s in d.status if s.name == name]
            return found[-1] if found else None

        rates = [float(dict((v.key, v.value) for v in s.values)["rate_hz"])
                 for d in diagnostics for s in d.status if s.name == "tracker: image input"
                 and int(dict((v.key, v.value) for v in s.values)["frames_received"]) > 25]
        assert rates and all(5.0 < r < 20.0 for r in rates if r > 0), rates
        assert latest("tracker: image input").level == DiagnosticStatus.OK
        values = {v.key: v.value for v in latest("tracker: image input").values}
        # the bad frame arrived: dropped, never counted as missing
        assert values["frames_missing"] == "0" and values["dropped_frames"] == "1"
        # every other frame lost on the way: WARN, counted, and said in the log
        tick(list(range(40, 80, 2)), 0.2)
        assert h.spin_until(lambda: latest("tracker: image input") is not None
                            and latest("tracker: image input").level
                            == DiagnosticStatus.WARN, timeout=3.0)
        status = latest("tracker: image input")
        values = {v.key: v.value for v in status.values}
        assert "frames missing" in status.message
        assert 15 <= int(values["frames_missing"]) <= 20
        assert any("never arrived" in w for w in warnings)
    finally:
        h.close()


def test_qos_overridden_from_parameters(ros_context) -> None:
    from rclpy.parameter import Parameter
    from rclpy.qos import ReliabilityPolicy

    h = Harness(ros_context, parameter_overrides=[
        Parameter("qos_overrides./bearings.publisher.reliability", value="best_effort"),
        Parameter("qos_overrides./bearings.publisher.depth", value=3),
        # (depth, not reliability: with a reliable reader facing the harness's
        # best-effort camera, an incompatible pair, later tests in this process were
        # seen to receive no raw image from the sim at all)
        Parameter("qos_overrides./image.subscription.depth", value=2)])
    try:
        assert h.spin_until(lambda: len(h.peer.get_publishers_info_by_topic("/bearings")) == 1)
        bearings = h.peer.get_publishers_info_by_topic("/bearings")[0].qos_profile
        assert bearings.reliability == ReliabilityPolicy.BEST_EFFORT
        assert h.node._bearings.qos_profile.depth == 3  # the graph does not carry depth
        assert h.node._image_sub.qos_profile.depth == 2
        image = h.peer.get_subscriptions_info_by_topic("/image")[0].qos_profile
        assert image.reliability == ReliabilityPolicy.BEST_EFFORT  # sensor data, kept
    finally:
        h.close()


def _packaged_parameters() -> dict:
    from anglenav_ros.common.config_files import read_yaml
    from anglenav_ros.vision.tracker import default_config_path, flatten_parameters

    data = read_yaml(default_config_path(), "tracker config")
    return flatten_parameters(data["/tracker"]["ros__parameters"])


def test_packaged_config_lists_the_code_defaults() -> None:
    """One set of defaults: what config/tracker.yaml says of the node, the code says too."""
    from anglenav_ros.nodes.tracker_parameters import NODE_DEFAULTS
    from anglenav_ros.vision.tracker import NODE_KEYS, TrackerConfig, default_config_path

    packaged = _packaged_parameters()
    assert {k: packaged.get(k) for k in NODE_DEFAULTS} == NODE_DEFAULTS
    assert "diagnostic_period" not in packaged  # replaced by diagnostic_updater.period
    # track and calibrate read the same file and skip exactly the node's own keys.
    assert {k.split(".")[0] for k in NODE_DEFAULTS} <= set(NODE_KEYS)
    assert not {k.split(".")[0] for k in NODE_KEYS} & set(TrackerConfig.KEYS)
    TrackerConfig.from_yaml(default_config_path())


def test_packaged_config_and_the_node_declarations_agree(ros_context) -> None:
    """Every key of config/tracker.yaml is declared by the node with that default.

    And every parameter the node declares with a value is in the file (except the
    other camera model's keys, and rclpy's own).
    """
    from anglenav_ros.cli.node_docs import RCLPY_PARAMETERS
    from anglenav_ros.nodes.tracker_node import TrackerNode
    from anglenav_ros.nodes.tracker_parameters import _CAMERA_KEYS, plain

    packaged = _packaged_parameters()
    node = TrackerNode(context=ros_context)
    try:
        declared = {name: plain(p.value) for name, p in node._parameters.items()
                    if name not in RCLPY_PARAMETERS and not name.startswith("qos_overrides.")}
    finally:
        node.destroy_node()
    for name, value in packaged.items():
        assert name in declared, f"{name} in tracker.yaml, not declared by the node"
        assert declared[name] == pytest.approx(value), name
        assert type(declared[name]) is type(value), name  # float stays float, int int
    model = packaged["camera.model"]
    other = {f"camera.{k}" for m, keys in _CAMERA_KEYS.items() if m != model for k in keys}
    other -= {f"camera.{k}" for k in _CAMERA_KEYS[model]}
    unlisted = sorted(n for n, v in declared.items()
                      if v is not None and n not in packaged and n not in other)
    assert unlisted == [], f"declared by the node with a default, not in tracker.yaml: {unlisted}"
    # The per-landmark search keys are declared, unset (the common settings).
    assert declared["landmarks.L1.radii"] is None
    assert declared["landmarks.L3.open_saturation"] is None


def test_a_params_value_of_the_wrong_type_is_a_clear_error(ros_context) -> None:
    from rclpy.parameter import Parameter

    from anglenav_ros.common.errors import ConfigError
    from anglenav_ros.nodes.tracker_node import TrackerNode

    with pytest.raises(ConfigError, match="landmarks.L1.max_gap_px"):
        TrackerNode(context=ros_context,
                    parameter_overrides=[Parameter("landmarks.L1.max_gap_px", value=2.5)])


def test_calibrated_ring_config_gives_the_bearings_track_gives(ros_context, tmp_path,
                                                               capsys) -> None:
    """A real ring frame's config run by the node gives the bearings ``track`` gives.

    The config is calibrated with docs/camera_setup.md's command and loaded from a
    params file; the frame is published as an Image.
    """
    import json
    from pathlib import Path

    from anglenav_ros.cli import calibrate, track

    real = Path(__file__).resolve().parents[1] / "data" / "real" / "omicron"
    config = tmp_path / "ring.yaml"
    assert calibrate.main([
        str(real / "frame07.jpg"), "--camera", "catadioptric", "--center", "auto",
        "--radii", "auto", "--mirrored", "--forward", "Y",
        "--region", "Y:60,255,110,400", "--region", "B:525,70,695,295",
        "--region", "O:222,547,275,598", "--out", str(config)]) == 0
    capsys.readouterr()
    frame = real / "frame05.jpg"
    out = tmp_path / "bearings.json"
    assert track.main([str(frame), "--config", str(config), "--out", str(out),
                       "--independent", "--quiet"]) == 0
    expected = json.loads(out.read_text())[0]["landmarks"]
    # The own bands and open gates find both goals; frame05 has no ball, and none is
    # reported (the orange connector on the robot is not taken for it).
    assert set(expected) == {"Y", "B"}

    h = Harness(ros_context, cli_args=["--ros-args", "--params-file", str(config)])
    try:
        search = {s.ident: s for s in h.node._config.search}
        assert search["Y"].radii is not None and h.node._config.models[0].open_saturation
        image = cv2.imread(str(frame))
        msg = h.image_msg(image, 30, 0)
        assert h.publish_until(h.raw, [msg], lambda: len(h.received) >= 1, timeout=15.0)
        got = h.received[0]
        assert sorted(got.name) == sorted(expected)
        for name, bearing, confidence in zip(got.name, got.position, got.effort):
            assert bearing == pytest.approx(expected[name]["bearing"], abs=1e-6), name
            assert confidence == pytest.approx(expected[name]["confidence"], abs=1e-3), name
    finally:
        h.close()


def test_node_process_with_a_bad_config_exits_with_the_reason(ros_env) -> None:
    """``ros2 run`` with autostart: a configure that fails ends the process, status 1."""
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "anglenav_ros", "tracker", "--ros-args",
         "-p", "landmarks.L1.covariance:=[0.001, 0.002, 0.001]"],
        env=ros_env, capture_output=True, text=True, timeout=60)
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert "positive definite" in output and "configure failed" in output
    assert "Traceback" not in output
