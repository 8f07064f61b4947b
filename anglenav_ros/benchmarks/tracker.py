"""``bench tracker``: tracker ms/frame and accuracy against a plain OpenCV baseline, same frames.

Frames: the simulator's busy lab scene (config/lab_busy.yaml: the three landmarks, a
person walking through, distractors of similar hue; realistic exposure drift, noise and
blur), rendered along a loop round the landmarks at 1024x256 and 2048x512, all before
any timing.  Both methods run on one core (``cv2.setNumThreads(1)``), interleaved frame
by frame, on the same frames in the same run:

* ``tracker``: :class:`anglenav_ros.vision.tracker.BlobTracker` following the landmarks through
  the sequence (as the node runs it); ``cold`` also times it with its tracks reset
  before every frame (every blob found and shape-checked afresh);
* ``baseline``: per landmark colour, ``cvtColor(BGR2HSV)`` once, then ``inRange`` (hue
  +-10 of the landmark's, S >= 80, V >= 40; two ranges for red), ``findContours``, the
  largest contour's centroid as the bearing.

Accuracy (error against the renderer's ground truth, frames where the landmark is at
least half visible) is reported for both, so a speed-up is not bought with accuracy;
the tracker's is also split into unoccluded (>= 99% visible) and partly hidden views.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import cv2
import numpy as np

from anglenav_ros.common.progress import Progress
from anglenav_ros.vision.camera import CylindricalCamera
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig, default_config_path

RESOLUTIONS = ((1024, 256), (2048, 512))


class HsvBaseline:
    """The plain per-colour cvtColor + inRange + findContours tracker (no sub-pixel, no seam)."""

    def __init__(self, config: TrackerConfig, camera: CylindricalCamera) -> None:
        self.camera = camera
        self.ranges: list[tuple[str, list[tuple[tuple[int, int, int], tuple[int, int, int]]]]] = []
        for model in config.models:
            pixel = np.array([[model.display_bgr]], dtype=np.uint8)
            hue = int(cv2.cvtColor(pixel, cv2.COLOR_BGR2HSV)[0, 0, 0])
            lo, hi = hue - 10, hue + 10
            spans = [(max(lo, 0), min(hi, 179))]
            if lo < 0:
                spans.append((180 + lo, 179))
            if hi > 179:
                spans.append((0, hi - 180))
            self.ranges.append((model.ident, [((a, 80, 40), (b, 255, 255)) for a, b in spans]))

    def process(self, image: np.ndarray) -> dict[str, float]:
        """Bearing (rad) of the largest blob of each landmark colour."""
        hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
        out: dict[str, float] = {}
        for ident, spans in self.ranges:
            mask = cv2.inRange(hsv, spans[0][0], spans[0][1])
            for lo, hi in spans[1:]:
                mask = cv2.bitwise_or(mask, cv2.inRange(hsv, lo, hi))
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            if not contours:
                continue
            moments = cv2.moments(max(contours, key=cv2.contourArea))
            if moments["m00"] > 0:
                out[ident] = float(self.camera.bearing_of_column(moments["m10"] / moments["m00"]))
        return out


def loop_poses(count: int, speed: float = 1.0,
               rate: float = 10.0) -> list[tuple[float, float, float, float]]:
    """``(x, y, yaw, t)`` at ``rate`` Hz along an ellipse round the lab landmarks.

    The robot drives at ``speed`` m/s (more than the B21R's 0.3 m/s, so that a few
    hundred frames see the landmarks from all sides); its heading wobbles about the
    path's tangent.
    """
    a, b = 4.2, 2.9
    perimeter = math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))
    poses = []
    for i in range(count):
        t = i / rate
        s = 2.0 * math.pi * speed * t / perimeter
        x, y = 6.0 + a * math.cos(s), 4.5 + b * math.sin(s)
        yaw = math.atan2(b * math.cos(s), -a * math.sin(s)) + 0.4 * math.sin(3 * s)
        poses.append((x, y, yaw, t))
    return poses


def _error_stats(errors: list[float]) -> dict[str, float]:
    if not errors:
        return {"median_error_deg": float("nan"), "p99_error_deg": float("nan")}
    e = np.degrees(np.asarray(errors))
    return {"median_error_deg": round(float(np.median(e)), 5),
            "p99_error_deg": round(float(np.percentile(e, 99)), 5)}


def run_resolution(width: int, height: int, frames: int, config: TrackerConfig,
                   scene: str, show_progress: bool = True,
                   raw: dict[str, Any] | None = None) -> dict[str, Any]:
    """Render the frames, then time and score tracker and baseline on them.

    ``raw``, when given, receives the per-frame times and per-detection errors (rad).
    """
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world

    camera = CylindricalCamera(width, height)
    config = replace(config, camera=camera)
    renderer = Renderer(load_lab_world(scene), camera, seed=1)
    rendered = []
    with Progress(frames, f"render {width}x{height}", enabled=show_progress) as bar:
        for x, y, yaw, t in loop_poses(frames):
            rendered.append(renderer.render(x, y, yaw, t))
            bar.advance()
    tracker, cold = BlobTracker(config), BlobTracker(config)
    baseline = HsvBaseline(config, camera)
    ours_ms, cold_ms, base_ms = [], [], []
    errors: dict[str, list[float]] = {"tracker": [], "cold": [], "baseline": [],
                                      "tracker_unoccluded": [], "tracker_partly_hidden": []}
    visible = detected = ghosts = 0
    clock = time.perf_counter
    with Progress(frames, f"time {width}x{height}", enabled=show_progress) as bar:
        for frame in rendered:
            t0 = clock()
            found = tracker.process(frame.image, frame.t)
            t1 = clock()
            cold.reset()
            found_cold = cold.process(frame.image, frame.t)
            t2 = clock()
            found_base = baseline.process(frame.image)
            t3 = clock()
            ours_ms.append(1e3 * (t1 - t0))
            cold_ms.append(1e3 * (t2 - t1))
            base_ms.append(1e3 * (t3 - t2))
            for ident, truth in frame.truth.items():
                if truth.visible_fraction <= 0.0 and ident in found:
                    ghosts += 1
                if truth.visible_fraction < 0.5:
                    continue
                visible += 1
                detected += ident in found
                for name, result in (("tracker", {k: d.bearing for k, d in found.items()}),
                                     ("cold", {k: d.bearing for k, d in found_cold.items()}),
                                     ("baseline", found_base)):
                    if ident in result:
                        error = abs(math.remainder(result[ident] - truth.bearing, 2 * math.pi))
                        errors[name].append(error)
                        if name == "tracker":
                            errors["tracker_unoccluded" if truth.visible_fraction >= 0.99
                                   else "tracker_partly_hidden"].append(error)
            bar.advance()
    if raw is not None:
        raw.update(ms=ours_ms, baseline_ms=base_ms, errors=errors)
    ms_median = float(np.median(ours_ms))
    baseline_median = float(np.median(base_ms))
    return {
        "resolution": f"{width}x{height}",
        "frames": frames,
        "ms_median": round(ms_median, 4),
        "ms_p99": round(float(np.percentile(ours_ms, 99)), 4),
        "baseline_ms_median": round(baseline_median, 4),
        "baseline_ms_p99": round(float(np.percentile(base_ms, 99)), 4),
        "speedup": round(baseline_median / ms_median, 3),
        "cold_ms_median": round(float(np.median(cold_ms)), 4),
        "cold_speedup": round(baseline_median / float(np.median(cold_ms)), 3),
        "detection_rate": round(detected / visible, 5) if visible else float("nan"),
        "bearings_for_hidden_landmarks": ghosts,
        "accuracy": {name: {**_error_stats(errs), "detections": len(errs)}
                     for name, errs in errors.items()},
    }


def plot(results: list[dict[str, Any]], raws: list[dict[str, Any]], path: str) -> None:
    """Error CDFs (tracker, baseline) and frame-time histograms per resolution (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(6 * len(results), 7), squeeze=False)
    for col, (result, raw) in enumerate(zip(results, raws)):
        ax = axes[0][col]
        for name, style in (("tracker_unoccluded", "-"), ("tracker", "--"),
                            ("baseline", ":")):
            e = np.sort(np.degrees(np.asarray(raw["errors"][name])))
            if e.size:
                ax.plot(np.maximum(e, 1e-4), np.arange(1, e.size + 1) / e.size, style,
                        label=name.replace("_", " "))
        ax.set_xscale("log")
        ax.axvline(0.05, color="grey", lw=0.8)
        ax.axvline(0.3, color="grey", lw=0.8)
        ax.set_xlabel("bearing error (deg)")
        ax.set_ylabel("fraction of detections")
        ax.set_title(f"{result['resolution']}: error CDF (targets 0.05 / 0.3 deg)")
        ax.legend(loc="lower right")
        ax = axes[1][col]
        top = float(np.percentile(raw["baseline_ms"], 99))
        bins = np.linspace(0, max(top, 1e-3), 60)
        ax.hist(np.clip(raw["ms"], 0, top), bins=bins, alpha=0.7, label="tracker")
        ax.hist(np.clip(raw["baseline_ms"], 0, top), bins=bins, alpha=0.7,
                label="cvtColor+inRange+findContours")
        ax.set_xlabel("ms per frame (one core)")
        ax.set_ylabel("frames")
        ax.set_title(f"{result['resolution']}: speed-up {result['speedup']:.2f}x (medians)")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anglenav_ros bench tracker",
        description="Tracker ms/frame (median, p99) on one core at 1024x256 and 2048x512 "
                    "against a cvtColor+inRange+findContours baseline on the same frames, "
                    "with both methods' bearing errors against ground truth.")
    parser.add_argument("--json", metavar="OUT", default=None, help="write the results here")
    parser.add_argument("--frames", type=int, default=150, help="frames per resolution")
    parser.add_argument("--scene", default="lab_busy",
                        help="scene config/<scene>.yaml (default lab_busy)")
    parser.add_argument("--config", default=None, help="tracker YAML (default: packaged)")
    parser.add_argument("--plot", metavar="PNG", default=None,
                        help="plot error distributions and frame times here")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print a table and optionally write JSON."""
    args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.frames < 10:
        print("bench tracker: --frames must be at least 10", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    config = TrackerConfig.from_yaml(args.config or default_config_path())
    raws: list[dict[str, Any]] = [{} for _ in RESOLUTIONS]
    results = [run_resolution(w, h, args.frames, config, args.scene, not args.quiet, raw)
               for (w, h), raw in zip(RESOLUTIONS, raws)]
    if args.plot:
        plot(results, raws, args.plot)
    print(f"{'resolution':>10} {'ms_median':>9} {'ms_p99':>7} {'base_ms':>8} {'speedup':>7} "
          f"{'cold_ms':>7} {'err_med':>8} {'err_p99':>8} {'base_err':>8} {'detect':>7}")
    for r in results:
        acc = r["accuracy"]
        print(f"{r['resolution']:>10} {r['ms_median']:9.3f} {r['ms_p99']:7.3f} "
              f"{r['baseline_ms_median']:8.3f} {r['speedup']:6.2f}x {r['cold_ms_median']:7.3f} "
              f"{acc['tracker']['median_error_deg']:8.4f} {acc['tracker']['p99_error_deg']:8.4f} "
              f"{acc['baseline']['median_error_deg']:8.4f} {r['detection_rate']:7.4f}")
    print("ms per frame on one core; errors in degrees (median, p99; baseline median); "
          "detect = fraction of frames with a landmark >= 50% visible in which it was found")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"benchmark": "tracker", "scene": args.scene, "threads": 1,
                       "results": results}, handle, indent=1)
            handle.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
