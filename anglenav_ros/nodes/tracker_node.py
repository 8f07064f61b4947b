"""``tracker`` node: panoramic images in, landmark bearings out (thin wrapper of the core).

Subscribes ``image`` (sensor_msgs/Image: bgr8, rgb8, bgra8, rgba8, mono8) and
``image/compressed`` (sensor_msgs/CompressedImage: JPEG, PNG), sensor-data QoS.
Publishes ``bearings`` (sensor_msgs/JointState: name = landmark id, position = bearing
in rad, effort = confidence in [0, 1], velocity = apparent angular width in rad,
header = the image's; unseen landmarks left out), ``markers``
(visualization_msgs/MarkerArray: one ray per seen landmark), ``debug_image``
(sensor_msgs/Image with the detections drawn; computed only while someone subscribes)
and ``/diagnostics``.  Parameters: config/tracker.yaml (the camera
model and one colour model per landmark id), declared with descriptors and validated
as a whole before any change is accepted.  A bad frame is dropped with a throttled
error naming the problem; the node keeps running.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Mapping
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CompressedImage, Image, JointState
from visualization_msgs.msg import Marker, MarkerArray

from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.vision.image_codec import (
    decode_compressed,
    image_from_msg_fields,
    image_to_msg_fields,
)
from anglenav_ros.vision.tracker import (
    BlobTracker,
    TrackerConfig,
    default_config_path,
    draw_detections,
    flatten_parameters,
    nest_parameters,
)

_CAMERA_DEFAULTS: dict[str, Any] = {
    "camera.model": "cylindrical", "camera.width": 1024, "camera.height": 256,
    "camera.offset": 0.0, "camera.direction": 1, "camera.horizon_row": -1.0,
    "camera.cx": 0.0, "camera.cy": 0.0, "camera.r_inner": 0.0, "camera.r_outer": 0.0,
    "camera.image_width": 0, "camera.image_height": 0, "camera.unwrap_width": 1024,
    "camera.unwrap_height": 128, "camera.horizon_radius": -1.0,
}
_CAMERA_KEYS = {
    "cylindrical": ("width", "height", "offset", "direction", "horizon_row"),
    "catadioptric": ("cx", "cy", "r_inner", "r_outer", "offset", "direction", "image_width",
                     "image_height", "unwrap_width", "unwrap_height", "horizon_radius"),
}
_NODE_DEFAULTS: dict[str, Any] = {"marker_frame": "base_link", "marker_length": 3.0,
                                  "diagnostic_period": 1.0}
_DESCRIPTIONS = {
    "landmark_ids": "landmark ids in the configured order (each needs landmarks.<id>.*)",
    "camera.model": "camera model: cylindrical (unwrapped panorama) or catadioptric (ring)",
    "camera.width": "cylindrical: panorama width (px)",
    "camera.height": "cylindrical: panorama height (px)",
    "camera.offset": "bearing offset (rad) added after the direction",
    "camera.direction": "+1 or -1: bearing increases leftwards (+1) or rightwards",
    "camera.horizon_row": "cylindrical: image row of the camera height (-1 = middle row)",
    "camera.cx": "catadioptric: ring centre column (px)",
    "camera.cy": "catadioptric: ring centre row (px)",
    "camera.r_inner": "catadioptric: inner ring radius (px)",
    "camera.r_outer": "catadioptric: outer ring radius (px)",
    "camera.image_width": "catadioptric: expected image width (0 = any)",
    "camera.image_height": "catadioptric: expected image height (0 = any)",
    "camera.unwrap_width": "catadioptric: columns of the unwrapped panorama",
    "camera.unwrap_height": "catadioptric: rows of the unwrapped panorama",
    "camera.horizon_radius": "catadioptric: ring radius (px) of the horizon (-1 = midway)",
    "chromaticity": "colour model mean (r, g) = (R, G) / (R + G + B)",
    "covariance": "colour model covariance [s_rr, s_rg, s_gg] in chromaticity",
    "max_distance": "Mahalanobis gate of the colour model",
    "min_brightness": "darkest usable pixel (brightest channel, 0-255)",
    "display_bgr": "colour (B, G, R) of the landmark in debug images and markers",
    "marker_frame": "frame_id of the RViz bearing rays",
    "marker_length": "length (m) of each bearing ray",
    "diagnostic_period": "seconds between /diagnostics messages (set at start-up)",
}
_RANGES: dict[str, tuple[float, float]] = {
    "camera.width": (8, 16384), "camera.height": (8, 16384), "camera.direction": (-1, 1),
    "camera.offset": (-2 * math.pi, 2 * math.pi), "camera.image_width": (0, 16384),
    "camera.image_height": (0, 16384), "camera.unwrap_width": (8, 16384),
    "camera.unwrap_height": (8, 4096), "max_distance": (0.1, 100.0),
    "min_brightness": (0.0, 254.0), "marker_length": (0.01, 100.0),
    "diagnostic_period": (0.1, 60.0),
}
_READ_ONLY = {"diagnostic_period"}  # the timer is made once, at start-up
_MODEL_DEFAULTS: dict[str, Any] = {"max_distance": 3.0, "min_brightness": 25.0,
                                   "display_bgr": [255, 255, 255]}
_MODEL_TYPES = {"chromaticity": Parameter.Type.DOUBLE_ARRAY,
                "covariance": Parameter.Type.DOUBLE_ARRAY,
                "max_distance": Parameter.Type.DOUBLE, "min_brightness": Parameter.Type.DOUBLE,
                "display_bgr": Parameter.Type.INTEGER_ARRAY}


def _descriptor(name: str, value: Any) -> ParameterDescriptor:
    key = name.rsplit(".", 1)[-1] if name.startswith("landmarks.") else name
    text = _DESCRIPTIONS.get(key)
    if text is None and "." in name:
        text = f"{name.split('.')[0]} setting {key} (see config/tracker.yaml)"
    descriptor = ParameterDescriptor(description=text or name,
                                     read_only=name in _READ_ONLY)
    bounds = _RANGES.get(key)
    if bounds is not None and isinstance(value, bool) is False:
        if isinstance(value, int):
            descriptor.integer_range = [IntegerRange(from_value=int(bounds[0]),
                                                     to_value=int(bounds[1]), step=1)]
        elif isinstance(value, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)]
    return descriptor


def _plain(value: Any) -> Any:
    """Parameter value -> plain Python (lists for arrays)."""
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return list(value.tolist() if hasattr(value, "tolist") else value)
    return value


def config_from_parameters(values: Mapping[str, Any]) -> TrackerConfig:
    """Build the tracker config from the node's (flat) parameter values."""
    nested = nest_parameters({k: _plain(v) for k, v in values.items()
                              if k.split(".")[0] in TrackerConfig.KEYS})
    camera = nested.get("camera", {})
    model = str(camera.get("model", "cylindrical")).strip().lower()
    if model not in _CAMERA_KEYS:
        raise ConfigError(f"camera.model: expected 'cylindrical' or 'catadioptric', "
                          f"got {model!r}")
    nested["camera"] = {"model": model, **{k: camera[k] for k in _CAMERA_KEYS[model]
                                           if k in camera}}
    ids = nested.get("landmark_ids", [])
    nested["landmarks"] = {i: m for i, m in nested.get("landmarks", {}).items() if i in ids}
    for ident, model_params in nested["landmarks"].items():
        for key in ("chromaticity", "covariance"):
            if model_params.get(key) in (None, []):
                raise ConfigError(f"landmarks.{ident}.{key}: not set (run calibrate)")
    return TrackerConfig.from_dict(nested, "tracker parameters")


