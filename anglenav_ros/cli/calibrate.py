r"""``calibrate``: set the tracker up from one labelled frame; write tracker YAML.

    python -m anglenav_ros calibrate IMAGE --region ID:x0,y0,x1,y1 [--region ...] \\
        [--camera cylindrical|catadioptric] [--center auto|CX,CY] [--radii auto|R_IN,R_OUT] \\
        [--background x0,y0,x1,y1 ...] [--forward ID|ANGLE] [--mirrored] \\
        --out tracker.yaml [--preview PNG]

IMAGE is a PNG/JPEG file or a rosbag2 bag (``--topic``, ``--frame``).  Each region is a
pixel rectangle (x0, y0 inclusive, x1, y1 exclusive) round one landmark; the landmark
order is the order of the ``--region`` options.

* Camera.  ``--camera catadioptric``: the raw ring image of a camera and a convex
  mirror; ``--center auto`` finds the optical centre from the lens reflection at the
  mirror apex (:func:`anglenav_ros.vision.ring_calibration.find_lens_centre`), checked
  against the centre of the most complete concentric edges (when they disagree, a
  warning, and the latter is taken),
  ``--radii auto`` the useful ring (outside the lens reflection, inside the mirror rim
  and the image; a rim that does not enclose the centre, as against a bright wall, is
  left out).  ``--camera cylindrical``: an unwrapped panorama of the image's
  size.  Without ``--camera`` the camera of ``--base`` is kept (a cylindrical one
  resized to the image).  The image size is recorded: other sizes are refused.
* Robot frame.  ``--mirrored``: the camera looks up into the mirror and sees the world
  mirrored (bearings run clockwise in the image); ``--forward ID`` puts the robot's
  forward axis (bearing 0) on landmark ID as seen in this frame, ``--forward ANGLE``
  at ANGLE degrees in the image (counter-clockwise as displayed, 0 = image right, for
  a ring; the panorama's bearing, for a cylinder).  Bearings then come out in the robot
  frame, counter-clockwise positive.
* Colours (:func:`anglenav_ros.vision.colour.learn_contrasted_model`, the default for
  a catadioptric camera): each landmark's colour is learned from its region against
  the rest of the image (the other regions, everything outside them and, weighted four
  times, the ``--background`` rectangles), with its own gate; the frame's median
  brightness is recorded (``detection.reference_brightness``) and every frame tracked is
  scaled to it first (:mod:`anglenav_ros.vision.exposure`).  ``--colour plain`` (the
  default for a cylindrical camera, whose regions are drawn on the landmark alone)
  fits the region's pixels with ``--tolerance`` added: on the package's clean renders
  it keeps bearings within 0.1 deg where the contrasted gate gives 0.3 deg.
* Search limits (catadioptric, or ``--bands own``): each landmark's own band (ring radii
  or panorama rows) and vote from where its pixels lie (one thickness further each
  way); for a ring also the gap closed inside its runs (the widest gap inside the labelled
  landmark, at least 35 % of its width: a robot in front must not split a goal in
  two); for every camera its width and aspect limits from the blob found in this
  frame (a third to three times its width, 0.4 to 2.5 times its aspect).

The new config is tried on the same image and a JSON report printed: each landmark's
bearing and confidence, the share of the image its colour claims, the camera found;
``--preview`` writes the annotated frame (:func:`anglenav_ros.vision.annotate.annotate_frame`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from typing import Any

import cv2
import numpy as np

from anglenav_ros.cli.frames import is_bag, iter_frames
from anglenav_ros.common.errors import AnglenavError, ConfigError, ImageError
from anglenav_ros.vision.annotate import annotate_frame
from anglenav_ros.vision.camera import CatadioptricCamera, CylindricalCamera, PanoramicCamera
from anglenav_ros.vision.colour import ColourModel, learn_colour_model, learn_contrasted_model
from anglenav_ros.vision.exposure import median_brightness
from anglenav_ros.vision.frame_calibration import (
    Box,
    learned_limits,
    region_masks,
    useful_shares,
)
from anglenav_ros.vision.ring_calibration import (
    Circle,
    auto_radii,
    find_lens_centre,
    find_lens_centres,
    find_mirror_rim,
    is_compact,
    landmark_radii,
    landmark_rows,
    plausible_rim,
)
from anglenav_ros.vision.tracker import BlobTracker
from anglenav_ros.vision.tracker_config import (
    LandmarkSettings,
    TrackerConfig,
    default_config_path,
)

#: ``band_shifts`` of a compact landmark on a ring (a ball): its band is searched moved
#: one band length nearer and farther too.  On the real frames (docs/camera_setup.md)
#: balls found went from 8 to 13 of 18 with no report more on anything else.
COMPACT_BAND_SHIFTS = 1

#: Circles of one centre the lens reflection needs (its barrel's edges, the lens rim).
MIN_LENS_CIRCLES = 3

#: ``--center auto`` warns and takes the concentric edges' centre when its two estimates
#: (the lens circle's fit and the centre of the most complete concentric edges) lie
#: further apart than this share of the image's smaller side.  On the package's 14 real
#: frames and 44 copies of them resampled, padded, mirrored and recompressed, that
#: happened on all 12 whose fit was more than 7 px off (in px of a 711 px image) and on
#: 1 of the 45 within 6 px, never on an original (at most 1.11 % of the side apart).
CENTRE_CHECK_SHARE = 0.012


def _box(text: str, what: str) -> Box:
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"{what} {text!r}: expected x0,y0,x1,y1")
    try:
        x0, y0, x1, y1 = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} {text!r}: coordinates must be integers") \
            from None
    if x1 <= x0 or y1 <= y0 or x0 < 0 or y0 < 0:
        raise argparse.ArgumentTypeError(f"{what} {text!r}: need 0 <= x0 < x1 and 0 <= y0 < y1")
    return x0, y0, x1, y1


def parse_region(text: str) -> tuple[str, Box]:
    """Parse ``ID:x0,y0,x1,y1`` (pixels; x1, y1 exclusive)."""
    ident, sep, rest = text.partition(":")
    if not sep or not ident.strip():
        raise argparse.ArgumentTypeError(f"region {text!r}: expected ID:x0,y0,x1,y1")
    return ident.strip(), _box(rest, f"region {text!r}:")


def parse_background(text: str) -> Box:
    """Parse ``x0,y0,x1,y1`` (pixels; x1, y1 exclusive)."""
    return _box(text, "background")


def parse_auto_pair(text: str) -> tuple[float, float] | None:
    """Parse ``auto`` (None) or ``A,B`` (two finite numbers)."""
    return _pair(text, "value")


def _pair(text: str, what: str) -> tuple[float, float] | None:
    if text.strip().lower() == "auto":
        return None
    parts = text.split(",")
    try:
        a, b = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} {text!r}: expected auto or two numbers "
                                         "A,B") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise argparse.ArgumentTypeError(f"{what} {text!r}: numbers must be finite")
    return a, b


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anglenav_ros calibrate",
        description="Set the landmark tracker up from one labelled image or bag frame: the "
                    "camera model (a ring's centre and radii found automatically), the "
                    "robot's forward axis and handedness, each landmark's colour learned "
                    "against the rest of the image, its band and shape; write the tracker "
                    "config (ROS params-file form).",
        epilog="example (ring camera looking up into a mirror): calibrate frame.jpg "
               "--camera catadioptric --center auto --radii auto --mirrored --forward Y "
               "--region Y:645,370,735,555 --region B:72,400,165,580 --out tracker.yaml "
               "--preview preview.png")
    parser.add_argument("image", help="PNG/JPEG image, or a rosbag2 bag directory / .mcap")
    parser.add_argument("--region", action="append", type=parse_region, required=True,
                        metavar="ID:x0,y0,x1,y1",
                        help="rectangle round landmark ID (repeat, in the landmark order)")
    parser.add_argument("--background", action="append", type=parse_background, default=[],
                        metavar="x0,y0,x1,y1",
                        help="rectangle with no landmark in it (repeat): extra negative "
                             "evidence for the colours")
    parser.add_argument("--out", required=True, help="tracker YAML to write")
    parser.add_argument("--camera", choices=("cylindrical", "catadioptric"), default=None,
                        help="camera model (default: the one in --base)")
    parser.add_argument("--center", default="auto", metavar="auto|CX,CY", type=parse_auto_pair,
                        help="catadioptric: ring centre in pixels, or auto (default)")
    parser.add_argument("--radii", default="auto", metavar="auto|R_IN,R_OUT", type=parse_auto_pair,
                        help="catadioptric: useful ring radii in pixels, or auto (default)")
    parser.add_argument("--bands", choices=("auto", "own", "horizon"), default="auto",
                        help="where each landmark is searched: its own band learned from "
                             "its region (own), or the common horizon band (horizon); "
                             "auto (default): own for catadioptric, horizon for cylindrical")
    parser.add_argument("--unwrap-width", type=int, default=1024,
                        help="catadioptric: columns of the unwrapped panorama (default 1024)")
    parser.add_argument("--forward", default=None, metavar="ID|ANGLE",
                        help="robot forward axis: on landmark ID as seen in this frame, or "
                             "at ANGLE degrees in the image (default: image right / the "
                             "panorama's own zero)")
    parser.add_argument("--mirrored", action="store_true",
                        help="the camera sees the world mirrored (looks up into the mirror)")
    parser.add_argument("--preview", default=None, metavar="PNG",
                        help="write the annotated calibration frame here")
    parser.add_argument("--base", default=None,
                        help="config to take the camera and settings from "
                             "(default: the packaged config/tracker.yaml)")
    parser.add_argument("--topic", default=None, help="bag image topic (default: the only one)")
    parser.add_argument("--frame", type=int, default=0, help="bag frame index (default 0)")
    parser.add_argument("--colour", choices=("auto", "contrast", "plain"), default="auto",
                        help="colour learning: against the rest of the image (contrast), "
                             "or the region alone with --tolerance/--max-distance (plain); "
                             "auto (default): contrast for a catadioptric camera, plain "
                             "for a cylindrical one")
    parser.add_argument("--tolerance", type=float, default=0.03,
                        help="plain: chromaticity std added to the learned spread (0.03)")
    parser.add_argument("--max-distance", type=float, default=3.0,
                        help="plain: Mahalanobis gate of each colour model (default 3.0)")
    parser.add_argument("--min-brightness", type=float, default=25.0,
                        help="plain: darkest pixel (brightest channel, 0-255) used (25)")
    return parser


def _load_image(args: argparse.Namespace) -> np.ndarray:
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


def _ring_camera(args: argparse.Namespace, image: np.ndarray, direction: int,
                 found: dict[str, Any]) -> CatadioptricCamera:
    h, w = image.shape[:2]
    centre = args.center
    lens: Circle | None = None
    concentric: Circle | None = None
    try:
        rim: Circle | None = find_mirror_rim(image)
    except ImageError:
        rim = None
    if centre is None or args.radii is None:
        try:  # the concentric estimate only checks an auto centre
            estimates = find_lens_centres(image, ("fit", "concentric") if centre is None
                                          else ("fit",))
            lens, concentric = estimates["fit"], estimates.get("concentric")
        except ImageError:
            if centre is None and rim is None:
                raise
        if lens is not None and lens.support < MIN_LENS_CIRCLES:
            lens = None  # one stray circle is not a lens reflection
    if centre is None:
        if lens is not None:
            assert concentric is not None  # found with the fit, from the same circles
            check, other = _centre_check(image, lens, concentric)
            method = "lens reflection"
            if other is not None:
                # The two estimates disagree: the concentric edges' fails less often.
                lens, method = other, "concentric edges (the lens circle's fit disagreed)"
            centre = (lens.cx, lens.cy)
            found["centre"] = {"method": method, "cx": round(lens.cx, 1),
                               "cy": round(lens.cy, 1), "lens_radius": round(lens.radius, 1),
                               "circles": lens.support}
            if lens.pupil_radius is not None:
                # The circle found is a mount's opening round a smaller lens: its pupil.
                pupil = "lens pupil (inside the circle found)"
                found["centre"].update(pupil_radius=round(lens.pupil_radius, 1), method=(
                    pupil if other is None else f"{method}, {pupil}"))
            found["centre"]["check"] = check
        elif rim is not None:
            # No lens reflection: the rim's centre, good only for a mirror on the axis.
            centre = (rim.cx, rim.cy)
            found["centre"] = {"method": "mirror rim (no lens reflection found; check the "
                                         "preview, or give --center CX,CY)",
                               "cx": round(rim.cx, 1), "cy": round(rim.cy, 1)}
            print("calibrate: warning: no lens reflection found, the ring centre is the "
                  "mirror rim's; check the preview or give --center CX,CY", file=sys.stderr)
        else:
            raise ImageError("no ring centre found (give --center CX,CY)")
    cx, cy = centre
    fitted, rim = rim, plausible_rim(rim, cx, cy, (w, h), lens.radius if lens else 0.0)
    if fitted is not None and rim is None:
        found["mirror_rim"] = {"rejected": "the bright area's edge does not enclose the "
                                           "centre (a bright surround?); the ring is "
                                           "bounded by the image",
                               "cx": round(fitted.cx, 1), "cy": round(fitted.cy, 1),
                               "radius": round(fitted.radius, 1)}
    radii = args.radii
    if radii is None:
        radii = auto_radii((w, h), cx, cy, lens, rim)
        found["radii"] = {"r_inner": round(radii[0], 1), "r_outer": round(radii[1], 1)}
    if rim is not None:
        found["mirror_rim"] = {"cx": round(rim.cx, 1), "cy": round(rim.cy, 1),
                               "radius": round(rim.radius, 1),
                               "off_centre_px": round(math.hypot(rim.cx - cx, rim.cy - cy), 1)}
    r_inner, r_outer = radii
    height = max(8, int(round(r_outer - r_inner)))
    return CatadioptricCamera(cx, cy, r_inner, r_outer, 0.0, direction, image_width=w,
                              image_height=h, unwrap_width=args.unwrap_width,
                              unwrap_height=height)


def _centre_check(image: np.ndarray, lens: Circle, other: Circle
                  ) -> tuple[dict[str, Any], Circle | None]:
    """The lens fit's centre checked against the concentric edges'; (report, the latter).

    Two methods of :func:`find_lens_centre` that fail differently: the fit takes the
    most complete single circle (a circle of the robot's body may beat the lens), the
    other the point the edges ring most completely.  When they lie more than
    :data:`CENTRE_CHECK_SHARE` of the smaller side apart, a warning is printed and the
    concentric estimate is returned to be used (on the package's frames and their
    copies it was the better of the two in most disagreements; docs/camera_setup.md);
    None otherwise.  The report describes the estimate not used.
    """
    side = min(image.shape[:2])
    apart = math.hypot(other.cx - lens.cx, other.cy - lens.cy)
    if apart <= CENTRE_CHECK_SHARE * side:
        return {"method": "concentric edges", "cx": round(other.cx, 1),
                "cy": round(other.cy, 1), "apart_px": round(apart, 1), "agrees": True}, None
    print(f"calibrate: warning: the lens circle's centre ({lens.cx:.0f}, {lens.cy:.0f}) and "
          f"the concentric edges' ({other.cx:.0f}, {other.cy:.0f}) are {apart:.0f} px "
          "apart: the concentric edges' is taken; check the preview (the cross must sit on "
          "the lens reflection) or give --center CX,CY", file=sys.stderr)
    return {"method": "lens circle fit", "cx": round(lens.cx, 1), "cy": round(lens.cy, 1),
            "apart_px": round(apart, 1), "agrees": False}, other


def _camera(args: argparse.Namespace, image: np.ndarray, base: PanoramicCamera,
            found: dict[str, Any]) -> PanoramicCamera:
    h, w = image.shape[:2]
    model = args.camera or ("catadioptric" if isinstance(base, CatadioptricCamera)
                            else "cylindrical")
    direction = -1 if args.mirrored else base.direction
    if model == "catadioptric":
        if args.camera is None:  # keep the base's ring, pin the image size
            return replace(base, image_width=w, image_height=h, direction=direction)
        return _ring_camera(args, image, direction, found)
    if args.camera is None:
        try:
            lens = find_lens_centre(image)
        except ImageError:
            lens = None
        if lens is not None and lens.support >= MIN_LENS_CIRCLES:
            print("calibrate: warning: this looks like a ring image (a lens reflection at "
                  f"{lens.cx:.0f},{lens.cy:.0f}) but is set up as a cylindrical panorama; "
                  "give --camera catadioptric for a camera and mirror", file=sys.stderr)
    if isinstance(base, CylindricalCamera) and base.image_shape == (h, w):
        return replace(base, direction=direction)
    offset = base.offset if isinstance(base, CylindricalCamera) else 0.0
    return CylindricalCamera(w, h, offset, direction)


def _learn(args: argparse.Namespace, image: np.ndarray, masks: dict[str, np.ndarray],
           unlabelled: np.ndarray, background: np.ndarray
           ) -> tuple[list[ColourModel], dict[str, dict[str, float]], dict[str, np.ndarray]]:
    models, report, pixels = [], {}, {}
    for ident, mask in masks.items():
        region = image[mask]
        if args.colour == "plain":
            models.append(learn_colour_model(ident, region, tolerance=args.tolerance,
                                             max_distance=args.max_distance,
                                             min_brightness=args.min_brightness))
            pixels[ident] = mask
            continue
        others = [image[unlabelled]] + [image[m] for k, m in masks.items() if k != ident]
        others += [image[background]] * 4
        model, fit = learn_contrasted_model(ident, region, np.concatenate(others))
        models.append(model)
        pixels[ident] = mask & model.matches(image)
        report[ident] = {"gate": model.max_distance, "recall": round(fit.recall, 3),
                         "false_claims_per_landmark_pixel": round(fit.false_claims, 3)}
    return models, report, pixels


def _forward_offset(args: argparse.Namespace, config: TrackerConfig,
                    image: np.ndarray) -> float:
    """The camera offset that puts bearing 0 on the robot's forward axis."""
    camera = config.camera
    text = args.forward
    if text is None:
        return camera.offset
    if text in config.landmark_ids:
        # The panorama is then resampled at the new offset: the landmark comes out at
        # 0 to within the sub-pixel noise (about 0.1 deg).
        seen = BlobTracker(replace(config, camera=replace(camera, offset=0.0))).process(image)
        if text not in seen:
            raise ConfigError(f"--forward {text}: the landmark is not found in this frame")
        return -seen[text].bearing
    try:
        angle = math.radians(float(text))
    except ValueError:
        raise ConfigError(f"--forward {text!r}: expected a landmark id "
                          f"{list(config.landmark_ids)} or an angle in degrees") from None
    return -camera.direction * angle


def calibrate(args: argparse.Namespace, image: np.ndarray
              ) -> tuple[TrackerConfig, dict[str, Any]]:
    """The calibrated config and the report (the tool without its file output)."""
    ids = [ident for ident, _ in args.region]
    if len(set(ids)) != len(ids):
        raise ConfigError(f"--region: each landmark once, got {ids}")
    base = TrackerConfig.from_yaml(args.base or default_config_path())
    found: dict[str, Any] = {}
    camera = _camera(args, image, base.camera, found)
    masks, unlabelled, background = region_masks(image, args.region, args.background, camera)
    if args.colour == "auto":
        args.colour = "contrast" if isinstance(camera, CatadioptricCamera) else "plain"
    models, colour_report, pixels = _learn(args, image, masks, unlabelled, background)
    search = []
    detection = base.detection
    own_bands = args.bands == "own" or (args.bands == "auto"
                                        and isinstance(camera, CatadioptricCamera))
    for ident in ids:
        if not own_bands:
            search.append(LandmarkSettings(ident))
        elif isinstance(camera, CatadioptricCamera):
            band, vote = landmark_radii(camera, pixels[ident])
            # A ball rolls: its band is searched moved nearer and farther too.
            shifts = COMPACT_BAND_SHIFTS if is_compact(camera, pixels[ident]) else None
            search.append(LandmarkSettings(ident, radii=band, band_vote=vote,
                                           band_shifts=shifts))
        else:
            band, vote = landmark_rows(camera.height, pixels[ident])
            search.append(LandmarkSettings(ident, rows=band, band_vote=vote))
    if own_bands:
        detection = replace(detection, band_rows=max(detection.band_rows, 32))
    if args.colour == "contrast":
        # Later frames are scaled to this frame's brightness before classification.
        panorama, _ = camera.to_panorama(image)
        detection = replace(detection, reference_brightness=round(
            median_brightness(panorama), 1))
    config = TrackerConfig(landmark_ids=tuple(ids), models=tuple(models), camera=camera,
                           detection=detection, tracking=base.tracking, search=tuple(search))
    config = learned_limits(config, image, pixels)
    # band_shifts only where a moved band fits the ring (the tracker builds those).
    moved = {k for k, _ in BlobTracker(config).moved_bands}
    config = replace(config, search=tuple(
        s if k in moved or s.band_shifts is None else replace(s, band_shifts=None)
        for k, s in enumerate(config.search, start=1)))
    offset = _forward_offset(args, config, image)
    config = replace(config, camera=replace(config.camera, offset=offset))
    config = TrackerConfig.from_dict(config.to_dict(), "calibrated config")
    report: dict[str, Any] = {"camera": {"model": type(config.camera).__name__,
                                         "image_size": [image.shape[1], image.shape[0]],
                                         "offset_deg": round(math.degrees(offset), 2),
                                         "direction": config.camera.direction, **found}}
    report["colours"] = colour_report
    return config, report


def main(argv: list[str] | None = None) -> int:
    """Run the tool; returns 0, 1 on bad input (message on stderr), 2 on usage errors."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        image = _load_image(args)
        config, report = calibrate(args, image)
        tracker = BlobTracker(config)
        found = tracker.process(image)
        shares = useful_shares(tracker, image)
        config.to_yaml(args.out, header="made by: python -m anglenav_ros calibrate "
                       + " ".join(sys.argv[1:] if argv is None else argv))
        if args.preview:
            sheet = annotate_frame(tracker, image, found)
            if not cv2.imwrite(args.preview, sheet):
                raise ConfigError(f"{args.preview}: cannot write the preview image")
    except (AnglenavError, OSError) as exc:
        print(f"calibrate: {exc}", file=sys.stderr)
        return 1
    ids = list(config.landmark_ids)
    report["landmarks"] = {
        ident: ({"bearing_deg": round(math.degrees(found[ident].bearing), 3),
                 "confidence": round(found[ident].confidence, 3)}
                if ident in found else None) for ident in ids}
    report["image_share"] = {ident: round(share, 4) for ident, share in zip(ids, shares)}
    print(json.dumps({"out": args.out, **report}, indent=1))
    unseen = [ident for ident in ids if report["landmarks"][ident] is None]
    if unseen:
        print(f"calibrate: warning: {unseen} not found in the image with the new config; "
              "check their regions", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
