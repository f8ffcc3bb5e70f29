"""Paired A/B of two train_step builds (issue 16): two `train_step --serve` processes, one
step (or grid sample, or self-supervised step) of each in turn, the order alternating; prints the
medians and the median of the per-pair ratios A/B, steadier on shared cores than two runs
against torch.

usage: python3 bench/ab_serve.py A B N [step|grid|ssl] [BATCH]
"""
import json, os, subprocess, sys, statistics
a, b, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
cmd = sys.argv[4] if len(sys.argv) > 4 else "step"
batch = sys.argv[5] if len(sys.argv) > 5 else "4"
env = dict(os.environ, RAYON_NUM_THREADS="2")
def spawn(binary):
    args = [binary, "--serve", "--warmup", "2", "--grid-iters", "0", "--batch", batch]
    if cmd == "ssl":
        args += ["--ssl-steps", "1"]
    p = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, text=True)
    json.loads(p.stdout.readline())
    return p
procs = [spawn(a), spawn(b)]
key = "grid_sample_ms" if cmd == "grid" else "step_ms"
times = [[], []]
for i in range(n):
    order = (0, 1) if i % 2 == 0 else (1, 0)
    for k in order:
        procs[k].stdin.write(cmd + "\n"); procs[k].stdin.flush()
        r = json.loads(procs[k].stdout.readline())
        times[k].append(r[key])
for p in procs:
    p.stdin.write("quit\n"); p.stdin.flush(); p.wait()
ratios = [x / y for x, y in zip(times[0], times[1])]
print(json.dumps({"cmd": cmd, "batch": batch, "n": n, "A_median": statistics.median(times[0]),
                  "B_median": statistics.median(times[1]), "paired_median_A_over_B": statistics.median(ratios)}))
