r"""``calibrate``: learn landmark colours from labelled image regions; write tracker YAML.

    python -m anglenav_ros calibrate IMAGE --region L1:x0,y0,x1,y1 [--region ...] \\
        --out tracker.yaml

IMAGE is a PNG/JPEG file or a rosbag2 bag (``--topic``, ``--frame``).  Each region is a
pixel rectangle (x0, y0 inclusive, x1, y1 exclusive) on one landmark; its pixels train
that landmark's colour model (:func:`anglenav_ros.vision.colour.learn_colour_model`).  The
landmark order is the order of the ``--region`` options.  The camera model and the
detection/tracking settings come from ``--base`` (default: the packaged
config/tracker.yaml; a cylindrical camera takes the image's size).  The new config is
then tried on the same image and each landmark's bearing printed, so a bad region shows
at once.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace

from anglenav_ros.cli.frames import is_bag, iter_frames
from anglenav_ros.common.errors import AnglenavError, ConfigError, ImageError
from anglenav_ros.vision.camera import CylindricalCamera
from anglenav_ros.vision.colour import learn_colour_model
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig, default_config_path


def parse_region(text: str) -> tuple[str, tuple[int, int, int, int]]:
    """Parse ``ID:x0,y0,x1,y1`` (pixels; x1, y1 exclusive)."""
    ident, sep, rest = text.partition(":")
    parts = rest.split(",")
    if not sep or not ident.strip() or len(parts) != 4:
        raise argparse.ArgumentTypeError(f"region {text!r}: expected ID:x0,y0,x1,y1")
    try:
        x0, y0, x1, y1 = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"region {text!r}: coordinates must be integers") \
            from None
    if x1 <= x0 or y1 <= y0 or x0 < 0 or y0 < 0:
        raise argparse.ArgumentTypeError(f"region {text!r}: need 0 <= x0 < x1 and 0 <= y0 < y1")
    return ident.strip(), (x0, y0, x1, y1)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anglenav_ros calibrate",
        description="Learn each landmark's colour (a Gaussian in rg-chromaticity) from "
                    "labelled rectangles of one image or bag frame and write the tracker "
                    "config (ROS params-file form).",
        epilog="example: calibrate view.png --region L1:500,120,506,136 "
               "--region L2:620,120,626,136 --region L3:300,110,310,140 --out tracker.yaml")
    parser.add_argument("image", help="PNG/JPEG image, or a rosbag2 bag directory / .mcap")
    parser.add_argument("--region", action="append", type=parse_region, required=True,
                        metavar="ID:x0,y0,x1,y1",
                        help="pixels of landmark ID (repeat, in the landmark order)")
    parser.add_argument("--out", required=True, help="tracker YAML to write")
    parser.add_argument("--base", default=None,
                        help="config to take the camera and settings from "
                             "(default: the packaged config/tracker.yaml)")
    parser.add_argument("--topic", default=None, help="bag image topic (default: the only one)")
    parser.add_argument("--frame", type=int, default=0, help="bag frame index (default 0)")
    parser.add_argument("--tolerance", type=float, default=0.03,
                        help="chromaticity std added to the learned spread (default 0.03)")
    parser.add_argument("--max-distance", type=float, default=3.0,
                        help="Mahalanobis gate of each colour model (default 3.0)")
    parser.add_argument("--min-brightness", type=float, default=25.0,
                        help="darkest pixel (brightest channel, 0-255) used (default 25)")
    return parser


def _load_image(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    if is_bag(args.image):
        for index, frame in enumerate(iter_frames([args.image], args.topic)):
            if index == args.frame:
                if frame.image is None:
                    raise ImageError(f"{frame.name}: {frame.error}")
                return frame.image
        raise ConfigError(f"{args.image}: has no frame {args.frame}")
    frame = next(iter(iter_frames([args.image])))
    if frame.image is None:
        raise ImageError(str(frame.error))
    return frame.image


def main(argv: list[str] | None = None) -> int:
    """Run the tool; returns 0, 1 on bad input (message on stderr), 2 on usage errors."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        image = _load_image(args)
        h, w = image.shape[:2]
        ids = [ident for ident, _ in args.region]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"--region: each landmark once, got {ids}")
        models = []
        for ident, (x0, y0, x1, y1) in args.region:
            if x1 > w or y1 > h:
                raise ConfigError(f"--region {ident}:{x0},{y0},{x1},{y1} leaves the "
                                  f"{w}x{h} image")
            models.append(learn_colour_model(ident, image[y0:y1, x0:x1].reshape(-1, 3),
                                             tolerance=args.tolerance,
                                             max_distance=args.max_distance,
                                             min_brightness=args.min_brightness))
        base = TrackerConfig.from_yaml(args.base or default_config_path())
        camera = base.camera
        if isinstance(camera, CylindricalCamera) and camera.image_shape != (h, w):
            camera = CylindricalCamera(w, h, camera.offset, camera.direction)
        config = replace(base, landmark_ids=tuple(ids), models=tuple(models), camera=camera)
        config = TrackerConfig.from_dict(config.to_dict(), "calibrated config")
        found = BlobTracker(config).process(image)
        config.to_yaml(args.out)
    except (AnglenavError, OSError) as exc:
        print(f"calibrate: {exc}", file=sys.stderr)
        return 1
    report = {ident: ({"bearing_deg": round(math.degrees(found[ident].bearing), 3),
                       "confidence": round(found[ident].confidence, 3)}
                      if ident in found else None) for ident in ids}
    print(json.dumps({"out": args.out, "landmarks": report}, indent=1))
    unseen = [ident for ident, seen in report.items() if seen is None]
    if unseen:
        print(f"calibrate: warning: {unseen} not found in the image with the new config; "
              "check their regions", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
