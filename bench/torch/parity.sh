#!/usr/bin/env bash
# svdist's weights in PyTorch against burn: for several model configs, bench/src/bin/torch_parity.rs
# writes a perturbed network as the trainer saves it (model.safetensors with its metadata), an
# input and burn's output; bench/torch/load_svdist.py loads the file into svdistnet.py's network
# from the metadata alone and compares (fails above 1e-4). The first config is also exported to
# ONNX and run with onnxruntime where installed.
#
#   bench/torch/parity.sh            # needs: pip install torch safetensors numpy [onnx onnxscript onnxruntime]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${TORCH_PARITY:-target/release/torch_parity}
[ -x "$bin" ] || cargo build --release --workspace --bin torch_parity
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
configs=(
  "--size 128x96 --base-channels 16 --blocks 2,1,1,1 --camera-input ct"
  "--size 96x64 --base-channels 8 --blocks 1,2,1,3 --camera-input rays --semantic --seed 1"
  "--size 64x64 --base-channels 16 --blocks 1,1,1,1 --camera-input none --seed 2"
  "--size 256x192 --base-channels 16 --blocks 1,1,1,1 --camera-input ct --seed 3"
)
for i in "${!configs[@]}"; do
  # shellcheck disable=SC2086
  "$bin" --out "$out/$i" ${configs[$i]} >/dev/null
  onnx=()
  if [ "$i" = 0 ] && python3 -c "import onnxscript" 2>/dev/null; then onnx=(--onnx "$out/0/svdistnet.onnx"); fi
  python3 bench/torch/load_svdist.py "$out/$i" "${onnx[@]}" 2>/dev/null | python3 -c "
import json, sys
r = json.load(sys.stdin)
m = r['model_config']
line = (f\"{m['camera_input']:4} base {m['base_channels']:2} blocks {m['blocks']} semantic {str(m['semantic']):5} \"
        f\"{r['input']['width']}x{r['input']['height']}: max |torch - burn| {r['max_abs_diff_distance_m']:.2e} m\")
if 'max_abs_diff_semantic_logits' in r:
    line += f\", semantic logits {r['max_abs_diff_semantic_logits']:.2e}\"
if 'onnx' in r and 'max_abs_diff_distance_m' in r['onnx']:
    line += f\"; ONNX (onnxruntime {r['onnx']['onnxruntime']}) {r['onnx']['max_abs_diff_distance_m']:.2e} m\"
print(line, 'ok' if r['ok'] else 'FAILED')
sys.exit(0 if r['ok'] else 1)
"
done
