#!/usr/bin/env bash
# The labelled real frames written as other cameras would give them, then scored like
# the originals: each of the three cameras' groups at half size, 480 px high, padded
# (120 px left and right, 40 px top and bottom) and saved at JPEG quality 60, and
# mirrored.  The copies go to a temporary directory; the scores to
# docs/results/camera/other_cameras/ (real_frames.md lists every report).  About 1.5 min.
# Run from the repository root: bash docs/results/camera/run_other_cameras.sh
set -euo pipefail
here=docs/results/camera
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
groups=()
for group in omicron omicron_robot_b omicron_handheld; do
  src=test/data/real/$group
  python "$here/transform_group.py" "$src" "$work/half_$group" --scale 0.5 > /dev/null
  python "$here/transform_group.py" "$src" "$work/vga_$group" --height 480 > /dev/null
  python "$here/transform_group.py" "$src" "$work/padq_$group" --pad 120,40 \
    --jpeg-quality 60 > /dev/null
  python "$here/transform_group.py" "$src" "$work/mirror_$group" --mirror > /dev/null
  groups+=("$work/half_$group" "$work/vga_$group" "$work/padq_$group" "$work/mirror_$group")
done
mkdir -p "$here/other_cameras"
python "$here/evaluate_real_frames.py" "${groups[@]}" --out "$here/other_cameras" \
  --made-by "bash $here/run_other_cameras.sh" > /dev/null
# The temporary paths in the record are replaced by the group names.
sed -i "s#$work/##g" "$here/other_cameras/real_frames.md" "$here/other_cameras/real_frames.json"
python - "$here/other_cameras/real_frames.json" <<'PY'
import json, sys
summary = json.load(open(sys.argv[1]))["summary"]["all"]
print(f"goals within 2 deg {summary['goals_right']} of {summary['goals_labelled']}, "
      f"wrong {summary['goals_wrong']}, missed {summary['goals_missed']}, "
      f"centre warnings {summary['centre_warnings']}")
PY
