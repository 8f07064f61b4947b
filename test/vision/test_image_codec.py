"""image_codec: sensor_msgs Image / CompressedImage fields to BGR, and the errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from anglenav_ros.common.errors import ImageError
from anglenav_ros.vision.image_codec import (
    decode_compressed,
    image_from_msg_fields,
    image_to_msg_fields,
)

RNG = np.random.default_rng(3)
BGR = RNG.integers(0, 256, (12, 20, 3), dtype=np.uint8)


@pytest.mark.parametrize("encoding,convert", [("bgr8", None), ("rgb8", cv2.COLOR_BGR2RGB),
                                              ("bgra8", cv2.COLOR_BGR2BGRA),
                                              ("rgba8", cv2.COLOR_BGR2RGBA)])
def test_colour_encodings(encoding: str, convert: int | None) -> None:
    pixels = BGR if convert is None else cv2.cvtColor(BGR, convert)
    channels = pixels.shape[2]
    out = image_from_msg_fields(encoding, 20, 12, 20 * channels, pixels.tobytes())
    np.testing.assert_array_equal(out, BGR)


def test_mono_and_row_padding() -> None:
    grey = RNG.integers(0, 256, (5, 7), dtype=np.uint8)
    padded = np.zeros((5, 8), np.uint8)
    padded[:, :7] = grey
    out = image_from_msg_fields("mono8", 7, 5, 8, padded.tobytes())
    assert out.shape == (5, 7, 3)
    np.testing.assert_array_equal(out[..., 1], grey)


def test_raw_errors_name_the_problem() -> None:
    with pytest.raises(ImageError, match="unsupported image encoding 'yuv422'"):
        image_from_msg_fields("yuv422", 20, 12, 40, bytes(480))
    with pytest.raises(ImageError, match="needs 720"):
        image_from_msg_fields("bgr8", 20, 12, 60, bytes(100))
    with pytest.raises(ImageError, match="step 30 is smaller"):
        image_from_msg_fields("bgr8", 20, 12, 30, bytes(720))
    with pytest.raises(ImageError, match="empty or implausible"):
        image_from_msg_fields("bgr8", 0, 12, 0, b"")


def test_compressed_round_trip_and_errors() -> None:
    ok, png = cv2.imencode(".png", BGR)
    np.testing.assert_array_equal(decode_compressed("png", png.tobytes()), BGR)
    ok, jpeg = cv2.imencode(".jpg", BGR)
    assert decode_compressed("bgr8; jpeg compressed bgr8", jpeg.tobytes()).shape == (12, 20, 3)
    with pytest.raises(ImageError, match="truncated JPEG|corrupt"):
        decode_compressed("jpeg", jpeg.tobytes()[:-20])
    with pytest.raises(ImageError, match="no data"):
        decode_compressed("jpeg", b"")
    with pytest.raises(ImageError, match="neither JPEG nor PNG"):
        decode_compressed("jpeg", b"\x00" * 50)
    with pytest.raises(ImageError, match="unsupported compressed image format 'tiff'"):
        decode_compressed("tiff", png.tobytes())


def test_image_to_msg_fields_round_trip() -> None:
    encoding, w, h, step, data = image_to_msg_fields(BGR)
    np.testing.assert_array_equal(image_from_msg_fields(encoding, w, h, step, data), BGR)
    with pytest.raises(ImageError):
        image_to_msg_fields(BGR.astype(np.float32))
