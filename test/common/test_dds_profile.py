"""The packaged Fast DDS profile and the environment that selects it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from anglenav_ros.common.dds_profile import (
    PROFILE_CHOICE_VAR,
    PROFILE_VARS,
    apply_large_image_profile,
    large_image_profile,
)

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_profile_gives_a_segment_for_2048x512_frames_at_30_hz() -> None:
    root = ET.parse(large_image_profile()).getroot()
    shm = [d for d in root.iterfind(".//f:transport_descriptor", NS)
           if d.findtext("f:type", namespaces=NS) == "SHM"]
    assert len(shm) == 1
    segment = int(shm[0].findtext("f:segment_size", namespaces=NS))
    assert segment >= 4 * 2048 * 512 * 3  # several frames in flight
    participant = root.find(".//f:participant[@is_default_profile='true']", NS)
    used = [t.text for t in participant.iterfind(".//f:userTransports/f:transport_id", NS)]
    assert shm[0].findtext("f:transport_id", namespaces=NS) in used
    kinds = {d.findtext("f:transport_id", namespaces=NS): d.findtext("f:type", namespaces=NS)
             for d in root.iterfind(".//f:transport_descriptor", NS)}
    assert "UDPv4" in {kinds[t] for t in used}  # other hosts still reached


def test_environment_selection(tmp_path: Path) -> None:
    env: dict[str, str] = {}
    assert apply_large_image_profile(env) == str(large_image_profile())
    assert all(env[v] == str(large_image_profile()) for v in PROFILE_VARS)
    own = {PROFILE_VARS[0]: "/etc/my_profile.xml"}
    assert apply_large_image_profile(own) == "/etc/my_profile.xml"  # never replaced
    assert PROFILE_VARS[1] not in own
    assert apply_large_image_profile({PROFILE_CHOICE_VAR: "none"}) is None
    other = tmp_path / "other.xml"
    other.write_text("<dds/>")
    env = {PROFILE_CHOICE_VAR: str(other)}
    assert apply_large_image_profile(env) == str(other) == env[PROFILE_VARS[0]]
    assert apply_large_image_profile({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}) is None
