r"""Score the tracker on labelled real ring frames: calibrate on each, track the others.

    python docs/results/camera/evaluate_real_frames.py test/data/real/omicron [GROUP ...] \
        --out docs/results/camera

Each GROUP directory holds the frames of one camera with ``boxes.json`` and
``truth.json`` (see test/data/real/omicron/NOTICE.md; ``truth.json`` may give
``centres`` per frame, overriding ``centre``, and ``negatives``: look-alike regions,
``{frame: [{"kind": ..., "box": [x0, y0, x1, y1]}]}``, where no report may land).
For every frame F of a group: ``calibrate F --camera catadioptric --center auto
--radii auto --region ID:box ...`` (the boxes of F only, nothing else set), then
``track`` the group's other frames with ``--independent`` (configs in a temporary
directory).  A report is *right* within 2 deg of the hand label, *wrong* otherwise; a
report of an object not in the frame is a *ghost*; a labelled object not reported is
*missed*; a report that is not right, outside the object's own labelled extent, and
whose bearing falls inside a negative box's span of bearings (seen from the labelled
centre) *lands on a negative*.  A wrong
report over 10 deg off, or a ghost, is *another object*.  Confidence is scored by the
area under the ROC curve of right against wrong-or-ghost reports, and of right against
other objects; given too are the ``min_confidence`` keeping the most right reports (a
bad one counted twice) and the least ones dropping every bad report, and every report
of another object.  ``centre_warnings`` counts the calibrations whose auto centre
``calibrate`` warned about (its two estimates apart).  Figures per group and over all
groups; writes ``real_frames.json`` and ``real_frames.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from anglenav_ros.cli import calibrate, track

RIGHT_DEG = 2.0
OTHER_OBJECT_DEG = 10.0  # a wrong report this far off is another object
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


def _auc(right: list[float], wrong: list[float]) -> float | None:
    if not right or not wrong:
        return None
    wins = sum((r > w) + 0.5 * (r == w) for r in right for w in wrong)
    return round(wins / (len(right) * len(wrong)), 4)


def _quiet(function, args: list[str]) -> tuple[int, str]:  # type: ignore[no-untyped-def]
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = function(args)
    return code, out.getvalue()


def box_bearing_span(box: list[int], centre: list[float]) -> tuple[float, float]:
    """(start, width) in deg, CCW as displayed, of a box's pixels seen from ``centre``."""
    x0, y0, x1, y1 = box
    v, u = np.mgrid[y0:y1, x0:x1]
    angles = np.degrees(np.arctan2(centre[1] - v, u - centre[0])).ravel()
    mid = math.degrees(math.atan2(np.sin(np.radians(angles)).mean(),
                                  np.cos(np.radians(angles)).mean()))
    rel = np.remainder(angles - mid + 180.0, 360.0) - 180.0
    return float(mid + rel.min()), float(rel.max() - rel.min())


def _in_span(bearing: float, span: tuple[float, float]) -> bool:
    return float(np.remainder(bearing - span[0], 360.0)) <= span[1]


def load_group(data: Path) -> dict[str, Any]:
    """A group's frames, boxes, labels, per-frame centres and negative spans."""
    boxes = json.loads((data / "boxes.json").read_text())
    truth = json.loads((data / "truth.json").read_text())
    frames = sorted(k for k in boxes if k.lower().endswith(IMAGE_SUFFIXES))
    centres = {f: truth.get("centres", {}).get(f, truth.get("centre")) for f in frames}
    missing = [f for f in frames if centres[f] is None]
    if missing:
        raise SystemExit(f"{data}: no labelled centre for {missing}")
    negatives = {f: [(n["kind"], box_bearing_span(n["box"], centres[f]))
                     for n in truth.get("negatives", {}).get(f, [])] for f in frames}
    return {"name": data.name, "path": data, "frames": frames, "boxes": boxes,
            "labels": truth["labels"], "centres": centres, "negatives": negatives}


def _score(group: dict[str, Any], cal: str, frame: str, ident: str,
           got: dict[str, Any] | None) -> dict[str, Any] | None:
    want = group["labels"].get(frame, {}).get(ident)
    row: dict[str, Any] = {"frame": frame, "id": ident,
                           "kind": "ball" if ident == "O" else "goal"}
    if got is None:
        if want is None:
            return None
        row["result"] = "missed"
        return row
    bearing = math.degrees(got["bearing"])
    row.update(bearing_deg=round(bearing, 2), confidence=got["confidence"])
    if want is None:
        row["result"] = "ghost"
    else:
        err = math.remainder(bearing - want["bearing_deg"], 360.0)
        row["error_deg"] = round(err, 2)
        row["result"] = "right" if abs(err) <= RIGHT_DEG else "wrong"
    own = None if want is None else (want["bearing_deg"] - want.get("extent_deg", 0.0) / 2,
                                     want.get("extent_deg", 0.0))
    if row["result"] != "right" and not (own is not None and _in_span(bearing, own)):
        hit = [kind for kind, span in group["negatives"][frame] if _in_span(bearing, span)]
        if hit:
            row["negative"] = hit[0]
    return row


