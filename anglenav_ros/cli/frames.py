"""Frames for the ``track`` and ``calibrate`` tools: image files or a bag's image topic."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from anglenav_ros.common.errors import BagError, ImageError
from anglenav_ros.vision.image_codec import decode_compressed, image_from_msg_fields

__all__ = ["Frame", "count_frames", "is_bag", "iter_frames", "message_image"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


@dataclass(frozen=True)
class Frame:
    """One input frame: a name for the output, the BGR image (or the reason it is bad)."""

    name: str
    image: np.ndarray | None
    stamp: float | None = None
    error: str | None = None


def is_bag(path: str | Path) -> bool:
    """Return True for a rosbag2 directory (metadata.yaml) or a bare .mcap file."""
    p = Path(path)
    return (p.is_dir() and (p / "metadata.yaml").exists()) or p.suffix == ".mcap"


def message_image(msg: Any) -> np.ndarray:
    """BGR image of a sensor_msgs Image or CompressedImage message (ImageError if bad)."""
    if hasattr(msg, "format"):
        return decode_compressed(msg.format, msg.data)
    return image_from_msg_fields(msg.encoding, msg.width, msg.height, msg.step, msg.data)


def _image_topics(path: str | Path) -> dict[str, str]:
    from anglenav_ros.bagio.bag import bag_info

    info = bag_info(path)
    return {t.name: t.msgtype for t in info.topics.values() if t.msgtype in IMAGE_TYPES}


def _bag_topic(path: str | Path, topic: str | None) -> str:
    """Return the bag's image topic ``topic`` names, or its only one when ``topic`` is None.

    ``topic`` matches the stored name with or without the leading slash.
    """
    from anglenav_ros.bagio.bag import same_topic

    topics = _image_topics(path)
    if topic is not None:
        hits = [t for t in topics if t == topic] or [t for t in topics if same_topic(t, topic)]
        if not hits:
            raise BagError(f"{path}: no image topic {topic!r} (image topics: "
                           f"{sorted(topics) or 'none'})")
        return hits[0]
    if len(topics) != 1:
        raise BagError(f"{path}: {len(topics)} image topics {sorted(topics)}; choose one with "
                       "--topic")
    return next(iter(topics))


def count_frames(inputs: Sequence[str], topic: str | None = None) -> int:
    """Number of frames :func:`iter_frames` will yield (for the progress bar)."""
    total = 0
    for item in inputs:
        if is_bag(item):
            from anglenav_ros.bagio.bag import bag_info

            name = _bag_topic(item, topic)
            total += bag_info(item).topics[name].message_count
        else:
            total += 1
    return max(total, 1)


def iter_frames(inputs: Sequence[str], topic: str | None = None) -> Iterator[Frame]:
    """Yield the frames of image files (PNG/JPEG) and bags, in the order given.

    A file that cannot be read or decoded, and a bag message that does not deserialize,
    gives a Frame with ``error`` set (the tools report it and go on); a missing or
    corrupt bag raises BagError.
    """
    for item in inputs:
        if is_bag(item):
            from anglenav_ros.bagio.bag import iter_decoded

            name = _bag_topic(item, topic)
            for index, (raw, msg, error) in enumerate(iter_decoded(item, topics=[name])):
                t_ns = raw.t_ns
                label = f"{item}:{name}#{index}"
                if msg is None:
                    yield Frame(label, None, t_ns * 1e-9, error)
                    continue
                stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                try:
                    yield Frame(label, message_image(msg), stamp or t_ns * 1e-9)
                except ImageError as exc:
                    yield Frame(label, None, stamp or t_ns * 1e-9, str(exc))
            continue
        path = Path(item)
        if not path.is_file():
            yield Frame(item, None, None, f"{item}: no such image file")
            continue
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            yield Frame(item, None, None, f"{item}: not a readable PNG/JPEG image")
            continue
        yield Frame(item, image)
