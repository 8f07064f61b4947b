"""Tracker configuration: settings dataclasses and tracker.yaml / ROS-parameter plumbing.

:class:`TrackerConfig` is everything :class:`anglenav_ros.vision.tracker.BlobTracker`
needs: the landmark order, a colour model per landmark
(:class:`anglenav_ros.vision.colour.ColourModel`), optional per-landmark search limits
(:class:`LandmarkSettings`: where on the ring and what shape), the camera model and the
detection and tracking settings.  It reads and writes config/tracker.yaml (the
``/tracker: ros__parameters:`` form the node takes, or a bare mapping) and converts to
and from ROS parameter names (``camera.width``).  Configs written before the
per-landmark limits and the tracking gains existed still load: every new key is
optional and defaults to the old behaviour.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from anglenav_ros.common.config_files import read_yaml
from anglenav_ros.common.errors import ConfigError
from anglenav_ros.common.share_paths import share_path
from anglenav_ros.vision.blobs import DetectionSettings
from anglenav_ros.vision.camera import (
    CatadioptricCamera,
    CylindricalCamera,
    PanoramicCamera,
    camera_from_config,
)
from anglenav_ros.vision.colour import ColourModel

__all__ = [
    "LANDMARK_PARAMETER_KINDS",
    "LANDMARK_SEARCH_KEYS",
    "NODE_KEYS",
    "LandmarkSettings",
    "TrackerConfig",
    "TrackingSettings",
    "camera_to_dict",
    "default_config_path",
    "flatten_parameters",
    "nest_parameters",
    "ros_parameters",
]

#: (name, low, high) of every tracking setting: the bounds :class:`TrackingSettings` checks.
_TRACKING_BOUNDS = (
    ("frame_period", 1e-4, 10.0), ("gate_margin", 1e-4, math.pi),
    ("max_rate_change", 0.0, 100.0), ("width_tolerance", 0.01, 10.0),
    ("forget_after", 0.0, 1e6), ("ambiguity", 0.0, 1.0), ("min_confidence", 0.0, 1.0),
    ("width_gain", 0.0, 1.0), ("width_rate_gain", 0.0, 1.0), ("max_width_rate", 0.0, 100.0),
    ("width_noise_px", 0.0, 100.0), ("width_noise_fraction", 0.0, 1.0),
    ("max_occluded_time", 0.0, 1e6), ("width_rate_memory", 1e-3, 1e6),
    ("prediction_noise_px", 1e-3, 100.0), ("rate_noise", 0.0, 100.0),
    ("bearing_acceleration", 0.0, 1000.0), ("side_prior", 0.5, 1.0),
)


@dataclass(frozen=True)
class TrackingSettings:
    """Temporal tracking parameters (config/tracker.yaml ``tracking.*``).

    ``frame_period`` (s) is assumed between frames that carry no time stamp;
    ``gate_margin`` (rad) and ``max_rate_change`` (rad/s) size the search gate around the
    prediction; ``width_tolerance`` is the standard deviation of log(width ratio) a blob
    may differ from its track by; ``forget_after`` (s) unseen drops a track;
    ``ambiguity`` (0..1): with no track, a second landmark-shaped blob scoring at least
    this fraction of the best makes the landmark missing; ``min_confidence``: weaker
    detections are reported missing.

    Gains of the filters (rarely changed):

    * ``width_gain`` / ``width_rate_gain``: alpha-beta gains on the log apparent width,
      per view; ``max_width_rate`` (1/s): the largest rate of change of log width kept
      (a landmark 0.5 m away approached at 0.5 m/s);
    * ``width_noise_px`` + ``width_noise_fraction`` * width: the least width noise of a
      clean blob;
    * ``max_occluded_time`` (s): a landmark seen narrower than predicted in every view
      for this long is taken at its new width;
    * ``width_rate_memory`` (s): while a landmark is missing its width rate decays with
      this time constant (a missing landmark stops the robot), so the width is
      extrapolated by at most the rate times this across any gap;
    * ``prediction_noise_px``: least bearing prediction noise one frame on (more when
      the innovations have been larger), plus ``rate_noise`` (rad/s) and half a
      ``bearing_acceleration`` (rad/s^2) over the frames the landmark went unseen;
    * ``side_prior``: probability that an occluder is on the side expected from the
      previous view (it keeps moving the way it did relative to the landmark).
    """

    frame_period: float = 0.1
    gate_margin: float = 0.05
    max_rate_change: float = 0.6
    width_tolerance: float = 0.5
    forget_after: float = 3.0
    ambiguity: float = 0.8
    min_confidence: float = 0.05
    width_gain: float = 0.4
    width_rate_gain: float = 0.08
    max_width_rate: float = 1.0
    width_noise_px: float = 0.2
    width_noise_fraction: float = 0.02
    max_occluded_time: float = 2.0
    width_rate_memory: float = 1.0
    prediction_noise_px: float = 0.5
    rate_noise: float = 0.03
    bearing_acceleration: float = 0.3
    side_prior: float = 0.95

    def __post_init__(self) -> None:
        for name, low, high in _TRACKING_BOUNDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(float(value)) or not low <= float(value) <= high:
                raise ConfigError(f"tracking.{name}: expected a number in [{low}, {high}], "
                                  f"got {value!r}")
            object.__setattr__(self, name, float(value))


#: ROS parameter kind of every optional per-landmark key (``landmarks.<id>.<key>``) that
#: calibrate may write beside the colour model's required ones: what a node declares
#: (without a value: unset means the common setting).
LANDMARK_PARAMETER_KINDS = {
    "open_saturation": "bool", "false_claims": "double", "radii": "double_array",
    "rows": "double_array",
    "band_vote": "double", "max_gap_px": "integer", "band_shifts": "integer",
    "min_aspect": "double",
    "max_aspect": "double", "min_fill": "double", "min_width_deg": "double",
    "max_width_deg": "double",
}

#: Optional keys of ``landmarks.<id>`` beside the colour model's (:class:`LandmarkSettings`).
LANDMARK_SEARCH_KEYS = ("radii", "rows", "band_vote", "max_gap_px", "band_shifts",
                        "min_aspect", "max_aspect", "min_fill", "min_width_deg", "max_width_deg")


def _whole(value: object) -> bool:
    """Whether ``value`` is a finite whole number (not a bool)."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) \
        and math.isfinite(value) and value == int(value)


