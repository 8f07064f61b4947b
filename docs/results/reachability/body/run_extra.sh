#!/usr/bin/env bash
# Body-mode reachability on layouts the body mode was not worked on: three random
# triangles and one random five-landmark layout (numpy default_rng(16), landmarks drawn
# uniformly in [1.5, 10.5] x [1.5, 6.5] m, kept when every pair is at least 2 m apart and
# the first three's circumradius is under 6 m), one start in each region (of the grid
# points 0.25 m apart at least 1 m from every landmark and 0.3 m off the circle, the
# one farthest from the landmarks).  Then two more four-landmark layouts and a second
# five-landmark one, drawn after the triples' hand-over was written to check it on
# layouts it was not worked on (draw_layout.py with seeds 25, 26 and 27; it prints
# the landmarks and starts below).  Last, a four-, a five- and a six-landmark layout
# drawn (seeds 28, 29, 30) after the triples' order and stall hand-over were written,
# to check those on layouts they were not worked on.  Same settings as run_matrix.sh.
# Run from the repository root: bash docs/results/reachability/body/run_extra.sh
set -euo pipefail
out=docs/results/reachability/body
run() {  # name landmarks start
  python -m anglenav_ros reachability --grid 50 --robot-radius 0.26 --landmark-radius 0.15 \
    --landmarks "$2" --start "$3" --out "$out/$1" --quiet
}
layout() {  # name landmarks start_T start_circle start_H start_rest
  local name=$1 landmarks=$2 region
  shift 2
  for region in T circle H rest; do
    run "${name}_$region" "$landmarks" "$1"
    shift
  done
}
layout rand1 6.6,3.65,2.35,3.24,7.09,1.61 4.5,2.75 4,0.25 11.75,7.75 11.75,4
layout rand2 2.9,4.96,10.13,6.42,7.47,2.32 6.25,5.5 6,7.75 11,0.25 0.25,0.25
layout rand3 7.79,4.66,7.34,1.53,10.01,3.44 8.25,3 9,2 2.25,7.75 0.25,7.75
layout five 4.7,4.09,9.9,1.79,7.19,3.76,7.91,6.2,1.72,5.72 8.5,2.5 0.25,0.25 11.75,7.75 0.25,2.25
layout fourb 1.77,4.66,8.36,4.42,4.97,5.80,4.16,2.43 6.5,4.5 9.5,0.25 10.25,7.75 11.75,0.25
layout fourc 7.06,4.05,3.79,4.07,9.02,1.51,3.46,6.33 5.5,3.25 2.25,0.25 11.75,7.75 0.25,0.25
layout fiveb 8.29,6.48,3.95,3.39,1.87,3.46,2.66,6.33,6.35,4.25 4.75,4.75 5.5,7.75 11.75,0.25 \
  11.75,3.25
layout fourd 6.61,1.51,9.10,3.75,6.04,5.01,3.76,3.84 7.25,3.5 5.75,3.25 0.25,7.75 0.25,0.25
layout fivec 3.98,5.87,2.25,4.86,10.41,3.06,3.45,3.09,7.73,6.48 6.25,4 7,0.25 0.25,7.75 \
  11.75,7.75
layout six 9.46,2.65,5.31,1.52,4.28,3.80,10.35,6.03,2.20,5.62,1.51,2.80 6.75,3.25 7,6 \
  0.25,7.75 6.25,7.75
