r"""Score the tracker on labelled real ring frames: calibrate on each, track the others.

    python docs/results/camera/evaluate_real_frames.py test/data/real/omicron \
        --out docs/results/camera

For every frame F of the data set (``boxes.json``, ``truth.json``; see its NOTICE.md):
``calibrate F --camera catadioptric --center auto --radii auto --region ID:box ...``
(the boxes of F only, nothing else set), then ``track`` the other frames with
``--independent`` (configs in a temporary directory).  A report is *right* within
2 deg of the hand label, *wrong* otherwise (another object); a report of an object
not in the frame is a *ghost*; a labelled object not reported is *missed*.
Confidence is scored by the area under the ROC curve of right against wrong-or-ghost
reports, and of right against reports of another object (ghosts, or over 10 deg
off); given too are the ``min_confidence`` keeping the most right reports (a bad one
counted twice) and the least ones dropping every bad report, and every report of
another object.  Writes ``real_frames.json`` and ``real_frames.md``.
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

from anglenav_ros.cli import calibrate, track

RIGHT_DEG = 2.0
OTHER_OBJECT_DEG = 10.0  # a wrong report this far off is another object


def _auc(right: list[float], wrong: list[float]) -> float | None:
    if not right or not wrong:
        return None
    wins = sum((r > w) + 0.5 * (r == w) for r in right for w in wrong)
    return wins / (len(right) * len(wrong))


def _quiet(function, args: list[str]) -> tuple[int, str]:  # type: ignore[no-untyped-def]
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = function(args)
    return code, out.getvalue()


def main(argv: list[str] | None = None) -> int:
    """Run the evaluation; writes the results and prints the summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("data", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    boxes = json.loads((args.data / "boxes.json").read_text())
    truth = json.loads((args.data / "truth.json").read_text())
    labels, centre = truth["labels"], truth["centre"]
    frames = sorted(k for k in boxes if k.endswith(".jpg"))
    args.out.mkdir(parents=True, exist_ok=True)
    folds, reports = [], []
    work = Path(tempfile.mkdtemp(prefix="real_frames_"))
    for cal in frames:
        config = work / f"tracker_{Path(cal).stem}.yaml"
        command = [str(args.data / cal), "--camera", "catadioptric", "--center", "auto",
                   "--radii", "auto", "--out", str(config)]
        for ident, box in boxes[cal].items():
            command += ["--region", f"{ident}:" + ",".join(map(str, box))]
        code, text = _quiet(calibrate.main, command)
        if code != 0:
            raise SystemExit(f"calibrate failed on {cal}")
        found = json.loads(text)
        fold = {"calibration_frame": cal, "centre": found["camera"].get("centre"),
                "centre_error_px": round(math.hypot(found["camera"]["centre"]["cx"] - centre[0],
                                                    found["camera"]["centre"]["cy"] - centre[1]),
                                         2),
                "mirror_rim": found["camera"].get("mirror_rim"),
                "image_share": found["image_share"], "reports": []}
        others = [f for f in frames if f != cal]
        code, text = _quiet(track.main, [*(str(args.data / f) for f in others), "--config",
                                         str(config), "--out", "-", "--independent",
                                         "--quiet"])
        for frame, entry in zip(others, json.loads(text)):
            for ident in boxes[cal]:
                got = entry.get("landmarks", {}).get(ident)
                want = labels[frame].get(ident)
                row = {"frame": frame, "id": ident, "kind": "goal" if ident != "O" else "ball"}
                if got is None:
                    if want is None:
                        continue
                    row["result"] = "missed"
                else:
                    bearing = math.degrees(got["bearing"])
                    row.update(bearing_deg=round(bearing, 2), confidence=got["confidence"])
                    if want is None:
                        row["result"] = "ghost"
                    else:
                        err = math.remainder(bearing - want["bearing_deg"], 360.0)
                        row["error_deg"] = round(err, 2)
                        row["result"] = "right" if abs(err) <= RIGHT_DEG else "wrong"
                fold["reports"].append(row)
                reports.append(row)
        folds.append(fold)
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
    summary = {
        "reports": len(reports),
        "right": sum(r["result"] == "right" for r in reports),
        "wrong": sum(r["result"] == "wrong" for r in reports),
        "ghost": sum(r["result"] == "ghost" for r in reports),
        "missed": sum(r["result"] == "missed" for r in reports),
        "goals_labelled": sum(r["result"] != "ghost" for r in goals),
        "goals_right": sum(r["result"] == "right" for r in goals),
        "median_error_deg_right_or_wrong": round(statistics.median(
            abs(r["error_deg"]) for r in reports if "error_deg" in r), 3),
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
    (args.out / "real_frames.json").write_text(
        json.dumps({"summary": summary, "folds": folds}, indent=1) + "\n", encoding="utf-8")
    lines = ["# Tracker on real ring frames (calibrate on one, track the others)", "",
             "Made by `python docs/results/camera/evaluate_real_frames.py "
             "test/data/real/omicron --out docs/results/camera`.", "",
             "| calibration frame | centre error (px) | right | wrong | ghost | missed |",
             "|---|---|---|---|---|---|"]
    for fold in folds:
        rs = [r["result"] for r in fold["reports"]]
        lines.append(f"| {fold['calibration_frame']} | {fold['centre_error_px']} | "
                     f"{rs.count('right')} | {rs.count('wrong')} | {rs.count('ghost')} | "
                     f"{rs.count('missed')} |")
    lines += ["", "| figure | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in summary.items()]
    lines += ["", "Every report (frame, id, bearing, error, confidence):", ""]
    for fold in folds:
        lines.append(f"- calibrated on {fold['calibration_frame']}:")
        for r in fold["reports"]:
            lines.append(f"  - {r['frame']} {r['id']}: {r['result']}"
                         + (f", {r['bearing_deg']} deg" if "bearing_deg" in r else "")
                         + (f", error {r['error_deg']} deg" if "error_deg" in r else "")
                         + (f", confidence {r['confidence']}" if "confidence" in r else ""))
    (args.out / "real_frames.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
