"""sensor_msgs/Image and CompressedImage fields to BGR arrays, with errors that say why not.

ROS-free: callers pass the message's fields (``encoding, width, height, step, data`` or
``format, data``), so nodes, the ``track``/``calibrate`` tools and bag readers share one
conversion.  Every failure is an :class:`~anglenav_ros.common.errors.ImageError` naming the
problem (unknown encoding, wrong size, corrupt compression).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from anglenav_ros.common.errors import ImageError

__all__ = ["SUPPORTED_ENCODINGS", "decode_compressed", "image_from_msg_fields",
           "image_to_msg_fields"]

#: Raw encodings accepted (channels, conversion to BGR).
SUPPORTED_ENCODINGS: dict[str, tuple[int, int | None]] = {
    "bgr8": (3, None),
    "rgb8": (3, cv2.COLOR_RGB2BGR),
    "bgra8": (4, cv2.COLOR_BGRA2BGR),
    "rgba8": (4, cv2.COLOR_RGBA2BGR),
    "mono8": (1, cv2.COLOR_GRAY2BGR),
    "8uc1": (1, cv2.COLOR_GRAY2BGR),
    "8uc3": (3, None),
}

_MAX_PIXELS = 64_000_000


def _as_bytes(data: bytes | bytearray | memoryview | Sequence[int] | np.ndarray) -> bytes:
    if isinstance(data, (bytes, bytearray, memoryview)):
        return bytes(data)
    if isinstance(data, np.ndarray):
        return data.astype(np.uint8, copy=False).tobytes()
    try:
        return bytes(data)
    except (TypeError, ValueError) as exc:
        raise ImageError(f"image data is not a byte sequence: {exc}") from None


def image_from_msg_fields(encoding: str, width: int, height: int, step: int,
                          data: bytes | bytearray | memoryview | Sequence[int] | np.ndarray,
                          ) -> np.ndarray:
    """Return an HxWx3 uint8 BGR copy of a sensor_msgs/Image's pixels.

    Encodings: bgr8, rgb8, bgra8, rgba8, mono8 (grey copied to all channels).
    ``step`` (bytes per row) may exceed ``width * channels`` (row padding).  Raises
    ImageError on an unknown encoding, a zero or implausible size, a step too small for
    a row, or fewer bytes than ``step * height``.
    """
    key = str(encoding).strip().lower()
    if key not in SUPPORTED_ENCODINGS:
        raise ImageError(f"unsupported image encoding {encoding!r} "
                         f"(supported: {', '.join(sorted(SUPPORTED_ENCODINGS))})")
    channels, conversion = SUPPORTED_ENCODINGS[key]
    width, height, step = int(width), int(height), int(step)
    if width <= 0 or height <= 0 or width * height > _MAX_PIXELS:
        raise ImageError(f"image size {width}x{height} is empty or implausible")
    if step < width * channels:
        raise ImageError(f"image step {step} is smaller than a {encoding} row "
                         f"({width} x {channels} = {width * channels} bytes)")
    raw = _as_bytes(data)
    if len(raw) < step * height:
        raise ImageError(f"image data has {len(raw)} bytes, {encoding} {width}x{height} with "
                         f"step {step} needs {step * height}")
    rows = np.frombuffer(raw, dtype=np.uint8, count=step * height).reshape(height, step)
    pixels = rows[:, :width * channels].reshape(height, width, channels)
    if conversion is None:
        return np.ascontiguousarray(pixels).copy()
    return cv2.cvtColor(np.ascontiguousarray(pixels), conversion)


def decode_compressed(fmt: str, data: bytes | bytearray | memoryview | Sequence[int]
                      | np.ndarray) -> np.ndarray:
    """Decode a sensor_msgs/CompressedImage (JPEG or PNG) into HxWx3 uint8 BGR.

    ``fmt`` is the message's format string (e.g. ``"jpeg"``, ``"bgr8; jpeg compressed
    bgr8"``, ``"png"``); an empty format is accepted when the bytes are JPEG or PNG.
    Raises ImageError on another format, empty data or data that does not decode.
    """
    raw = _as_bytes(data)
    text = str(fmt).lower()
    if not raw:
        raise ImageError(f"compressed image ({fmt!r}) has no data")
    is_jpeg, is_png = raw[:3] == b"\xff\xd8\xff", raw[:8] == b"\x89PNG\r\n\x1a\n"
    named = "jpeg" in text or "jpg" in text or "png" in text
    if not named and text.strip():
        raise ImageError(f"unsupported compressed image format {fmt!r} (JPEG or PNG only)")
    if not (is_jpeg or is_png):
        raise ImageError(f"compressed image ({fmt!r}) is neither JPEG nor PNG data "
                         f"(starts with {raw[:8].hex()})")
    image = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ImageError(f"compressed image ({fmt!r}, {len(raw)} bytes) is corrupt: "
                         "it does not decode")
    if is_jpeg and not raw.rstrip(b"\x00").endswith(b"\xff\xd9"):
        # OpenCV fills a truncated JPEG with grey and only warns: refuse it instead.
        raise ImageError(f"compressed image ({fmt!r}, {len(raw)} bytes) is a truncated JPEG "
                         "(no end-of-image marker)")
    return image


def image_to_msg_fields(image: np.ndarray) -> tuple[str, int, int, int, bytes]:
    """Return ``(encoding, width, height, step, data)`` of a BGR (or grey) uint8 image."""
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or \
            (image.ndim == 3 and image.shape[2] != 3):
        raise ImageError(f"expected an HxW or HxWx3 uint8 image, got {image.shape} "
                         f"{image.dtype}")
    h, w = image.shape[:2]
    if image.ndim == 2:
        return "mono8", w, h, w, np.ascontiguousarray(image).tobytes()
    return "bgr8", w, h, 3 * w, np.ascontiguousarray(image).tobytes()
