"""``tracker`` node: panoramic images in, landmark bearings out (thin wrapper of the core).

A managed (lifecycle) node: configure builds the tracker from the parameters and the
publishers, activate subscribes to the camera, deactivate unsubscribes, cleanup drops
everything; with ``autostart`` (default true) it configures and activates itself, so
``ros2 run`` just works, and a lifecycle manager sets ``autostart:=false``.

Subscribes one image transport, chosen by ``transport`` as image_transport names them:
``raw`` -> ``<image>`` (sensor_msgs/Image: bgr8, rgb8, bgra8, rgba8, mono8) or
``compressed`` -> ``<image>/compressed`` (sensor_msgs/CompressedImage: JPEG, PNG), where
``<image>`` is the name ``image`` resolves to after remapping; sensor-data QoS.
Publishes ``bearings`` (sensor_msgs/JointState: name = landmark id, position = bearing
in rad in the base frame, effort = confidence in [0, 1], velocity = apparent angular
width in rad; header = the image's stamp and ``base_frame``; unseen landmarks left
out), ``markers`` (visualization_msgs/MarkerArray: one ray per seen landmark),
``debug_image`` (sensor_msgs/Image: the annotated sheet of
:func:`anglenav_ros.vision.annotate.annotate_frame`, as wide as the camera image: the
frame with the searched ring or band, candidates and detections, then the unwrapped
panorama and the colour models' class maps; computed only while someone subscribes)
and ``/diagnostics`` (diagnostic_updater's style: ``<node>: image input`` with the rate
from the node clock and the frames that never arrived, ``<node>: landmarks``).  QoS of
the image and bearings topics can be overridden with
``qos_overrides.<topic>.<subscription|publisher>.<policy>`` parameters.

Every image is checked before it costs anything: a compressed image's size is read
from its header and refused unless it is the camera's (and under
``max_image_pixels``), truncated or corrupt data is refused, a raw image's fields must
match its data.  A bad frame is dropped with a throttled error naming the problem; the
next good frame is tracked at once.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Mapping
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import QoSMessageLostInfo, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.time import Time
from sensor_msgs.msg import CompressedImage, Image, JointState
from visualization_msgs.msg import Marker, MarkerArray

from anglenav_ros.common.dds_profile import PROFILE_VARS, apply_large_image_profile
from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.nodes.tracker_parameters import (
    _CAMERA_DEFAULTS,
    _LANDMARK_OPTIONAL_TYPES,
    _MODEL_DEFAULTS,
    _MODEL_TYPES,
    NODE_DEFAULTS,
    check_node_values,
    config_from_parameters,
    descriptor,
    expected_image_size,
)
from anglenav_ros.vision.annotate import annotate_frame
from anglenav_ros.vision.frame_gaps import FrameGaps
from anglenav_ros.vision.image_codec import (
    decode_compressed,
    image_from_msg_fields,
    image_to_msg_fields,
)
from anglenav_ros.vision.tracker import (
    BlobTracker,
    TrackerConfig,
    default_config_path,
    flatten_parameters,
)

#: Frames after activation at which the node says once whether frames went missing.
_STARTUP_FRAMES = 30


class TrackerNode(LifecycleNode):
    """Images -> BlobTracker -> bearings, markers, debug image, diagnostics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("tracker", **kwargs)
        defaults = flatten_parameters(TrackerConfig.from_yaml(default_config_path()).to_dict())
        self._declare(defaults)
        self._config: TrackerConfig | None = None
        self._tracker: BlobTracker | None = None
        self._rebuild = False
        self._image_sub: Any = None
        self._bearings: Any = None
        self._markers: Any = None
        self._debug: Any = None
        self._diagnostics: Any = None
        self._diag_timer: Any = None
        self._active = False
        self._image_topic = ""
        self._reset_counters()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self.get_parameter("autostart").value:
            self.trigger_configure()
            if self._config is not None:
                self.trigger_activate()

    # -- parameters ----------------------------------------------------------------------

    def _declare(self, defaults: Mapping[str, Any]) -> None:
        values = {k: v for k, v in defaults.items() if not k.startswith("landmarks.")
                  and not k.startswith("camera.")}
        values.update(_CAMERA_DEFAULTS)
        values.update({k: v for k, v in defaults.items() if k.startswith("camera.")})
        values.update(NODE_DEFAULTS)
        for name, value in values.items():
            self._declare_one(name, value)
        ids = [str(i) for i in self.get_parameter("landmark_ids").value]
        for ident in ids:
            for key, kind in _MODEL_TYPES.items():
                name = f"landmarks.{ident}.{key}"
                value = defaults.get(name, _MODEL_DEFAULTS.get(key))
                # None: a landmark the packaged config does not know (typed, no value)
                self._declare_one(name, kind if value is None else value)
            # calibrate's bands, shape limits and one-sided gate: without them a
            # calibrated ring config would run with the common band and closed gates.
            for key, kind in _LANDMARK_OPTIONAL_TYPES.items():
                name = f"landmarks.{ident}.{key}"
                self._declare_one(name, defaults.get(name, kind))

    def _declare_one(self, name: str, value: Any) -> None:
        """Declare ``name`` with a default, or a Parameter.Type for one without a value."""
        shown = 0.0 if isinstance(value, Parameter.Type) else value
        try:
            self.declare_parameter(name, value, descriptor(name, shown))
        except InvalidParameterTypeException as exc:  # a params file's value of another type
            raise ConfigError(f"parameter {name}: {exc}") from None

    def _values(self, changes: Mapping[str, Any] | None = None) -> dict[str, Any]:
        values = {name: p.value for name, p in self._parameters.items()}
        values.update(changes or {})
        return values

    def _tracker_values(self, changes: Mapping[str, Any] | None = None) -> dict[str, Any]:
        return {k: v for k, v in self._values(changes).items()
                if k.split(".")[0] in TrackerConfig.KEYS}

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept or refuse a change as a whole; nothing is applied here."""
        changes = {p.name: p.value for p in params}
        problem = check_node_values({k: v for k, v in changes.items() if k in NODE_DEFAULTS})
        if problem:
            return SetParametersResult(successful=False, reason=problem)
        if "landmark_ids" in changes:
            unknown = [i for i in changes["landmark_ids"]
                       if f"landmarks.{i}.chromaticity" not in self._parameters]
            if unknown:
                return SetParametersResult(
                    successful=False,
                    reason=f"landmark_ids: no declared colour model for {unknown}; "
                           "restart with a params file from calibrate")
        if self._config is not None and any(k.split(".")[0] in TrackerConfig.KEYS
                                            for k in changes):
            try:
                config_from_parameters(self._tracker_values(changes))
            except (ConfigError, ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        """Apply an accepted change: new tracker config, transport or diagnostics period."""
        names = {p.name for p in params}
        if self._config is not None and any(n.split(".")[0] in TrackerConfig.KEYS
                                            for n in names):
            self._rebuild = True  # swapped in by the next frame, on the executor's thread
        if "expected_rate" in names:
            self._gaps.expected_rate = float(self.get_parameter("expected_rate").value)
        if "transport" in names and self._active:
            self._unsubscribe()
            self._subscribe()
        if "diagnostic_updater.period" in names and self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(self._period(), self._publish_diagnostics)

    def _period(self) -> float:
        return float(self.get_parameter("diagnostic_updater.period").value)

    # -- lifecycle -----------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the tracker from the parameters; create the publishers and diagnostics."""
        try:
            self._config = config_from_parameters(self._tracker_values())
        except (ConfigError, ValueError, TypeError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            self._config = None
            return TransitionCallbackReturn.FAILURE
        self._tracker = BlobTracker(self._config)
        override = QoSOverridingOptions.with_default_policies()
        self._bearings = self.create_lifecycle_publisher(
            JointState, "bearings", 10, qos_overriding_options=override)
        self._markers = self.create_lifecycle_publisher(MarkerArray, "markers", 10)
        self._debug = self.create_lifecycle_publisher(Image, "debug_image",
                                                      qos_profile_sensor_data)
        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._diag_timer = self.create_timer(self._period(), self._publish_diagnostics)
        self._reset_counters()
        self.get_logger().info(
            f"configured: tracking {list(self._config.landmark_ids)} with a "
            f"{type(self._config.camera).__name__}")
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start publishing and subscribe to the one image transport."""
        result = super().on_activate(state)
        self._gaps.reset()
        self._window_start = self._now()
        self._window_frames = self._window_missing = self._window_lost = 0
        self._startup_checked = False
        self._active = True
        self._subscribe()
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Unsubscribe from the images; publishers stop (diagnostics go on)."""
        self._active = False
        self._unsubscribe()
        self.get_logger().info("deactivated: no longer subscribed to images")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the tracker, publishers and diagnostics: back to unconfigured."""
        self._release()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Unsubscribe and drop everything."""
        self._active = False
        self._unsubscribe()
        self._release()
        return super().on_shutdown(state)

    def _release(self) -> None:
        for publisher in (self._bearings, self._markers, self._debug):
            if publisher is not None:
                self.destroy_lifecycle_publisher(publisher)
        if self._diagnostics is not None:
            self.destroy_publisher(self._diagnostics)
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        self._bearings = self._markers = self._debug = None
        self._diagnostics = self._diag_timer = None
        self._config = self._tracker = None

    def _subscribe(self) -> None:
        """One subscription: ``<image>`` or ``<image>/compressed``, as image_transport."""
        transport = str(self.get_parameter("transport").value)
        base = self.resolve_topic_name("image")
        self._image_topic = base if transport == "raw" else f"{base}/compressed"
        events = SubscriptionEventCallbacks(message_lost=self._on_message_lost)
        override = QoSOverridingOptions.with_default_policies()
        if transport == "raw":
            self._image_sub = self.create_subscription(
                Image, self._image_topic, self._on_image, qos_profile_sensor_data,
                event_callbacks=events, qos_overriding_options=override)
        else:
            self._image_sub = self.create_subscription(
                CompressedImage, self._image_topic, self._on_compressed,
                qos_profile_sensor_data, event_callbacks=events,
                qos_overriding_options=override)
        self.get_logger().info(f"active: {transport} images on {self._image_topic}")

    def _unsubscribe(self) -> None:
        if self._image_sub is not None:
            self.destroy_subscription(self._image_sub)
            self._image_sub = None

    # -- frames --------------------------------------------------------------------------

    def _reset_counters(self) -> None:
        self._frames = self._dropped = self._lost_by_middleware = 0
        self._gaps = FrameGaps(float(self.get_parameter("expected_rate").value))
        self._window_start = self._now()
        self._window_frames = self._window_missing = self._window_lost = 0
        self._startup_checked = False
        self._last_problem = ""
        self._visible: list[str] = []
        self._hardware_id = ""

    def _now(self) -> Time:
        return self.get_clock().now()

    def _drop(self, problem: str) -> None:
        self._dropped += 1
        self._last_problem = problem
        self.get_logger().error(f"dropped a frame: {problem}", throttle_duration_sec=2.0)

    def _on_message_lost(self, info: QoSMessageLostInfo) -> None:
        lost = int(info.total_count_change)
        self._lost_by_middleware += lost
        self._window_lost += lost
        self.get_logger().warning(
            f"{lost} sample(s) on {self._image_topic} lost by the middleware "
            f"({self._lost_by_middleware} so far)" + self._profile_hint(),
            throttle_duration_sec=5.0)

    def _limits(self) -> tuple[tuple[int, int] | None, int]:
        assert self._config is not None
        return (expected_image_size(self._config),
                int(self.get_parameter("max_image_pixels").value))

    def _on_image(self, msg: Image) -> None:
        if self._config is None:
            return
        self._count_arrival(msg.header)  # before any check: a bad frame did arrive
        expect, cap = self._limits()
        try:
            image = image_from_msg_fields(msg.encoding, msg.width, msg.height, msg.step,
                                          msg.data, expect_size=expect, max_pixels=cap)
        except AnglenavError as exc:
            self._drop(f"{self._image_topic}: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - MemoryError included: never stop on one frame
            self._drop(f"{self._image_topic}: {type(exc).__name__}: {exc}")
            return
        self._track(image, msg.header)

    def _on_compressed(self, msg: CompressedImage) -> None:
        if self._config is None:
            return
        self._count_arrival(msg.header)  # before any check: a bad frame did arrive
        expect, cap = self._limits()
        try:
            image = decode_compressed(msg.format, msg.data, expect_size=expect,
                                      max_pixels=cap)
        except AnglenavError as exc:
            self._drop(f"{self._image_topic}: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - MemoryError included: never stop on one frame
            self._drop(f"{self._image_topic}: {type(exc).__name__}: {exc}")
            return
        self._track(image, msg.header)

    def _count_arrival(self, header: Any) -> None:
        stamp = header.stamp.sec + 1e-9 * header.stamp.nanosec
        missing = self._gaps.add(stamp) if stamp > 0 else 0
        self._window_frames += 1
        self._window_missing += missing
        if missing:
            self.get_logger().warning(
                f"{missing} frame(s) on {self._image_topic} never arrived (stamp gap; "
                f"{self._gaps.missing} of {self._gaps.missing + self._gaps.received} so far)"
                + self._profile_hint(), throttle_duration_sec=5.0)
        if not self._startup_checked and self._gaps.received >= _STARTUP_FRAMES:
            self._startup_checked = True
            if self._gaps.missing or self._lost_by_middleware:
                self.get_logger().warning(
                    f"frames go missing from the start: {self._gaps.missing} of the first "
                    f"{self._gaps.missing + self._gaps.received} on {self._image_topic} "
                    f"(stamp gaps), {self._lost_by_middleware} lost by the middleware"
                    + self._profile_hint())

    def _profile_hint(self) -> str:
        if self.get_parameter("transport").value != "raw":
            return ""
        return ("; raw images over 512 KB need the camera's process to use a Fast DDS "
                "profile with a larger shared-memory segment (FASTRTPS_DEFAULT_PROFILES_FILE="
                "<share>/anglenav_ros/config/fastdds_large_images.xml)")

    def _track(self, image: Any, header: Any) -> None:
        if self._rebuild:
            self._rebuild = False
            try:
                self._config = config_from_parameters(self._tracker_values())
                self._tracker = BlobTracker(self._config)
            except (ConfigError, ValueError, TypeError) as exc:  # validated: not expected
                self._drop(f"new parameters not applied: {exc}")
        stamp = header.stamp.sec + 1e-9 * header.stamp.nanosec
        self._hardware_id = header.frame_id or self._hardware_id
        assert self._tracker is not None and self._config is not None
        try:
            found = self._tracker.process(image, stamp if stamp > 0 else None)
        except AnglenavError as exc:
            self._drop(str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - one frame must never stop the node
            self._drop(f"tracker failed on this frame: {type(exc).__name__}: {exc}")
            return
        self._frames += 1
        ids = [i for i in self._config.landmark_ids if i in found]
        self._visible = ids
        out = JointState()
        out.header.stamp = header.stamp
        out.header.frame_id = str(self.get_parameter("base_frame").value)
        out.name = ids
        out.position = [float(found[i].bearing) for i in ids]
        out.effort = [float(found[i].confidence) for i in ids]
        # velocity carries the apparent width: the homing node's keep-out and occlusion
        # bridging need it, and JointState has no better-named field of the same length.
        out.velocity = [float(found[i].width) for i in ids]
        self._bearings.publish(out)
        self._markers.publish(self._marker_array(found, header))
        if self._debug.get_subscription_count() > 0:
            drawn = annotate_frame(self._tracker, image, found)
            encoding, width, height, step, data = image_to_msg_fields(drawn)
            debug = Image(header=header, height=height, width=width, encoding=encoding,
                          is_bigendian=0, step=step, data=data)
            self._debug.publish(debug)

    def _marker_array(self, found: Mapping[str, Any], header: Any) -> MarkerArray:
        assert self._config is not None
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

    def _status(self, task: str) -> DiagnosticStatus:
        name = self.get_fully_qualified_name().lstrip("/")
        return DiagnosticStatus(name=f"{name}: {task}",
                                hardware_id=self._hardware_id or "panoramic camera")

    def _input_status(self, elapsed: float) -> DiagnosticStatus:
        status = self._status("image input")
        rate = self._window_frames / elapsed if elapsed > 0 else float("nan")
        expected = float(self.get_parameter("expected_rate").value)
        period = self._gaps.period
        window_total = self._window_frames + self._window_missing
        if not self._active:
            status.level, status.message = DiagnosticStatus.OK, "inactive (not subscribed)"
        elif self._window_frames == 0:
            status.level = DiagnosticStatus.WARN
            status.message = f"no images on {self._image_topic}"
        elif self._window_missing or self._window_lost:
            status.level = DiagnosticStatus.WARN
            status.message = (f"frames missing: {self._window_missing} of {window_total} "
                              f"never arrived (stamp gaps); {self._window_lost} lost by "
                              "the middleware")
        elif expected > 0 and math.isfinite(rate) and rate < 0.8 * expected:
            status.level = DiagnosticStatus.WARN
            status.message = f"rate {rate:.1f} Hz below the expected {expected:.1f} Hz"
        else:
            status.level, status.message = DiagnosticStatus.OK, "receiving every frame"
        profile = next((os.environ[v] for v in PROFILE_VARS if os.environ.get(v)), "")
        values = {
            "topic": self._image_topic,
            "transport": str(self.get_parameter("transport").value),
            "rate_hz": f"{rate:.2f}",
            "expected_rate_hz": f"{expected:.2f}" if expected > 0 else "learnt from stamps",
            "stamp_period_s": f"{period:.4f}" if period else "",
            "frames_received": str(self._gaps.received),
            "frames_missing": str(self._gaps.missing),
            "frames_missing_in_period": str(self._window_missing),
            "lost_by_middleware": str(self._lost_by_middleware),
            "lost_by_middleware_in_period": str(self._window_lost),
            "dropped_frames": str(self._dropped),
            "last_problem": self._last_problem,
            "fastdds_profile": profile,
        }
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return status

    def _landmark_status(self) -> DiagnosticStatus:
        status = self._status("landmarks")
        ids = list(self._config.landmark_ids) if self._config is not None else []
        missing = [i for i in ids if i not in self._visible]
        if not self._active:
            status.level, status.message = DiagnosticStatus.OK, "inactive"
        elif self._frames == 0:
            status.level, status.message = DiagnosticStatus.WARN, "no frame tracked yet"
        elif missing:
            status.level = DiagnosticStatus.WARN
            status.message = f"landmarks not visible: {missing}"
        else:
            status.level, status.message = DiagnosticStatus.OK, "all landmarks visible"
        values = {"frames_tracked": str(self._frames),
                  "visible_landmarks": ",".join(self._visible),
                  "base_frame": str(self.get_parameter("base_frame").value)}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return status

    def _publish_diagnostics(self) -> None:
        now = self._now()
        elapsed = (now - self._window_start).nanoseconds * 1e-9
        if elapsed <= 0.0 and self._window_frames == 0:
            return  # simulated time stands still: nothing to rate yet
        array = DiagnosticArray()
        array.header.stamp = now.to_msg()
        array.status = [self._input_status(elapsed), self._landmark_status()]
        self._diagnostics.publish(array)
        self._window_start = now
        self._window_frames = self._window_missing = self._window_lost = 0


def _parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="tracker",
        description="Colour-blob landmark tracker (managed node): subscribes image (raw) or "
                    "image/compressed (transport:=compressed); publishes bearings "
                    "(sensor_msgs/JointState), markers, debug_image and /diagnostics.",
        epilog="ROS arguments: --ros-args --params-file config/tracker.yaml "
               "-r image:=/camera/image -p transport:=compressed -p autostart:=false")


def main(args: list[str] | None = None) -> None:
    """Run the tracker node until shutdown."""
    from rclpy.utilities import remove_ros_args

    _parser().parse_args(remove_ros_args(list(sys.argv if args is None else args))[1:])
    apply_large_image_profile()  # debug_image is a full-size raw image (before rclpy.init)
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = TrackerNode()
        if node.get_parameter("autostart").value and node._config is None:
            print("tracker: configure failed (see the error above)", flush=True)
            status = 1
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"tracker: {exc}", flush=True)
        status = 1
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT/SIGTERM arrived while the node was being built or a callback ran:
        # rcl calls fail on the shut-down context; that is a normal exit.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if status:
        raise SystemExit(status)


__all__ = ["TrackerNode", "config_from_parameters", "main"]
