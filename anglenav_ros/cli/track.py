"""``track``: run the landmark tracker over image files or a bag; write per-frame bearings.

    python -m anglenav_ros track INPUT... [--config tracker.yaml] --out bearings.json \
        [--annotate DIR]

INPUT: PNG/JPEG files (one frame each, in the order given) and/or rosbag2 bags (every
message on the image topic, ``--topic``).  The output JSON is a list with one entry per
frame: ``{"input": name, "stamp": s or null, "landmarks": {id: {"bearing": rad,
"confidence": c}}}``; a missing landmark is absent, a frame that cannot be decoded or
does not fit the camera carries ``"error"`` instead.  Frames form one sequence (the
tracker follows landmarks from frame to frame) unless ``--independent``.  A frame of
another size than the config's camera is refused (``"error"``, and a message on stderr).
``--annotate DIR`` writes each frame's debug sheet there
(:func:`anglenav_ros.vision.annotate.annotate_frame`: ring or band, detections with ids,
bearings and confidences, candidates, panorama and class maps), ``NNNNN_<name>.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import cv2

from anglenav_ros.cli.frames import count_frames, iter_frames
from anglenav_ros.common.errors import AnglenavError, ImageError
from anglenav_ros.common.progress import Progress
from anglenav_ros.vision.annotate import annotate_frame
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig, default_config_path


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anglenav_ros track",
        description="Track the configured landmarks through image files (PNG/JPEG) or a "
                    "bag's image topic and write their bearings (rad, as in "
                    "docs/conventions.md) and confidences per frame as JSON.")
    parser.add_argument("inputs", nargs="+", metavar="INPUT",
                        help="image files and/or rosbag2 bags (directory or .mcap)")
    parser.add_argument("--config", default=None,
                        help="tracker YAML (default: the packaged config/tracker.yaml)")
    parser.add_argument("--out", required=True, help="JSON file to write ('-' = stdout)")
    parser.add_argument("--topic", default=None,
                        help="bag image topic as stored, with or without the leading slash "
                             "(default: the bag's only image topic)")
    parser.add_argument("--independent", action="store_true",
                        help="forget tracks between frames (unrelated still images)")
    parser.add_argument("--annotate", default=None, metavar="DIR",
                        help="write an annotated debug sheet of every frame into DIR")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the tool; 0 on success, 1 when the config or a bag cannot be read."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        config = TrackerConfig.from_yaml(args.config or default_config_path())
        tracker = BlobTracker(config)
        total = count_frames(args.inputs, args.topic)
        results: list[dict[str, Any]] = []
        errors = 0
        size_errors: list[str] = []
        annotate = Path(args.annotate) if args.annotate else None
        if annotate is not None:
            annotate.mkdir(parents=True, exist_ok=True)
        with Progress(total, "track", enabled=not args.quiet) as bar:
            for frame in iter_frames(args.inputs, args.topic):
                entry: dict[str, Any] = {"input": frame.name, "stamp": frame.stamp}
                if frame.image is None:
                    entry["error"] = frame.error
                else:
                    if args.independent:
                        tracker.reset()
                    try:
                        found = tracker.process(frame.image, frame.stamp)
                    except ImageError as exc:
                        entry["error"] = str(exc)
                        if "expects" in str(exc):
                            size_errors.append(f"{frame.name}: {exc}")
                    else:
                        if annotate is not None:
                            stem = Path(frame.name).stem.replace("/", "_").replace(":", "_")
                            sheet = annotate_frame(tracker, frame.image, found)
                            cv2.imwrite(str(annotate / f"{len(results):05d}_{stem}.png"), sheet)
                        entry["landmarks"] = {
                            ident: {"bearing": round(d.bearing, 7),
                                    "confidence": round(d.confidence, 4)}
                            for ident, d in found.items()}
                errors += "error" in entry
                results.append(entry)
                bar.advance()
        text = json.dumps(results, indent=1)
        if args.out == "-":
            print(text)
        else:
            Path(args.out).write_text(text + "\n", encoding="utf-8")
    except (AnglenavError, OSError) as exc:
        print(f"track: {exc}", file=sys.stderr)
        return 1
    for message in size_errors[:3]:
        print(f"track: refused {message}", file=sys.stderr)
    if errors:
        print(f"track: {errors} of {len(results)} frames could not be used (see 'error')",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