class TrackerNode(Node):
    """Images -> BlobTracker -> bearings, markers, debug image, diagnostics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("tracker", **kwargs)
        defaults = flatten_parameters(TrackerConfig.from_yaml(default_config_path()).to_dict())
        self._declare(defaults)
        self._config = config_from_parameters(self._tracker_values())
        self._tracker = BlobTracker(self._config)
        self._pending: TrackerConfig | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._bearings = self.create_publisher(JointState, "bearings", 10)
        self._markers = self.create_publisher(MarkerArray, "markers", 10)
        self._debug = self.create_publisher(Image, "debug_image", qos_profile_sensor_data)
        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(Image, "image", self._on_image, qos_profile_sensor_data)
        self.create_subscription(CompressedImage, "image/compressed", self._on_compressed,
                                 qos_profile_sensor_data)
        self._frames = self._dropped = 0
        self._period_frames = 0
        self._last_problem = ""
        self._visible: list[str] = []
        self._last_frame_time: float | None = None
        period = float(self.get_parameter("diagnostic_period").value)
        self._period_start = time.monotonic()
        self.create_timer(period, self._publish_diagnostics)
        self.get_logger().info(
            f"tracking {list(self._config.landmark_ids)} with a "
            f"{type(self._config.camera).__name__}")

    # -- parameters ----------------------------------------------------------------------

    def _declare(self, defaults: Mapping[str, Any]) -> None:
        values = {k: v for k, v in defaults.items() if not k.startswith("landmarks.")
                  and not k.startswith("camera.")}
        values.update(_CAMERA_DEFAULTS)
        values.update({k: v for k, v in defaults.items() if k.startswith("camera.")})
        values.update(_NODE_DEFAULTS)
        for name, value in values.items():
            self.declare_parameter(name, value, _descriptor(name, value))
        ids = [str(i) for i in self.get_parameter("landmark_ids").value]
        for ident in ids:
            for key, kind in _MODEL_TYPES.items():
                name = f"landmarks.{ident}.{key}"
                value = defaults.get(name, _MODEL_DEFAULTS.get(key))
                if value is None:  # a landmark the packaged config does not know
                    self.declare_parameter(name, kind, _descriptor(name, 0.0))
                else:
                    self.declare_parameter(name, value, _descriptor(name, value))

    def _tracker_values(self, changes: Mapping[str, Any] | None = None) -> dict[str, Any]:
        values = {name: p.value for name, p in self._parameters.items()
                  if name.split(".")[0] in TrackerConfig.KEYS}
        values.update(changes or {})
        return values

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        node_changes = {k: v for k, v in changes.items() if k in _NODE_DEFAULTS}
        for name, value in node_changes.items():
            if name == "marker_frame" and not str(value).strip():
                return SetParametersResult(successful=False,
                                           reason="marker_frame: must not be empty")
        if any(k.split(".")[0] in TrackerConfig.KEYS for k in changes):
            if "landmark_ids" in changes:
                unknown = [i for i in changes["landmark_ids"]
                           if f"landmarks.{i}.chromaticity" not in self._parameters]
                if unknown:
                    return SetParametersResult(
                        successful=False,
                        reason=f"landmark_ids: no declared colour model for {unknown}; "
                               "restart with a params file from calibrate")
            try:
                self._pending = config_from_parameters(self._tracker_values(changes))
            except (ConfigError, ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # -- frames --------------------------------------------------------------------------

    def _drop(self, problem: str) -> None:
        self._dropped += 1
        self._last_problem = problem
        self.get_logger().error(f"dropped a frame: {problem}", throttle_duration_sec=2.0)

    def _on_image(self, msg: Image) -> None:
        try:
            image = image_from_msg_fields(msg.encoding, msg.width, msg.height, msg.step,
                                          msg.data)
        except AnglenavError as exc:
            self._drop(f"image: {exc}")
            return
        self._track(image, msg.header)

    def _on_compressed(self, msg: CompressedImage) -> None:
        try:
            image = decode_compressed(msg.format, msg.data)
        except AnglenavError as exc:
            self._drop(f"image/compressed: {exc}")
            return
        self._track(image, msg.header)

    def _track(self, image: Any, header: Any) -> None:
        if self._pending is not None:
            self._config, self._pending = self._pending, None
            self._tracker = BlobTracker(self._config)
        stamp = header.stamp.sec + 1e-9 * header.stamp.nanosec
        try:
            found = self._tracker.process(image, stamp if stamp > 0 else None)
        except AnglenavError as exc:
            self._drop(str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - one frame must never stop the node
            self._drop(f"tracker failed on this frame: {type(exc).__name__}: {exc}")
            return
        self._frames += 1
        self._period_frames += 1
        ids = [i for i in self._config.landmark_ids if i in found]
        self._visible = ids
        out = JointState()
        out.header = header
        out.name = ids
        out.position = [float(found[i].bearing) for i in ids]
        out.effort = [float(found[i].confidence) for i in ids]
        # velocity carries the apparent width: the homing node's keep-out and occlusion
        # bridging need it, and JointState has no better-named field of the same length.
        out.velocity = [float(found[i].width) for i in ids]
        self._bearings.publish(out)
        self._markers.publish(self._marker_array(found, header))
        if self._debug.get_subscription_count() > 0:
            drawn = draw_detections(image, found, self._config)
            encoding, width, height, step, data = image_to_msg_fields(drawn)
            debug = Image(header=header, height=height, width=width, encoding=encoding,
                          is_bigendian=0, step=step, data=data)
            self._debug.publish(debug)

    def _marker_array(self, found: Mapping[str, Any], header: Any) -> MarkerArray:
        frame = str(self.get_parameter("marker_frame").value)
        length = float(self.get_parameter("marker_length").value)
        markers = MarkerArray()
        for index, model in enumerate(self._config.models):
            marker = Marker()
            marker.header.stamp = header.stamp
            marker.header.frame_id = frame
            marker.ns = "bearings"
            marker.id = index
            detection = found.get(model.ident)
            if detection is None:
                marker.action = Marker.DELETE
                markers.markers.append(marker)
                continue
            marker.type = Marker.ARROW
            marker.action = Marker.ADD
            marker.points = [Point(x=0.0, y=0.0, z=0.0),
                             Point(x=length * math.cos(detection.bearing),
                                   y=length * math.sin(detection.bearing), z=0.0)]
            marker.scale.x, marker.scale.y, marker.scale.z = 0.02, 0.06, 0.1
            b, g, r = model.display_bgr
            marker.color.r, marker.color.g, marker.color.b = r / 255.0, g / 255.0, b / 255.0
            marker.color.a = float(max(0.2, detection.confidence))
            marker.text = model.ident
            markers.markers.append(marker)
        return markers

    # -- diagnostics ---------------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        elapsed = max(now - self._period_start, 1e-6)
        rate = self._period_frames / elapsed
        self._period_start, self._period_frames = now, 0
        status = DiagnosticStatus(name="anglenav_ros: tracker", hardware_id="panoramic camera")
        missing = [i for i in self._config.landmark_ids if i not in self._visible]
        if rate == 0.0:
            status.level, status.message = DiagnosticStatus.WARN, "no images"
        elif missing:
            status.level = DiagnosticStatus.WARN
            status.message = f"landmarks not visible: {missing}"
        else:
            status.level, status.message = DiagnosticStatus.OK, "all landmarks visible"
        values = {"rate_hz": f"{rate:.2f}", "frames": str(self._frames),
                  "dropped_frames": str(self._dropped),
                  "visible_landmarks": ",".join(self._visible),
                  "last_problem": self._last_problem}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self._diagnostics.publish(array)


def _parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="tracker",
        description="Colour-blob landmark tracker node: subscribes image / image/compressed, "
                    "publishes bearings (sensor_msgs/JointState), markers, debug_image and "
                    "/diagnostics.",
        epilog="ROS arguments: --ros-args --params-file config/tracker.yaml "
               "-r image:=/camera/image")


def main(args: list[str] | None = None) -> None:
    """Run the tracker node until shutdown."""
    from rclpy.utilities import remove_ros_args

    _parser().parse_args(remove_ros_args(list(sys.argv if args is None else args))[1:])
    rclpy.init(args=args)
    node = None
    try:
        node = TrackerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"tracker: {exc}", flush=True)
        raise SystemExit(1) from None
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT/SIGTERM arrived while the node was being built or a callback ran:
        # rcl calls fail on the shut-down context; that is a normal exit.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


__all__ = ["TrackerNode", "config_from_parameters", "main"]
