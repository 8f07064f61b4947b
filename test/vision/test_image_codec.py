"""image_codec: sensor_msgs Image / CompressedImage fields to BGR, and the errors."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest

from anglenav_ros.common.errors import ImageError
from anglenav_ros.vision import image_codec
from anglenav_ros.vision.image_codec import (
    compressed_image_size,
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
    with pytest.raises(ImageError, match="size 0x12 is empty"):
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


# -- hostile and damaged input (issue: images that cannot exhaust the tracker) ---------

def _png_chunk(kind: bytes, payload: bytes) -> bytes:
    return (struct.pack(">I", len(payload)) + kind + payload
            + struct.pack(">I", zlib.crc32(kind + payload)))


def _png_bomb(width: int = 20000, height: int = 20000, size: int = 1 << 20) -> bytes:
    """A PNG of about ``size`` bytes whose header declares width x height RGB pixels."""
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    data = zlib.compress(np.random.default_rng(0).bytes(size), 1)
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", header) + _png_chunk(b"IDAT", data)
            + _png_chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def panorama() -> np.ndarray:
    """A realistic 1024x256 frame (noise, blur, landmarks) as a camera would send it."""
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world
    from anglenav_ros.vision.camera import CylindricalCamera

    return Renderer(load_lab_world(), CylindricalCamera(1024, 256), seed=2).render(
        6.0, 1.2, 1.4).image


def test_sizes_come_from_the_headers(panorama: np.ndarray) -> None:
    ok, jpeg = cv2.imencode(".jpg", panorama)
    assert compressed_image_size(jpeg.tobytes()) == ("jpeg", 1024, 256)
    ok, png = cv2.imencode(".png", BGR)
    assert compressed_image_size(png.tobytes()) == ("png", 20, 12)
    progressive = cv2.imencode(".jpg", panorama, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])[1]
    assert compressed_image_size(progressive.tobytes()) == ("jpeg", 1024, 256)
    np.testing.assert_array_equal(decode_compressed("jpeg", progressive.tobytes()),
                                  cv2.imdecode(progressive, cv2.IMREAD_COLOR))
    assert compressed_image_size(_png_bomb(size=1000)) == ("png", 20000, 20000)
    with pytest.raises(ImageError, match="no frame header"):
        compressed_image_size(b"\xff\xd8\xff\xda\x00\x02")
    with pytest.raises(ImageError, match="past the end"):
        compressed_image_size(jpeg.tobytes()[:30])


def test_decompression_bomb_is_refused_before_decoding() -> None:
    bomb = _png_bomb()
    assert len(bomb) > 1_000_000
    with pytest.raises(ImageError, match="20000x20000 pixels, more than the cap .*not decoded"):
        decode_compressed("png", bomb)
    with pytest.raises(ImageError, match="declares 20000x20000 pixels, the camera model "
                                         "expects 1024x256: not decoded"):
        decode_compressed("png", bomb, expect_size=(1024, 256), max_pixels=10**12)
    small = _png_bomb(64, 64, 100)  # within the cap: decoded, and short of data
    with pytest.raises(ImageError, match="corrupt"):
        decode_compressed("png", small)


@pytest.mark.parametrize("kept", [0.3, 0.9, 0.99, 0.999, 0.9999])
def test_truncated_jpeg_is_refused_with_or_without_an_end_marker(panorama: np.ndarray,
                                                                 kept: float) -> None:
    jpeg = cv2.imencode(".jpg", panorama, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()
    cut = jpeg[:int(len(jpeg) * kept)]
    with pytest.raises(ImageError, match="truncated or corrupt JPEG: the decoder reports "
                                         "'Corrupt JPEG data: premature end"):
        decode_compressed("jpeg", cut + b"\xff\xd9")
    with pytest.raises(ImageError, match="truncated JPEG: the data ends inside scan 1"):
        decode_compressed("jpeg", cut)


def test_corrupt_data_is_refused(panorama: np.ndarray) -> None:
    jpeg = cv2.imencode(".jpg", panorama)[1].tobytes()
    rng = np.random.default_rng(1)
    for _ in range(5):
        damaged = bytearray(jpeg)
        for index in rng.integers(1000, len(jpeg) - 10, 20):
            damaged[index] = int(rng.integers(0, 256))
        with pytest.raises(ImageError, match="corrupt"):
            decode_compressed("jpeg", bytes(damaged))
    with pytest.raises(ImageError, match="after the JPEG end marker"):
        decode_compressed("jpeg", jpeg + b"more")
    png = cv2.imencode(".png", panorama)[1].tobytes()
    with pytest.raises(ImageError, match="fails its CRC check"):
        decode_compressed("png", png[:100] + bytes([png[100] ^ 1]) + png[101:])
    with pytest.raises(ImageError, match="truncated PNG"):
        decode_compressed("png", png[:-20])
    np.testing.assert_array_equal(decode_compressed("png", png), panorama)


def test_decoder_errors_become_image_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    png = cv2.imencode(".png", BGR)[1].tobytes()

    def fail(*_: object) -> None:
        raise MemoryError

    monkeypatch.setattr(image_codec.cv2, "imdecode", fail)
    with pytest.raises(ImageError, match="out of memory"):
        decode_compressed("png", png)

    def cv_fail(*_: object) -> None:
        raise cv2.error("OpenCV(4) imgcodecs: error: (-215:Assertion failed) size")

    monkeypatch.setattr(image_codec.cv2, "imdecode", cv_fail)
    with pytest.raises(ImageError, match="cv2.error"):
        decode_compressed("png", png)


def test_raw_images_must_match_their_fields() -> None:
    data = BGR.tobytes()
    with pytest.raises(ImageError, match="has 721 bytes"):
        image_from_msg_fields("bgr8", 20, 12, 60, data + b"\x00")  # longer than step*height
    with pytest.raises(ImageError, match="has 720 bytes, rgba8 20x12 with step 80 needs 960"):
        image_from_msg_fields("rgba8", 20, 12, 80, data)  # bgr8 bytes labelled rgba8
    with pytest.raises(ImageError, match="camera model expects 1024x256"):
        image_from_msg_fields("bgr8", 20, 12, 60, data, expect_size=(1024, 256))
    with pytest.raises(ImageError, match="more than the cap of 100 pixels"):
        image_from_msg_fields("bgr8", 20, 12, 60, data, max_pixels=100)
    np.testing.assert_array_equal(
        image_from_msg_fields("bgr8", 20, 12, 60, data, expect_size=(20, 12)), BGR)
