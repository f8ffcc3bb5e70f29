#!/usr/bin/env bash
# Training throughput from disk against online (images rendered while training runs), at the
# lens-diversity `cpu` preset's shapes (128×96, batch 8, base 16), interleaved so that both see
# the same machine load. Prints images/s and the share of the wall time the step waited for its
# batch, per run, from each run's metrics.jsonl.
#
#   bench/online_vs_disk.sh experiments/lens-diversity/data/train-N064 [rounds] [steps]
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:?a dataset to train on from disk, e.g. experiments/lens-diversity/data/train-N064}
rounds=${2:-2}
steps=${3:-60}
bin=${SVDIST:-target/release/svdist}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
common=(--steps "$steps" --batch-size 8 --size 128x96 --base-channels 16)
for r in $(seq "$rounds"); do
  "$bin" train --data "$data" --out "$out/disk-$r" "${common[@]}" >/dev/null
  "$bin" train --online --world-preset tiny --pool 16 --renew-every 400 --out "$out/online-$r" "${common[@]}" >/dev/null
done
python3 - "$out" <<'PY'
import json, pathlib, statistics, sys
for run in sorted(pathlib.Path(sys.argv[1]).iterdir()):
    lines = [json.loads(l) for l in (run / "metrics.jsonl").read_text().splitlines()]
    ips = [l["images_per_s"] for l in lines]
    wait = [l["data_wait_share"] for l in lines]
    print(f"{run.name:10} images/s median {statistics.median(ips):6.2f} (windows {min(ips):.2f}–{max(ips):.2f})"
          f"  waiting for data {statistics.median(wait):.3f} of the wall time")
PY
