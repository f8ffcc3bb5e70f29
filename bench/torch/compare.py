"""svdist-trainer's supervised step (burn, flex CPU backend) beside the PyTorch reference of the
same network and step (bench/torch/svdistnet.py): same batch, resolution and thread count; and
grid_sample_2d forward + backward in both. Writes bench/results/trainer.json.

The machine this was written on is shared with training jobs, so the two are interleaved one
step at a time: burn runs as `train_step --serve` in a child process that answers a `step` or
`grid` line with one JSON line, PyTorch runs here, and the order within each pair alternates.
Machine noise then hits both alike, and the ratio of the two medians is the number to read.

Run from the repository root: `python3 bench/torch/compare.py` (options: --help).
"""

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))


def med(rows, key):
    return statistics.median(r[key] for r in rows)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--steps", type=int, default=12, help="measured steps per framework (interleaved)")
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--grid-iters", type=int, default=20)
    p.add_argument("--ssl-steps", type=int, default=8,
                   help="measured self-supervised steps per framework (view synthesis of two sources, the losses)")
    p.add_argument("--burn-binary", default=None,
                   help="a prebuilt train_step to run instead of building this tree's (e.g. an older build; "
                        "one without the `ssl` command needs --ssl-steps 0)")
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--width", type=int, default=256)
    p.add_argument("--height", type=int, default=192)
    p.add_argument("--base-channels", type=int, default=16)
    p.add_argument("--blocks", default="1,1,1,1")
    p.add_argument("--device", default="cpu", help="train_step's --device: cpu, or wgpu / cuda with --features")
    p.add_argument("--features", default="", help="cargo features for svdist-bench, e.g. cuda")
    p.add_argument("--torch-device", default="cpu", help="cpu or cuda")
    p.add_argument("--omp-spin", action="store_true",
                   help="leave OpenMP's default (spinning) wait policy to torch; by default OMP_WAIT_POLICY=PASSIVE")
    p.add_argument("--out", default="bench/results/trainer.json")
    args = p.parse_args()
    if not args.omp_spin:
        # On cores shared with other jobs, OpenMP threads that spin at barriers while their peer
        # is preempted made torch's two-thread step 5x slower than its one-thread step; rayon
        # (burn) parks idle workers. Must be set before torch is imported.
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

    env = dict(os.environ)
    # burn-flex computes on rayon's global pool (gemm's Parallelism::Rayon(0) uses the same pool),
    # which RAYON_NUM_THREADS sizes; torch.set_num_threads below for the reference.
    env["RAYON_NUM_THREADS"] = str(args.threads)
    build = ["cargo", "build", "--release", "-q", "-p", "svdist-bench", "--bin", "train_step"]
    if args.features:
        build += ["--features", args.features]
    binary = args.burn_binary
    if binary is None:
        subprocess.run(build, cwd=ROOT, env=env, check=True)
        binary = ROOT / "target/release/train_step"
    burn = subprocess.Popen(
        [str(binary), "--serve", "--warmup", str(args.warmup),
         "--grid-iters", str(args.grid_iters), "--batch", str(args.batch), "--size", f"{args.width}x{args.height}",
         "--base-channels", str(args.base_channels), "--blocks", args.blocks, "--device", args.device],
        cwd=ROOT, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(command):
        burn.stdin.write(command + "\n")
        burn.stdin.flush()
        return json.loads(burn.stdout.readline())

    import svdistnet  # noqa: E402 (after the path is set)
    import torch

    targs = svdistnet.parser().parse_args(
        ["--threads", str(args.threads), "--warmup", str(args.warmup), "--grid-iters", str(args.grid_iters),
         "--batch", str(args.batch), "--width", str(args.width), "--height", str(args.height),
         "--base-channels", str(args.base_channels), "--blocks", args.blocks, "--device", args.torch_device])
    header = json.loads(burn.stdout.readline())  # burn's warm-up is done
    tb = svdistnet.setup(targs)
    jobs = [("step", args.steps, ask, tb.step), ("grid", args.grid_iters, ask, tb.grid_sample)]
    if args.ssl_steps > 0:
        ts = svdistnet.SelfSupervised(tb.net, header["lens"], args.batch, svdistnet.DEVICE)
        for _ in range(args.warmup):
            ts.step()
        jobs.append(("ssl", args.ssl_steps, ask, ts.step))

    runs = {name: {kind: [] for kind, *_ in jobs} for name in ("burn", "torch")}
    for kind, n, burn_fn, torch_fn in jobs:
        for i in range(n):
            pair = [("burn", lambda: burn_fn(kind)), ("torch", torch_fn)]
            for name, fn in pair if i % 2 == 0 else pair[::-1]:
                runs[name][kind].append(fn())
            if kind in ("step", "ssl"):
                b, t = runs["burn"][kind][-1], runs["torch"][kind][-1]
                print(f"{kind} {i + 1}/{n}: burn {b['step_ms']:.0f} ms, torch {t['step_ms']:.0f} ms", flush=True)
    burn.stdin.write("quit\n")
    burn.stdin.close()
    burn.wait()

    def summary(name, framework, params):
        s, g = runs[name]["step"], runs[name]["grid"]
        out = {"framework": framework, "params": params}
        for key in ("step_ms", "forward_ms", "backward_ms", "optimizer_ms", "cpu_ms"):
            out[key] = med(s, key)
        # --grid-iters 0 measures no grid sampling: the keys are then None, not a crash.
        out["grid_sample_ms"] = med(g, "grid_sample_ms") if g else None
        out["grid_sample_cpu_ms"] = med(g, "cpu_ms") if g else None
        out["step_ms_all"] = [r["step_ms"] for r in s]
        out["loss_first_last"] = [s[0]["loss"], s[-1]["loss"]]
        if runs[name].get("ssl"):
            ssl = runs[name]["ssl"]
            for key in ("step_ms", "forward_ms", "backward_ms", "optimizer_ms", "cpu_ms"):
                out["ssl_" + key] = med(ssl, key)
            out["ssl_step_ms_all"] = [r["step_ms"] for r in ssl]
            out["ssl_loss_first_last"] = [ssl[0]["loss"], ssl[-1]["loss"]]
        return out

    b = summary("burn", header["framework"], header["params"])
    b["rayon_threads"] = header["rayon_threads"]
    t = summary("torch", f"torch {torch.__version__}", tb.params)
    t["threads"] = torch.get_num_threads()
    t["params_with_bn_running_stats"] = tb.params + tb.running
    # Paired ratios: step i of burn over the step of torch run right beside it.
    paired = [x["step_ms"] / y["step_ms"] for x, y in zip(runs["burn"]["step"], runs["torch"]["step"])]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    report = {
        "date": datetime.date.today().isoformat(),
        "commit": commit,
        "machine": f"{os.cpu_count()} shared cores, also running training jobs",
        "load_average_at_end": os.getloadavg(),
        "threads": args.threads,
        "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY"),
        "batch": args.batch, "width": args.width, "height": args.height,
        "base_channels": args.base_channels, "blocks": args.blocks,
        "steps": args.steps, "warmup": args.warmup, "grid_iters": args.grid_iters,
        "note": "medians of single steps interleaved burn/torch (order alternating) after a warm-up; cpu_ms is "
                "process CPU time (all threads); the machine is shared, so read the ratios, not absolute times",
        "step_ratio_burn_over_torch": b["step_ms"] / t["step_ms"],
        "step_ratio_paired_median": statistics.median(paired),
        "step_ratio_of_minima": min(b["step_ms_all"]) / min(t["step_ms_all"]),
        "step_cpu_ratio": b["cpu_ms"] / t["cpu_ms"],
        "forward_ratio": b["forward_ms"] / t["forward_ms"],
        "backward_ratio": b["backward_ms"] / t["backward_ms"],
        "optimizer_ratio": b["optimizer_ms"] / t["optimizer_ms"],
        "grid_sample_ratio_burn_over_torch": b["grid_sample_ms"] / t["grid_sample_ms"] if b["grid_sample_ms"] else None,
        "grid_sample_cpu_ratio": b["grid_sample_cpu_ms"] / t["grid_sample_cpu_ms"] if b["grid_sample_ms"] else None,
        "ssl_step_ratio_burn_over_torch": b["ssl_step_ms"] / t["ssl_step_ms"] if "ssl_step_ms" in b else None,
        "ssl_step_ratio_paired_median": statistics.median(
            x["step_ms"] / y["step_ms"] for x, y in zip(runs["burn"].get("ssl", []), runs["torch"].get("ssl", []))
        ) if runs["burn"].get("ssl") else None,
        "ssl_forward_ratio": b["ssl_forward_ms"] / t["ssl_forward_ms"] if "ssl_step_ms" in b else None,
        "ssl_backward_ratio": b["ssl_backward_ms"] / t["ssl_backward_ms"] if "ssl_step_ms" in b else None,
        "burn_binary": str(args.burn_binary) if args.burn_binary else None,
        "burn": b,
        "torch": t,
    }
    out = ROOT / args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps({k: v for k, v in report.items() if k not in ("burn", "torch")}, indent=2))
    for name in ("burn", "torch"):
        x = report[name]
        print(f"{name:5s} {x['framework']}: params {x['params']}, step {x['step_ms']:.0f} ms "
              f"(forward {x['forward_ms']:.0f}, backward {x['backward_ms']:.0f}, optimizer {x['optimizer_ms']:.1f}; "
              f"CPU {x['cpu_ms']:.0f} ms)"
              + (f", grid sample fwd+bwd {x['grid_sample_ms']:.1f} ms" if x["grid_sample_ms"] else "")
              + (f", self-supervised step {x['ssl_step_ms']:.0f} ms (forward {x['ssl_forward_ms']:.0f}, "
                 f"backward {x['ssl_backward_ms']:.0f})" if "ssl_step_ms" in x else ""))
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
