r"""Write a labelled group of ring frames as another camera would give them.

    python docs/results/camera/transform_group.py test/data/real/omicron OUT_DIR \
        [--height H | --scale S] [--pad X,Y] [--mirror] [--jpeg-quality Q]

Each frame of the group (see test/data/real/README.md) is resampled so that its height
is ``H`` px (or by ``S``), padded with ``X`` black columns left and right and ``Y`` rows
top and bottom (a sensor larger than the mirror's image), flipped left-right (a camera
mounted the other way round) and saved as JPEG at quality ``Q``.  Its labels go with it:
boxes and negatives scale and move with the pixels, the ring centre too (pixel centres:
``x' = (x + 0.5) * s - 0.5``), a bearing ``b`` stays (uniform scale and shift keep the
angles about the centre) or becomes ``180 - b`` when mirrored.  ``OUT_DIR`` is then a
group ``evaluate_real_frames.py`` scores like the originals:

    python docs/results/camera/evaluate_real_frames.py OUT_DIR --out RESULTS_DIR

The frames written are modified copies of the group's frames and stay under their
licence: the group's NOTICE.md is copied beside them.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


class Transform:
    """Scale ``scale``, then pad ``pad`` (x, y), then mirror about the new width."""

    def __init__(self, scale: float, pad: tuple[int, int], mirror: bool) -> None:
        self.scale, self.pad, self.mirror = scale, pad, mirror
        self.width = 0  # the output image's, set by :meth:`image`

    def edge(self, x: float, y: float) -> tuple[float, float]:
        """A pixel edge (a box corner) in the new image."""
        if self.mirror and not self.width:
            raise RuntimeError("Transform.image must run first: mirroring needs the width")
        x, y = x * self.scale + self.pad[0], y * self.scale + self.pad[1]
        return (self.width - x if self.mirror else x), y

    def point(self, x: float, y: float) -> tuple[float, float]:
        """A pixel position (the ring centre) in the new image."""
        if self.mirror and not self.width:
            raise RuntimeError("Transform.image must run first: mirroring needs the width")
        x = (x + 0.5) * self.scale - 0.5 + self.pad[0]
        y = (y + 0.5) * self.scale - 0.5 + self.pad[1]
        return (self.width - 1.0 - x if self.mirror else x), y

    def box(self, box: list[int]) -> list[int]:
        """A rectangle (x0, y0, x1, y1; x1, y1 exclusive), grown to whole pixels."""
        (x0, y0), (x1, y1) = self.edge(box[0], box[1]), self.edge(box[2], box[3])
        return [math.floor(min(x0, x1)), math.floor(min(y0, y1)),
                math.ceil(max(x0, x1)), math.ceil(max(y0, y1))]

    def bearing(self, degrees: float) -> float:
        """A labelled bearing (deg, about the centre, as displayed) in the new image."""
        return round(math.remainder(180.0 - degrees if self.mirror else degrees, 360.0), 3)

    def image(self, image: np.ndarray) -> np.ndarray:
        """The frame resampled, padded and mirrored (sets ``width``)."""
        if self.scale != 1.0:
            shrink = self.scale < 1.0
            image = cv2.resize(image, None, fx=self.scale, fy=self.scale,
                               interpolation=cv2.INTER_AREA if shrink else cv2.INTER_CUBIC)
        if self.pad != (0, 0):
            image = cv2.copyMakeBorder(image, self.pad[1], self.pad[1], self.pad[0],
                                       self.pad[0], cv2.BORDER_CONSTANT, value=(0, 0, 0))
        self.width = image.shape[1]
        return np.ascontiguousarray(image[:, ::-1]) if self.mirror else image


def transform_group(source: Path, out: Path, height: int | None = None,
                    scale: float | None = None, pad: tuple[int, int] = (0, 0),
                    mirror: bool = False, quality: int = 95) -> dict[str, Any]:
    """Write the transformed group into ``out``; returns its truth.json content."""
    boxes = json.loads((source / "boxes.json").read_text())
    truth = json.loads((source / "truth.json").read_text())
    frames = sorted(k for k in boxes if k.lower().endswith(IMAGE_SUFFIXES))
    out.mkdir(parents=True, exist_ok=True)
    new_boxes: dict[str, Any] = {}
    new_truth: dict[str, Any] = {"convention": truth["convention"], "centres": {},
                                 "labels": {}, "negatives": {}}
    for frame in frames:
        image = cv2.imread(str(source / frame))
        if image is None:
            raise SystemExit(f"{source / frame}: cannot read the image")
        s = scale if scale is not None else (height / image.shape[0] if height else 1.0)
        t = Transform(s, pad, mirror)
        name = Path(frame).stem + ".jpg"
        if name in new_boxes:
            raise SystemExit(f"{source}: two frames would both be written as {name}")
        centre = truth.get("centres", {}).get(frame, truth.get("centre"))
        if centre is None:
            raise SystemExit(f"{source}: no labelled centre for {frame}")
        if not cv2.imwrite(str(out / name), t.image(image),  # sets t.width first
                           [cv2.IMWRITE_JPEG_QUALITY, quality]):
            raise SystemExit(f"{out / name}: cannot write the image")
        new_boxes[name] = {ident: t.box(box) for ident, box in boxes[frame].items()}
        new_truth["centres"][name] = [round(v, 2) for v in t.point(*centre)]
        new_truth["labels"][name] = {
            ident: {"bearing_deg": t.bearing(label["bearing_deg"]),
                    "extent_deg": label.get("extent_deg", 0.0),
                    **({"radius_px": [round(r * s, 1) for r in label["radius_px"]]}
                       if "radius_px" in label else {})}
            for ident, label in truth["labels"].get(frame, {}).items()}
        new_truth["negatives"][name] = [{"kind": n["kind"], "box": t.box(n["box"])}
                                        for n in truth.get("negatives", {}).get(frame, [])]
    new_truth["centre"] = new_truth["centres"][Path(frames[0]).stem + ".jpg"]
    (out / "boxes.json").write_text(json.dumps(new_boxes, indent=1) + "\n")
    (out / "truth.json").write_text(json.dumps(new_truth, indent=1) + "\n")
    if (source / "NOTICE.md").is_file():
        shutil.copyfile(source / "NOTICE.md", out / "NOTICE.md")
    return new_truth


def main(argv: list[str] | None = None) -> int:
    """Run the tool; 0 on success."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="a labelled group (boxes.json, truth.json)")
    parser.add_argument("out", type=Path, help="directory to write the new group into")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--height", type=int, help="resample every frame to this height (px)")
    size.add_argument("--scale", type=float, help="resample every frame by this factor")
    parser.add_argument("--pad", default="0,0", help="black columns,rows added each side")
    parser.add_argument("--mirror", action="store_true", help="flip the frames left-right")
    parser.add_argument("--jpeg-quality", type=int, default=95, help="JPEG quality 1-100")
    args = parser.parse_args(argv)
    try:
        pad_x, pad_y = (int(v) for v in args.pad.split(","))
    except ValueError:
        parser.error(f"--pad {args.pad!r}: expected X,Y")
    if (args.scale is not None and args.scale <= 0) or (args.height is not None
                                                         and args.height < 16):
        parser.error("--scale must be positive, --height at least 16")
    if min(pad_x, pad_y) < 0 or not 1 <= args.jpeg_quality <= 100:
        parser.error("--pad must be non-negative, --jpeg-quality in 1-100")
    transform_group(args.source, args.out, args.height, args.scale, (pad_x, pad_y),
                    args.mirror, args.jpeg_quality)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
