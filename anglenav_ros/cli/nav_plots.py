"""Figures of the reachability study: maps (Fig. 1/5), paths (Fig. 4/7), precision."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from anglenav_ros.nav.reachability import PathRecord, circumcircle

__all__ = ["plot_map", "plot_map_pair", "plot_paths", "plot_precision"]

_STATE_COLOURS = {1: "tab:orange", 2: "tab:blue", 3: "tab:red"}
_STATE_LABELS = {1: "basic (uncertain)", 2: "basic (certain)", 3: "complementary"}


def _figure() -> Any:
    """Return pyplot with the non-interactive Agg backend selected."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _bodies(ax: Any, landmarks: np.ndarray, landmark_radius: float,
            contact: float) -> None:
    """Landmark cylinders (filled) and the contact distance R + r (dashed) of body mode."""
    from matplotlib.patches import Circle

    for x, y in landmarks:
        if landmark_radius > 0:
            ax.add_patch(Circle((x, y), landmark_radius, color="0.3", zorder=4))
        ax.add_patch(Circle((x, y), contact, fill=False, ls="--", color="tab:red", lw=0.8,
                            zorder=4))


def _scene(ax: Any, landmarks: np.ndarray, start: np.ndarray | None,
           extent: Sequence[float]) -> None:
    centre, radius = circumcircle(landmarks)
    t = np.linspace(0, 2 * np.pi, 400)
    ax.plot(centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), "k-", lw=0.8)
    tri = np.vstack((landmarks[:3], landmarks[:1]))
    ax.plot(tri[:, 0], tri[:, 1], "k--", lw=0.6)
    span = max(extent[1] - extent[0], extent[3] - extent[2])
    for i in range(3):  # lines through landmark pairs bound the sets H_j
        a, b = landmarks[i], landmarks[(i + 1) % 3]
        u = (b - a) / np.linalg.norm(b - a)
        seg = np.array([a - 3 * span * u, b + 3 * span * u])
        ax.plot(seg[:, 0], seg[:, 1], ":", color="0.4", lw=0.6)
    ax.scatter(landmarks[:, 0], landmarks[:, 1], s=40, c="k", marker="^", zorder=5)
    for k, (x, y) in enumerate(landmarks):
        ax.annotate(f"L{k + 1}", (x, y), textcoords="offset points", xytext=(4, 4))
    if start is not None:
        ax.scatter([start[0]], [start[1]], s=60, c="tab:green", marker="*", zorder=6)
        ax.annotate("start", (start[0], start[1]), textcoords="offset points", xytext=(4, -10))
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _map_axes(ax: Any, reached: ArrayLike, extent: Sequence[float], landmarks: ArrayLike,
              start: ArrayLike, title: str, excluded: ArrayLike | None,
              collided: ArrayLike | None, body: tuple[float, float] | None) -> None:
    grid = np.asarray(reached, dtype=bool)
    shade = np.where(grid, 0.6, 1.0)
    rgb = np.repeat(shade[..., None], 3, axis=-1)
    if excluded is not None:  # not a goal (inside contact, or a landmark hidden there)
        rgb[np.asarray(excluded, dtype=bool)] = (0.75, 0.85, 1.0)
    if collided is not None:
        rgb[np.asarray(collided, dtype=bool)] = (0.9, 0.3, 0.3)
    ax.imshow(rgb, origin="lower", extent=tuple(extent), interpolation="nearest")
    lm = np.asarray(landmarks, float)
    _scene(ax, lm, np.asarray(start, float), extent)
    if body is not None:
        _bodies(ax, lm, body[1], body[0] + body[1])
    ax.set_title(title, fontsize=9)