def evaluate_group(group: dict[str, Any], work: Path) -> list[dict[str, Any]]:
    """Calibrate on each frame of ``group`` through the CLI, track the others; the folds."""
    folds = []
    data, frames, boxes = group["path"], group["frames"], group["boxes"]
    for cal in frames:
        config = work / f"tracker_{group['name']}_{Path(cal).stem}.yaml"
        command = [str(data / cal), "--camera", "catadioptric", "--center", "auto",
                   "--radii", "auto", "--out", str(config)]
        for ident, box in boxes[cal].items():
            command += ["--region", f"{ident}:" + ",".join(map(str, box))]
        code, text = _quiet(calibrate.main, command)
        fold: dict[str, Any] = {"group": group["name"], "calibration_frame": cal,
                                "reports": []}
        others = [f for f in frames if f != cal]
        if code != 0:
            fold["calibrate_failed"] = True
            for frame in others:
                for ident in boxes[cal]:
                    row = _score(group, cal, frame, ident, None)
                    if row is not None:
                        fold["reports"].append(row)
            folds.append(fold)
            continue
        found = json.loads(text)
        centre = group["centres"][cal]
        got_centre = found["camera"]["centre"]
        fold.update(centre=got_centre,
                    centre_error_px=round(math.hypot(got_centre["cx"] - centre[0],
                                                     got_centre["cy"] - centre[1]), 2),
                    radii=found["camera"].get("radii"),
                    calibration_landmarks=found["landmarks"],
                    image_share=found["image_share"])
        code, text = _quiet(track.main, [*(str(data / f) for f in others), "--config",
                                         str(config), "--out", "-", "--independent",
                                         "--quiet"])
        for frame, entry in zip(others, json.loads(text)):
            for ident in boxes[cal]:
                row = _score(group, cal, frame, ident,
                             entry.get("landmarks", {}).get(ident))
                if row is not None:
                    fold["reports"].append(row)
        folds.append(fold)
    return folds


