"""sensor_msgs/Image and CompressedImage fields to BGR arrays, with errors that say why not.

ROS-free: callers pass the message's fields (``encoding, width, height, step, data`` or
``format, data``), so nodes, the ``track``/``calibrate`` tools and bag readers share one
conversion.  Every failure is an :class:`~anglenav_ros.common.errors.ImageError` naming the
problem (unknown encoding, wrong size, corrupt compression).
"""

from __future__ import annotations

import os
import re
import struct
import sys
import tempfile
import threading
import zlib
from collections.abc import Sequence

import cv2
import numpy as np

from anglenav_ros.common.errors import ImageError

__all__ = ["MAX_PIXELS", "SUPPORTED_ENCODINGS", "compressed_image_size", "decode_compressed",
           "image_from_msg_fields", "image_to_msg_fields"]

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

#: Default cap on decoded pixels (16 Mpx: 4096 x 4096, about 50 MB of BGR).
MAX_PIXELS = 16_777_216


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
                          *, expect_size: tuple[int, int] | None = None,
                          max_pixels: int = MAX_PIXELS) -> np.ndarray:
    """Return an HxWx3 uint8 BGR copy of a sensor_msgs/Image's pixels.

    Encodings: bgr8, rgb8, bgra8, rgba8, mono8 (grey copied to all channels).
    ``step`` (bytes per row) may exceed ``width * channels`` (row padding).  Raises
    ImageError on an unknown encoding; a zero size, one
    other than ``expect_size`` (``(width, height)``, when given) or one of more than
    ``max_pixels``; a step too small for a row; or data that is
    not exactly ``step * height`` bytes (as sensor_msgs/Image requires).
    """
    key = str(encoding).strip().lower()
    if key not in SUPPORTED_ENCODINGS:
        raise ImageError(f"unsupported image encoding {encoding!r} "
                         f"(supported: {', '.join(sorted(SUPPORTED_ENCODINGS))})")
    channels, conversion = SUPPORTED_ENCODINGS[key]
    width, height, step = int(width), int(height), int(step)
    if width <= 0 or height <= 0:
        raise ImageError(f"image size {width}x{height} is empty")
    if expect_size is not None and (width, height) != tuple(expect_size):
        raise ImageError(f"image is {width}x{height}, the camera model expects "
                         f"{expect_size[0]}x{expect_size[1]}")
    if width * height > max_pixels:
        raise ImageError(f"image size {width}x{height} is more than the cap of "
                         f"{max_pixels} pixels")
    row = width * channels
    if step < row:
        raise ImageError(f"image step {step} is smaller than a {encoding} row "
                         f"({width} x {channels} = {row} bytes)")
    raw = _as_bytes(data)
    if len(raw) != step * height:
        raise ImageError(f"image data has {len(raw)} bytes, {encoding} {width}x{height} with "
                         f"step {step} needs {step * height}")
    rows = np.frombuffer(raw, dtype=np.uint8, count=step * height).reshape(height, step)
    pixels = rows[:, :row].reshape(height, width, channels)
    if conversion is None:
        return np.ascontiguousarray(pixels).copy()
    return cv2.cvtColor(np.ascontiguousarray(pixels), conversion)


def compressed_image_size(data: bytes | bytearray | memoryview | Sequence[int] | np.ndarray,
                          ) -> tuple[str, int, int]:
    """Return ``(kind, width, height)`` of JPEG or PNG data, read from its header only.

    PNG: the IHDR chunk (first, 13 bytes, CRC checked).  JPEG: the segments are walked
    from SOI to the first frame header (SOF0-SOF15 less DHT/JPG/DAC); a scan, an end of
    image or the end of the data before it, a zero height (DNL) or a segment length
    that runs past the data is an ImageError.  Nothing is decompressed, so a small file
    that declares a huge image costs nothing.
    """
    raw = _as_bytes(data)
    if raw[:8] == _PNG_SIGNATURE:
        return ("png", *_png_size(raw))
    if raw[:2] == b"\xff\xd8":
        return ("jpeg", *_jpeg_frame(raw)[:2])
    raise ImageError(f"compressed image is neither JPEG nor PNG data "
                     f"(starts with {raw[:8].hex()})")


