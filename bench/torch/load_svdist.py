"""svdist's weights in PyTorch, checked against burn: loads DIR/model.safetensors with
svdistnet.load_svdist (the network built from the file's metadata alone), runs it on
DIR/sample.safetensors's input and compares with burn's output there (both written by
`cargo run --release -p svdist-bench --bin torch_parity -- --out DIR`). Prints a JSON report and
exits 1 if the largest absolute difference exceeds --tolerance (default 1e-4: metres for the
distance, logits for the semantic head).

`--onnx FILE` also exports the loaded network to ONNX through svdistnet.export_onnx and, where
onnxruntime is installed, runs the ONNX file on the same input and compares it too.

Run: `python3 bench/torch/load_svdist.py DIR [--onnx DIR/svdistnet.onnx]` (bench/torch/parity.sh
runs both sides for several configs).
"""

import argparse
import contextlib
import json
import os
import sys

import torch
from safetensors.torch import load_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import svdistnet  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("--tolerance", type=float, default=1e-4)
    p.add_argument("--onnx", help="also export to this ONNX file (and check it with onnxruntime if installed)")
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)

    model, meta = svdistnet.load_svdist(os.path.join(args.dir, "model.safetensors"))
    sample = load_file(os.path.join(args.dir, "sample.safetensors"))
    image, ct = sample["image"], [sample[f"ct.{k}"] for k in range(5)]
    with torch.no_grad():
        distance, semantic = model.forward_all(image, ct)
    report = {
        "torch": torch.__version__,
        "model_config": meta["model_config"],
        "input": meta["input"],
        "shape": list(distance.shape),
        "params": svdistnet.num_params(model),
        "distance_range_m": [distance.min().item(), distance.max().item()],
        "max_abs_diff_distance_m": (distance - sample["distance"]).abs().max().item(),
        "max_rel_diff_distance": ((distance - sample["distance"]).abs() / sample["distance"]).max().item(),
    }
    worst = report["max_abs_diff_distance_m"]
    if "semantic" in sample:
        report["max_abs_diff_semantic_logits"] = (semantic - sample["semantic"]).abs().max().item()
        worst = max(worst, report["max_abs_diff_semantic_logits"])

    if args.onnx:
        h, w = image.shape[-2:]
        # The exporter reports its progress on stdout, which is this script's JSON.
        with contextlib.redirect_stdout(sys.stderr):
            svdistnet.export_onnx(model, args.onnx, w, h, batch=image.shape[0])
        report["onnx"] = {"file": args.onnx, "bytes": os.path.getsize(args.onnx)}
        try:
            import onnxruntime as ort
        except ImportError:
            report["onnx"]["onnxruntime"] = "not installed: not run"
        else:
            session = ort.InferenceSession(args.onnx, providers=["CPUExecutionProvider"])
            feeds = {"image": image.numpy(), **{f"ct{k}": ct[k].numpy() for k in range(5)}}
            (out,) = session.run(["distance"], feeds)
            diff = float(abs(torch.from_numpy(out) - sample["distance"]).max())
            report["onnx"]["onnxruntime"] = ort.__version__
            report["onnx"]["max_abs_diff_distance_m"] = diff
            worst = max(worst, diff)

    report["tolerance"] = args.tolerance
    report["ok"] = worst <= args.tolerance
    print(json.dumps(report, indent=2))
    sys.exit(0 if report["ok"] else 1)


if __name__ == "__main__":
    main()
