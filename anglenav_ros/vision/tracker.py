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
a guess.  A landmark with its own band (``calibrate`` on a ring) has its vote and edge
support scored against twice the vote its band needs (a blob found on the band's far
end alone: against its far end's rows and vote), and, when shapes are checked, its
aspect against the one learned.  A landmark with ``band_shifts`` (a ball, which rolls)
is also searched on copies of its band moved by the band's length nearer and farther,
each with the band's vote.  Settings and gains: :class:`TrackerConfig`
(:mod:`anglenav_ros.vision.tracker_config`), per-landmark limits
:class:`LandmarkSettings`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from anglenav_ros.common.errors import ImageError
from anglenav_ros.nav.angles import wrap_angle
from anglenav_ros.vision.annotate import draw_detections
from anglenav_ros.vision.blobs import (
    FAR_END_REPLACE,
    FAR_END_VOTE,
    BandDetector,
    Candidate,
    run_columns,
)
from anglenav_ros.vision.camera import CatadioptricCamera
from anglenav_ros.vision.colour import ColourClassifier
from anglenav_ros.vision.exposure import normalise_exposure
from anglenav_ros.vision.tracker_config import (
    NODE_KEYS,
    LandmarkSettings,
    TrackerConfig,
    TrackingSettings,
    camera_to_dict,
    default_config_path,
    flatten_parameters,
    nest_parameters,
    ros_parameters,
)

__all__ = [
    "BlobTracker",
    "Detection",
    "FAR_END_REPLACE",
    "FAR_END_SHARE",
    "FAR_END_VOTE",
    "LandmarkSettings",
    "NODE_KEYS",
    "TrackerConfig",
    "TrackingSettings",
    "camera_to_dict",
    "default_config_path",
    "draw_detections",
    "flatten_parameters",
    "nest_parameters",
    "ros_parameters",
]

#: Share of a ring landmark's band searched as its far end, either side of the band's rim
#: side: there a landmark seen thinner than it was labelled (farther away) is found on
#: the far end's own rows.  Measured on the real frames (docs/camera_setup.md): 0.1-0.2
#: give the same goal reports.
FAR_END_SHARE = 0.15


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
        bands = [self._band_of(s) for s in config.search]
        self.detector = BandDetector(self.panorama_camera, self.classifier, config.detection,
                                     bands, [s.band_vote for s in config.search],
                                     [s.max_gap_px for s in config.search],
                                     [self._far_end_of(s, band)
                                      for s, band in zip(config.search, bands)],
                                     FAR_END_VOTE, FAR_END_REPLACE)
        #: Moved copies of landmarks' bands (``band_shifts``): (label, copy) -> detector.
        self.moved_bands = self._moved_bands(bands)
        # Colour vote and edge support are scored against twice the vote a column needs
        # (1 for the common band's 0.5): a wide band's object covers only part of it.
        self._vote_scale = [1.0 / min(1.0, 2.0 * v) for v in self.detector.label_votes]
        self._far_vote_scale = [1.0 / min(1.0, 2.0 * v) if v > 0 else 1.0
                                for v in self.detector.far_votes]
        # A colour that also took much of the calibration frame is a less sure report.
        self._reliability = [1.0 / (1.0 + m.false_claims) for m in config.models]
        d = config.detection
        self._shape_limits = [
            (d.min_aspect if s.min_aspect is None else s.min_aspect,
             math.inf if s.max_aspect is None else s.max_aspect,
             d.min_fill if s.min_fill is None else s.min_fill,
             0.0 if s.min_width_deg is None else math.radians(s.min_width_deg),
             math.inf if s.max_width_deg is None else math.radians(s.max_width_deg))
            for s in config.search]
        self._tracks: dict[int, _Track] = {}
        self._time: float | None = None
        self.last_panorama: np.ndarray | None = None
        self.last_candidates: list[Candidate] = []

    def _band_of(self, search: LandmarkSettings) -> tuple[float, float] | None:
        """A landmark's own band in panorama rows (top, bottom), or None for the common one."""
        camera = self.config.camera
        if search.rows is not None:
            return search.rows
        if search.radii is not None and isinstance(camera, CatadioptricCamera):
            span = (camera.r_outer - camera.r_inner) / camera.unwrap_height
            near, far = (min(max(r, camera.r_inner), camera.r_outer) for r in search.radii)
            return (camera.r_outer - far) / span - 0.5, (camera.r_outer - near) / span - 0.5
        return None

    def _moved_bands(self, bands: list[tuple[float, float] | None]
                     ) -> dict[tuple[int, int], BandDetector]:
        """A detector per moved copy of a band, for landmarks with ``band_shifts``.

        Copies ``i`` band lengths toward the panorama's top (copy ``2 i - 1``) and
        bottom (``2 i``) that lie inside the panorama; each has the band's vote, gap and
        edge windows and returns that landmark's candidates only.
        """
        config, height = self.config, self.panorama_camera.height
        labels = len(config.landmark_ids)
        copies = {}
        for k, (s, band) in enumerate(zip(config.search, bands), start=1):
            if not s.band_shifts or band is None:
                continue
            length = band[1] - band[0]
            for i in range(1, s.band_shifts + 1):
                for copy, shift in ((2 * i - 1, -i * length), (2 * i, i * length)):
                    top, bottom = band[0] + shift, band[1] + shift
                    if top < -0.5 - 1e-6 or bottom > height - 0.5 + 1e-6:
                        continue
                    # Every label's gap, as on the band: the edge windows reach the same.
                    copies[(k, copy)] = BandDetector(
                        self.panorama_camera, self.classifier, config.detection,
                        [(top, bottom)] * labels, [s.band_vote] * labels,
                        [x.max_gap_px for x in config.search], labels=(k,), moved=copy)
        return copies

    def _detector_of(self, c: Candidate) -> BandDetector:
        return self.detector if c.moved == 0 else self.moved_bands[(c.label, c.moved)]

    def _far_end_of(self, search: LandmarkSettings, band: tuple[float, float] | None
                    ) -> tuple[float, float] | None:
        """The far end of a landmark's band on a ring (panorama rows), else None.

        On a ring the panorama's top row is the mirror's rim, the direction of the
        horizon: a landmark farther away than where it was labelled images thinner and
        nearer the rim (or, on a tilted mirror, past the band's rim side), so the far end
        is ``FAR_END_SHARE`` of the band either side of the band's top, inside the ring.
        """
        if band is None or search.radii is None or FAR_END_SHARE <= 0 \
                or not isinstance(self.config.camera, CatadioptricCamera):
            return None
        reach = FAR_END_SHARE * (band[1] - band[0])
        return max(-0.5, band[0] - reach), band[0] + reach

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
        panorama = normalise_exposure(panorama, self.config.detection.reference_brightness)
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
        candidates = self._with_moved_bands(self.detector.detect(panorama), panorama)
        self.last_panorama = panorama
        self.last_candidates = candidates
        by_label: dict[int, list[Candidate]] = {}
        for c in candidates:
            if self._width_fits(c):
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

    def _with_moved_bands(self, candidates: list[Candidate], panorama: np.ndarray
                          ) -> list[Candidate]:
        """The band's candidates with the moved bands' ones added.

        A moved band's blob must have its landmark's width.  Of overlapping blobs of one
        landmark found on different bands (a ball across two), only the one of the best
        blob quality stays: one blob, not two competing ones.
        """
        if not self.moved_bands:
            return candidates
        out = list(candidates)
        width = self.panorama_camera.width
        for detector in self.moved_bands.values():
            for c in detector.detect(panorama):
                if not self._width_fits(c):
                    continue  # it would replace a blob and then be refused itself
                over = [o for o in out if o.label == c.label and _overlap(o, c, width)]
                if all(self._blob_quality(c) > self._blob_quality(o) for o in over):
                    out = [o for o in out if o not in over] + [c]
        return out

    # -- choice of a blob per landmark ------------------------------------------------------

    def _blob_quality(self, c: Candidate) -> float:
        # Rows disagreeing by 1 px (or 5 % of a blob wider than 20 px): halved.
        spread = c.edge_spread / max(1.0, 0.05 * (c.right - c.left))
        agreement = 1.0 / (1.0 + spread * spread)
        scale = (self._far_vote_scale if c.far else self._vote_scale)[c.label - 1]
        return max(0.0, min(1.0, c.vote * scale)) * min(1.0, c.edge_support * scale) \
            * agreement

    def _landmark_shaped(self, panorama: np.ndarray, c: Candidate) -> float:
        """Fill of the blob when it has its landmark's shape (aspect, fill), else 0.

        With both aspect limits of its own, the fill is weighed by how near the aspect is
        to their geometric middle (the aspect learned): exp(-(ln ratio)^2 / (2 * 0.5^2)).
        """
        shape = self._detector_of(c).shape(panorama, c)
        min_aspect, max_aspect, min_fill, _, _ = self._shape_limits[c.label - 1]
        if shape is None or not min_aspect <= shape.aspect <= max_aspect \
                or shape.fill < min_fill:
            return 0.0
        if min_aspect > 0 and math.isfinite(max_aspect):
            ratio = math.log(shape.aspect / math.sqrt(min_aspect * max_aspect))
            return shape.fill * math.exp(-2.0 * ratio * ratio)
        return shape.fill

    def _width_fits(self, c: Candidate) -> bool:
        """True when the blob's apparent width is within its landmark's limits."""
        _, _, _, low, high = self._shape_limits[c.label - 1]
        return low <= c.width <= high

    def _choose(self, label: int, candidates: list[Candidate], track: _Track | None,
                now: float, panorama: np.ndarray) -> Detection | None:
        settings = t = self.config.tracking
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
            confidence = best_score * (1.0 - ambiguity) * self._reliability[label - 1]
            if confidence < settings.min_confidence:
                return None
            self._tracks[label] = _Track(best.bearing, 0.0, best.width, now, bearing_var=(
                self.panorama_camera.radians_per_pixel ** 2))
            return self._detection(best, confidence, recaptured=False)
        dt = max(now - track.time, 1e-6)
        predicted = wrap_angle(track.bearing + track.rate * dt)
        step = track.step if track.step > 0 else settings.frame_period
        unseen = max(0.0, dt - step)  # time unseen beyond one frame
        decay = math.exp(-unseen / t.width_rate_memory)
        width = track.width * math.exp(track.width_rate * (
            dt - unseen + t.width_rate_memory * (1.0 - decay)))
        gap = track.missing and unseen > step  # more than one frame missed
        # On a recapture the width is anywhere between the last one and the extrapolated
        # one (the robot may have stopped): blobs in that range fit it fully.
        low, high = (min(track.width, width), max(track.width, width)) if track.missing \
            else (width, width)
        gate = settings.gate_margin + 0.5 * width + settings.max_rate_change * dt
        in_gate = []
        for c in candidates:
            miss = abs(wrap_angle(c.bearing - predicted))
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
        confidence = quality * (0.5 + 0.5 * near) * self._reliability[label - 1]
        if len(in_gate) > 1:
            second = in_gate[1][0] * in_gate[1][1]
            confidence *= 1.0 - 0.5 * second / max(quality * near, 1e-12)
        recaptured = track.missing
        hidden = self._hidden_weight(best, low, track.width_var) if track.seen >= 2 else 0.0
        bearing, occluder, sure = best.bearing, 0.0, 1.0
        if hidden > 0.0:
            # Partly hidden: centre on the landmark's own edge and the predicted width.
            spread = math.hypot(t.prediction_noise_px * self.panorama_camera.radians_per_pixel,
                                math.sqrt(track.bearing_var)) \
                + t.rate_noise * unseen + 0.5 * t.bearing_acceleration * unseen * unseen
            expected = -track.occluder if recaptured else track.occluder
            p_left, centre = self._occluded_centre(best, predicted, width, spread, expected)
            bearing = wrap_angle(best.bearing + hidden * wrap_angle(centre - best.bearing))
            occluder = hidden * (2.0 * p_left - 1.0)
            sure = 1.0 - hidden * (1.0 - abs(2.0 * p_left - 1.0))
            confidence *= 0.5 + 0.5 * sure  # halved when the own edge is a guess
        if confidence < settings.min_confidence:
            return None
        innovation = wrap_angle(bearing - predicted)
        if track.seen == 1 and not recaptured:
            rate = innovation / dt  # two views: the rate they give
        else:
            rate = track.rate + 0.5 * sure * innovation / dt
        bearing_var = track.bearing_var
        if track.seen >= 2:  # not the second view, whose innovation is the unknown rate
            bearing_var += 0.3 * (innovation * innovation - bearing_var)
        self._tracks[label] = self._next_track(t, track, bearing, rate, bearing_var, width,
                                               best.width, now, dt, hidden, occluder,
                                               decay if gap else None)
        return self._detection(best, max(0.0, min(1.0, confidence)), recaptured, bearing)

    def _hidden_weight(self, c: Candidate, width: float, width_var: float) -> float:
        """How surely a blob narrower than the predicted ``width`` is partly hidden, 0..1.

        0 within one standard deviation of a clean blob's log-width noise (at least
        ``tracking.width_noise_px`` plus ``width_noise_fraction``, more for a track whose width
        has been hard to predict), 1 from three.
        """
        t = self.config.tracking
        floor = t.width_noise_px * self.panorama_camera.radians_per_pixel / max(width, 1e-9) \
            + t.width_noise_fraction
        noise = math.sqrt(floor * floor + width_var)
        deficit = math.log(max(width, 1e-9) / max(c.width, 1e-9))
        return max(0.0, min(1.0, (deficit / noise - 1.0) / 2.0))

    @staticmethod
    def _next_track(t: TrackingSettings, track: _Track, bearing: float, rate: float,
                    bearing_var: float, width: float, seen_width: float, now: float,
                    dt: float, hidden: float, occluder: float, gap: float | None = None) -> _Track:
        """The track after a detection; ``width`` is the predicted one.

        The log width and its rate are updated (alpha-beta) with gains scaled by
        ``1 - hidden``: a clean view counts fully, a surely partly hidden one not at all
        (the width stays predicted, at least the visible one) unless the landmark has
        looked narrower in every view for over ``tracking.max_occluded_time`` (it is smaller now).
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
            width_rate = max(-t.max_width_rate, min(t.max_width_rate, clean * change / dt
                                                   + hidden * gap * track.width_rate))
            width_var = track.width_var
        else:
            innovation = math.log(max(seen_width, 1e-9) / max(width, 1e-9))
            width *= math.exp(clean * t.width_gain * innovation)
            width_rate = max(-t.max_width_rate,
                             min(t.max_width_rate,
                                 track.width_rate + clean * t.width_rate_gain * innovation / dt))
            width_var = track.width_var \
                + clean * 0.2 * (innovation * innovation - track.width_var)
        since = None
        if hidden > 0.0:
            since = now if track.occluded_since is None or track.missing \
                else track.occluded_since
            if now - since > t.max_occluded_time:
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
        cam, t = self.panorama_camera, self.config.tracking
        e1 = float(cam.bearing_of_column(c.left - 0.5))
        e2 = float(cam.bearing_of_column(c.right - 0.5))
        side = 1.0 if wrap_angle(e1 - e2) > 0 else -1.0
        half = 0.5 * width
        floor = math.exp(-4.5)  # three standard deviations
        z1 = wrap_angle(e1 - (predicted + side * half)) / spread
        z2 = wrap_angle(e2 - (predicted - side * half)) / spread
        prior_left = 0.5 + (t.side_prior - 0.5) * max(-1.0, min(1.0, occluder))
        left = prior_left * (math.exp(-0.5 * min(z1 * z1, 50.0)) + floor)
        right = (1.0 - prior_left) * (math.exp(-0.5 * min(z2 * z2, 50.0)) + floor)
        p_left = left / (left + right)
        from_left = wrap_angle(e1 - side * half)
        from_right = wrap_angle(e2 + side * half)
        return p_left, wrap_angle(from_right + p_left * wrap_angle(from_left - from_right))

    def _detection(self, c: Candidate, confidence: float, recaptured: bool,
                   bearing: float | None = None) -> Detection:
        column = 0.5 * (c.left + c.right) % self.panorama_camera.width
        return Detection(bearing=c.bearing if bearing is None else bearing,
                         confidence=float(max(0.0, min(1.0, confidence))), width=c.width,
                         column=column, recaptured=recaptured)


def _overlap(a: Candidate, b: Candidate, width: int) -> bool:
    """Whether two runs share a panorama column (runs may cross the seam)."""
    return bool((run_columns(a.start, a.end, width) & run_columns(b.start, b.end, width))
                .any())
