"""Colour-blob landmark tracker: panoramic images to landmark bearings (paper, Sec. V).

:class:`BlobTracker` turns each frame into ``{landmark id: Detection}``.  Per frame:
the camera model gives the standard forward panorama (:mod:`anglenav_ros.vision.camera`),
:class:`anglenav_ros.vision.blobs.BandDetector` finds every blob of a landmark colour with a
sub-pixel bearing, and a per-landmark track chooses among them:

* *prediction*: a constant-rate (alpha-beta) track of each bearing predicts where the
  landmark is now; the search gate around it grows with the time since it was last seen
  (``gate_margin + max_rate_change * dt``, the bearing cannot jump faster than the robot
  can turn and move);
* *choice*: inside the gate, the blob most consistent with the prediction, the track's
  width and its own cleanliness wins; when several blobs compete, or the track is young,
  blob shapes are checked (tall, filled, on the horizon) so a distractor of similar hue is
  rejected;
* *width*: an alpha-beta filter on the log apparent width follows it and its rate of
  change (the width grows as the robot drives at a landmark), from clean views only;
  while the landmark is missing the rate decays (a missing landmark stops the robot),
  and on recapture any width between the last one and the extrapolated one fits: a
  clean view there sets the width and the rate over the gap;
* *partial occlusion*: a blob narrower than the predicted width (by more than the
  width noise) is partly hidden.  Its centre is put half the predicted width from the
  landmark's own edge; which edge that is, is weighed from how near each lies to where
  the bearing prediction puts it and from the side the occluder covered in the previous
  view (or, when the landmark comes out from behind it, the other side); when the two
  are even the blob's own centre results;
* *occlusion*: nothing in the gate means the landmark is reported missing, never
  guessed; when it reappears inside the widened gate it is recaptured (the paper's person
  walking in front of the landmarks);  after ``forget_after`` seconds unseen, the track is
  dropped and the landmark must be found afresh: the single blob of its colour with a
  landmark's shape, or nothing when two such blobs are equally good.

Confidence in [0, 1] is the product of the blob's colour vote, the fraction of rows
that gave both edges, the agreement of those rows, its width agreement with the track
and its closeness to the prediction; halved for a partly hidden blob whose own edge is
a guess.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from anglenav_ros.common.config_files import read_yaml
from anglenav_ros.common.errors import ConfigError, ImageError
from anglenav_ros.common.share_paths import share_path
from anglenav_ros.vision.blobs import BandDetector, Candidate, DetectionSettings
from anglenav_ros.vision.camera import (
    CatadioptricCamera,
    CylindricalCamera,
    PanoramicCamera,
    camera_from_config,
)
from anglenav_ros.vision.colour import ColourClassifier, ColourModel

__all__ = [
    "BlobTracker",
    "Detection",
    "TrackerConfig",
    "TrackingSettings",
    "camera_to_dict",
    "default_config_path",
    "draw_detections",
    "NODE_KEYS",
    "flatten_parameters",
    "nest_parameters",
    "ros_parameters",
]


def _wrap(angle: float) -> float:
    r = math.remainder(angle, 2.0 * math.pi)
    return math.pi if r <= -math.pi else r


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
    """

    frame_period: float = 0.1
    gate_margin: float = 0.05
    max_rate_change: float = 0.6
    width_tolerance: float = 0.5
    forget_after: float = 3.0
    ambiguity: float = 0.8
    min_confidence: float = 0.05

    def __post_init__(self) -> None:
        for name, low, high in (("frame_period", 1e-4, 10.0), ("gate_margin", 1e-4, math.pi),
                                ("max_rate_change", 0.0, 100.0),
                                ("width_tolerance", 0.01, 10.0), ("forget_after", 0.0, 1e6),
                                ("ambiguity", 0.0, 1.0), ("min_confidence", 0.0, 1.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(float(value)) or not low <= float(value) <= high:
                raise ConfigError(f"tracking.{name}: expected a number in [{low}, {high}], "
                                  f"got {value!r}")
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class Detection:
    """One landmark seen in one frame.

    ``bearing`` (rad, (-pi, pi]), ``confidence`` in [0, 1], angular ``width`` (rad),
    ``column`` (continuous column of the centre in the tracked panorama) and
    ``recaptured`` (first detection after the landmark was missing).
    """

    bearing: float
    confidence: float
    width: float
    column: float
    recaptured: bool = False


def default_config_path() -> Path:
    """Path of the packaged config/tracker.yaml (installed share dir, else the checkout)."""
    try:
        return share_path("config/tracker.yaml")
    except OSError:  # ament index present but unconfigured: use the source checkout
        return Path(__file__).resolve().parents[2] / "config" / "tracker.yaml"


#: Parameters of the ``tracker`` node itself that may share tracker.yaml (ignored here).
NODE_KEYS = ("marker_frame", "marker_length", "diagnostic_period", "use_sim_time")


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


@dataclass(frozen=True)
class TrackerConfig:
    """Everything the tracker needs: landmark order, colour models, camera, settings."""

    landmark_ids: tuple[str, ...]
    models: tuple[ColourModel, ...]
    camera: PanoramicCamera
    detection: DetectionSettings = field(default_factory=DetectionSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)

    KEYS = ("landmark_ids", "camera", "landmarks", "detection", "tracking")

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
        models = tuple(ColourModel.from_dict(i, landmarks[i]) for i in ids)
        if "camera" not in data:
            raise ConfigError("camera: missing (model, width, height, ...)")
        camera = camera_from_config(_sub(data, "camera"))
        return cls(landmark_ids=ids, models=models, camera=camera,
                   detection=_settings(DetectionSettings, _sub(data, "detection"), "detection"),
                   tracking=_settings(TrackingSettings, _sub(data, "tracking"), "tracking"))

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
                "landmarks": {m.ident: m.to_dict() for m in self.models},
                "detection": asdict(self.detection),
                "tracking": asdict(self.tracking)}

    def to_yaml(self, path: str | Path, node_name: str = "tracker") -> None:
        """Write tracker.yaml in the ``/<node>: ros__parameters:`` form (atomically)."""
        path = Path(path)
        text = ("# Landmark tracker configuration (python -m anglenav_ros calibrate writes it).\n"
                + yaml.safe_dump({f"/{node_name}": {"ros__parameters": self.to_dict()}},
                                 sort_keys=False, default_flow_style=None))
        tmp = path.with_name(path.name + ".tmp")
        try:
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
        except OSError as exc:
            raise ConfigError(f"{path}: cannot write tracker config: {exc.strerror}") from None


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
        return {"model": "cylindrical", "width": camera.width, "height": camera.height,
                "offset": camera.offset, "direction": camera.direction,
                "horizon_row": float(camera.horizon_row if camera.horizon_row is not None
                                     else -1.0)}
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


#: Gains of the alpha-beta filter on the log apparent width (per view) and the largest
#: rate of change of log width it keeps (1/s: a landmark 0.5 m away approached at
#: 0.5 m/s).
_WIDTH_GAIN = 0.4
_WIDTH_RATE_GAIN = 0.08
_MAX_WIDTH_RATE = 1.0
#: Least width noise of a clean blob: this many pixels plus this fraction of the width.
_WIDTH_NOISE_PX = 0.2
_WIDTH_NOISE_FRACTION = 0.02
#: A landmark seen narrower than predicted in every view for this long (s) is taken at
#: its new width.
_MAX_OCCLUDED_TIME = 2.0
#: While a landmark is missing its width rate decays with this time constant (s): a
#: missing landmark stops the robot, or the rate is not known any more.  The width is
#: extrapolated at the decaying rate, so by at most the rate times this across any gap.
_WIDTH_RATE_MEMORY = 1.0
#: Bearing prediction noise of a track one frame on: at least this many pixels (more
#: when its innovations have been larger); plus a rate error (rad/s) and half a bearing
#: acceleration (rad/s^2) over any frames it went unseen.
_PREDICTION_NOISE_PX = 0.5
_RATE_NOISE = 0.03
_BEARING_ACCELERATION = 0.3
#: Probability that an occluder is on the side expected from the previous view (it
#: keeps moving the way it did relative to the landmark).
_SIDE_PRIOR = 0.95


@dataclass
class _Track:
    """State of one landmark's track.

    ``width`` (rad), ``width_rate`` (d ln width / dt, 1/s) and ``width_var`` (mean
    squared innovation of ln width) follow the apparent width through clean views only;
    ``bearing_var`` (rad^2) is the mean squared innovation of the bearing and ``step``
    (s) the time between its last two views.
    ``occluder`` in [-1, 1] is where an occluder covered the landmark in the last partly
    hidden view (+1 right, -1 left in panorama columns, 0 unknown or none) and
    ``occluded_since`` the time that occlusion began.
    """

    bearing: float
    rate: float
    width: float
    time: float
    seen: int = 1
    missing: bool = False
    width_rate: float = 0.0
    width_var: float = 0.0
    bearing_var: float = 0.0
    step: float = 0.0
    occluder: float = 0.0
    occluded_since: float | None = None


class BlobTracker:
    """Per-frame landmark detection with temporal tracking (see the module docstring)."""

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        self.classifier = ColourClassifier(config.models)
        camera = config.camera
        self.panorama_camera = camera.panorama_camera \
            if isinstance(camera, CatadioptricCamera) else camera
        self.detector = BandDetector(self.panorama_camera, self.classifier, config.detection)
        self._tracks: dict[int, _Track] = {}
        self._time: float | None = None
        self.last_panorama: np.ndarray | None = None
        self.last_candidates: list[Candidate] = []

    def reset(self) -> None:
        """Forget every track (the next frame is searched afresh)."""
        self._tracks.clear()
        self._time = None

    def process(self, image_bgr: np.ndarray, stamp: float | None = None) -> dict[str, Detection]:
        """Detect the landmarks in one frame; missing landmarks are absent.

        ``stamp`` (s) is the frame's time; without it frames are ``frame_period`` apart.
        Raises ImageError (and changes no track) when the image does not fit the camera.
        """
        if not isinstance(image_bgr, np.ndarray):
            raise ImageError(f"expected a numpy image, got {type(image_bgr).__name__}")
        panorama, _ = self.config.camera.to_panorama(image_bgr)
        settings = self.config.tracking
        if stamp is None:
            now = 0.0 if self._time is None else self._time + settings.frame_period
        else:
            now = float(stamp)
            if not math.isfinite(now):
                raise ImageError(f"frame stamp {stamp!r} is not finite")
            if self._time is not None and now < self._time:
                self.reset()  # time went backwards (a bag looped): start afresh
        self._time = now
        candidates = self.detector.detect(panorama)
        self.last_panorama = panorama
        self.last_candidates = candidates
        by_label: dict[int, list[Candidate]] = {}
        for c in candidates:
            by_label.setdefault(c.label, []).append(c)
        out: dict[str, Detection] = {}
        for k, ident in enumerate(self.config.landmark_ids, start=1):
            track = self._tracks.get(k)
            if track is not None and now - track.time > settings.forget_after:
                del self._tracks[k]
                track = None
            detection = self._choose(k, by_label.get(k, []), track, now, panorama)
            if detection is not None:
                out[ident] = detection
        if not out and len(self._tracks) >= 2 and candidates:
            # Every tracked landmark left its gate at once: the view jumped (a still image
            # from elsewhere, a kidnapped robot), not a few occlusions.  Search afresh and
            # accept only if all of them are found again.
            saved = dict(self._tracks)
            self._tracks.clear()
            fresh = {ident: d for k, ident in enumerate(self.config.landmark_ids, start=1)
                     if (d := self._choose(k, by_label.get(k, []), None, now, panorama))}
            if all(self.config.landmark_ids[k - 1] in fresh for k in saved):
                out = {ident: replace(d, recaptured=True) for ident, d in fresh.items()}
            else:
                self._tracks = saved
        for k, ident in enumerate(self.config.landmark_ids, start=1):
            if ident not in out and k in self._tracks:
                self._tracks[k].missing = True
        return out

    # -- choice of a blob per landmark ------------------------------------------------------

    def _blob_quality(self, c: Candidate) -> float:
        agreement = 1.0 / (1.0 + c.edge_spread ** 2)  # rows disagreeing by 1 px: halved
        return max(0.0, min(1.0, c.vote)) * c.edge_support * agreement

    def _landmark_shaped(self, panorama: np.ndarray, c: Candidate) -> float:
        """Fill of the blob when it has a landmark's shape, else 0."""
        shape = self.detector.shape(panorama, c)
        settings = self.config.detection
        if shape is None or shape.aspect < settings.min_aspect or shape.fill < settings.min_fill:
            return 0.0
        return shape.fill

    def _choose(self, label: int, candidates: list[Candidate], track: _Track | None,
                now: float, panorama: np.ndarray) -> Detection | None:
        settings = self.config.tracking
        if not candidates:
            return None
        if track is None:
            scored = []
            for c in candidates:
                shaped = self._landmark_shaped(panorama, c)
                if shaped > 0:
                    scored.append((shaped * self._blob_quality(c), c))
            if not scored:
                return None
            scored.sort(key=lambda item: -item[0])
            best_score, best = scored[0]
            if len(scored) > 1 and scored[1][0] >= settings.ambiguity * best_score:
                return None  # two equally good blobs of this colour: do not guess
            ambiguity = scored[1][0] / best_score if len(scored) > 1 and best_score > 0 else 0.0
            confidence = best_score * (1.0 - ambiguity)
            if confidence < settings.min_confidence:
                return None
            self._tracks[label] = _Track(best.bearing, 0.0, best.width, now, bearing_var=(
                self.panorama_camera.radians_per_pixel ** 2))
            return self._detection(best, confidence, recaptured=False)
        dt = max(now - track.time, 1e-6)
        predicted = _wrap(track.bearing + track.rate * dt)
        step = track.step if track.step > 0 else settings.frame_period
        unseen = max(0.0, dt - step)  # time unseen beyond one frame
        decay = math.exp(-unseen / _WIDTH_RATE_MEMORY)
        width = track.width * math.exp(track.width_rate * (
            dt - unseen + _WIDTH_RATE_MEMORY * (1.0 - decay)))
        gap = track.missing and unseen > step  # more than one frame missed
        # On a recapture the width is anywhere between the last one and the extrapolated
        # one (the robot may have stopped): blobs in that range fit it fully.
        low, high = (min(track.width, width), max(track.width, width)) if track.missing \
            else (width, width)
        gate = settings.gate_margin + 0.5 * width + settings.max_rate_change * dt
        in_gate = []
        for c in candidates:
            miss = abs(_wrap(c.bearing - predicted))
            if miss <= gate:
                ratio = math.log(max(c.width, 1e-9) / max(min(max(c.width, low), high), 1e-9))
                size = math.exp(-0.5 * (ratio / settings.width_tolerance) ** 2)
                near = math.exp(-0.5 * (miss / (0.5 * gate)) ** 2)
                in_gate.append((self._blob_quality(c) * size, near, c))
        if not in_gate:
            return None
        if len(in_gate) > 1 or track.seen < 3 or track.missing:
            # Competing blobs, a young track or a recapture: only landmark shapes count.
            in_gate = [(q * self._landmark_shaped(panorama, c), near, c)
                       for q, near, c in in_gate]
            in_gate = [item for item in in_gate if item[0] > 0]
            if not in_gate:
                return None
        in_gate.sort(key=lambda item: -(item[0] * item[1]))
        quality, near, best = in_gate[0]
        confidence = quality * (0.5 + 0.5 * near)
        if len(in_gate) > 1:
            second = in_gate[1][0] * in_gate[1][1]
            confidence *= 1.0 - 0.5 * second / max(quality * near, 1e-12)
        recaptured = track.missing
        hidden = self._hidden_weight(best, low, track.width_var) if track.seen >= 2 else 0.0
        bearing, occluder, sure = best.bearing, 0.0, 1.0
        if hidden > 0.0:
            # Partly hidden: centre on the landmark's own edge and the predicted width.
            spread = math.hypot(_PREDICTION_NOISE_PX * self.panorama_camera.radians_per_pixel,
                                math.sqrt(track.bearing_var)) \
                + _RATE_NOISE * unseen + 0.5 * _BEARING_ACCELERATION * unseen * unseen
            expected = -track.occluder if recaptured else track.occluder
            p_left, centre = self._occluded_centre(best, predicted, width, spread, expected)
            bearing = _wrap(best.bearing + hidden * _wrap(centre - best.bearing))
            occluder = hidden * (2.0 * p_left - 1.0)
            sure = 1.0 - hidden * (1.0 - abs(2.0 * p_left - 1.0))
            confidence *= 0.5 + 0.5 * sure  # halved when the own edge is a guess
        if confidence < settings.min_confidence:
            return None
        innovation = _wrap(bearing - predicted)
        if track.seen == 1 and not recaptured:
            rate = innovation / dt  # two views: the rate they give
        else:
            rate = track.rate + 0.5 * sure * innovation / dt
        bearing_var = track.bearing_var
        if track.seen >= 2:  # not the second view, whose innovation is the unknown rate
            bearing_var += 0.3 * (innovation * innovation - bearing_var)
        self._tracks[label] = self._next_track(track, bearing, rate, bearing_var, width,
                                               best.width, now, dt, hidden, occluder,
                                               decay if gap else None)
        return self._detection(best, max(0.0, min(1.0, confidence)), recaptured, bearing)

    def _hidden_weight(self, c: Candidate, width: float, width_var: float) -> float:
        """How surely a blob narrower than the predicted ``width`` is partly hidden, 0..1.

        0 within one standard deviation of a clean blob's log-width noise (at least
        ``_WIDTH_NOISE_PX`` plus ``_WIDTH_NOISE_FRACTION``, more for a track whose width
        has been hard to predict), 1 from three.
        """
        floor = _WIDTH_NOISE_PX * self.panorama_camera.radians_per_pixel / max(width, 1e-9) \
            + _WIDTH_NOISE_FRACTION
        noise = math.sqrt(floor * floor + width_var)
        deficit = math.log(max(width, 1e-9) / max(c.width, 1e-9))
        return max(0.0, min(1.0, (deficit / noise - 1.0) / 2.0))

    @staticmethod
    def _next_track(track: _Track, bearing: float, rate: float, bearing_var: float,
                    width: float, seen_width: float, now: float, dt: float, hidden: float,
                    occluder: float, gap: float | None = None) -> _Track:
        """The track after a detection; ``width`` is the predicted one.

        The log width and its rate are updated (alpha-beta) with gains scaled by
        ``1 - hidden``: a clean view counts fully, a surely partly hidden one not at all
        (the width stays predicted, at least the visible one) unless the landmark has
        looked narrower in every view for over ``_MAX_OCCLUDED_TIME`` (it is smaller now).
        On a recapture after more than one missed frame, ``gap`` is the factor the width
        rate decayed by while missing: a clean view sets the width and the mean rate over
        the gap (a stopped robot: none), a surely partly hidden one keeps the predicted
        width and the decayed rate.
        """
        clean = 1.0 - hidden
        if gap is not None:
            innovation = math.log(max(seen_width, 1e-9) / max(width, 1e-9))
            change = math.log(max(seen_width, 1e-9) / max(track.width, 1e-9))
            width *= math.exp(clean * innovation)
            width_rate = max(-_MAX_WIDTH_RATE, min(_MAX_WIDTH_RATE, clean * change / dt
                                                   + hidden * gap * track.width_rate))
            width_var = track.width_var
        else:
            innovation = math.log(max(seen_width, 1e-9) / max(width, 1e-9))
            width *= math.exp(clean * _WIDTH_GAIN * innovation)
            width_rate = max(-_MAX_WIDTH_RATE,
                             min(_MAX_WIDTH_RATE,
                                 track.width_rate + clean * _WIDTH_RATE_GAIN * innovation / dt))
            width_var = track.width_var \
                + clean * 0.2 * (innovation * innovation - track.width_var)
        since = None
        if hidden > 0.0:
            since = now if track.occluded_since is None or track.missing \
                else track.occluded_since
            if now - since > _MAX_OCCLUDED_TIME:
                width, width_rate, since = seen_width, 0.0, None
            else:
                width = max(width, seen_width)
        return _Track(bearing, rate, width, now, track.seen + 1, width_rate=width_rate,
                      width_var=width_var, bearing_var=bearing_var, step=dt,
                      occluder=occluder, occluded_since=since)

    def _occluded_centre(self, c: Candidate, predicted: float, width: float, spread: float,
                         occluder: float) -> tuple[float, float]:
        """Probability that a partly hidden blob's left edge is the landmark's, and its centre.

        Each edge hypothesis puts the centre half the predicted ``width`` from that edge
        (the other edge is an occluder's); its likelihood is how near the edge lies to
        where the prediction (``predicted`` centre, standard deviation ``spread``) puts
        it, with a floor so that a prediction far from both edges decides nothing.
        ``occluder`` (-1 left .. +1 right, 0 no idea) is the side an occluder is expected
        on: the prior.  The centre returned is the hypotheses' mean: the blob's own
        centre when they are even.
        """
        cam = self.panorama_camera
        e1 = float(cam.bearing_of_column(c.left - 0.5))
        e2 = float(cam.bearing_of_column(c.right - 0.5))
        side = 1.0 if _wrap(e1 - e2) > 0 else -1.0
        half = 0.5 * width
        floor = math.exp(-4.5)  # three standard deviations
        z1 = _wrap(e1 - (predicted + side * half)) / spread
        z2 = _wrap(e2 - (predicted - side * half)) / spread
        prior_left = 0.5 + (_SIDE_PRIOR - 0.5) * max(-1.0, min(1.0, occluder))
        left = prior_left * (math.exp(-0.5 * min(z1 * z1, 50.0)) + floor)
        right = (1.0 - prior_left) * (math.exp(-0.5 * min(z2 * z2, 50.0)) + floor)
        p_left = left / (left + right)
        from_left = _wrap(e1 - side * half)
        from_right = _wrap(e2 + side * half)
        return p_left, _wrap(from_right + p_left * _wrap(from_left - from_right))

    def _detection(self, c: Candidate, confidence: float, recaptured: bool,
                   bearing: float | None = None) -> Detection:
        column = 0.5 * (c.left + c.right) % self.panorama_camera.width
        return Detection(bearing=c.bearing if bearing is None else bearing,
                         confidence=float(max(0.0, min(1.0, confidence))), width=c.width,
                         column=column, recaptured=recaptured)


def draw_detections(image: np.ndarray, detections: Mapping[str, Detection],
                    config: TrackerConfig) -> np.ndarray:
    """Copy of ``image`` with each detection drawn (line at its bearing, id, confidence)."""
    out = image.copy()
    colours = {m.ident: tuple(int(c) for c in m.display_bgr) for m in config.models}
    camera = config.camera
    h, w = out.shape[:2]
    for ident, d in detections.items():
        colour = colours.get(ident, (255, 255, 255))
        label = f"{ident} {math.degrees(d.bearing):.2f} ({d.confidence:.2f})"
        if isinstance(camera, CatadioptricCamera):
            (u0, u1), (v0, v1) = camera.pixel_of([d.bearing, d.bearing],
                                                 [camera.r_inner, camera.r_outer])
            p0, p1 = (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1)))
        else:
            u = int(round(float(camera.column_of_bearing(d.bearing))))
            p0, p1 = (u, 0), (u, h - 1)
        cv2.line(out, p0, p1, (255, 255, 255), 3)
        cv2.line(out, p0, p1, colour, 1)
        text_at = (min(max(p1[0] + 3, 0), w - 90), max(min(p1[1], h - 4) if p1[1] > 12 else 12,
                                                       12))
        cv2.putText(out, label, text_at, cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 2)
        cv2.putText(out, label, text_at, cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1)
    return out