def plot_map(path: str | Path, reached: ArrayLike, extent: Sequence[float],
             landmarks: ArrayLike, start: ArrayLike, title: str = "",
             excluded: ArrayLike | None = None, collided: ArrayLike | None = None,
             body: tuple[float, float] | None = None) -> None:
    """Reached goals grey (as Fig. 1 and 5), with landmarks, circle, triangle, start.

    Body mode (``body`` = (robot radius, landmark radius)): cylinders and the contact
    distance drawn, goals that are none (``excluded``) pale blue, collisions red.
    """
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7, 7 * (extent[3] - extent[2]) / (extent[1] - extent[0])
                                    + 0.6))
    _map_axes(ax, reached, extent, landmarks, start, title, excluded, collided, body)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_map_pair(path: str | Path, point: ArrayLike, body_map: ArrayLike,
                  extent: Sequence[float], landmarks: ArrayLike, start: ArrayLike,
                  titles: tuple[str, str], body: tuple[float, float],
                  excluded: ArrayLike | None = None, collided: ArrayLike | None = None
                  ) -> None:
    """Point-robot map (carry-through) beside the body map of the same study."""
    plt = _figure()
    aspect = (extent[3] - extent[2]) / (extent[1] - extent[0])
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5 * aspect + 0.8))
    _map_axes(axes[0], point, extent, landmarks, start, titles[0], None, None, None)
    _map_axes(axes[1], body_map, extent, landmarks, start, titles[1], excluded, collided,
              body)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_paths(path: str | Path, records: Sequence[PathRecord], extent: Sequence[float],
               landmarks: ArrayLike, start: ArrayLike, labels: Sequence[str] | None = None,
               background: ArrayLike | None = None, title: str = "",
               body: tuple[float, float] | None = None) -> None:
    """Paths from one start (as Fig. 4 and 7), coloured by the law in use along the path."""
    plt = _figure()
    from anglenav_ros.nav.automaton import RULE_NAMES

    fig, ax = plt.subplots(figsize=(8, 8 * (extent[3] - extent[2]) / (extent[1] - extent[0])
                                    + 0.6))
    if background is not None:
        ax.imshow(np.where(np.asarray(background, bool), 0.8, 1.0), origin="lower",
                  cmap="gray", vmin=0, vmax=1, extent=tuple(extent), interpolation="nearest")
    _scene(ax, np.asarray(landmarks, float), np.asarray(start, float), extent)
    if body is not None:
        _bodies(ax, np.asarray(landmarks, float), body[1], body[0] + body[1])
    used: set[int] = set()
    for k, rec in enumerate(records):
        pos, st = rec.positions, rec.states
        for code, colour in _STATE_COLOURS.items():
            seg = np.where(st == code, 1.0, np.nan)
            if np.isfinite(seg).any():
                used.add(code)
                ax.plot(pos[:, 0] * seg, pos[:, 1] * seg, "-", color=colour, lw=1.4)
        used_laws = [_STATE_LABELS[c].split(" ")[0] for c in dict.fromkeys(st.tolist())
                     if c in _STATE_LABELS]
        laws = "+".join(dict.fromkeys(used_laws))
        rule = {"rule4_landmark_loop": "rule4 loop", "rule4_no_progress": "rule4 progress"
                }.get(RULE_NAMES[rec.decided_by], RULE_NAMES[rec.decided_by].split("_")[0])
        name = labels[k] if labels else f"T{k + 1}"
        mark = "o" if rec.reached else "x"
        ax.plot(*rec.goal, mark, color="k", ms=7, mfc="none" if rec.reached else "k")
        failed = " COLLIDED" if rec.collided else " FAILED"
        text = f"{name}: {laws}" + (f" ({rule})" if rule else "") + ("" if rec.reached
                                                                     else failed)
        ax.annotate(text, tuple(rec.goal), textcoords="offset points", xytext=(5, 5),
                    fontsize=8)
    for code in sorted(used):
        ax.plot([], [], "-", color=_STATE_COLOURS[code], label=_STATE_LABELS[code])
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_precision(path: str | Path, values: ArrayLike, extent: Sequence[float],
                   landmarks: ArrayLike, start: ArrayLike | None = None) -> None:
    """Log-scale map of the position error per degree of bearing noise (cm/deg)."""
    plt = _figure()
    from matplotlib.colors import LogNorm

    v = np.asarray(values, float) * np.deg2rad(1.0) * 100.0
    finite = v[np.isfinite(v)]
    vmax = float(np.percentile(finite, 99)) if finite.size else 1.0
    fig, ax = plt.subplots(figsize=(8, 8 * (extent[3] - extent[2]) / (extent[1] - extent[0])
                                    + 0.6))
    im = ax.imshow(np.where(np.isfinite(v), v, vmax), origin="lower", cmap="viridis",
                   norm=LogNorm(vmin=max(float(finite.min()) if finite.size else 0.1, 1e-3),
                                vmax=vmax), extent=tuple(extent), interpolation="nearest")
    fig.colorbar(im, ax=ax, label="position error per 1 deg bearing noise [cm]")
    _scene(ax, np.asarray(landmarks, float), None if start is None else np.asarray(start, float),
           extent)
    ax.set_title("precision map (Jacobian of the angular separations)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
