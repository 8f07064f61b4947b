"""Bags in the rosbag2 layout (MCAP): reading, writing, reindexing and the test-bag fixtures."""

from __future__ import annotations

from anglenav_ros.bagio.bag import (
    BagInfo,
    BagWriter,
    SerializedMessage,
    TopicInfo,
    absolute_topic,
    bag_info,
    cdr_length,
    check_bag,
    exact_cdr,
    iter_decoded,
    match_topics,
    message_class,
    msgtype_of,
    playback_qos,
    read_bag,
    read_serialized,
    ros_distro,
)
from anglenav_ros.bagio.reindex import ReindexReport, reindex

__all__ = [
    "BagInfo",
    "BagWriter",
    "ReindexReport",
    "SerializedMessage",
    "TopicInfo",
    "absolute_topic",
    "bag_info",
    "cdr_length",
    "check_bag",
    "exact_cdr",
    "iter_decoded",
    "match_topics",
    "message_class",
    "msgtype_of",
    "playback_qos",
    "read_bag",
    "read_serialized",
    "reindex",
    "ros_distro",
]
