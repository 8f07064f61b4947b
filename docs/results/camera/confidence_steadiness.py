r"""How much the tracker's confidence moves when the ring centre moves by one pixel.

    python docs/results/camera/confidence_steadiness.py test/data/real/omicron [GROUP ...]

For every frame F of each labelled group (see test/data/real/README.md): ``calibrate F
--camera catadioptric --center auto --radii auto --region ...`` as in
``evaluate_real_frames.py``, then the group's other frames are tracked (each on its
own) with that config and with the centre moved 1 px right, left, down and up:

* *tracking*: the same calibrated config, only its centre moved (how the tracker's own
  measurements react);
* *calibration*: ``calibrate`` run again with ``--center`` at the moved point and the
  same radii (the colour gates learned move with the ring's pixels, too).

Printed per mode: the reports found both times, the median, 90th percentile and
largest ``|ln(confidence moved / confidence)|``, the reports found only one of the two
times, and (calibration) the colour gates that changed.  A steady confidence keeps
these near 0: a ``min_confidence`` only means something if a 1 px change of the centre
does not move a report across it.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
from evaluate_real_frames import _quiet, load_group  # this script's directory

from anglenav_ros.cli import calibrate
from anglenav_ros.vision.tracker import BlobTracker
from anglenav_ros.vision.tracker_config import TrackerConfig

SHIFTS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))


def _calibrate(args: list[str]) -> dict[str, Any]:
    code, text = _quiet(calibrate.main, args)
    if code != 0:
        raise SystemExit(f"calibrate failed: {' '.join(args)}")
    report: dict[str, Any] = json.loads(text)
    return report


def _confidences(config: TrackerConfig, images: list[Any]) -> list[dict[str, float]]:
    return [{ident: d.confidence for ident, d in BlobTracker(config).process(image).items()}
            for image in images]


def _compare(base: list[dict[str, float]], moved: list[dict[str, float]],
             logs: list[float]) -> int:
    """Append |ln ratio| of the reports in both; return how many are in only one."""
    once = 0
    for a, b in zip(base, moved):
        for ident in set(a) | set(b):
            if ident in a and ident in b and a[ident] > 0 and b[ident] > 0:
                logs.append(abs(math.log(b[ident] / a[ident])))
            else:
                once += 1
    return once


def measure(group: Path, work: Path, out: dict[str, Any]) -> None:
    """Add one group's |ln ratio|s, found-once counts and gate changes to ``out``."""
    loaded = load_group(group)
    boxes, frames = loaded["boxes"], loaded["frames"]
    images = {f: cv2.imread(str(group / f)) for f in frames}
    for n, cal in enumerate(frames, 1):
        print(f"{group.name}: {cal} ({n}/{len(frames)})", file=sys.stderr, flush=True)
        regions = [arg for ident, box in boxes[cal].items()
                   for arg in ("--region", f"{ident}:" + ",".join(map(str, box)))]
        config_path = work / "steadiness.yaml"
        common = ["--camera", "catadioptric", "--out", str(config_path), *regions]
        report = _calibrate([str(group / cal), "--center", "auto", "--radii", "auto",
                             *common])
        config = TrackerConfig.from_yaml(config_path)
        cx, cy = config.camera.cx, config.camera.cy
        radii = f"{config.camera.r_inner},{config.camera.r_outer}"
        others = [images[f] for f in frames if f != cal]
        base = _confidences(config, others)
        for dx, dy in SHIFTS:
            moved = replace(config, camera=replace(config.camera, cx=cx + dx, cy=cy + dy))
            out["tracking"]["once"] += _compare(base, _confidences(moved, others),
                                                out["tracking"]["logs"])
            again = _calibrate([str(group / cal), "--center", f"{cx + dx},{cy + dy}",
                                "--radii", radii, *common])
            out["calibration"]["once"] += _compare(
                base, _confidences(TrackerConfig.from_yaml(config_path), others),
                out["calibration"]["logs"])
            for ident, colour in again["colours"].items():
                out["gates"][0] += 1
                out["gates"][1] += colour["gate"] != report["colours"][ident]["gate"]


def summary(logs: list[float], once: int) -> dict[str, Any]:
    """Median, 90th percentile and largest |ln ratio|, and the reports found once."""
    ordered = sorted(logs)
    if not ordered:
        return {"reports": 0, "found_once": once}
    return {"reports": len(ordered),
            "median_abs_ln_ratio": round(statistics.median(ordered), 3),
            "p90_abs_ln_ratio": round(ordered[int(0.9 * (len(ordered) - 1))], 3),
            "max_abs_ln_ratio": round(ordered[-1], 3), "found_once": once}


def main(argv: list[str] | None = None) -> int:
    """Run the measurement; prints JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("groups", nargs="+", type=Path, help="labelled groups of ring frames")
    args = parser.parse_args(argv)
    out: dict[str, Any] = {"tracking": {"logs": [], "once": 0},
                           "calibration": {"logs": [], "once": 0}, "gates": [0, 0]}
    with tempfile.TemporaryDirectory() as work:
        for group in args.groups:
            measure(group, Path(work), out)
    result = {"shift_px": 1.0,
              "tracking": summary(out["tracking"]["logs"], out["tracking"]["once"]),
              "calibration": {**summary(out["calibration"]["logs"],
                                        out["calibration"]["once"]),
                              "gates": out["gates"][0], "gates_changed": out["gates"][1]}}
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
