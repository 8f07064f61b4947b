#!/usr/bin/env bash
# Body-mode reachability on layouts the body mode was not worked on: three random
# triangles and one random five-landmark layout (numpy default_rng(16), landmarks drawn
# uniformly in [1.5, 10.5] x [1.5, 6.5] m, kept when every pair is at least 2 m apart and
# the first three's circumradius is under 6 m), one start in each region (of the grid
# points 0.25 m apart at least 1 m from every landmark and 0.3 m off the circle, the
# one farthest from the landmarks).  Then two more four-landmark layouts and a second
# five-landmark one, drawn after the triples' hand-over was written to check it on
# layouts it was not worked on (draw_layout.py with seeds 25, 26 and 27; it prints
# the landmarks and starts below).  Same settings as run_matrix.sh.
# Run from the repository root: bash docs/results/reachability/body/run_extra.sh
set -euo pipefail
out=docs/results/reachability/body
run() {  # name landmarks start
  python -m anglenav_ros reachability --grid 50 --robot-radius 0.26 --landmark-radius 0.15 \
    --landmarks "$2" --start "$3" --out "$out/$1" --quiet
}
rand1=6.6,3.65,2.35,3.24,7.09,1.61
rand2=2.9,4.96,10.13,6.42,7.47,2.32
rand3=7.79,4.66,7.34,1.53,10.01,3.44
five=4.7,4.09,9.9,1.79,7.19,3.76,7.91,6.2,1.72,5.72
run rand1_T "$rand1" 4.5,2.75;     run rand1_circle "$rand1" 4,0.25
run rand1_H "$rand1" 11.75,7.75;   run rand1_rest "$rand1" 11.75,4
run rand2_T "$rand2" 6.25,5.5;     run rand2_circle "$rand2" 6,7.75
run rand2_H "$rand2" 11,0.25;      run rand2_rest "$rand2" 0.25,0.25
run rand3_T "$rand3" 8.25,3;       run rand3_circle "$rand3" 9,2
run rand3_H "$rand3" 2.25,7.75;    run rand3_rest "$rand3" 0.25,7.75
run five_T "$five" 8.5,2.5;        run five_circle "$five" 0.25,0.25
run five_H "$five" 11.75,7.75;     run five_rest "$five" 0.25,2.25
fourb=1.77,4.66,8.36,4.42,4.97,5.80,4.16,2.43
fourc=7.06,4.05,3.79,4.07,9.02,1.51,3.46,6.33
fiveb=8.29,6.48,3.95,3.39,1.87,3.46,2.66,6.33,6.35,4.25
run fourb_T "$fourb" 6.5,4.5;       run fourb_circle "$fourb" 9.5,0.25
run fourb_H "$fourb" 10.25,7.75;    run fourb_rest "$fourb" 11.75,0.25
run fourc_T "$fourc" 5.5,3.25;      run fourc_circle "$fourc" 2.25,0.25
run fourc_H "$fourc" 11.75,7.75;    run fourc_rest "$fourc" 0.25,0.25
run fiveb_T "$fiveb" 4.75,4.75;     run fiveb_circle "$fiveb" 5.5,7.75
run fiveb_H "$fiveb" 11.75,0.25;    run fiveb_rest "$fiveb" 11.75,3.25
