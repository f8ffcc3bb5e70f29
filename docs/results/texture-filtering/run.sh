#!/bin/bash
# Self-supervised learning on the default textures, rendered before (base: commit 2cd4286, point-
# sampled textures) and after texture filtering (new), as issue 18 measured it: the default preset,
# one sequence of three frames at 512×386 (8 train images), 300 steps of self-supervised training
# with the ground-truth poses at 256×192, batch 4, base width 16; Abs Rel on the train split,
# median-scaled and metric. Resumable: rerun it after a kill.
#   BASE_SVDIST=/path/to/svdist-2cd4286 docs/results/texture-filtering/run.sh [WORK_DIR]
set -e
svdist="${SVDIST:-$PWD/target/release/svdist}"
base="${BASE_SVDIST:?the svdist binary of commit 2cd4286}"
out="$PWD/docs/results/texture-filtering"
work="${1:-$PWD/experiments/texture-filtering}"
mkdir -p "$work" && cd "$work"
export NODEVICE_SELECT=1
# The objective of these runs: c = 0.1 on the image alone (the default when they were made).
echo '{"self_supervised": {"robust_scale": 0.1, "pyramid": 1}}' > objective_before.json
for b in new base; do
  bin="$base"; [ $b = new ] && bin="$svdist"
  [ -f data_$b/manifest.json ] || "$bin" generate --out data_$b --sequences 1 --frames 3 --resolution 512x386 --quiet
  resume=(); [ -f run_$b/latest.json ] && resume=(--resume)
  "$svdist" train --data data_$b --out run_$b --config objective_before.json --mode self-supervised --pose gt \
    --steps 300 --batch-size 4 --size 256x192 --base-channels 16 "${resume[@]}"
  "$svdist" eval --run run_$b --data data_$b --split train --median-scaling --out "$out/eval_$b.json"
  "$svdist" eval --run run_$b --data data_$b --split train --out "$out/eval_metric_$b.json"
done

# The objective on the filtered images: the robust loss's scale c and the photometric pyramid
# (self_supervised.robust_scale, .pyramid), each run from the new run's own config with one change.
variant() { # name, python expression editing the dict `c`
  python3 - "$1" "$2" <<'PY'
import json, sys
name, edit = sys.argv[1], sys.argv[2]
c = json.load(open("run_new/config.json"))["train"]
# run_new of the original runs was written before the pyramid key existed, and meant one level.
c["self_supervised"].setdefault("pyramid", 1)
exec(edit)
json.dump(c, open(f"config_{name}.json", "w"), indent=2)
PY
  resume=(); [ -f run_$1/latest.json ] && resume=(--resume)
  "$svdist" train --data data_new --out run_$1 --config config_$1.json "${resume[@]}"
  "$svdist" eval --run run_$1 --data data_new --split train --median-scaling --out "$out/eval_$1.json"
  "$svdist" eval --run run_$1 --data data_new --split train --out "$out/eval_metric_$1.json"
}
variant c0.3 'c["self_supervised"]["robust_scale"] = 0.3'
variant c0.03 'c["self_supervised"]["robust_scale"] = 0.03'
variant c0.01 'c["self_supervised"]["robust_scale"] = 0.01'
variant p3 'c["self_supervised"]["pyramid"] = 3'
variant c0.03_p3 'c["self_supervised"]["robust_scale"] = 0.03; c["self_supervised"]["pyramid"] = 3'
variant c0.03_p3_s1 'c["self_supervised"]["robust_scale"] = 0.03; c["self_supervised"]["pyramid"] = 3; c["seed"] = 1'

# Seeds: the objective before issue 18 and the two pyramid objectives, paired by seed.
variant new_s1 'c["seed"] = 1'
variant new_s2 'c["seed"] = 2'
variant c0.03_p3_s2 'c["self_supervised"]["robust_scale"] = 0.03; c["self_supervised"]["pyramid"] = 3; c["seed"] = 2'
variant c0.01_p3 'c["self_supervised"]["robust_scale"] = 0.01; c["self_supervised"]["pyramid"] = 3'
variant c0.01_p3_s1 'c["self_supervised"]["robust_scale"] = 0.01; c["self_supervised"]["pyramid"] = 3; c["seed"] = 1'
variant c0.01_p3_s2 'c["self_supervised"]["robust_scale"] = 0.01; c["self_supervised"]["pyramid"] = 3; c["seed"] = 2'
