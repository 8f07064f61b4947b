"""Turn hand entries for real catadioptric frames into bearing labels.

Each group directory under ``test/data/real/`` holds a ``hand_entry.json`` written by
a person looking at zoomed crops of the frames: the mirror centre read off the lens
reflection, a box around each object and a colour threshold (HSV range) chosen per
object and frame.  This script applies those entries and writes the group's
``boxes.json`` and ``truth.json`` (the schema of ``test/data/real/omicron/``) and a
small ``labels_overlay.png`` for review.  It does not use the package's tracker.

Bearing convention: ``atan2(cy - v, u - cx)`` in degrees (counter-clockwise as
displayed, 0 = image right).  A goal's bearing is the midpoint of its angular extent,
the ball's is the bearing of its pixel centroid.

Usage, from the repository root::

    python test/data/real/label_frames.py test/data/real/<group> [--check OUT_DIR]

``--check`` also writes, per object, the zoomed box with its mask overlaid, to check
by eye that the threshold covers the object and nothing else.

hand_entry.json::

    {
      "centre": [cx, cy],
      "centres": {"<frame>": [cx, cy]},          # optional per-frame override
      "frames": {
        "<frame>": {
          "objects": {
            "<id>": {
              "box": [x0, y0, x1, y1],            # x1, y1 exclusive
              "hsv_lo": [h, s, v], "hsv_hi": [h, s, v],   # OpenCV HSV, h in 0..179;
                                                  # h_lo > h_hi wraps through red
              "exclude": [[x0, y0, x1, y1]],      # optional, removed from the mask
              "largest_component": true           # optional, default false
            }
          },
          "negatives": [{"kind": "skin", "box": [x0, y0, x1, y1]}]   # optional
        }
      },
      "notes": {...}                               # free text, copied nowhere
    }
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

BALL_IDS = frozenset({"O"})
CONVENTION = "bearing = atan2(cy - v, u - cx), degrees, CCW as displayed, 0 = image right"
BOXES_NOTE = (
    "hand-drawn boxes (x0,y0,x1,y1, x1/y1 exclusive) around each object, read off the "
    "images by eye; Y = yellow goal, B = blue goal, O = orange ball; absent objects omitted"
)
OVERLAY_TILE_WIDTH = 520
OVERLAY_MAX_BYTES = 300_000
POSTERISE_STEP = 16
ID_COLOURS_BGR = {"Y": (0, 220, 255), "B": (255, 120, 0), "O": (0, 100, 255)}


@dataclass(frozen=True)
class ObjectLabel:
    """Measured label of one object in one frame."""

    bearing_deg: float
    pixel_mean_bearing_deg: float
    extent_deg: float
    radius_px: tuple[float, float, float]
    pixels: int
    box: tuple[int, int, int, int]

    def as_json(self) -> dict[str, Any]:
        """The truth.json entry of this label."""
        return {
            "bearing_deg": round(self.bearing_deg, 2),
            "pixel_mean_bearing_deg": round(self.pixel_mean_bearing_deg, 2),
            "extent_deg": round(self.extent_deg, 2),
            "radius_px": [round(r, 1) for r in self.radius_px],
            "pixels": self.pixels,
            "box": list(self.box),
        }


def wrap_deg(angle: float) -> float:
    """Wrap an angle in degrees to [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


def angular_span(bearings_deg: np.ndarray) -> tuple[float, float]:
    """Smallest arc holding all bearings: (start, width) in degrees.

    The arc is the complement of the largest gap between circularly sorted bearings,
    so it is correct across the +-180 wrap.
    """
    ordered = np.sort(np.mod(bearings_deg, 360.0))
    gaps = np.diff(np.concatenate([ordered, ordered[:1] + 360.0]))
    widest = int(np.argmax(gaps))
    start = ordered[(widest + 1) % ordered.size]
    return float(start), float(360.0 - gaps[widest])


def circular_mean_deg(bearings_deg: np.ndarray) -> float:
    """Circular mean of bearings in degrees."""
    rad = np.radians(bearings_deg)
    return math.degrees(math.atan2(float(np.sin(rad).mean()), float(np.cos(rad).mean())))


def object_mask(image_bgr: np.ndarray, entry: dict[str, Any]) -> np.ndarray:
    """Boolean mask (box-sized) of the object's pixels per its hand entry."""
    x0, y0, x1, y1 = entry["box"]
    hsv = cv2.cvtColor(image_bgr[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
    lo = np.array(entry["hsv_lo"], dtype=np.uint8)
    hi = np.array(entry["hsv_hi"], dtype=np.uint8)
    if lo[0] <= hi[0]:
        mask = cv2.inRange(hsv, lo, hi) > 0
    else:  # hue range wraps through 0 (red)
        upper = cv2.inRange(hsv, lo, np.array([179, hi[1], hi[2]], dtype=np.uint8))
        lower = cv2.inRange(hsv, np.array([0, lo[1], lo[2]], dtype=np.uint8), hi)
        mask = (upper > 0) | (lower > 0)
    for ex0, ey0, ex1, ey1 in entry.get("exclude", []):
        mask[max(ey0 - y0, 0):max(ey1 - y0, 0), max(ex0 - x0, 0):max(ex1 - x0, 0)] = False
    if entry.get("largest_component", False) and mask.any():
        count, comp, stats, _ = cv2.connectedComponentsWithStats(
            mask.astype(np.uint8), connectivity=8)
        biggest = 1 + int(np.argmax(stats[1:count, cv2.CC_STAT_AREA]))
        mask = comp == biggest
    return mask


def measure(mask: np.ndarray, box: tuple[int, int, int, int],
            centre: tuple[float, float], is_ball: bool) -> ObjectLabel:
    """Bearing, extent and radii of the masked pixels about the mirror centre."""
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        raise ValueError(f"empty mask in box {box}")
    u = cols + box[0]
    v = rows + box[1]
    du = u - centre[0]
    dv = centre[1] - v
    bearings = np.degrees(np.arctan2(dv, du))
    radii = np.hypot(du, dv)
    start, width = angular_span(bearings)
    if is_ball:
        bearing = math.degrees(math.atan2(float(dv.mean()), float(du.mean())))
    else:
        bearing = wrap_deg(start + width / 2.0)
    return ObjectLabel(
        bearing_deg=bearing,
        pixel_mean_bearing_deg=circular_mean_deg(bearings),
        extent_deg=width,
        radius_px=(float(radii.min()), float(np.median(radii)), float(radii.max())),
        pixels=int(rows.size),
        box=box,
    )


def frame_centre(hand: dict[str, Any], frame: str) -> tuple[float, float]:
    """The frame's mirror centre: its per-frame override, else the group's."""
    cx, cy = hand.get("centres", {}).get(frame, hand["centre"])
    return float(cx), float(cy)


def write_check_crop(path: Path, image_bgr: np.ndarray, box: tuple[int, int, int, int],
                     mask: np.ndarray, scale: int = 3) -> None:
    """Save the box zoomed, left plain, right with the mask tinted magenta."""
    x0, y0, x1, y1 = box
    crop = image_bgr[y0:y1, x0:x1].copy()
    tinted = crop.copy()
    tinted[mask] = (0.45 * tinted[mask] + 0.55 * np.array([255, 0, 255])).astype(np.uint8)
    pair = np.concatenate([crop, np.full((crop.shape[0], 4, 3), 255, np.uint8), tinted], 1)
    cv2.imwrite(str(path), cv2.resize(pair, None, fx=scale, fy=scale,
                                      interpolation=cv2.INTER_NEAREST))


def draw_tile(image_bgr: np.ndarray, frame: str, centre: tuple[float, float],
              labels: dict[str, ObjectLabel], negatives: list[dict[str, Any]]) -> np.ndarray:
    """One downscaled frame with centre cross, boxes, bearing rays and negatives."""
    scale = OVERLAY_TILE_WIDTH / image_bgr.shape[1]
    tile = cv2.resize(image_bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    tile = (tile // POSTERISE_STEP) * POSTERISE_STEP  # fewer levels: a much smaller PNG
    cx, cy = centre[0] * scale, centre[1] * scale
    ray = 0.7 * OVERLAY_TILE_WIDTH
    for neg in negatives:
        x0, y0, x1, y1 = (round(c * scale) for c in neg["box"])
        cv2.rectangle(tile, (x0, y0), (x1, y1), (160, 160, 160), 1)
        cv2.putText(tile, neg["kind"], (x0, max(y0 - 2, 8)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.3, (220, 220, 220), 1, cv2.LINE_AA)
    for obj_id, label in labels.items():
        colour = ID_COLOURS_BGR.get(obj_id, (255, 255, 255))
        x0, y0, x1, y1 = (round(c * scale) for c in label.box)
        cv2.rectangle(tile, (x0, y0), (x1, y1), colour, 1)
        rad = math.radians(label.bearing_deg)
        end = (round(cx + ray * math.cos(rad)), round(cy - ray * math.sin(rad)))
        cv2.line(tile, (round(cx), round(cy)), end, colour, 1, cv2.LINE_AA)
        text_at = (x0, min(y1 + 10, tile.shape[0] - 2))
        cv2.putText(tile, f"{obj_id} {label.bearing_deg:.1f}", text_at,
                    cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1, cv2.LINE_AA)
    cv2.drawMarker(tile, (round(cx), round(cy)), (255, 0, 255),
                   cv2.MARKER_CROSS, 12, 1)
    (text_w, text_h), _ = cv2.getTextSize(frame, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)
    cv2.rectangle(tile, (0, 0), (text_w + 8, text_h + 8), (0, 0, 0), -1)
    cv2.putText(tile, frame, (4, text_h + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                cv2.LINE_AA)
    return tile


def tile_overlay(tiles: list[np.ndarray], columns: int = 2) -> np.ndarray:
    """Tile equal-width images into a grid, padding with black."""
    height = max(t.shape[0] for t in tiles)
    padded = [np.pad(t, ((0, height - t.shape[0]), (0, 0), (0, 0))) for t in tiles]
    while len(padded) % columns:
        padded.append(np.zeros_like(padded[0]))
    rows = [np.concatenate(padded[i:i + columns], 1) for i in range(0, len(padded), columns)]
    return np.concatenate(rows, 0)


def write_overlay(path: Path, overlay: np.ndarray) -> None:
    """Save the overlay PNG, halving its size until it fits the size budget."""
    while True:
        ok, data = cv2.imencode(".png", overlay, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise RuntimeError("PNG encoding failed")
        if data.size <= OVERLAY_MAX_BYTES or overlay.shape[1] < 200:
            path.write_bytes(data.tobytes())
            return
        overlay = cv2.resize(overlay, None, fx=0.8, fy=0.8, interpolation=cv2.INTER_AREA)


def label_group(group: Path, check_dir: Path | None = None) -> dict[str, Any]:
    """Label every frame of a group; write boxes.json, truth.json, labels_overlay.png."""
    hand = json.loads((group / "hand_entry.json").read_text())
    boxes: dict[str, Any] = {"_note": BOXES_NOTE}
    labels: dict[str, Any] = {}
    negatives: dict[str, Any] = {}
    tiles = []
    for frame, entry in hand["frames"].items():
        image = cv2.imread(str(group / frame))
        if image is None:
            raise FileNotFoundError(group / frame)
        centre = frame_centre(hand, frame)
        frame_labels: dict[str, ObjectLabel] = {}
        for obj_id, obj in entry.get("objects", {}).items():
            bx0, by0, bx1, by1 = (int(c) for c in obj["box"])
            box = (bx0, by0, bx1, by1)
            mask = object_mask(image, obj)
            frame_labels[obj_id] = measure(mask, box, centre, obj_id in BALL_IDS)
            if check_dir is not None:
                write_check_crop(check_dir / f"{group.name}_{Path(frame).stem}_{obj_id}.png",
                                 image, box, mask)
        boxes[frame] = {k: list(v.box) for k, v in frame_labels.items()}
        labels[frame] = {k: v.as_json() for k, v in frame_labels.items()}
        if entry.get("negatives"):
            negatives[frame] = [{"kind": n["kind"], "box": list(n["box"])}
                                for n in entry["negatives"]]
        tiles.append(draw_tile(image, frame, centre, frame_labels, entry.get("negatives", [])))
    truth: dict[str, Any] = {"centre": [float(c) for c in hand["centre"]]}
    if hand.get("centres"):
        truth["centres"] = {k: [float(c) for c in v] for k, v in hand["centres"].items()}
    truth["convention"] = CONVENTION
    truth["labels"] = labels
    if negatives:
        truth["negatives"] = negatives
    (group / "boxes.json").write_text(json.dumps(boxes, indent=1) + "\n")
    (group / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    write_overlay(group / "labels_overlay.png", tile_overlay(tiles))
    return truth


def main() -> None:
    """Command-line entry: label the given group directories."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("groups", nargs="+", type=Path, help="group directories")
    parser.add_argument("--check", type=Path, default=None,
                        help="also write zoomed mask-overlay crops into this directory")
    args = parser.parse_args()
    if args.check is not None:
        args.check.mkdir(parents=True, exist_ok=True)
    for group in args.groups:
        truth = label_group(group, args.check)
        for frame, objects in truth["labels"].items():
            summary = ", ".join(f"{k} {v['bearing_deg']:.1f} ({v['pixels']} px)"
                                for k, v in objects.items())
            print(f"{group.name}/{frame}: {summary}")


if __name__ == "__main__":
    main()
