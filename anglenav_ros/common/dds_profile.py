"""The packaged Fast DDS profile for large images, and the environment that selects it.

rmw_fastrtps reads ``FASTRTPS_DEFAULT_PROFILES_FILE`` (Fast DDS 2, Jazzy) or
``FASTDDS_DEFAULT_PROFILES_FILE`` (Fast DDS 3) once, when the process creates its first
participant (``rclpy.init``), so the variable must be set before that, or in the
environment of a child process.  A profile the user chose is never replaced.
``ANGLENAV_FASTDDS_PROFILE`` picks another file, or ``none`` for no profile at all
(the ``bench delivery`` baseline).
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from anglenav_ros.common.share_paths import share_path

__all__ = ["PROFILE_CHOICE_VAR", "PROFILE_FILE", "PROFILE_VARS", "apply_large_image_profile",
           "large_image_profile"]

#: Variables Fast DDS reads the default profiles file from (2.x name first).
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
#: The package's own switch: a file to use instead, or ``none``.
PROFILE_CHOICE_VAR = "ANGLENAV_FASTDDS_PROFILE"
#: The profile, relative to the package's share directory.
PROFILE_FILE = "config/fastdds_large_images.xml"


def large_image_profile() -> Path:
    """Path of the packaged profile (16 MB shared-memory segment, UDPv4)."""
    return share_path(PROFILE_FILE)


def apply_large_image_profile(env: MutableMapping[str, str] | None = None) -> str | None:
    """Point Fast DDS at the large-image profile in ``env`` (default: ``os.environ``).

    Nothing changes when a profiles file is already set, when another rmw than
    rmw_fastrtps is selected, or when ``ANGLENAV_FASTDDS_PROFILE=none``.  Returns the
    profile in force afterwards (``None`` when there is none).
    """
    env = os.environ if env is None else env
    current = next((env[v] for v in PROFILE_VARS if env.get(v)), None)
    if current is not None:
        return current
    rmw = env.get("RMW_IMPLEMENTATION", "")
    if rmw and not rmw.startswith("rmw_fastrtps"):
        return None
    choice = env.get(PROFILE_CHOICE_VAR, "").strip()
    if choice.lower() == "none":
        return None
    path = Path(choice).expanduser() if choice else large_image_profile()
    if not path.is_file():
        return None
    for name in PROFILE_VARS:
        env[name] = str(path)
    return str(path)
