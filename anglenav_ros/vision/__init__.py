"""Vision, ROS-free: panoramic cameras, colour models, blobs, the tracker, image decoding."""

from __future__ import annotations

from anglenav_ros.vision.annotate import annotate_frame, class_map
from anglenav_ros.vision.blobs import (
    BandDetector,
    Candidate,
    DetectionSettings,
    Shape,
    band_row_indices,
    find_runs,
    measure_shape,
    strip_row_indices,
    subpixel_edges,
)
from anglenav_ros.vision.camera import (
    CatadioptricCamera,
    CylindricalCamera,
    PanoramicCamera,
    camera_from_config,
    circular_mean,
)
from anglenav_ros.vision.colour import (
    BITS,
    ColourClassifier,
    ColourModel,
    chromaticity,
    learn_colour_model,
)
from anglenav_ros.vision.image_codec import (
    SUPPORTED_ENCODINGS,
    decode_compressed,
    image_from_msg_fields,
    image_to_msg_fields,
)
from anglenav_ros.vision.synthetic_panorama import (
    LAB_BGR,
    Bar,
    Effects,
    Truth,
    bar_for_cylinder,
    render_bars,
)
from anglenav_ros.vision.tracker import BlobTracker, Detection, draw_detections
from anglenav_ros.vision.tracker_config import (
    NODE_KEYS,
    LandmarkSettings,
    TrackerConfig,
    TrackingSettings,
    camera_to_dict,
    default_config_path,
    flatten_parameters,
    nest_parameters,
    ros_parameters,
)

__all__ = [
    "BITS",
    "BandDetector",
    "Bar",
    "BlobTracker",
    "Candidate",
    "CatadioptricCamera",
    "ColourClassifier",
    "ColourModel",
    "CylindricalCamera",
    "Detection",
    "DetectionSettings",
    "Effects",
    "LAB_BGR",
    "LandmarkSettings",
    "NODE_KEYS",
    "PanoramicCamera",
    "SUPPORTED_ENCODINGS",
    "Shape",
    "TrackerConfig",
    "TrackingSettings",
    "Truth",
    "annotate_frame",
    "band_row_indices",
    "bar_for_cylinder",
    "camera_from_config",
    "camera_to_dict",
    "chromaticity",
    "circular_mean",
    "class_map",
    "decode_compressed",
    "default_config_path",
    "draw_detections",
    "find_runs",
    "flatten_parameters",
    "image_from_msg_fields",
    "image_to_msg_fields",
    "learn_colour_model",
    "measure_shape",
    "nest_parameters",
    "render_bars",
    "ros_parameters",
    "strip_row_indices",
    "subpixel_edges",
]
