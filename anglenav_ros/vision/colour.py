"""Landmark colour models: a learned Gaussian in rg-chromaticity, applied through a lookup table.

Model (one per landmark id, config/tracker.yaml ``landmarks.<id>``).  A pixel
``(B, G, R)`` maps to its chromaticity ``c = (R, G) / (R + G + B)``, which does not
change when the light gets brighter or dimmer (a common factor cancels), so +-30%
brightness and the shading across a cylinder leave it alone.  Each landmark's colour
is a 2-D Gaussian ``N(mu, Sigma)`` over ``c``, learned from labelled pixels
(:func:`learn_colour_model`, used by ``calibrate``); ``Sigma`` is the sample covariance
plus ``tolerance**2 * I`` so that the white-balance shifts, sensor noise and JPEG
artefacts the training image did not show still fall inside.  A pixel belongs to the
landmark whose Mahalanobis distance ``sqrt((c - mu)^T Sigma^-1 (c - mu))`` is smallest,
when it is at most ``max_distance`` and the pixel's brightest channel reaches
``min_brightness`` (below that chromaticity is noise).  This follows the Bayesian
colour classification of the tracker the paper used (Argyros and Lourakis, its ref. [2])
with a parametric model in place of a histogram.

Speed: :class:`ColourClassifier` evaluates every model once, at construction, on a
64 x 64 x 64 grid of quantised BGR values; classifying a pixel is then one table
lookup, however many landmarks there are.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError

__all__ = [
    "BITS",
    "ColourClassifier",
    "ColourModel",
    "ContrastReport",
    "chromaticity",
    "learn_colour_model",
    "learn_contrasted_model",
]

#: Keys of ``landmarks.<id>`` a colour model may leave out (defaults apply).
_OPTIONAL_KEYS = ("max_distance", "min_brightness", "display_bgr", "open_saturation",
                  "false_claims")

#: Bits kept per channel in the lookup table (64 levels: table of 2**18 labels).
BITS = 6
_SHIFT = 8 - BITS
_LEVELS = 1 << BITS


def chromaticity(bgr: ArrayLike) -> NDArray[np.float64]:
    """Return rg-chromaticity ``(R, G) / (R + G + B)`` of BGR values shaped (..., 3).

    Black (sum 0) maps to the neutral point (1/3, 1/3).
    """
    x = np.asarray(bgr, dtype=float)
    total = x.sum(axis=-1, keepdims=True)
    safe = np.where(total > 0, total, 1.0)
    rg = np.stack([x[..., 2], x[..., 1]], axis=-1) / safe
    return np.where(total > 0, rg, 1.0 / 3.0)


def _mahalanobis(rg: NDArray[np.float64], mu: NDArray[np.float64], cov: NDArray[np.float64],
                 open_saturation: bool = False) -> NDArray[np.float64]:
    """Mahalanobis distance of chromaticities ``rg`` (..., 2) from ``mu``.

    ``open_saturation``: the part of the deviation pointing away from neutral, along
    the mean's saturation direction, is dropped (see :class:`ColourModel`).
    """
    d = rg - mu
    if open_saturation:
        away = mu - 1.0 / 3.0
        norm = float(np.hypot(away[0], away[1]))
        if norm > 1e-6:
            u = away / norm
            along = d @ u
            d = d - np.maximum(along, 0.0)[..., None] * u
    q = np.einsum("...i,ij,...j->...", d, np.linalg.inv(cov), d)
    return np.sqrt(np.maximum(q, 0.0))


def _number(value: object, where: str, low: float | None = None,
            high: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(float(value)):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    number = float(value)
    if (low is not None and number < low) or (high is not None and number > high):
        raise ConfigError(f"{where}: must lie in [{low}, {high}], got {value!r}")
    return number


def _numbers(value: object, count: int, where: str) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != count:
        raise ConfigError(f"{where}: expected a list of {count} numbers, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]") for i, v in enumerate(value))


@dataclass(frozen=True)
class ColourModel:
    """One landmark's colour: Gaussian over rg-chromaticity plus a brightness floor.

    ``covariance`` is ``(s_rr, s_rg, s_gg)``; ``display_bgr`` is the mean colour, used
    to draw the landmark in debug images and RViz markers.  With ``open_saturation`` the
    gate is one-sided along saturation: a colour of the same hue but further from
    neutral (1/3, 1/3) than the mean counts as the mean (a painted goal under stronger
    light looks more saturated, grey and white mirror areas less).  ``false_claims``:
    pixels of the calibration frame off the landmark that the gate takes, per landmark
    pixel (set by ``calibrate``; 0 = unknown): a colour shared with much of the scene
    (skin, cardboard) makes a report of it less sure, and the tracker scales the
    landmark's confidence by ``1 / (1 + false_claims)``.
    """

    ident: str
    chromaticity: tuple[float, float]
    covariance: tuple[float, float, float]
    max_distance: float = 3.0
    min_brightness: float = 25.0
    display_bgr: tuple[int, int, int] = (255, 255, 255)
    open_saturation: bool = False
    false_claims: float = 0.0

    def __post_init__(self) -> None:
        where = f"landmarks.{self.ident}"
        if not isinstance(self.ident, str) or not self.ident:
            raise ConfigError(f"landmark id {self.ident!r} must be a non-empty string")
        mu = _numbers(self.chromaticity, 2, f"{where}.chromaticity")
        if not (0.0 <= mu[0] <= 1.0 and 0.0 <= mu[1] <= 1.0 and mu[0] + mu[1] <= 1.0 + 1e-9):
            raise ConfigError(f"{where}.chromaticity: (r, g) must be non-negative with "
                              f"r + g <= 1, got {list(mu)}")
        cov = _numbers(self.covariance, 3, f"{where}.covariance")
        if cov[0] <= 0 or cov[2] <= 0 or cov[0] * cov[2] - cov[1] ** 2 <= 1e-16:
            raise ConfigError(f"{where}.covariance: [s_rr, s_rg, s_gg] must be positive "
                              f"definite, got {list(cov)}")
        object.__setattr__(self, "chromaticity", (mu[0], mu[1]))
        object.__setattr__(self, "covariance", cov)
        object.__setattr__(self, "max_distance",
                           _number(self.max_distance, f"{where}.max_distance", 0.1, 100.0))
        object.__setattr__(self, "min_brightness",
                           _number(self.min_brightness, f"{where}.min_brightness", 0.0, 254.0))
        bgr = _numbers(self.display_bgr, 3, f"{where}.display_bgr")
        if not all(0 <= c <= 255 for c in bgr):
            raise ConfigError(f"{where}.display_bgr: values must lie in 0..255, got {list(bgr)}")
        object.__setattr__(self, "display_bgr", tuple(int(round(c)) for c in bgr))
        object.__setattr__(self, "false_claims",
                           _number(self.false_claims, f"{where}.false_claims", 0.0, 1e6))
        if not isinstance(self.open_saturation, bool):
            raise ConfigError(f"{where}.open_saturation: expected true or false, got "
                              f"{self.open_saturation!r}")

    @property
    def inverse_covariance(self) -> NDArray[np.float64]:
        """``Sigma^-1`` as a 2x2 array."""
        s_rr, s_rg, s_gg = self.covariance
        return np.linalg.inv(np.array([[s_rr, s_rg], [s_rg, s_gg]]))

    def distance(self, bgr: ArrayLike) -> NDArray[np.float64]:
        """Mahalanobis distance in chromaticity of BGR values shaped (..., 3)."""
        return _mahalanobis(chromaticity(bgr), np.asarray(self.chromaticity),
                            self.full_covariance, self.open_saturation)

    @property
    def full_covariance(self) -> NDArray[np.float64]:
        """``Sigma`` as a 2x2 array."""
        s_rr, s_rg, s_gg = self.covariance
        return np.array([[s_rr, s_rg], [s_rg, s_gg]])

    def matches(self, bgr: ArrayLike) -> NDArray[np.bool_]:
        """Return True where a BGR value is bright enough and within ``max_distance``."""
        x = np.asarray(bgr, dtype=float)
        return (x.max(axis=-1) >= self.min_brightness) & (self.distance(x) <= self.max_distance)

    def to_dict(self) -> dict[str, Any]:
        """Config mapping (the ``landmarks.<id>`` entry of tracker.yaml)."""
        out = {"chromaticity": [round(v, 6) for v in self.chromaticity],
               "covariance": [float(f"{v:.6g}") for v in self.covariance],
               "max_distance": float(self.max_distance),
               "min_brightness": float(self.min_brightness),
               "display_bgr": list(self.display_bgr)}
        if self.open_saturation:
            out["open_saturation"] = True
        if self.false_claims > 0:
            out["false_claims"] = float(f"{self.false_claims:.4g}")
        return out

    @classmethod
    def from_dict(cls, ident: str, data: Mapping[str, Any]) -> ColourModel:
        """Build from a ``landmarks.<id>`` config mapping."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"landmarks.{ident}: expected a mapping, got {data!r}")
        allowed = {"chromaticity", "covariance", "max_distance", "min_brightness",
                   "display_bgr", "open_saturation", "false_claims"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"landmarks.{ident}: unknown key(s) {unknown} "
                              f"(allowed: {sorted(allowed)})")
        for key in ("chromaticity", "covariance"):
            if key not in data:
                raise ConfigError(f"landmarks.{ident}: missing {key!r} (run calibrate)")
        # None: an optional key left unset (a ROS parameter declared without a value).
        kwargs = {key: data[key] for key in allowed if key in data
                  and not (data[key] is None and key in _OPTIONAL_KEYS)}
        return cls(ident=ident, **kwargs)


