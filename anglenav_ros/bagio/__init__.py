"""Bags in the rosbag2 layout (MCAP): reading, writing and the test-bag fixtures."""

from __future__ import annotations

from anglenav_ros.bagio.bag import (
    BagInfo,
    BagWriter,
    SerializedMessage,
    TopicInfo,
    absolute_topic,
    bag_info,
    check_bag,
    message_class,
    msgtype_of,
    playback_qos,
    read_bag,
    read_serialized,
)

__all__ = [
    "BagInfo",
    "BagWriter",
    "SerializedMessage",
    "TopicInfo",
    "absolute_topic",
    "bag_info",
    "check_bag",
    "message_class",
    "msgtype_of",
    "playback_qos",
    "read_bag",
    "read_serialized",
]