def decode_compressed(fmt: str, data: bytes | bytearray | memoryview | Sequence[int]
                      | np.ndarray, *, expect_size: tuple[int, int] | None = None,
                      max_pixels: int = MAX_PIXELS) -> np.ndarray:
    """Decode a sensor_msgs/CompressedImage (JPEG or PNG) into HxWx3 uint8 BGR.

    ``fmt`` is the message's format string (e.g. ``"jpeg"``, ``"bgr8; jpeg compressed
    bgr8"``, ``"png"``); an empty format is accepted when the bytes are JPEG or PNG.
    Before anything is decompressed the size is read from the header
    (:func:`compressed_image_size`) and refused when it is not ``expect_size``
    (``(width, height)``, when given) or has more than ``max_pixels`` pixels.  A PNG
    must be whole (every chunk's CRC, IEND last); a JPEG must be whole too: every scan
    has entropy-coded data, the last marker is EOI, and the decoder reports no
    premature end or corrupt data (libjpeg only warns and fills the rest with grey;
    its warnings are read here and refused).  Decoder failures (``cv2.error``,
    ``MemoryError``) become ImageError.  Raises ImageError naming the problem.
    """
    raw = _as_bytes(data)
    text = str(fmt).lower()
    what = f"compressed image ({fmt!r}, {len(raw)} bytes)"
    if not raw:
        raise ImageError(f"compressed image ({fmt!r}) has no data")
    named = "jpeg" in text or "jpg" in text or "png" in text
    if not named and text.strip():
        raise ImageError(f"unsupported compressed image format {fmt!r} (JPEG or PNG only)")
    if raw[:8] == _PNG_SIGNATURE:
        kind = "png"
        width, height = _png_size(raw)
    elif raw[:3] == b"\xff\xd8\xff":
        kind = "jpeg"
        width, height, scans_end = _jpeg_frame(raw)
    else:
        raise ImageError(f"compressed image ({fmt!r}) is neither JPEG nor PNG data "
                         f"(starts with {raw[:8].hex()})")
    if expect_size is not None and (width, height) != tuple(expect_size):
        raise ImageError(f"{what} declares {width}x{height} pixels, the camera model "
                         f"expects {expect_size[0]}x{expect_size[1]}: not decoded")
    if width * height > max_pixels:
        raise ImageError(f"{what} declares {width}x{height} pixels, more than the cap of "
                         f"{max_pixels}: not decoded")
    if kind == "png":
        _check_png_chunks(raw, what)
    else:
        _check_jpeg_scans(raw, scans_end, what)
    image, warnings = _imdecode(raw)
    if image is None:
        raise ImageError(f"{what} is corrupt: it does not decode"
                         + (f" ({warnings})" if warnings else ""))
    if kind == "jpeg" and warnings:
        raise ImageError(f"{what} is a truncated or corrupt JPEG: the decoder reports "
                         f"{warnings!r}")
    if image.shape[1] != width or image.shape[0] != height:
        raise ImageError(f"{what} decoded to {image.shape[1]}x{image.shape[0]}, its header "
                         f"declares {width}x{height}")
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


