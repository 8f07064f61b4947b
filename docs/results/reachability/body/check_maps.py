"""Independent check of body-mode reachability maps (issue 16's acceptance figure).

For every result directory given (default: every ``*/`` beside this script holding a
``map.npy`` and a ``summary.json``) this recomputes, from ``map.npy`` and the
summary's ``landmarks``, ``extent``, ``grid``, ``robot_radius_m`` and
``landmark_radius_m`` only, the region of each goal and the fraction of goals reached
outside the 3 % circle band and the clearance (robot radius + landmark radius +
0.05 m from every landmark's centre).  Every goal that is not ``True`` in
``map.npy`` is a miss, excluded goals included.  The geometry here is its own (it
imports nothing of the package).

Regions, for the first three landmarks A, B, C: T is the triangle's interior; circle
the rest of the circumcircle's interior; H the union over vertices V of the points
outside the circle that lie on the far side of both edge lines through V (the
vertical angle at V); rest everything else.

Usage: python docs/results/reachability/body/check_maps.py [DIR ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

BAND = 0.03
MARGIN = 0.05
REGION_NAMES = ("T", "circle", "H", "rest")


def circle_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the circle through three points (perpendicular bisectors)."""
    # Solve 2 (b - a) . x = |b|^2 - |a|^2, 2 (c - a) . x = |c|^2 - |a|^2.
    m = 2.0 * np.array([b - a, c - a])
    rhs = np.array([b @ b - a @ a, c @ c - a @ a])
    centre = np.linalg.solve(m, rhs)
    return centre, float(np.linalg.norm(a - centre))


def side_of(p: np.ndarray, q: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Sign of the cross product (q - p) x (x - p) for each point x."""
    return np.sign((q[0] - p[0]) * (points[:, 1] - p[1])
                   - (q[1] - p[1]) * (points[:, 0] - p[0]))


def regions(points: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
    """Region index into REGION_NAMES for each point."""
    a, b, c = landmarks[:3]
    centre, radius = circle_through(a, b, c)
    verts = (a, b, c)
    # same side of edge (u, v) as the third vertex w
    inner = []
    for k in range(3):
        u, v, w = verts[k], verts[(k + 1) % 3], verts[(k + 2) % 3]
        inner.append(side_of(u, v, points) == side_of(u, v, w[None])[0])
    triangle = inner[0] & inner[1] & inner[2]
    in_circle = np.linalg.norm(points - centre, axis=1) < radius
    vertical = np.zeros(points.shape[0], dtype=bool)
    for k in range(3):
        # vertex verts[k] is on edges (k-1, k) and (k, k+1): outside both
        vertical |= ~inner[(k - 1) % 3] & ~inner[k]
    out = np.full(points.shape[0], 3)
    out[vertical & ~in_circle] = 2
    out[in_circle] = 1
    out[triangle] = 0
    return out


def check(directory: Path) -> dict[str, object]:
    """Fractions reached outside the band and the clearance, overall and per region."""
    summary = json.loads((directory / "summary.json").read_text())
    reached = np.load(directory / "map.npy").astype(bool)
    landmarks = np.asarray(summary["landmarks"], dtype=float)
    xmin, xmax, ymin, ymax = summary["extent"]
    n = int(summary["grid"])
    xs = xmin + (np.arange(n) + 0.5) * (xmax - xmin) / n
    ys = ymin + (np.arange(n) + 0.5) * (ymax - ymin) / n
    gx, gy = np.meshgrid(xs, ys)  # row index = y, as map.npy is stored
    points = np.stack((gx.ravel(), gy.ravel()), axis=-1)
    hits = reached.ravel()
    centre, radius = circle_through(*landmarks[:3])
    clearance = float(summary["robot_radius_m"]) + float(summary["landmark_radius_m"]) + MARGIN
    off_band = np.abs(np.linalg.norm(points - centre, axis=1) - radius) > BAND * radius
    nearest = np.linalg.norm(points[:, None, :] - landmarks[None], axis=-1).min(axis=1)
    counted = off_band & (nearest >= clearance)
    region = regions(points, landmarks)
    row: dict[str, object] = {"goals": int(counted.sum()),
                              "all": float(hits[counted].mean()) if counted.any() else None}
    for k, name in enumerate(REGION_NAMES):
        mask = counted & (region == k)
        row[name] = float(hits[mask].mean()) if mask.any() else None
        row[f"{name}_goals"] = int(mask.sum())
    row["missed"] = int((counted & ~hits).sum())
    excluded = directory / "excluded.npy"
    if excluded.exists():
        row["missed_excluded"] = int((counted & np.load(excluded).ravel()).sum())
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="*", type=Path)
    parser.add_argument("--json", type=Path, default=None, help="write the table as JSON")
    args = parser.parse_args(argv)
    dirs = args.dirs or sorted(p.parent for p in Path(__file__).parent.glob("*/map.npy"))
    table = {str(d.name): check(d) for d in dirs}

    def fmt(v: object) -> str:
        return "-" if v is None else f"{v:.3f}"

    print("| run | goals | all | T | circle | H | rest | missed (excluded) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in table.items():
        cells = [fmt(r[k]) for k in ("all", *REGION_NAMES)]
        print(f"| {name} | {r['goals']} | " + " | ".join(cells)
              + f" | {r['missed']} ({r.get('missed_excluded', '-')}) |")
    if args.json is not None:
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
