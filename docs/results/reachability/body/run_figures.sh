#!/usr/bin/env bash
# Body-mode figures of docs/design/body_reachability.md (lab, R = 0.26 m, r = 0.15 m):
# point map beside body map, paths of hard cases, goals on rings round the landmarks,
# and the body-mode benchmark.  Run from the repository root.
set -euo pipefail
body="--robot-radius 0.26 --landmark-radius 0.15"
python -m anglenav_ros reachability --grid 100 $body --compare-point \
  --near-landmarks 0.46,0.5,0.6,0.8,1.0 --paths lab --out docs/results/reachability/body_lab_E --quiet
python -m anglenav_ros reachability --grid 100 $body --start 1,7 --compare-point \
  --near-landmarks 0.46,0.5,0.6,0.8,1.0 \
  --paths "10,2;6,6.2;8.3,5.4;6,2.45;4.2,4.3;11,4.6" --out docs/results/reachability/body_lab_H --quiet
python -m anglenav_ros bench reachability --grid 200 $body \
  --json docs/results/reachability/bench_reachability_body.json