def summarise(reports: list[dict[str, Any]], folds: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of a set of reports (one group's, or all)."""
    right = [r["confidence"] for r in reports if r["result"] == "right"]
    bad = [r["confidence"] for r in reports if r["result"] in ("wrong", "ghost")]
    other = [r["confidence"] for r in reports if r["result"] == "ghost"
             or (r["result"] == "wrong" and abs(r["error_deg"]) > OTHER_OBJECT_DEG)]
    thresholds = sorted({0.0, *right, *bad})

    def kept(t: float) -> tuple[int, int]:
        return sum(c >= t for c in right), sum(c >= t for c in bad)

    best = max(thresholds, key=lambda t: (kept(t)[0] - 2 * kept(t)[1], -t))
    clean = min((t for t in thresholds if kept(t)[1] == 0), default=None)
    no_other = min((t for t in sorted({0.0, *right, *other})
                    if not any(c >= t for c in other)), default=None)
    goals = [r for r in reports if r["kind"] == "goal"]
    balls = [r for r in reports if r["kind"] == "ball"]
    errors = [abs(r["error_deg"]) for r in reports if "error_deg" in r]
    goal_errors = [abs(r["error_deg"]) for r in goals if "error_deg" in r]
    centre_errors = [f["centre_error_px"] for f in folds if "centre_error_px" in f]
    return {
        "folds": len(folds),
        "calibrations_failed": sum(bool(f.get("calibrate_failed")) for f in folds),
        "centre_error_px_median": round(statistics.median(centre_errors), 2)
        if centre_errors else None,
        "centre_error_px_max": max(centre_errors, default=None),
        "centre_warnings": sum(f.get("centre", {}).get("check", {}).get("agrees") is False
                               for f in folds),
        "reports": len(reports),
        "right": sum(r["result"] == "right" for r in reports),
        "wrong": sum(r["result"] == "wrong" for r in reports),
        "ghost": sum(r["result"] == "ghost" for r in reports),
        "missed": sum(r["result"] == "missed" for r in reports),
        "other_objects": len(other),
        "on_negatives": sum("negative" in r for r in reports),
        "goals_labelled": sum(r["result"] != "ghost" for r in goals),
        "goals_right": sum(r["result"] == "right" for r in goals),
        "goals_wrong": sum(r["result"] == "wrong" for r in goals),
        "goals_missed": sum(r["result"] == "missed" for r in goals),
        "goal_ghosts": sum(r["result"] == "ghost" for r in goals),
        "balls_labelled": sum(r["result"] != "ghost" for r in balls),
        "balls_right": sum(r["result"] == "right" for r in balls),
        "ball_ghosts": sum(r["result"] == "ghost" for r in balls),
        "median_error_deg_goals": round(statistics.median(goal_errors), 3)
        if goal_errors else None,
        "median_error_deg_right_or_wrong": round(statistics.median(errors), 3)
        if errors else None,
        "confidence_auc": _auc(right, bad),
        "confidence_auc_against_other_objects": _auc(right, other),
        "suggested_min_confidence": round(best, 3),
        "right_kept_at_suggestion": kept(best)[0],
        "bad_kept_at_suggestion": kept(best)[1],
        "least_min_confidence_dropping_every_bad_report": clean,
        "right_kept_then": kept(clean)[0] if clean is not None else None,
        "least_min_confidence_dropping_every_other_object": no_other,
        "right_kept_without_other_objects": kept(no_other)[0] if no_other is not None
        else None,
    }


def _markdown(groups: list[dict[str, Any]], folds: list[dict[str, Any]],
              summaries: dict[str, dict[str, Any]], command: str) -> list[str]:
    lines = ["# Tracker on real ring frames (calibrate on one, track the others)", "",
             f"Made by `{command}`.", "",
             "Per calibration frame:", "",
             ("| group | calibration frame | centre error (px) | centre check apart (px) "
              "| right | wrong | ghost | missed | on negatives |"),
             "|---|---|---|---|---|---|---|---|---|"]
    for fold in folds:
        rs = [r["result"] for r in fold["reports"]]
        centre = "calibrate failed" if fold.get("calibrate_failed") \
            else fold["centre_error_px"]
        check = fold.get("centre", {}).get("check", {})
        apart = check.get("apart_px", "-") if check.get("agrees", True) \
            else f"{check['apart_px']} (warned)"
        lines.append(f"| {fold['group']} | {fold['calibration_frame']} | {centre} | {apart} | "
                     f"{rs.count('right')} | {rs.count('wrong')} | {rs.count('ghost')} | "
                     f"{rs.count('missed')} | {sum('negative' in r for r in fold['reports'])} |")
    names = [g["name"] for g in groups] + (["all"] if len(groups) > 1 else [])
    lines += ["", "| figure | " + " | ".join(names) + " |",
              "|---|" + "---|" * len(names)]
    for key in summaries[names[0]]:
        lines.append(f"| {key} | " + " | ".join(str(summaries[n][key]) for n in names) + " |")
    lines += ["", "Every report (frame, id, result, bearing, error, confidence):", ""]
    for fold in folds:
        lines.append(f"- {fold['group']}, calibrated on {fold['calibration_frame']}"
                     + (" (calibrate failed)" if fold.get("calibrate_failed") else "") + ":")
        for r in fold["reports"]:
            lines.append(f"  - {r['frame']} {r['id']}: {r['result']}"
                         + (f", {r['bearing_deg']} deg" if "bearing_deg" in r else "")
                         + (f", error {r['error_deg']} deg" if "error_deg" in r else "")
                         + (f", confidence {r['confidence']}" if "confidence" in r else "")
                         + (f", on a negative ({r['negative']})" if "negative" in r else ""))
    return lines


def _shown(path: Path) -> str:
    """``path`` as recorded: relative to the working directory when inside it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    """Run the evaluation; writes the results and prints the summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("data", type=Path, nargs="+", help="group directories")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--made-by", help="the command to record as having made the "
                        "results (default: this one, as given)")
    args = parser.parse_args(argv)
    groups = [load_group(d) for d in args.data]
    args.out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="real_frames_"))
    folds: list[dict[str, Any]] = []
    summaries = {}
    for group in groups:
        own = evaluate_group(group, work)
        folds += own
        summaries[group["name"]] = summarise([r for f in own for r in f["reports"]], own)
    if len(groups) > 1:
        summaries["all"] = summarise([r for f in folds for r in f["reports"]], folds)
    command = args.made_by or ("python docs/results/camera/evaluate_real_frames.py "
                               + " ".join(_shown(d) for d in args.data)
                               + f" --out {_shown(args.out)}")
    (args.out / "real_frames.json").write_text(
        json.dumps({"command": command, "summary": summaries, "folds": folds}, indent=1)
        + "\n", encoding="utf-8")
    (args.out / "real_frames.md").write_text(
        "\n".join(_markdown(groups, folds, summaries, command)) + "\n", encoding="utf-8")
    print(json.dumps(summaries, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