# -- headers ---------------------------------------------------------------------------

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: JPEG markers that carry no length field: TEM, RST0-RST7 (SOI and EOI handled apart).
_STANDALONE = {0x01, *range(0xD0, 0xD8)}
#: Start-of-frame markers (SOF0-SOF15 less DHT 0xC4, JPG 0xC8 and DAC 0xCC).
_SOF = set(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
_SOS, _EOI = 0xDA, 0xD9


def _png_size(raw: bytes) -> tuple[int, int]:
    if len(raw) < 33:
        raise ImageError(f"PNG data of {len(raw)} bytes is too short for its header")
    length, kind = struct.unpack(">I4s", raw[8:16])
    if kind != b"IHDR" or length != 13:
        raise ImageError("PNG data does not start with a 13-byte IHDR chunk")
    if zlib.crc32(raw[12:29]) != struct.unpack(">I", raw[29:33])[0]:
        raise ImageError("PNG header (IHDR) fails its CRC check")
    width, height = struct.unpack(">II", raw[16:24])
    if width == 0 or height == 0:
        raise ImageError(f"PNG header declares an empty image ({width}x{height})")
    return width, height


def _check_png_chunks(raw: bytes, what: str) -> None:
    """Every chunk inside the data with a good CRC, an IDAT, and IEND as the last one."""
    pos, seen_idat = 8, False
    while True:
        if pos + 12 > len(raw):
            raise ImageError(f"{what} is a truncated PNG (no IEND chunk)")
        length, kind = struct.unpack(">I4s", raw[pos:pos + 8])
        end = pos + 12 + length
        if end > len(raw):
            raise ImageError(f"{what} is a truncated PNG (chunk {kind!r} runs past the "
                             "end of the data)")
        crc = struct.unpack(">I", raw[end - 4:end])[0]
        if zlib.crc32(raw[pos + 4:end - 4]) != crc:
            raise ImageError(f"{what} is a corrupt PNG (chunk {kind!r} fails its CRC check)")
        seen_idat = seen_idat or kind == b"IDAT"
        if kind == b"IEND":
            if not seen_idat:
                raise ImageError(f"{what} is a PNG without image data (no IDAT chunk)")
            return
        pos = end


def _jpeg_segments(raw: bytes, pos: int) -> tuple[int, int, int]:
    """Next marker at or after ``pos`` (fill bytes skipped): ``(marker, start, end)``.

    ``start`` is the offset of the marker's 0xFF, ``end`` the offset after its segment
    (after the marker itself for a marker without a length).
    """
    if pos >= len(raw) or raw[pos] != 0xFF:
        raise ImageError(f"JPEG data has no marker at byte {pos} (a segment is damaged)")
    start = pos
    while pos < len(raw) and raw[pos] == 0xFF:
        pos += 1
    if pos >= len(raw):
        raise ImageError("JPEG data ends inside a marker (truncated)")
    marker = raw[pos]
    pos += 1
    if marker in _STANDALONE or marker in (0xD8, _EOI):
        return marker, start, pos
    if pos + 2 > len(raw):
        raise ImageError(f"JPEG data ends inside the length of marker 0x{marker:02X}")
    length = (raw[pos] << 8) | raw[pos + 1]
    if length < 2 or pos + length > len(raw):
        raise ImageError(f"JPEG segment 0x{marker:02X} at byte {start} declares {length} "
                         "bytes, past the end of the data (truncated)")
    return marker, start, pos + length


def _jpeg_frame(raw: bytes) -> tuple[int, int, int]:
    """``(width, height, offset after the frame header)`` from a JPEG's SOF segment."""
    pos = 2
    while True:
        marker, start, end = _jpeg_segments(raw, pos)
        if marker in _SOF:
            if end - start < 10:
                raise ImageError("JPEG frame header (SOF) is too short")
            height, width = struct.unpack(">HH", raw[start + 5:start + 9])
            if height == 0 or width == 0:
                raise ImageError(f"JPEG frame header declares {width}x{height} (a zero "
                                 "height defined later by DNL is not supported)")
            return width, height, end
        if marker in (_SOS, _EOI):
            raise ImageError("JPEG data has no frame header (SOF) before its "
                             + ("first scan" if marker == _SOS else "end marker"))
        pos = end


def _check_jpeg_scans(raw: bytes, pos: int, what: str) -> None:
    """Segments, then each scan's entropy-coded data, up to an EOI that ends the data.

    Only zero padding may follow the EOI.  A scan with no entropy-coded bytes, a marker
    that cannot appear there, or data that ends before EOI is an ImageError.
    """
    scans = 0
    while True:
        try:
            marker, start, end = _jpeg_segments(raw, pos)
        except ImageError as exc:
            raise ImageError(f"{what} is a truncated or corrupt JPEG: {exc}") from None
        if marker == _EOI:
            if scans == 0:
                raise ImageError(f"{what} is a JPEG without a scan (no image data)")
            if raw[end:].strip(b"\x00"):
                raise ImageError(f"{what}: {len(raw) - end} bytes of data after the JPEG end "
                                 "marker")
            return
        if marker in _SOF or marker == 0xD8:
            raise ImageError(f"{what}: a second JPEG frame or image starts at byte {start}")
        pos = end
        if marker != _SOS:
            continue
        scans += 1
        pos = _entropy_end(raw, end)
        if pos >= len(raw):
            raise ImageError(f"{what} is a truncated JPEG: the data ends inside scan {scans} "
                             "(no end-of-image marker)")
        if pos == end:
            raise ImageError(f"{what} is a corrupt JPEG: scan {scans} has no entropy-coded "
                             "data")


def _entropy_end(raw: bytes, pos: int) -> int:
    """Offset of the first marker after entropy-coded data at ``pos`` (RSTn and 0xFF00 skip).

    The data's end when no marker follows (the caller reports it as truncated).
    """
    while True:
        found = raw.find(b"\xff", pos)
        if found < 0 or found + 1 >= len(raw):
            return len(raw)
        following = raw[found + 1]
        if following == 0x00 or 0xD0 <= following <= 0xD7:
            pos = found + 2
        else:
            return found


# -- decoding --------------------------------------------------------------------------

_STDERR_LOCK = threading.Lock()


def _imdecode(raw: bytes) -> tuple[np.ndarray | None, str]:
    """``cv2.imdecode`` with libjpeg's warnings (written to stderr) captured and returned.

    Other output written to stderr meanwhile (by any thread) is passed on afterwards.
    """
    buffer = np.frombuffer(raw, dtype=np.uint8)
    try:
        os.fstat(2)
    except OSError:  # no stderr to read the decoder's warnings from: decode as it is
        return _plain_imdecode(buffer)
    with _STDERR_LOCK, tempfile.TemporaryFile() as sink:
        try:
            sys.stderr.flush()
        except (OSError, ValueError, AttributeError):
            pass
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            try:
                image = cv2.imdecode(buffer, cv2.IMREAD_COLOR)
            except cv2.error as exc:
                image, failure = None, f"cv2.error: {str(exc).strip().splitlines()[-1]}"
            except MemoryError:
                image, failure = None, "out of memory"
            else:
                failure = ""
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        sink.seek(0)
        captured = sink.read().decode("utf-8", "replace")
    warnings: list[str] = []
    others: list[str] = []
    for line in captured.splitlines():
        (warnings if _REFUSED.search(line) else others).append(line.strip())
    if others:
        sys.stderr.write("\n".join(others) + "\n")
    return image, "; ".join(t for t in (failure, *warnings) if t)


def _plain_imdecode(buffer: np.ndarray) -> tuple[np.ndarray | None, str]:
    try:
        return cv2.imdecode(buffer, cv2.IMREAD_COLOR), ""
    except cv2.error as exc:
        return None, f"cv2.error: {str(exc).strip().splitlines()[-1]}"
    except MemoryError:
        return None, "out of memory"


#: Decoder messages that mean lost or damaged data (libjpeg: "Premature end of JPEG
#: file", "Corrupt JPEG data: premature end of data segment", "... extraneous bytes").
_REFUSED = re.compile(r"corrupt|premature|invalid|bogus|huffman|extraneous", re.IGNORECASE)