def learn_colour_model(ident: str, pixels_bgr: ArrayLike, tolerance: float = 0.03,
                       max_distance: float = 3.0, min_brightness: float = 25.0) -> ColourModel:
    """Fit a :class:`ColourModel` to labelled BGR pixels shaped (N, 3) (``calibrate``).

    Pixels darker than ``min_brightness`` are ignored; the sample covariance gets
    ``tolerance**2`` added on its diagonal (chromaticity units) for the conditions the
    sample did not show.  Raises ConfigError when fewer than 20 usable pixels remain.
    """
    x = np.asarray(pixels_bgr, dtype=float).reshape(-1, 3)
    usable = x[x.max(axis=1) >= min_brightness]
    if usable.shape[0] < 20:
        raise ConfigError(f"landmark {ident}: only {usable.shape[0]} pixels brighter than "
                          f"{min_brightness} in its region; need at least 20")
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise ConfigError(f"tolerance must be > 0, got {tolerance!r}")
    rg = chromaticity(usable)
    mu = rg.mean(axis=0)
    cov = np.cov(rg.T) + tolerance ** 2 * np.eye(2)
    mean_bgr = np.clip(np.median(usable, axis=0), 0, 255)
    return ColourModel(ident=ident, chromaticity=(float(mu[0]), float(mu[1])),
                       covariance=(float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])),
                       max_distance=max_distance, min_brightness=min_brightness,
                       display_bgr=(int(mean_bgr[0]), int(mean_bgr[1]), int(mean_bgr[2])))


