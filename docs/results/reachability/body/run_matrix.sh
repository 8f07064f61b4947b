#!/usr/bin/env bash
# Body-mode reachability matrix (docs/design/body_reachability.md): hybrid law,
# robot radius 0.26 m, landmark radius 0.15 m, 50 x 50 goals over the 12 m x 8 m room,
# four triangles and the lab with a fourth landmark, one start in each region.
# Run from the repository root: bash docs/results/reachability/body/run_matrix.sh
# (then run_extra.sh, and check_maps.py for the figures that count).
set -euo pipefail
out=docs/results/reachability/body
run() {  # name landmarks start
  python -m anglenav_ros reachability --grid 50 --robot-radius 0.26 --landmark-radius 0.15 \
    --landmarks "$2" --start "$3" --out "$out/$1" --quiet
}
lab=4.5,5,7.5,5,6,3
obtuse=3,4,9,4,6,5.2
collinear=2,4,6,4.25,10,4
scalene=3,2,9,3,5,6.5
four=4.5,5,7.5,5,6,3,9,6.5
run lab_T "$lab" 6,4.2;          run lab_circle "$lab" 6,5.9
run lab_H "$lab" 1,7;            run lab_rest "$lab" 2,2
run obtuse_T "$obtuse" 6,4.4;    run obtuse_circle "$obtuse" 6,2
run obtuse_H "$obtuse" 6,7.5;    run obtuse_rest "$obtuse" 0.5,0.5
run collinear_T "$collinear" 5,4.1;      run collinear_circle "$collinear" 6,2
run collinear_H "$collinear" 6,7;        run collinear_rest "$collinear" 1,4.25
run scalene_T "$scalene" 5.67,3.83;      run scalene_circle "$scalene" 7.5,1.5
run scalene_H "$scalene" 4.5,7.8;        run scalene_rest "$scalene" 11,7.5
run four_T "$four" 6,4.2;        run four_circle "$four" 6,5.9
run four_H "$four" 1,7;          run four_rest "$four" 2,2