def _pair(value: object, where: str, low: float = 0.0) -> tuple[float, float] | None:
    if value is None or (isinstance(value, Sequence) and not isinstance(value, str)
                         and len(value) == 0):
        return None  # unset (an empty ROS array parameter)
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise ConfigError(f"{where}: expected [low, high], got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{where}: expected two finite numbers, got {value!r}")
        out.append(float(v))
    if not low <= out[0] < out[1]:
        raise ConfigError(f"{where}: need {low} <= low < high, got {value!r}")
    return out[0], out[1]


def _optional(value: object, where: str, low: float, high: float) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)) or not low <= float(value) <= high:
        raise ConfigError(f"{where}: expected a number in [{low}, {high}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class LandmarkSettings:
    """Where one landmark is searched for and what shape it must have (all optional).

    ``radii`` (catadioptric camera, px from the ring centre) or ``rows`` (cylindrical
    camera, image rows top..bottom) is the landmark's own band: it is looked for there
    instead of the common horizon band (a near goal and a ball sit at different radii
    of a ring); ``band_vote`` is then the fraction of that band's rows that must show
    its colour for a column to count (a wide band for an object that moves across it
    needs less than the common ``detection.band_vote``) and ``max_gap_px`` the gap
    (panorama columns) closed inside its runs (a goal split by a robot in front of it).
    ``band_shifts``: the band is also searched moved by its own length this many times
    toward the horizon and this many away, where the moved band fits the panorama (a
    ball rolls across the field, nearer and farther than where it was labelled; each
    moved band keeps the band's vote, which one wide band would dilute).
    ``min_aspect``/``max_aspect`` (height / width in the unwrapped panorama),
    ``min_fill`` and ``min_width_deg``/``max_width_deg`` (apparent width) replace the
    common ``detection.*`` shape limits; unset ones fall back to them.
    ``calibrate`` learns them from the labelled region.
    """

    ident: str
    radii: tuple[float, float] | None = None
    rows: tuple[float, float] | None = None
    band_vote: float | None = None
    max_gap_px: int | None = None
    min_aspect: float | None = None
    max_aspect: float | None = None
    min_fill: float | None = None
    min_width_deg: float | None = None
    max_width_deg: float | None = None
    band_shifts: int | None = None

    def __post_init__(self) -> None:
        where = f"landmarks.{self.ident}"
        object.__setattr__(self, "radii", _pair(self.radii, f"{where}.radii"))
        object.__setattr__(self, "rows", _pair(self.rows, f"{where}.rows"))
        if self.radii is not None and self.rows is not None:
            raise ConfigError(f"{where}: set radii (catadioptric) or rows (cylindrical), "
                              "not both")
        for name, low, high in (("band_vote", 0.01, 1.0), ("min_aspect", 0.0, 100.0),
                                ("max_aspect", 0.0, 1000.0), ("min_fill", 0.0, 1.0),
                                ("min_width_deg", 0.0, 360.0), ("max_width_deg", 0.0, 360.0)):
            object.__setattr__(self, name, _optional(getattr(self, name), f"{where}.{name}",
                                                     low, high))
        if self.max_gap_px is not None:
            gap = self.max_gap_px
            if not _whole(gap) or not 0 <= gap <= 256:
                raise ConfigError(f"{where}.max_gap_px: expected an integer in [0, 256], "
                                  f"got {gap!r}")
            object.__setattr__(self, "max_gap_px", int(gap))
        if self.band_shifts is not None:
            shifts = self.band_shifts
            if not _whole(shifts) or not 0 <= shifts <= 4:
                raise ConfigError(f"{where}.band_shifts: expected an integer in [0, 4], "
                                  f"got {shifts!r}")
            if self.radii is None and self.rows is None:
                raise ConfigError(f"{where}.band_shifts: needs the landmark's own band "
                                  "(radii or rows)")
            object.__setattr__(self, "band_shifts", int(shifts))
        for low_name, high_name in (("min_aspect", "max_aspect"),
                                    ("min_width_deg", "max_width_deg")):
            low, high = getattr(self, low_name), getattr(self, high_name)
            if low is not None and high is not None and low > high:
                raise ConfigError(f"{where}: {low_name} {low} exceeds {high_name} {high}")

    @property
    def is_default(self) -> bool:
        """True when nothing is set (the landmark uses the common settings)."""
        return all(getattr(self, f.name) is None for f in fields(self) if f.name != "ident")

    def to_dict(self) -> dict[str, Any]:
        """The set keys, as they go into ``landmarks.<id>`` (unset ones are left out)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "ident" or value is None:
                continue
            if isinstance(value, tuple):
                out[f.name] = [round(v, 3) for v in value]
            elif isinstance(value, int):
                out[f.name] = value
            else:
                out[f.name] = round(float(value), 4)
        return out


def default_config_path() -> Path:
    """Path of the packaged config/tracker.yaml (installed share dir, else the checkout)."""
    try:
        return share_path("config/tracker.yaml")
    except OSError:  # ament index present but unconfigured: use the source checkout
        return Path(__file__).resolve().parents[2] / "config" / "tracker.yaml"


#: Top-level parameters of the ``tracker`` node itself that share tracker.yaml (ignored
#: here; ``diagnostic_updater`` holds ``diagnostic_updater.period``).
NODE_KEYS = ("autostart", "transport", "base_frame", "marker_frame", "marker_length",
             "max_image_pixels", "expected_rate", "diagnostic_updater", "use_sim_time")


def _sub(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: expected a mapping, got {value!r}")
    return value


def _settings(cls: type, data: Mapping[str, Any], where: str) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown} (allowed: {sorted(names)})")
    return cls(**dict(data))


def _landmark(ident: str, data: object) -> tuple[ColourModel, LandmarkSettings]:
    if not isinstance(data, Mapping):
        raise ConfigError(f"landmarks.{ident}: expected a mapping, got {data!r}")
    colour = {k: v for k, v in data.items() if k not in LANDMARK_SEARCH_KEYS}
    search = {k: v for k, v in data.items() if k in LANDMARK_SEARCH_KEYS and v is not None}
    return ColourModel.from_dict(ident, colour), LandmarkSettings(ident, **search)


@dataclass(frozen=True)
class TrackerConfig:
    """Everything the tracker needs: landmark order, colour models, camera, settings.

    ``search`` holds one :class:`LandmarkSettings` per landmark (empty: none set).
    """

    landmark_ids: tuple[str, ...]
    models: tuple[ColourModel, ...]
    camera: PanoramicCamera
    detection: DetectionSettings = field(default_factory=DetectionSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)
    search: tuple[LandmarkSettings, ...] = ()

    KEYS = ("landmark_ids", "camera", "landmarks", "detection", "tracking")

    def __post_init__(self) -> None:
        if not self.search:
            object.__setattr__(self, "search",
                               tuple(LandmarkSettings(i) for i in self.landmark_ids))
        if tuple(s.ident for s in self.search) != tuple(self.landmark_ids):
            raise ConfigError("search settings must follow landmark_ids")
        for s in self.search:
            if s.radii is not None and not isinstance(self.camera, CatadioptricCamera):
                raise ConfigError(f"landmarks.{s.ident}.radii: needs a catadioptric camera "
                                  "(use rows for a cylindrical one)")
            if s.rows is not None and not isinstance(self.camera, CylindricalCamera):
                raise ConfigError(f"landmarks.{s.ident}.rows: needs a cylindrical camera "
                                  "(use radii for a catadioptric one)")

    def landmark(self, ident: str) -> LandmarkSettings:
        """The search settings of landmark ``ident``."""
        return self.search[self.landmark_ids.index(ident)]

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<config>",
                  ignore: Iterable[str] = ()) -> TrackerConfig:
        """Build from a mapping: the ``ros__parameters`` of tracker.yaml, or a bare one.

        Top-level keys other than :attr:`KEYS` raise ConfigError unless in ``ignore``
        (the node's own parameters).  Messages name ``source``.
        """
        try:
            return cls._from_dict(data, set(ignore))
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None

    @classmethod
    def _from_dict(cls, data: Mapping[str, Any], ignore: set[str]) -> TrackerConfig:
        if not isinstance(data, Mapping):
            raise ConfigError(f"expected a mapping, got {type(data).__name__}")
        unknown = sorted(set(data) - set(cls.KEYS) - ignore)
        if unknown:
            raise ConfigError(f"unknown key(s) {unknown} (allowed: {list(cls.KEYS)})")
        landmarks = _sub(data, "landmarks")
        ids = data.get("landmark_ids", list(landmarks))
        if isinstance(ids, str) or not isinstance(ids, (list, tuple)) or not ids:
            raise ConfigError(f"landmark_ids: expected a non-empty list of ids, got {ids!r}")
        ids = tuple(str(i) for i in ids)
        if len(set(ids)) != len(ids):
            raise ConfigError(f"landmark_ids: duplicate ids in {list(ids)}")
        missing = [i for i in ids if i not in landmarks]
        if missing:
            raise ConfigError(f"landmarks: no colour model for {missing} "
                              "(run 'python -m anglenav_ros calibrate')")
        parsed = [_landmark(i, landmarks[i]) for i in ids]
        if "camera" not in data:
            raise ConfigError("camera: missing (model, width, height, ...)")
        camera = camera_from_config(_sub(data, "camera"))
        return cls(landmark_ids=ids, models=tuple(m for m, _ in parsed), camera=camera,
                   detection=_settings(DetectionSettings, _sub(data, "detection"), "detection"),
                   tracking=_settings(TrackingSettings, _sub(data, "tracking"), "tracking"),
                   search=tuple(s for _, s in parsed))

    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str = "tracker",
                  ignore: Iterable[str] = NODE_KEYS) -> TrackerConfig:
        """Read tracker.yaml (``/tracker: ros__parameters:`` form, or a bare mapping)."""
        path = Path(path)
        data = read_yaml(path, "tracker config")
        return cls.from_dict(ros_parameters(data, node_name, str(path)), str(path), ignore)

    def to_dict(self) -> dict[str, Any]:
        """Nested mapping in the form :meth:`from_dict` reads (tracker.yaml's parameters)."""
        return {"landmark_ids": list(self.landmark_ids),
                "camera": camera_to_dict(self.camera),
                "landmarks": {m.ident: {**m.to_dict(), **s.to_dict()}
                              for m, s in zip(self.models, self.search)},
                "detection": asdict(self.detection),
                "tracking": asdict(self.tracking)}

    def to_yaml(self, path: str | Path, node_name: str = "tracker",
                header: str = "") -> None:
        """Write tracker.yaml in the ``/<node>: ros__parameters:`` form (atomically).

        ``header`` (comment lines, without the ``#``) goes first, e.g. the command that
        made the file.
        """
        path = Path(path)
        lines = ["Landmark tracker configuration (python -m anglenav_ros calibrate writes it)."]
        lines += [line for line in header.splitlines() if line.strip()]
        text = "".join(f"# {line}\n" for line in lines) + yaml.dump(
            {f"/{node_name}": {"ros__parameters": self.to_dict()}},
            Dumper=_ParamsDumper, sort_keys=False, default_flow_style=None)
        tmp = path.with_name(path.name + ".tmp")
        try:
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
        except OSError as exc:
            raise ConfigError(f"{path}: cannot write tracker config: {exc.strerror}") from None


#: Plain words ROS 2's params-file parser (rcl_yaml_param_parser) reads as booleans.
_RCL_BOOL_WORDS = frozenset({"y", "yes", "true", "on", "n", "no", "false", "off"})


def _rcl_reads_as_non_string(text: str) -> bool:
    if text.lower() in _RCL_BOOL_WORDS:
        return True
    for parse in (float, lambda t: int(t, 0)):
        try:
            parse(text)
            return True
        except ValueError:
            pass
    return False


class _ParamsDumper(yaml.SafeDumper):
    """YAML dumper that quotes strings a params file must not leave plain.

    A landmark ``Y`` or ``N`` is a string to PyYAML but a boolean to rcl, which then
    refuses ``landmark_ids: [Y, B]``.
    """

    def represent_str(self, data: str) -> yaml.ScalarNode:
        if _rcl_reads_as_non_string(data):
            return self.represent_scalar("tag:yaml.org,2002:str", data, style="'")
        return super().represent_str(data)


_ParamsDumper.add_representer(str, _ParamsDumper.represent_str)


def ros_parameters(data: object, node_name: str, source: str) -> Mapping[str, Any]:
    """Return the ``ros__parameters`` mapping of ``/<node>`` (or ``/**``) in a params file."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a YAML mapping, got {type(data).__name__}")
    for key in (f"/{node_name}", node_name, "/**"):
        if key in data:
            block = data[key]
            if not isinstance(block, Mapping) or "ros__parameters" not in block:
                raise ConfigError(f"{source}: '{key}' has no 'ros__parameters' mapping")
            params = block["ros__parameters"]
            if not isinstance(params, Mapping):
                raise ConfigError(f"{source}: '{key}.ros__parameters' is not a mapping")
            return params
    if any(isinstance(v, Mapping) and "ros__parameters" in v for v in data.values()):
        raise ConfigError(f"{source}: no parameters for node '/{node_name}' "
                          f"(found {sorted(map(str, data))})")
    return data


def camera_to_dict(camera: PanoramicCamera) -> dict[str, Any]:
    """Config mapping of a camera model (inverse of :func:`camera_from_config`)."""
    if isinstance(camera, CylindricalCamera):
        # The middle row is written as -1 ("middle row"), so that it stays the middle
        # when the height changes (a node's camera.height parameter).
        row = camera.horizon
        return {"model": "cylindrical", "width": camera.width, "height": camera.height,
                "offset": camera.offset, "direction": camera.direction,
                "horizon_row": -1.0 if row == (camera.height - 1) / 2.0 else float(row)}
    out: dict[str, Any] = {"model": "catadioptric", "cx": camera.cx, "cy": camera.cy,
                           "r_inner": camera.r_inner, "r_outer": camera.r_outer,
                           "offset": camera.offset, "direction": camera.direction,
                           "unwrap_width": camera.unwrap_width,
                           "unwrap_height": camera.unwrap_height}
    if camera.horizon_radius is not None:
        out["horizon_radius"] = camera.horizon_radius
    if camera.image_width is not None:
        out["image_width"] = camera.image_width
    if camera.image_height is not None:
        out["image_height"] = camera.image_height
    return out


def flatten_parameters(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> ROS parameter names with dots (``camera.width``: 1024)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_parameters(value, name + "."))
        else:
            out[name] = value
    return out


def nest_parameters(flat: Mapping[str, Any]) -> dict[str, Any]:
    """ROS parameter names with dots -> nested mapping (inverse of :func:`flatten_parameters`)."""
    out: dict[str, Any] = {}
    for name, value in flat.items():
        node = out
        parts = name.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"parameter {name!r} clashes with a value at {part!r}")
        node[parts[-1]] = value
    return out
