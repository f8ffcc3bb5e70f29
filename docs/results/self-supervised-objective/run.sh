#!/bin/bash
# Issue 18, item 5: the self-supervised generalisation experiment (`cpu` preset, lens spread
# `woodscape`, one seed) with the objective of commit 71a2100 (c = 0.03, three pyramid levels),
# with the pose network and with the ground-truth poses, on one dataset. Resumable: rerun it after
# a kill. `--robust-scale 0.03` pins the objective these runs used; add `--seeds 3` for seeds 1, 2.
#   docs/results/self-supervised-objective/run.sh [WORK_DIR]
set -e
svdist="${SVDIST:-$PWD/target/release/svdist}"
work="${1:-$PWD/experiments}"
export NODEVICE_SELECT=1
common=(experiment generalisation --preset cpu --spread woodscape --mode self-supervised --robust-scale 0.03 --pyramid 3)
"$svdist" "${common[@]}" --pose net --out "$work/ss18-posenet"
"$svdist" "${common[@]}" --pose gt --out "$work/ss18-posegt" --data "$work/ss18-posenet/data-woodscape"
