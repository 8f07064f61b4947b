"""Figure of ``experiment --route``: the building, the taught path and milestones, every repeat."""

from __future__ import annotations

from typing import Any

from anglenav_ros.sim.route_experiment import TaughtRoute
from anglenav_ros.sim.world import World

__all__ = ["plot_route_experiment"]


def plot_route_experiment(path: str, world: World, result: dict[str, Any]) -> None:
    """The building, the taught path and milestones, and every repeated path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    taught: TaughtRoute = result["taught"]
    room = world.room
    aspect = (room.y_max - room.y_min) / (room.x_max - room.x_min)
    width = 14.0 if aspect < 0.5 else 8.0
    fig, ax = plt.subplots(figsize=(width, min(1.2 + width * aspect, 10.0)))
    ax.plot([room.x_min, room.x_max, room.x_max, room.x_min, room.x_min],
            [room.y_min, room.y_min, room.y_max, room.y_max, room.y_min], "k-", lw=2)
    for wall in world.walls:
        ax.plot([wall.x0, wall.x1], [wall.y0, wall.y1], "k-", lw=3)
    for run in result["runs"]:
        good = run.done and run.final_error_m <= 0.10
        ax.plot(run.path[:, 0], run.path[:, 1], "-", lw=0.6, alpha=0.7,
                color="tab:blue" if good else "tab:red")
    ax.plot(taught.path[:, 0], taught.path[:, 1], "k--", lw=1.2, label="taught path")
    mp = taught.milestone_poses
    ax.plot(mp[:, 0], mp[:, 1], "o", ms=5, mfc="white", mec="k", label="milestones")
    for k, (mx, my, _) in enumerate(mp):
        ax.annotate(str(k), (mx, my), textcoords="offset points", xytext=(0, 6), fontsize=6,
                    ha="center")
    for lm in world.landmarks:
        b, g, r = lm.colour
        ax.add_patch(plt.Circle((lm.x, lm.y), 0.25, color=(r / 255, g / 255, b / 255)))
        ax.annotate(lm.ident, (lm.x, lm.y), textcoords="offset points", xytext=(6, -3),
                    fontsize=7)
    ax.plot([], [], "-", color="tab:blue",
            label=f"repeats ({result['summary'].get('direction', 'reverse')})")
    s = result["summary"]
    ax.set_title(f"route of {s['route_length_m']:.1f} m, {s['milestones']} milestones, "
                 f"{len(s['landmark_sets'])} landmark sets; {s['runs']} repeats: "
                 f"{100 * s['success_rate']:.0f} % reached, final error "
                 f"{s['mean_error_cm']:.2f} +- {s['std_error_cm']:.2f} cm")
    ax.set_aspect("equal")
    ax.set_xlim(room.x_min - 0.5, room.x_max + 0.5)
    ax.set_ylim(room.y_min - 0.5, room.y_max + 0.5)
    ax.legend(loc="upper center", ncol=3, fontsize=8, bbox_to_anchor=(0.5, -0.08),
              frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
