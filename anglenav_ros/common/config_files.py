"""Read a YAML configuration file with errors that name the file and the fault."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from anglenav_ros.common.errors import ConfigError

__all__ = ["read_yaml"]


def read_yaml(path: str | Path, what: str) -> Any:
    """Return the parsed YAML document at ``path`` (``what`` names it in errors).

    Raises ConfigError "<path>: cannot read <what> (...)" when the file cannot be read
    and "<path>: not valid YAML (...)" when it does not parse.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
