"""Parameters of the ``tracker`` node: names, defaults, descriptors, validation.

The tracker's own configuration (camera model, one colour model per landmark,
detection and tracking settings) comes from config/tracker.yaml's keys
(:class:`~anglenav_ros.vision.tracker.TrackerConfig`); the node adds its own
(:data:`NODE_DEFAULTS`).  Each parameter is declared with a description and a range,
and a change is validated as a whole (:func:`check_node_values`,
:func:`config_from_parameters`) before it is accepted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.vision.image_codec import MAX_PIXELS
from anglenav_ros.vision.tracker import TrackerConfig, nest_parameters
from anglenav_ros.vision.tracker_config import LANDMARK_PARAMETER_KINDS

__all__ = ["NODE_DEFAULTS", "TRANSPORTS", "check_node_values", "config_from_parameters",
           "descriptor", "expected_image_size", "plain"]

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
#: The node's own parameters (not the tracker's config) and their defaults.
NODE_DEFAULTS: dict[str, Any] = {
    "autostart": True,
    "transport": "raw",
    "base_frame": "base_link",
    "marker_frame": "base_link",
    "marker_length": 3.0,
    "max_image_pixels": MAX_PIXELS,
    "expected_rate": 0.0,
    "diagnostic_updater.period": 1.0,
}
#: image_transport names the node subscribes with: raw -> <image>, compressed ->
#: <image>/compressed (sensor_msgs/CompressedImage, JPEG or PNG).
TRANSPORTS = ("raw", "compressed")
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
    "open_saturation": "gate one-sided along saturation: a more saturated colour of the "
                       "same hue counts as the mean (unset: false)",
    "false_claims": "calibration frame's pixels off the landmark its colour takes, per "
                    "landmark pixel; confidence is scaled by 1 / (1 + it) (unset: 0)",
    "radii": "catadioptric: the landmark's own band [low, high] (px from the ring centre; "
             "unset: the common band)",
    "rows": "cylindrical: the landmark's own band [top, bottom] (image rows; unset: the "
            "common band)",
    "band_vote": "fraction of its band's rows that must show its colour (unset: "
                 "detection.band_vote)",
    "max_gap_px": "gap (panorama columns) closed inside its runs (unset: "
                  "detection.max_gap_px)",
    "band_shifts": "its band is also searched moved by its length this many times toward "
                   "and away from the horizon (a ball; unset: 0)",
    "min_aspect": "least height / width of its blob (unset: detection.min_aspect)",
    "max_aspect": "largest height / width of its blob (unset: no limit)",
    "min_fill": "least fill of its blob's bounding box (unset: detection.min_fill)",
    "min_width_deg": "least apparent width (deg) (unset: no limit)",
    "max_width_deg": "largest apparent width (deg) (unset: no limit)",
    "autostart": "configure and activate at start-up (false: wait for a lifecycle manager)",
    "transport": "image transport: raw (subscribes <image>) or compressed "
                 "(<image>/compressed); <image> is the remapped name of 'image'",
    "base_frame": "frame_id of the bearings: their values are bearings in the base frame "
                  "(the camera's offset and direction applied)",
    "marker_frame": "frame_id of the RViz bearing rays",
    "marker_length": "length (m) of each bearing ray",
    "max_image_pixels": "larger images are refused before decoding (compressed: from the "
                        "header)",
    "expected_rate": "camera frame rate (Hz) for the missing-frame check; 0 = learn it "
                     "from the image stamps",
    "diagnostic_updater.period": "seconds between /diagnostics messages",
}
_RANGES: dict[str, tuple[float, float]] = {
    "camera.width": (8, 16384), "camera.height": (8, 16384), "camera.direction": (-1, 1),
    "camera.offset": (-2 * math.pi, 2 * math.pi), "camera.image_width": (0, 16384),
    "camera.image_height": (0, 16384), "camera.unwrap_width": (8, 16384),
    "camera.unwrap_height": (8, 4096), "max_distance": (0.1, 100.0),
    "min_brightness": (0.0, 254.0), "marker_length": (0.01, 100.0),
    "max_image_pixels": (64, 1 << 28), "expected_rate": (0.0, 1000.0),
    "diagnostic_updater.period": (0.1, 60.0),
}
_READ_ONLY = {"autostart"}
_MODEL_DEFAULTS: dict[str, Any] = {"max_distance": 3.0, "min_brightness": 25.0,
                                   "display_bgr": [255, 255, 255]}
_MODEL_TYPES = {"chromaticity": Parameter.Type.DOUBLE_ARRAY,
                "covariance": Parameter.Type.DOUBLE_ARRAY,
                "max_distance": Parameter.Type.DOUBLE, "min_brightness": Parameter.Type.DOUBLE,
                "display_bgr": Parameter.Type.INTEGER_ARRAY}
_KINDS = {"bool": Parameter.Type.BOOL, "double": Parameter.Type.DOUBLE,
          "double_array": Parameter.Type.DOUBLE_ARRAY, "integer": Parameter.Type.INTEGER}
#: Optional per-landmark keys (calibrate's bands, shape limits, one-sided gate) and their
#: ROS types: declared without a value, so unset ones load as the common settings.
_LANDMARK_OPTIONAL_TYPES = {key: _KINDS[kind]
                            for key, kind in LANDMARK_PARAMETER_KINDS.items()}


def descriptor(name: str, value: Any) -> ParameterDescriptor:
    """Descriptor of a tracker node parameter: description, range, read-only flag."""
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


def plain(value: Any) -> Any:
    """Parameter value -> plain Python (lists for arrays)."""
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return list(value.tolist() if hasattr(value, "tolist") else value)
    return value


def config_from_parameters(values: Mapping[str, Any]) -> TrackerConfig:
    """Build the tracker config from the node's (flat) parameter values."""
    nested = nest_parameters({k: plain(v) for k, v in values.items()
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


def check_node_values(values: Mapping[str, Any]) -> str:
    """Return why the node's own parameter values are unusable ('' when they are fine)."""
    transport = values.get("transport", NODE_DEFAULTS["transport"])
    if transport not in TRANSPORTS:
        return f"transport: expected one of {list(TRANSPORTS)}, got {transport!r}"
    for name in ("base_frame", "marker_frame"):
        if name in values and not str(values[name]).strip():
            return f"{name}: must not be empty"
        if name in values and str(values[name]).startswith("/"):
            return f"{name}: a frame id has no leading slash (REP 105), got {values[name]!r}"
    return ""


def expected_image_size(config: TrackerConfig) -> tuple[int, int] | None:
    """``(width, height)`` the camera model needs, or None when any size will do."""
    camera = config.camera
    width = getattr(camera, "width", getattr(camera, "image_width", None))
    height = getattr(camera, "height", getattr(camera, "image_height", None))
    if width is None or height is None:
        return None
    return int(width), int(height)