class ColourClassifier:
    """Pixel classifier for a list of colour models: label 0 = background, k = models[k - 1].

    The labels of all 2**18 quantised BGR values are computed once (:attr:`table`).
    """

    def __init__(self, models: Sequence[ColourModel]) -> None:
        if not models:
            raise ConfigError("no landmark colour models configured")
        if len(models) > 254:
            raise ConfigError(f"at most 254 landmark colour models, got {len(models)}")
        self.models = tuple(models)
        self.table = self._build_table()

    def _build_table(self) -> NDArray[np.uint8]:
        centres = np.arange(_LEVELS, dtype=float) * (1 << _SHIFT) + ((1 << _SHIFT) - 1) / 2.0
        # Table index = b << 2*BITS | g << BITS | r (the packing of :meth:`indices`).
        b, g, r = np.meshgrid(centres, centres, centres, indexing="ij")
        bgr = np.stack([b.ravel(), g.ravel(), r.ravel()], axis=-1)
        best = np.full(bgr.shape[0], np.inf)
        labels = np.zeros(bgr.shape[0], dtype=np.uint8)
        brightness = bgr.max(axis=1)
        for k, model in enumerate(self.models, start=1):
            d = model.distance(bgr)
            ok = (d <= model.max_distance) & (brightness >= model.min_brightness) & (d < best)
            labels[ok] = k
            best[ok] = d[ok]
        return labels

    @staticmethod
    def indices(bgr: np.ndarray) -> NDArray[np.uint32]:
        """Table indices of a uint8 BGR array shaped (..., 3)."""
        if bgr.dtype != np.uint8 or bgr.shape[-1] != 3:
            raise ValueError(f"expected uint8 BGR values shaped (..., 3), got {bgr.shape} "
                             f"{bgr.dtype}")
        flat = bgr.reshape(-1, 1, 3) if bgr.ndim != 3 else bgr
        packed = cv2.cvtColor(np.ascontiguousarray(flat), cv2.COLOR_BGR2BGRA)
        word = packed.view(np.uint32)[..., 0]
        # Little-endian word: byte0 = B, byte1 = G, byte2 = R.
        idx = ((word >> (16 + _SHIFT)) & (_LEVELS - 1)) \
            | ((word >> (8 + _SHIFT - BITS)) & ((_LEVELS - 1) << BITS)) \
            | ((word << (2 * BITS - _SHIFT)) & ((_LEVELS - 1) << (2 * BITS)))
        return np.asarray(idx, dtype=np.uint32).reshape(bgr.shape[:-1])

    def classify(self, bgr: np.ndarray) -> NDArray[np.uint8]:
        """Labels (uint8, 0 = background) of a uint8 BGR array shaped (..., 3)."""
        return self.table.take(self.indices(bgr))


