"""Draw a random landmark layout and one start per region, as run_extra.sh's layouts were.

Landmarks uniform in [1.5, 10.5] x [1.5, 6.5] m (numpy ``default_rng(SEED)``, all n at
once, drawn again until every pair is at least 2 m apart and the first three's
circumradius is under 6 m).  Starts: of the grid points 0.25 m apart inside the room
(0.25-11.75 x 0.25-7.75 m) at least 1 m from every landmark and 0.3 m off the first
three's circle, in each region the one farthest from the landmarks.

    python docs/results/reachability/body/draw_layout.py SEED N
prints the landmarks (run_extra.sh's form) and a start per region.
"""

from __future__ import annotations

import argparse

import numpy as np

from anglenav_ros.nav.reachability import REGIONS, classify_regions


def circumcircle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the circle through a, b, c (inf radius when collinear)."""
    d = 2.0 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    if abs(d) < 1e-12:
        return np.zeros(2), float("inf")
    sa, sb, sc = a @ a, b @ b, c @ c
    centre = np.array([sa * (b[1] - c[1]) + sb * (c[1] - a[1]) + sc * (a[1] - b[1]),
                       sa * (c[0] - b[0]) + sb * (a[0] - c[0]) + sc * (b[0] - a[0])]) / d
    return centre, float(np.linalg.norm(a - centre))


def draw(seed: int, n: int) -> tuple[np.ndarray, dict[str, tuple[float, float]]]:
    """The layout (n, 2) and ``{region: start}`` for this seed."""
    rng = np.random.default_rng(seed)
    while True:
        landmarks = rng.uniform([1.5, 1.5], [10.5, 6.5], size=(n, 2))
        gaps = np.linalg.norm(landmarks[:, None] - landmarks[None], axis=-1)
        centre, radius = circumcircle(*landmarks[:3])
        if gaps[np.triu_indices(n, 1)].min() >= 2.0 and radius < 6.0:
            break
    xs, ys = np.meshgrid(np.arange(0.25, 11.76, 0.25), np.arange(0.25, 7.76, 0.25),
                         indexing="ij")
    points = np.column_stack([xs.ravel(), ys.ravel()])
    nearest = np.linalg.norm(points[:, None] - landmarks[None], axis=-1).min(axis=-1)
    off_circle = np.abs(np.linalg.norm(points - centre, axis=1) - radius)
    usable = (nearest >= 1.0) & (off_circle >= 0.3)
    regions = classify_regions(points, landmarks[:3])
    starts = {}
    for k, name in enumerate(REGIONS):
        pick = usable & (regions == k)
        if pick.any():
            best = np.flatnonzero(pick)[np.argmax(nearest[pick])]
            starts[name] = (float(points[best, 0]), float(points[best, 1]))
    return landmarks, starts


def main() -> None:
    """Print the layout and starts of ``SEED N``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seed", type=int)
    parser.add_argument("n", type=int)
    args = parser.parse_args()
    landmarks, starts = draw(args.seed, args.n)
    print(",".join(f"{v:.2f}" for v in landmarks.ravel()))
    for name, (x, y) in starts.items():
        print(f"{name} {x:g},{y:g}")


if __name__ == "__main__":
    main()
