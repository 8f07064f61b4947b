"""Colour-blob detection in a panorama: candidate runs, sub-pixel bearing, blob shape.

All on the standard forward panorama (:mod:`anglenav_ros.vision.camera`):

1. *Band scan* (:meth:`BandDetector.detect`).  ``band_rows`` rows around the horizon are
   classified (:class:`anglenav_ros.vision.colour.ColourClassifier`).  A column belongs to a
   landmark's colour when at least ``band_vote`` of the band rows agree (a majority vote
   that removes speckle); runs of such columns, gaps of ``max_gap_px`` closed and runs
   narrower than ``min_width_px`` dropped, are the candidates (1-D connected
   components of the cleaned band mask).  Every landmark taller than the camera
   crosses the horizon (the lab's cylinders stand 1.5 m high, the camera 1.0 m), so the
   band sees it; the panorama is circular, so a run may cross the seam.
2. *Sub-pixel edges.*  On every band row, each candidate's left and right edge is
   located to a fraction of a pixel.  With ``p_u`` the pixel colours across the edge,
   from ``u0`` (background) to ``u1`` (landmark), a pixel's coverage is its projection
   ``alpha_u = <p_u - p_u0, p_u1 - p_u0> / |p_u1 - p_u0|^2`` clipped to [0, 1], and the
   edge lies at ``u0 + sum_u (1 - alpha_u)``: exact for an anti-aliased or symmetrically
   blurred step whatever the two colours are.  The candidate's bearing is the circular
   mean (:func:`anglenav_ros.vision.camera.circular_mean`) of the bearings of the row
   midpoints, the outer quarters of the sorted midpoints trimmed (rows an occluder cuts).
   A landmark with its own band (``label_bands``: a goal or a ball on a ring, seen
   obliquely, its edges leaning) instead gets the middle of its angular extent over the
   rows (10th percentile of the left edges to 90th of the right ones), the vote
   ``label_votes`` of its band and the gap ``label_gaps``.  With a far end
   (``far_bands``: round the rim's side of a ring landmark's band) its runs on the far
   end's own rows, at ``far_vote`` of them, are candidates too (the landmark seen
   farther, thinner, than where it was labelled) where no band run of that colour
   overlaps them, or in place of the band runs they hold when ``far_replace`` times as
   wide as those.
3. *Shape* (:func:`measure_shape`, when the tracker must choose between blobs).  A strip
   of rows spanning the image around the candidate is classified, opened with a
   vertical 3x1 kernel and split into 8-connected components; the component on the
   horizon gives the blob's vertical extent, fill ratio and aspect.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import wrap_angle
from anglenav_ros.vision.camera import CylindricalCamera, circular_mean
from anglenav_ros.vision.colour import ColourClassifier

__all__ = [
    "Candidate",
    "DetectionSettings",
    "FAR_END_REPLACE",
    "FAR_END_VOTE",
    "Shape",
    "band_row_indices",
    "band_rows_between",
    "BandDetector",
    "find_runs",
    "measure_shape",
    "run_columns",
    "strip_row_indices",
    "subpixel_edges",
]

_VERTICAL_OPEN = np.ones((3, 1), np.uint8)

#: Fraction of a far end's rows a column needs (as a band needs 40 % of the thickness).
FAR_END_VOTE = 0.4
#: A far run holding the band runs it overlaps replaces them when it is this many times
#: as wide as they are together (they were the landmark's thick part).
FAR_END_REPLACE = 3.0


@dataclass(frozen=True)
class DetectionSettings:
    """Detection parameters (config/tracker.yaml ``detection.*``).

    ``band_half_height``: half height of the horizon band, a fraction of the image
    height; ``band_offset``: the band's centre relative to the horizon, a fraction of
    the image height (negative = higher: landmarks mounted above the camera);
    ``band_rows``: rows classified in it (also the rows of the sub-pixel edges);
    ``band_vote``: fraction of band rows that must agree for a column to count;
    ``max_gap_px`` / ``min_width_px``: run clean-up; ``edge_window``: pixels taken on
    each side of an edge into the coverage sum (at least half the motion blur);
    ``strip_rows``: rows sampled over the image height to measure a blob's shape;
    ``min_aspect`` / ``min_fill``: least height/width and fill ratio of a landmark blob;
    ``reference_brightness``: the median brightness each panorama is scaled to before it
    is classified (:mod:`anglenav_ros.vision.exposure`; set by ``calibrate``), 0 = off.
    """

    band_half_height: float = 0.03
    band_offset: float = 0.0
    band_rows: int = 10
    band_vote: float = 0.5
    max_gap_px: int = 1
    min_width_px: float = 2.0
    edge_window: int = 2
    strip_rows: int = 48
    min_aspect: float = 1.0
    min_fill: float = 0.45
    reference_brightness: float = 0.0

    def __post_init__(self) -> None:
        for name, low, high, integer in (
                ("band_half_height", 0.001, 0.5, False), ("band_offset", -1.0, 1.0, False),
                ("band_rows", 1, 64, True),
                ("band_vote", 0.05, 1.0, False), ("max_gap_px", 0, 16, True),
                ("min_width_px", 1.0, 1000.0, False), ("edge_window", 1, 16, True),
                ("strip_rows", 4, 1024, True), ("min_aspect", 0.0, 100.0, False),
                ("min_fill", 0.0, 1.0, False), ("reference_brightness", 0.0, 255.0, False)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(float(value)) or \
                    (integer and float(value) != int(value)) or \
                    not low <= float(value) <= high:
                kind = "an integer" if integer else "a number"
                raise ConfigError(f"detection.{name}: expected {kind} in [{low}, {high}], "
                                  f"got {value!r}")
            object.__setattr__(self, name, int(value) if integer else float(value))


@dataclass(frozen=True)
class Candidate:
    """A run of landmark colour ``label`` (1-based model index) on the horizon band.

    ``start``/``end``: run columns (inclusive; ``end`` may pass the width across the
    seam); ``left``/``right``: sub-pixel edges in continuous columns (pixel ``u`` spans
    ``[u, u + 1)``); ``bearing`` (rad, (-pi, pi]) and angular ``width`` (rad); ``vote``:
    mean fraction of band rows of that colour over the run; ``edge_support``: fraction
    of band rows giving both edges; ``edge_spread``: median absolute deviation (px) of
    the row midpoints; ``far``: found on the far end of its band alone (``vote`` and
    ``edge_support`` are then fractions of the far end's rows); ``moved``: 0 when found
    on its band, else which moved copy of the band found it (the detector's ``moved``).
    """

    label: int
    start: int
    end: int
    left: float
    right: float
    bearing: float
    width: float
    vote: float
    edge_support: float
    edge_spread: float
    far: bool = False
    moved: int = 0


@dataclass(frozen=True)
class Shape:
    """Vertical extent (rows), fill ratio and aspect (height / width) of a blob."""

    top: int
    bottom: int
    fill: float
    aspect: float


def run_columns(start: int, end: int, width: int) -> NDArray[np.bool_]:
    """A ``width``-long mask of run ``start``-``end``'s columns (``end`` may pass the seam)."""
    cols = np.zeros(width, bool)
    cols[np.arange(start, end + 1) % width] = True
    return cols


def band_rows_between(camera: CylindricalCamera, band: tuple[float, float],
                      settings: DetectionSettings) -> NDArray[np.intp]:
    """``band_rows`` image rows spread over ``band`` = (top, bottom) rows (unique, inside)."""
    rows = np.rint(np.linspace(band[0], band[1], settings.band_rows)).astype(np.intp)
    return np.unique(np.clip(rows, 0, camera.height - 1))


def band_row_indices(camera: CylindricalCamera, settings: DetectionSettings) -> NDArray[np.intp]:
    """Image rows of the horizon band (unique, inside the image)."""
    half = settings.band_half_height * camera.height
    centre = camera.horizon + settings.band_offset * camera.height
    rows = np.rint(np.linspace(centre - half, centre + half,
                               settings.band_rows)).astype(np.intp)
    return np.unique(np.clip(rows, 0, camera.height - 1))


def find_runs(on: NDArray[np.bool_], max_gap: int = 0,
              min_length: float = 1.0) -> list[tuple[int, int]]:
    """Return the runs of True in a circular boolean array, as ``(start, end)`` inclusive.

    ``start`` lies in ``[0, n)``; ``end`` may pass ``n - 1`` for a run across the seam.
    Gaps of at most ``max_gap`` False entries are closed; runs shorter than
    ``min_length`` are dropped.  An all-True array gives no run (nothing stands out).
    """
    return find_runs_2d(np.asarray(on, dtype=bool).reshape(1, -1), max_gap, min_length)[0]


def find_runs_2d(on: NDArray[np.bool_], max_gap: int | Sequence[int] = 0,
                 min_length: float = 1.0) -> list[list[tuple[int, int]]]:
    """Apply :func:`find_runs` to each row of a (k, n) boolean array, in one vectorised pass.

    ``max_gap`` is one for all rows or one per row.
    """
    k, n = on.shape
    gaps = [int(max_gap)] * k if isinstance(max_gap, (int, np.integer)) \
        else [int(g) for g in max_gap]
    stride = n + 2
    padded = np.zeros((k, stride), np.int8)  # a False column either side of every row
    padded[:, 1:-1] = on
    # Transitions of the flattened rows alternate start, end (the padding separates rows):
    # a start at flat i is column i % stride, an end at flat i is column i % stride - 1.
    flips = np.flatnonzero(np.diff(padded.ravel())).tolist()
    per_row: list[list[list[int]]] = [[] for _ in range(k)]
    for i_start, i_end in zip(flips[::2], flips[1::2]):
        r, s, e = i_start // stride, i_start % stride, i_end % stride - 1
        runs = per_row[r]
        if runs and s - runs[-1][1] - 1 <= gaps[r]:
            runs[-1][1] = e
        else:
            runs.append([s, e])
    out: list[list[tuple[int, int]]] = []
    for runs, gap in zip(per_row, gaps):
        if len(runs) == 1 and runs[0] == [0, n - 1]:
            runs = []  # the whole circle: nothing stands out
        if len(runs) >= 2 and (n - 1 - runs[-1][1]) + runs[0][0] <= gap:
            # The last run continues across the seam into the first.
            last = runs.pop()
            runs[0] = [last[0], runs[0][1] + n]
        out.append([(s, e) for s, e in runs if e - s + 1 >= min_length])
    return out


def subpixel_edges(pixels: NDArray[np.uint8], fg: NDArray[np.bool_],
                   window: int) -> NDArray[np.float64]:
    """Sub-pixel position of the first background-to-landmark edge in each row.

    ``pixels`` (n, m, 3) and ``fg`` (n, m) run left to right; the result (n,) is in
    window coordinates (pixel ``i`` spans ``[i, i + 1)``), NaN where no clean edge
    lies inside.  Flip both arrays left-right for a trailing edge (``m - result``).
    """
    n, m = fg.shape
    pair = fg[:, :-1] & fg[:, 1:]  # two landmark pixels in a row: one noisy pixel is not enough
    j = pair.argmax(axis=1)
    u0 = j - (1 + window)
    span = 2 * window + 2
    valid = pair[np.arange(n), j] & (u0 >= 0) & (j + window < m)
    out = np.full(n, np.nan)
    rows = valid.nonzero()[0]
    if rows.size == 0:
        return out
    cols = u0[rows, None] + np.arange(span)[None, :]
    seg = pixels[rows[:, None], cols].astype(np.float32)  # (r, span, 3)
    rel = seg - seg[:, :1, :]
    d = rel[:, -1, :]  # landmark side minus background side, (r, 3)
    norm2 = (d * d).sum(axis=1)
    alpha = (rel * d[:, None, :]).sum(axis=2) / np.maximum(norm2, 1e-6)[:, None]
    np.clip(alpha, 0.0, 1.0, out=alpha)
    edge = u0[rows] + (span - alpha.sum(axis=1))
    ok = norm2 > 100.0  # the two sides differ by at least 10 grey levels
    out[rows[ok]] = edge[ok]
    return out


def _midpoint_stats(lefts: list[float], rights: list[float],
                    rows: list[int]) -> tuple[list[float], float]:
    """Trimmed row midpoints (outer quarters dropped) and their spread.

    The spread is the median absolute deviation of the midpoints about their median or,
    when that exceeds half a pixel, about a straight line through them (slope: the
    median of the pairwise slopes over the band ``rows``), whichever is smaller: a blob
    whose edges lean in the panorama, as a near goal's do on a ring, is not scored as
    ragged.
    """
    raw = [0.5 * (a + b) for a, b in zip(lefts, rights)]
    mids = sorted(raw)
    n = len(mids)
    centre = 0.5 * (mids[(n - 1) // 2] + mids[n // 2])
    deviations = sorted(abs(m - centre) for m in mids)
    spread = 0.5 * (deviations[(n - 1) // 2] + deviations[n // 2])
    if spread > 0.5 and n >= 3:  # ragged about the median: maybe leaning, fit a line
        slope = _median([(raw[j] - raw[i]) / (rows[j] - rows[i]) for i in range(n)
                         for j in range(i + 1, n) if rows[j] != rows[i]] or [0.0])
        row_centre = _median([float(r) for r in rows])
        deviations = sorted(abs(m - centre - slope * (r - row_centre))
                            for m, r in zip(raw, rows))
        spread = min(spread, 0.5 * (deviations[(n - 1) // 2] + deviations[n // 2]))
    quarter = n // 4
    return mids[quarter:n - quarter], spread


def _quantile(values: list[float], q: float) -> float:
    """The ``q`` quantile of ``values`` (linear between order statistics)."""
    ordered = sorted(values)
    x = q * (len(ordered) - 1)
    i = int(math.floor(x))
    j = min(i + 1, len(ordered) - 1)
    return ordered[i] + (x - i) * (ordered[j] - ordered[i])


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    n = len(ordered)
    return 0.5 * (ordered[(n - 1) // 2] + ordered[n // 2])


class BandDetector:
    """Candidate blobs of every landmark colour in panoramas of one camera (stages 1-2).

    Everything that depends only on the camera and settings (band rows, vote keys,
    edge windows) is computed once here.  With ``labels``, :meth:`detect` returns only
    those labels' candidates (a moved copy of one landmark's band); ``moved`` is stamped
    on every candidate (0: the band itself).
    """

    def __init__(self, camera: CylindricalCamera, classifier: ColourClassifier,
                 settings: DetectionSettings,
                 label_bands: Sequence[tuple[float, float] | None] | None = None,
                 label_votes: Sequence[float | None] | None = None,
                 label_gaps: Sequence[int | None] | None = None,
                 far_bands: Sequence[tuple[float, float] | None] | None = None,
                 far_vote: float = FAR_END_VOTE,
                 far_replace: float = FAR_END_REPLACE,
                 labels: Sequence[int] | None = None, moved: int = 0) -> None:
        self.camera = camera
        #: Labels (1-based) whose candidates :meth:`detect` returns (None: every one).
        self.labels = None if labels is None else frozenset(int(k) for k in labels)
        #: Stamped on the candidates (:attr:`Candidate.moved`).
        self.moved = int(moved)
        self.classifier = classifier
        self.settings = settings
        common = band_row_indices(camera, settings)
        self._labels = len(classifier.models)
        bands = list(label_bands or [])
        bands += [None] * (self._labels - len(bands))
        per_label = [common if band is None else band_rows_between(camera, band, settings)
                     for band in bands]
        fars = list(far_bands or [])
        fars += [None] * (self._labels - len(fars))
        # A far end's rows: its band's rows inside it, and rows continuing them past it.
        far_rows = [None if far is None or band is None
                    else _far_end_rows_of(camera, band, far, rows, settings)
                    for band, far, rows in zip(bands, fars, per_label)]
        self.rows = np.unique(np.concatenate(per_label + [r for r in far_rows if r is not None]))
        # allowed[i, k]: band row i counts for label k (label 0, background, everywhere).
        allowed = np.ones((self.rows.size, self._labels + 1), bool)
        for k, rows in enumerate(per_label, start=1):
            allowed[:, k] = np.isin(self.rows, rows)
        self._allowed = None if allowed.all() else allowed
        self._label_rows = per_label
        self._own_band = [band is not None for band in bands]
        self._row_counts = np.array([rows.size for rows in per_label], dtype=float)
        self._row_count_list = [float(n) for n in self._row_counts]
        self._allowed_rows = [set(np.flatnonzero(allowed[:, k]).tolist())
                              for k in range(1, self._labels + 1)]
        stride = self._labels + 1
        self._keys = np.broadcast_to(np.arange(camera.width, dtype=np.intp) * stride,
                                     (self.rows.size, camera.width)).copy()
        votes = list(label_votes or [])
        votes += [None] * (self._labels - len(votes))
        #: Fraction of its band's rows each label needs on a column (1-based label - 1).
        self.label_votes = np.array([settings.band_vote if v is None else float(v)
                                     for v in votes])
        self._need = np.maximum(1, np.ceil(self.label_votes * self._row_counts - 1e-9))
        gaps = list(label_gaps or [])
        gaps += [None] * (self._labels - len(gaps))
        #: Gap (columns) closed inside a run of each label.
        self.label_gaps = [settings.max_gap_px if g is None else int(g) for g in gaps]
        reach = settings.edge_window + max(self.label_gaps) + 3
        self._offsets = np.arange(-reach, reach + 1)
        self._rad_per_px = camera.radians_per_pixel
        self._strip_rows = strip_row_indices(camera, settings)
        # Strip rows (first, last index) a blob must cross: the horizon's, or the band's.
        self._strip_spans = [self._strip_span(band) for band in bands]
        if not 0.0 < far_vote <= 1.0 or not far_replace >= 1.0:
            raise ConfigError(f"far_vote must be in (0, 1] and far_replace at least 1, got "
                              f"{far_vote!r} and {far_replace!r}")
        self._init_far_ends(fars, far_rows, far_vote)
        self._far_replace = float(far_replace)

    def _strip_span(self, band: tuple[float, float] | None) -> tuple[int, int]:
        """First and last shape-strip index inside ``band`` (the horizon's when None)."""
        rows = self._strip_rows
        if band is None:
            centre = _strip_horizon(self.camera, self.settings, rows)
            return max(centre - 1, 0), centre + 1
        inside = np.flatnonzero((rows >= band[0]) & (rows <= band[1]))
        centre = int(np.argmin(np.abs(rows - 0.5 * (band[0] + band[1]))))
        return (int(inside[0]), int(inside[-1])) if inside.size else (centre, centre)

    def _init_far_ends(self, fars: list[tuple[float, float] | None],
                       far_rows: list[NDArray[np.intp] | None], far_vote: float) -> None:
        """Far ends of the bands: a landmark farther away than where it was labelled.

        It images thinner, on the far end of its band, and may give fewer rows than its
        band's vote; there a column needs ``far_vote`` of the far end's own rows.
        """
        # A far end of fewer than two rows could never give its vote: none.
        far_rows = [rows if rows is not None and rows.size >= 2 else None for rows in far_rows]
        #: Labels (1-based) searched on a far end too.
        self.far_labels = [k for k, rows in enumerate(far_rows, start=1) if rows is not None]
        allowed = np.zeros((self.rows.size, self._labels + 1), bool)
        counts = np.zeros(self._labels)
        for k, rows in enumerate(far_rows, start=1):
            if rows is not None:
                allowed[:, k] = np.isin(self.rows, rows)
                counts[k - 1] = float(rows.size)
        # Only the band rows some far end holds are counted again.
        self._far_row_index = np.flatnonzero(allowed.any(axis=1))
        self._far_allowed = allowed[self._far_row_index] if self.far_labels else None
        self._far_row_sets = [set(np.flatnonzero(allowed[:, k]).tolist())
                              for k in range(1, self._labels + 1)]
        self._far_row_counts = [float(n) for n in counts]
        # At least two rows: one row of a colour is noise, not a landmark.
        self._far_need = np.where(counts > 0, np.maximum(2, np.ceil(
            far_vote * counts - 1e-9)), np.inf)
        #: Fraction of its far end's rows each label needs (0 without a far end).
        self.far_votes = [float(far_vote) if n > 0 else 0.0 for n in counts]
        self._far_spans = [self._strip_span(band) for band in fars]

    def label_rows(self, label: int) -> NDArray[np.intp]:
        """Panorama rows searched for colour ``label`` (1-based): its band."""
        return self._label_rows[label - 1]

    def far_end_rows(self, label: int) -> NDArray[np.intp]:
        """Panorama rows of colour ``label``'s far end (1-based; empty without one)."""
        return self.rows[sorted(self._far_row_sets[label - 1])]

    def _bearing(self, continuous_column: float) -> float:
        cam = self.camera
        raw = math.pi - continuous_column * self._rad_per_px
        return wrap_angle(cam.direction * raw + cam.offset)

    def column_votes(self, panorama: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The searched rows' pixels and the votes per (column, label) (label 0 = background).

        The rows are every band's and far end's (:attr:`rows`); the votes count each
        label on its band's rows only.
        """
        band, votes, _ = self._votes(panorama)
        return band, votes

    def _votes(self, panorama: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """:meth:`column_votes` and the far ends' votes (None without far ends)."""
        w, nl = self.camera.width, self._labels
        band = panorama[self.rows]
        classes = self.classifier.classify(band)
        labels = classes
        if self._allowed is not None:  # a label outside its own band is background there
            labels = np.where(np.take_along_axis(self._allowed, classes.astype(np.intp), 1),
                              classes, np.uint8(0))
        # Votes per (column, label) in one bincount: key = column * (nl + 1) + label.
        votes = np.bincount((labels + self._keys).ravel(),
                            minlength=w * (nl + 1)).reshape(w, nl + 1)
        if self._far_allowed is None:
            return band, votes, None
        sub = classes[self._far_row_index]  # a far end may reach past its band
        far = np.where(np.take_along_axis(self._far_allowed, sub.astype(np.intp), 1),
                       sub, np.uint8(0))
        far_votes = np.bincount((far + self._keys[:sub.shape[0]]).ravel(),
                                minlength=w * (nl + 1)).reshape(w, nl + 1)
        return band, votes, far_votes

    def columns_on(self, votes: np.ndarray) -> NDArray[np.bool_]:
        """(labels, columns): where a column has its label's vote."""
        on: NDArray[np.bool_] = (votes[:, 1:] >= self._need[None, :]).T
        return on

    def detect(self, panorama: np.ndarray) -> list[Candidate]:
        """Band scan and sub-pixel bearings: every candidate blob of every colour."""
        settings, w = self.settings, self.camera.width
        nr = self.rows.size
        band, votes, far_votes = self._votes(panorama)
        runs = find_runs_2d(self.columns_on(votes), self.label_gaps, settings.min_width_px)
        found = [(k + 1, s, e, False) for k, label_runs in enumerate(runs)
                 for s, e in label_runs]
        if far_votes is not None:
            found = self._with_far_runs(found, far_votes)
        if self.labels is not None:
            found = [run for run in found if run[0] in self.labels]
        if not found:
            return []
        offsets, reach = self._offsets, int(self._offsets[-1])
        nc, nw = len(found), offsets.size
        # Windows: left edges around the run start, right ones (read leftwards) its end;
        # both start at a window's first column: start - reach, end + reach.
        firsts = np.array([s - reach for _, s, _, _ in found]
                          + [e + reach for _, _, e, _ in found])
        steps = np.repeat(np.array([1, -1]), nc)
        px = band[:, (firsts[:, None] + steps[:, None] * (offsets + reach)) % w]
        wanted = np.array([k for k, _, _, _ in found] * 2, dtype=np.uint8)
        fg = self.classifier.classify(px) == wanted[None, :, None]  # (nr, 2 nc, nw)
        edges = subpixel_edges(px.reshape(-1, nw, 3), fg.reshape(-1, nw),
                               settings.edge_window).reshape(nr, 2 * nc).T.tolist()
        out = []
        allowed = self._allowed
        for i, (k, start, end, far) in enumerate(found):
            first_left, first_right = start - reach, end + reach + 1.0
            rows_k = self._far_row_counts[k - 1] if far else self._row_count_list[k - 1]
            if far:
                own = self._far_row_sets[k - 1]
                pairs = [(first_left + a, first_right - b, r) for r, (a, b)
                         in enumerate(zip(edges[i], edges[nc + i]))
                         if r in own and first_left + a < first_right - b]
            elif allowed is None:
                pairs = [(first_left + a, first_right - b, r) for r, (a, b)
                         in enumerate(zip(edges[i], edges[nc + i]))
                         if first_left + a < first_right - b]  # NaN fails the comparison
            else:
                own = self._allowed_rows[k - 1]
                pairs = [(first_left + a, first_right - b, r) for r, (a, b)
                         in enumerate(zip(edges[i], edges[nc + i]))
                         if r in own and first_left + a < first_right - b]
            if not pairs:
                continue
            lefts, rights = [a for a, _, _ in pairs], [b for _, b, _ in pairs]
            kept, spread = _midpoint_stats(lefts, rights,
                                           [int(self.rows[r]) for _, _, r in pairs])
            if self._own_band[k - 1]:
                # A landmark seen obliquely on its own band (a near goal on a ring leans
                # and widens row by row): the middle of its angular extent over the rows.
                left, right = _quantile(lefts, 0.1), _quantile(rights, 0.9)
                bearing = self._bearing(0.5 * (left + right))
            else:
                left, right = _median(lefts), _median(rights)
                bearing = circular_mean([self._bearing(c) for c in kept])
            counted = far_votes if far and far_votes is not None else votes
            if end < w:
                total = int(counted[start:end + 1, k].sum())
            else:
                total = int(counted[start:, k].sum()) + int(counted[:end - w + 1, k].sum())
            out.append(Candidate(
                label=k, start=start, end=end, left=left, right=right,
                bearing=bearing, width=max(right - left, 0.0) * self._rad_per_px,
                vote=total / float(rows_k * (end - start + 1)),
                edge_support=len(pairs) / rows_k, edge_spread=spread, far=far,
                moved=self.moved))
        return out

    def _with_far_runs(self, found: list[tuple[int, int, int, bool]], far_votes: np.ndarray
                       ) -> list[tuple[int, int, int, bool]]:
        """Band runs and the far ends' runs.

        A far run no band run of its colour overlaps is added.  One that holds the band
        runs it overlaps and is ``far_replace`` times as wide as they are together
        replaces them: they were the parts of the landmark thick enough for the band.
        Otherwise the band runs stay and the far run is dropped.
        """
        w = self.camera.width
        far_on = (far_votes[:, 1:] >= self._far_need[None, :]).T
        far_runs = find_runs_2d(far_on, self.label_gaps, self.settings.min_width_px)
        out = list(found)
        for k in self.far_labels:
            for s, e in far_runs[k - 1]:
                cols = run_columns(s, e, w)
                over = [run for run in out if run[0] == k and not run[3]
                        and cols[np.arange(run[1], run[2] + 1) % w].any()]
                held = all(cols[np.arange(r[1], r[2] + 1) % w].all() for r in over)
                if over and not (held and e - s + 1 >= self._far_replace * sum(
                        r[2] - r[1] + 1 for r in over)):
                    continue
                out = [run for run in out if run not in over]
                out.append((k, s, e, True))
        return out

    def shape(self, panorama: np.ndarray, candidate: Candidate) -> Shape | None:
        """Shape of the blob through ``candidate`` (:func:`measure_shape`)."""
        spans = self._far_spans if candidate.far else self._strip_spans
        return measure_shape(panorama, self.camera, self.classifier, candidate, self.settings,
                             self._strip_rows, spans[candidate.label - 1])


def _far_end_rows_of(camera: CylindricalCamera, band: tuple[float, float],
                     far: tuple[float, float], rows: NDArray[np.intp],
                     settings: DetectionSettings) -> NDArray[np.intp]:
    """Rows of a far end ``far`` (top, bottom) of a landmark's ``band``.

    The band's ``rows`` inside it and, where it reaches past the band's top, rows
    continuing the band's spacing.
    """
    inside = rows[(rows >= far[0] - 0.5) & (rows <= far[1] + 0.5)]
    spacing = (band[1] - band[0]) / max(settings.band_rows - 1, 1)
    top = max(far[0], -0.5)
    steps = int(math.floor((band[0] - top) / spacing + 1e-9)) if spacing > 0 else 0
    beyond = np.rint(band[0] - spacing * np.arange(1, max(steps, 0) + 1)).astype(np.intp)
    beyond = beyond[beyond <= far[1] + 0.5]
    return np.unique(np.clip(np.concatenate([inside, beyond]), 0, camera.height - 1))


def strip_row_indices(camera: CylindricalCamera,
                      settings: DetectionSettings) -> NDArray[np.intp]:
    """Image rows of the shape strip: ``strip_rows`` spread over the height (unique)."""
    return np.unique(np.rint(np.linspace(0, camera.height - 1,
                                         settings.strip_rows)).astype(np.intp))


def _strip_horizon(camera: CylindricalCamera, settings: DetectionSettings,
                   rows: NDArray[np.intp]) -> int:
    """Index of the strip row nearest the band's centre."""
    band_centre = camera.horizon + settings.band_offset * camera.height
    return int(np.argmin(np.abs(rows - band_centre)))


def measure_shape(panorama: np.ndarray, camera: CylindricalCamera,
                  classifier: ColourClassifier, candidate: Candidate,
                  settings: DetectionSettings, rows: NDArray[np.intp] | None = None,
                  horizon: int | tuple[int, int] | None = None) -> Shape | None:
    """Vertical extent, fill and aspect of the connected blob through ``candidate``.

    None when no component of its colour lies on the band at its columns.  ``rows``
    (:func:`strip_row_indices`) and ``horizon`` (the index among them nearest the band,
    or the first and last index of a landmark's own band) may be passed in precomputed.
    """
    h, w = camera.height, camera.width
    if rows is None:
        rows = strip_row_indices(camera, settings)
    if horizon is None:
        horizon = _strip_horizon(camera, settings, rows)
    first_row, last_row = (max(horizon - 1, 0), horizon + 1) if isinstance(horizon, int) \
        else horizon
    length = candidate.end - candidate.start + 1
    margin = max(3, length // 3)
    step = max(1, (length + 2 * margin) // 48)
    first, last = candidate.start - margin, candidate.end + margin
    if first >= 0 and last < w:  # no seam: a strided view, then the rows
        strip = panorama[:, first:last + 1:step][rows]
    else:
        strip = panorama[np.ix_(rows, np.arange(first, last + 1, step) % w)]
    mask = (classifier.classify(strip) == candidate.label).view(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _VERTICAL_OPEN)
    count, comp, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count < 2:
        return None
    # Strip columns first + k * step inside the run: k from ceil(margin / step) on.
    k0, k1 = -(-margin // step), (candidate.end - first) // step
    votes = np.bincount(comp[first_row:last_row + 1, k0:k1 + 1].ravel(),
                        minlength=count)
    votes[0] = 0
    if not votes.any():
        return None
    ident = int(votes.argmax())
    x0, y0, wc, hc, area = (int(v) for v in stats[ident])
    top, bottom = int(rows[y0]), int(rows[y0 + hc - 1])
    height_px = bottom - top + h / rows.size
    width_px = max(candidate.right - candidate.left, float(wc * step), 1.0)
    return Shape(top=top, bottom=bottom, fill=area / float(wc * hc),
                 aspect=height_px / width_px)
