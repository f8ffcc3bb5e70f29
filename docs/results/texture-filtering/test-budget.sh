#!/bin/bash
# Self-supervised learning on the default textures at the test suite's budget (issue 18, item 3):
# the tiny preset with the default preset's texture sizes (its train split: one sequence of three
# frames, 8 listed images), 200 steps at 128×96, batch 2, base width 8, a rate of 1e-3 without
# drop, the ground-truth poses; median-scaled Abs Rel on the train split. Each objective with seeds
# 0-2 where the table in docs/RESULTS.md has them. Resumable: rerun it after a kill.
#   docs/results/texture-filtering/test-budget.sh [WORK_DIR]
set -e
svdist="${SVDIST:-$PWD/target/release/svdist}"
out="$PWD/docs/results/texture-filtering/test-budget"
work="${1:-$PWD/experiments/texture-filtering-test-budget}"
mkdir -p "$work" "$out" && cd "$work"
export NODEVICE_SELECT=1
printf '[scene.parking-lot]\ntexture_size = 256\nground_texture_size = 512\n\n[scene.street]\ntexture_size = 256\nground_texture_size = 512\n' > deftex.toml
[ -f data/manifest.json ] || "$svdist" generate --preset tiny --config deftex.toml --out data --quiet
run() { # name steps c pyramid seed learn_c
  python3 - "$@" <<'PY'
import json, sys
name, steps, c, p, seed, learn = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), sys.argv[6] == "1"
ss = {"pose": "gt", "robust_scale": c, "pyramid": p}
if learn:
    ss["learn_robust_scale"] = True
cfg = {"model": {"base_channels": 8}, "mode": "self-supervised", "self_supervised": ss,
       "steps": steps, "batch_size": 2, "width": 128, "height": 96, "seed": seed,
       "learning_rate": 1e-3, "drop_at": 1.0, "checkpoint_every": steps, "log_every": 1}
json.dump(cfg, open(f"config_{name}.json", "w"), indent=2)
PY
  resume=(); [ -f run_$1/latest.json ] && resume=(--resume)
  "$svdist" train --data data --out run_$1 --config config_$1.json "${resume[@]}"
  "$svdist" eval --run run_$1 --data data --split train --median-scaling --out "$out/eval_$1.json"
}
for s in 0 1 2; do
  run base_s$s 200 0.1 1 $s 0
  run c0.03_p3_s$s 200 0.03 3 $s 0
  run c0.03_p3_400_s$s 400 0.03 3 $s 0
  run c0.03_p4_s$s 200 0.03 4 $s 0
  run c0.01_p3_s$s 200 0.01 3 $s 0
done
run c0.03_s0 200 0.03 1 0 0
run p3_s0 200 0.1 3 0 0
run learn0.1_s0 200 0.1 1 0 1
run learn0.1_p3_s0 200 0.1 3 0 1
run learn0.03_p3_s0 200 0.03 3 0 1
