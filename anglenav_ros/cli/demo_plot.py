"""Figure of a demo run: room, landmarks, circle, regions, path coloured by state."""

from __future__ import annotations

from typing import Any

import numpy as np

from anglenav_ros.nav.reachability import classify_regions
from anglenav_ros.sim.world import World

STATE_COLOURS = {"basic_uncertain": "tab:orange", "basic_certain": "tab:blue",
                 "complementary": "tab:red", "reached": "tab:green", "lost": "tab:grey",
                 "idle": "black"}
REGION_COLOURS = ((0.80, 0.90, 1.00), (0.88, 0.95, 1.00), (1.00, 0.93, 0.85),
                  (1.00, 1.00, 1.00))


def plot_demo(path: str, world: World, result: dict[str, Any]) -> None:
    """Write ``path`` (PNG): regions (triangle, circle, H, rest), landmarks, path by state."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    room = world.room
    fig, ax = plt.subplots(figsize=(9, 6.4))
    xs = np.linspace(room.x_min, room.x_max, 361)
    ys = np.linspace(room.y_min, room.y_max, 241)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1)
    regions = classify_regions(grid, world.landmark_xy())
    ax.imshow(regions, origin="lower", extent=(room.x_min, room.x_max, room.y_min, room.y_max),
              cmap=ListedColormap(REGION_COLOURS), vmin=0, vmax=3, interpolation="nearest")
    cx, cy, r = world.circumcircle()
    ax.add_patch(plt.Circle((cx, cy), r, fill=False, ls="--", color="0.4", lw=1))
    ax.add_patch(plt.Rectangle((room.x_min, room.y_min), room.x_max - room.x_min,
                               room.y_max - room.y_min, fill=False, lw=2, color="0.2"))
    for lm in world.landmarks:
        b, g, rr = lm.colour
        ax.add_patch(plt.Circle((lm.x, lm.y), lm.radius, color=(rr / 255, g / 255, b / 255)))
        ax.annotate(lm.ident, (lm.x, lm.y), xytext=(6, 6), textcoords="offset points")
    for name, (gx, gy) in world.goals.items():
        ax.plot(gx, gy, "+", color="0.3", ms=8)
        ax.annotate(name, (gx, gy), xytext=(4, -12), textcoords="offset points", color="0.3")
    trail = result.get("path") or []
    seen: set[str] = set()
    for (x0, y0, s0), (x1, y1, _) in zip(trail, trail[1:]):
        label = s0 if s0 not in seen else None
        seen.add(s0)
        ax.plot([x0, x1], [y0, y1], "-", color=STATE_COLOURS.get(s0, "k"), lw=2.2, label=label)
    sx, sy = result["start"][:2]
    gx, gy = result["goal"][:2]
    ax.plot(sx, sy, "o", color="k", ms=8, label="start")
    ax.plot(gx, gy, "*", color="gold", mec="k", ms=16, label="goal")
    err = 100 * result["final_error_m"]
    visited = list(dict.fromkeys(result["states"]))  # first visits, in order
    lost = sum(1 for s in result["states"] if s == "lost")
    ax.set_title(f"homing {'reached' if result['reached'] else 'NOT reached'}: error "
                 f"{err:.2f} cm, {result['sim_time_s']:.0f} s, path "
                 f"{result['path_length_m']:.2f} m\nstates (first visits): "
                 + " -> ".join(visited) + (f"; lost {lost} times" if lost else ""),
                 fontsize=9)
    ax.set_xlim(room.x_min - 0.2, room.x_max + 0.2)
    ax.set_ylim(room.y_min - 0.2, room.y_max + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