@dataclass(frozen=True)
class ContrastReport:
    """How a contrasted colour model fits its samples (:func:`learn_contrasted_model`).

    ``kept``: labelled pixels taken as the landmark's (the rest of its region is
    background seen through the rectangle); ``recall``: fraction of those inside the
    gate; ``false_claims``: other pixels (outside every region, and the background
    regions) inside the gate, as a multiple of ``kept``; ``image_share``: fraction of
    all the image's pixels the model claims.
    """

    kept: int
    recall: float
    false_claims: float
    image_share: float


def _robust_fit(sample: NDArray[np.float64], keep: NDArray[np.bool_],
                allowed: NDArray[np.bool_], spread: float, rounds: int) -> NDArray[np.bool_]:
    """Return the samples a Gaussian settles on, starting from ``keep``.

    It is refitted ``rounds`` times on the ``allowed`` samples within 2.5 standard
    deviations (``spread`` added to the variances).
    """
    for _ in range(rounds):
        mu = sample[keep].mean(axis=0)
        cov = np.cov(sample[keep].T) + spread * np.eye(2)
        inside = allowed & (_mahalanobis(sample, mu, cov) <= 2.5)
        if inside.sum() < 20:
            break
        keep = inside
    return keep


def _seed(ratio: NDArray[np.float64], cells: NDArray[np.intp],
          min_ratio: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Return where the landmark's Gaussian starts and what it may grow into.

    Seed: the pixels of the most populated histogram cell among the most
    region-specific ones (ratio at least the square root of the highest).  Growth:
    pixels at least the fourth root of the highest ratio.  Background the rectangle
    caught is also more frequent there than elsewhere, but far less so than the
    landmark's own colour, and so cannot pull the mean towards it.
    """
    r = ratio[cells[:, 0], cells[:, 1]]
    top = float(r.max())
    high = r >= max(min_ratio, math.sqrt(top))
    flat = cells[:, 0] * ratio.shape[1] + cells[:, 1]
    counts = np.bincount(flat[high], minlength=ratio.size)
    seed = flat == int(np.argmax(counts))
    grow = r >= max(min_ratio, top ** 0.25)
    if seed.sum() < 3 or grow.sum() < 20:
        everything = np.ones(cells.shape[0], bool)
        return everything, everything
    return seed, grow


def learn_contrasted_model(ident: str, region_bgr: ArrayLike, other_bgr: ArrayLike,
                           tolerance: float = 0.01, min_distance: float = 1.0,
                           max_distance: float = 8.0, bins: int = 32,
                           min_ratio: float = 4.0, false_cost: float = 0.5,
                           open_saturation: bool = True
                           ) -> tuple[ColourModel, ContrastReport]:
    """Fit a landmark's colour from its labelled region against the rest of the image.

    ``region_bgr`` (N, 3): the pixels of the labelled rectangle, landmark and whatever
    background the rectangle caught; ``other_bgr`` (M, 3): pixels known not to be the
    landmark (the rest of the image, ``--background`` regions).  Steps:

    1. *Which region pixels are the landmark*: colours (a ``bins`` x ``bins``
       rg-chromaticity histogram) at least ``min_ratio`` times more frequent in the
       region than outside it.
    2. *Gaussian*: mean and covariance of those, refitted five times on the pixels
       within 2.5 standard deviations (robust to the region's edges); ``tolerance**2``
       is added on the diagonal (JPEG and white-balance noise).
    3. *Gate fitted to the samples*: ``max_distance`` is the Mahalanobis radius in
       [``min_distance``, ``max_distance``] (steps of 0.125) that maximises kept
       landmark pixels inside minus ``false_cost`` times other pixels inside (a stray
       pixel costs less than a lost landmark pixel: the detector needs a blob of them
       on the landmark's band, and the gate must reach colours under other light).
       With ``open_saturation`` (default) the gate is one-sided along saturation
       (:class:`ColourModel`).
    4. *Brightness floor*: 0.4 of the median of the kept pixels' brightest channel
       (dark mirror and shadow have no reliable colour; the landmark 2.5 times darker
       still passes, and frames are first scaled to the calibration frame's brightness,
       :mod:`anglenav_ros.vision.exposure`), at least 10; the gate of step 3 weighs
       only the pixels above it.
    5. *False claims*: the other pixels the model takes, per landmark pixel, are kept
       in the model (``false_claims``) to temper the tracker's confidence.

    Raises ConfigError when fewer than 20 region pixels stand out from the rest.
    """
    region = np.asarray(region_bgr, dtype=float).reshape(-1, 3)
    other = np.asarray(other_bgr, dtype=float).reshape(-1, 3)
    if region.shape[0] < 20 or other.shape[0] < 20:
        raise ConfigError(f"landmark {ident}: need at least 20 pixels in its region and "
                          f"outside it, got {region.shape[0]} and {other.shape[0]}")
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise ConfigError(f"tolerance must be > 0, got {tolerance!r}")
    rg_in, rg_out = chromaticity(region), chromaticity(other)
    edges = [[0.0, 1.0], [0.0, 1.0]]
    h_in, _, _ = np.histogram2d(rg_in[:, 0], rg_in[:, 1], bins=bins, range=edges)
    h_out, _, _ = np.histogram2d(rg_out[:, 0], rg_out[:, 1], bins=bins, range=edges)
    floor = 1.0 / max(region.shape[0], other.shape[0])
    ratio = (h_in / h_in.sum() + floor) / (h_out / h_out.sum() + floor)
    cell = np.clip((rg_in * bins).astype(int), 0, bins - 1)
    landmark = ratio[cell[:, 0], cell[:, 1]] >= min_ratio
    if landmark.sum() < 20:
        raise ConfigError(f"landmark {ident}: only {int(landmark.sum())} pixels of its region "
                          "differ in colour from the rest of the image; draw the region "
                          "tighter on the landmark")
    sample = rg_in[landmark]
    bright = region[landmark].max(axis=1)
    min_brightness = max(10.0, 0.4 * float(np.median(bright)))
    # The gate weighs only the pixels the brightness floor lets through.
    lit_in = bright >= min_brightness
    lit_out = other.max(axis=1) >= min_brightness
    seed, grow = _seed(ratio, cell[landmark], min_ratio)
    everything = np.ones(sample.shape[0], bool)
    fits = [_robust_fit(sample, everything, everything, 1e-8, 5),
            _robust_fit(sample, seed, grow, (0.5 / bins) ** 2, 8)]
    best_score = -np.inf
    for keep in fits:
        mu_k = sample[keep].mean(axis=0)
        cov_k = np.cov(sample[keep].T) + tolerance ** 2 * np.eye(2)
        d_in = np.sort(_mahalanobis(sample[lit_in], mu_k, cov_k, open_saturation))
        d_out = np.sort(_mahalanobis(rg_out[lit_out], mu_k, cov_k, open_saturation))
        gates = np.arange(min_distance, max_distance + 1e-9, 0.125)
        score = np.searchsorted(d_in, gates, side="right") \
            - false_cost * np.searchsorted(d_out, gates, side="right")
        if float(score.max()) > best_score:
            best_score = float(score.max())
            mu, cov, gate = mu_k, cov_k, float(gates[int(np.argmax(score))])
    mean_bgr = np.clip(np.median(region[landmark], axis=0), 0, 255)
    model = ColourModel(ident=ident, chromaticity=(float(mu[0]), float(mu[1])),
                        covariance=(float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])),
                        max_distance=gate, min_brightness=min_brightness,
                        display_bgr=(int(mean_bgr[0]), int(mean_bgr[1]), int(mean_bgr[2])),
                        open_saturation=open_saturation)
    claimed_in = model.matches(region[landmark])
    claimed_out = model.matches(other)
    false_claims = float(claimed_out.sum()) / float(landmark.sum())
    model = replace(model, false_claims=false_claims)
    report = ContrastReport(
        kept=int(landmark.sum()), recall=float(claimed_in.mean()),
        false_claims=false_claims,
        image_share=float(claimed_out.sum() + model.matches(region).sum())
        / float(region.shape[0] + other.shape[0]))
    return model, report
