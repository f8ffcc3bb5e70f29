"""PyTorch reference of svdist-trainer's distance network and supervised training step.

Layer for layer the network of trainer/src/{model,encoder,decoder}.rs with the default
ResNet-style encoder (no semantic decoder, no guidance): the same channel counts, kernel sizes,
strides, padding and bias flags, BatchNorm in training mode, nearest upsampling in the decoder,
the camera geometry tensor C_t (six channels) concatenated into the stem input, every stage input
and every skip, and D = 0.1 + 99.9·sigmoid(logit − 3) upsampled bilinearly (align_corners=True,
burn's InterpolateOptions default). The loss is trainer/src/losses/supervised.rs's L1 on log
distance over valid pixels; the optimiser burn's Adam defaults (β 0.9/0.999, ε 1e-5, no decay).

Run alone: `python3 bench/torch/svdistnet.py --threads 2` prints a JSON report like
`train_step`'s; bench/torch/compare.py runs both side by side.
"""

import argparse
import json
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

CT_CHANNELS = 6
MIN_DISTANCE = 0.1
MAX_DISTANCE = 100.0
LOGIT_OFFSET = -3.0


def widths(c):
    return [c, c, 2 * c, 4 * c, 8 * c]


class ConvBn(nn.Module):
    """conv (no bias, padding kernel // 2) → BatchNorm; the caller applies the non-linearity."""

    def __init__(self, cin, cout, kernel, stride):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, kernel, stride=stride, padding=kernel // 2, bias=False)
        self.bn = nn.BatchNorm2d(cout, eps=1e-5, momentum=0.1)

    def forward(self, x):
        return self.bn(self.conv(x))


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.first = ConvBn(cin, cout, 3, stride)
        self.second = ConvBn(cout, cout, 3, 1)
        self.shortcut = ConvBn(cin, cout, 1, stride) if (stride != 1 or cin != cout) else None

    def forward(self, x):
        y = self.second(F.relu(self.first(x)))
        skip = x if self.shortcut is None else self.shortcut(x)
        return F.relu(y + skip)


class Stage(nn.Module):
    def __init__(self, cin, cout, count):
        super().__init__()
        blocks = [BasicBlock(cin + CT_CHANNELS, cout, 2)]
        blocks += [BasicBlock(cout, cout, 1) for _ in range(1, max(count, 1))]
        self.blocks = nn.ModuleList(blocks)

    def forward(self, x, ct):
        x = torch.cat([x, ct], 1)
        for b in self.blocks:
            x = b(x)
        return x


class ResnetEncoder(nn.Module):
    def __init__(self, cin, base, blocks):
        super().__init__()
        w = widths(base)
        self.stem = ConvBn(cin + CT_CHANNELS, base, 3, 2)
        self.stages = nn.ModuleList([Stage(w[k], w[k + 1], blocks[k]) for k in range(4)])

    def forward(self, image, ct):
        stem = F.relu(self.stem(torch.cat([image, ct[0]], 1)))
        feats = [stem]
        x = stem
        for k, stage in enumerate(self.stages):
            x = stage(x, ct[k + 1])
            feats.append(x)
        return feats


def conv3(cin, cout):
    return nn.Conv2d(cin, cout, 3, padding=1, bias=True)


class UpBlock(nn.Module):
    def __init__(self, cin, skip, cout):
        super().__init__()
        self.up = conv3(cin, cout)
        self.fuse = conv3(cout + skip + CT_CHANNELS, cout)

    def forward(self, x, skip, ct):
        x = F.interpolate(x, size=skip.shape[-2:], mode="nearest")
        x = F.relu(self.up(x))
        return F.relu(self.fuse(torch.cat([x, skip, ct], 1)))


class Decoder(nn.Module):
    def __init__(self, base, outputs):
        super().__init__()
        w = widths(base)
        self.blocks = nn.ModuleList([UpBlock(w[4 - k], w[3 - k], w[3 - k]) for k in range(4)])
        self.head = conv3(base, outputs)

    def forward(self, feats, ct):
        stem, s1, s2, s3, s4 = feats
        x = s4
        for k, (block, skip) in enumerate(zip(self.blocks, [s3, s2, s1, stem])):
            x = block(x, skip, ct[4 - k])
        return self.head(x)


class DistanceNet(nn.Module):
    def __init__(self, base=16, blocks=(1, 1, 1, 1)):
        super().__init__()
        self.encoder = ResnetEncoder(3, base, blocks)
        self.distance = Decoder(base, 1)

    def forward(self, image, ct):
        h, w = image.shape[-2:]
        logit = self.distance(self.encoder(image, ct), ct)
        sigma = torch.sigmoid(logit + LOGIT_OFFSET)
        sigma = F.interpolate(sigma, size=(h, w), mode="bilinear", align_corners=True)
        return sigma * (MAX_DISTANCE - MIN_DISTANCE) + MIN_DISTANCE


def log_l1(pred, target, valid):
    count = valid.sum().clamp_min(1.0)
    target = target * valid + (1.0 - valid)
    diff = (pred.log() - target.log()).abs() * valid
    return diff.sum() / count


def num_params(model):
    """Trainable parameters."""
    return sum(p.numel() for p in model.parameters())


def num_running_stats(model):
    """BatchNorm's running mean and variance: burn's `num_params` counts them too (its
    `RunningState` visits as a parameter), torch keeps them as buffers."""
    return sum(b.numel() for n, b in model.named_buffers() if not n.endswith("num_batches_tracked"))


DEVICE = torch.device("cpu")


def sync():
    if DEVICE.type == "cuda":
        torch.cuda.synchronize()


def median(v):
    return statistics.median(v) if v else float("nan")


class Bench:
    """The supervised step on a fixed random batch, and a grid-sample forward + backward, ready to
    be timed one at a time (bench/torch/compare.py interleaves them with burn's)."""

    def __init__(self, args):
        torch.manual_seed(args.seed)
        w, h, b = args.width, args.height, args.batch
        self.net = DistanceNet(args.base_channels, args.blocks).train().to(DEVICE)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=4e-4, betas=(0.9, 0.999), eps=1e-5)
        self.image = torch.randn(b, 3, h, w, device=DEVICE)
        self.ct = [torch.rand(b, CT_CHANNELS, h >> k, w >> k, device=DEVICE) * 2 - 1 for k in range(5)]
        self.distance = torch.rand(b, 1, h, w, device=DEVICE) * 39.5 + 0.5
        self.valid = (torch.rand(b, 1, h, w, device=DEVICE) < 0.9).float()
        self.grid_image = torch.rand(b, 3, h, w, device=DEVICE)
        # Some samples land outside [-1, 1], where zeros padding applies.
        self.grid = torch.rand(b, h, w, 2, device=DEVICE) * 2.2 - 1.1
        self.params = num_params(self.net)
        self.running = num_running_stats(self.net)

    def step(self):
        """Forward (network, loss, loss.item() as the training loop reads it), backward, Adam."""
        sync()
        c0, t0 = time.process_time(), time.perf_counter()
        loss = log_l1(self.net(self.image, self.ct), self.distance, self.valid)
        value = loss.item()
        t1 = time.perf_counter()
        loss.backward()
        sync()
        t2 = time.perf_counter()
        self.opt.step()
        self.opt.zero_grad(set_to_none=True)
        sync()
        c3, t3 = time.process_time(), time.perf_counter()
        return {"step_ms": (t3 - t0) * 1e3, "forward_ms": (t1 - t0) * 1e3, "backward_ms": (t2 - t1) * 1e3,
                "optimizer_ms": (t3 - t2) * 1e3, "cpu_ms": (c3 - c0) * 1e3, "loss": value}

    def grid_sample(self):
        """F.grid_sample forward + backward; the grid requires grad (as view synthesis's does,
        through the predicted distance), the image does not."""
        grid = self.grid.clone().requires_grad_()
        sync()
        c0, t0 = time.process_time(), time.perf_counter()
        out = F.grid_sample(self.grid_image, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
        out.sum().backward()
        _ = grid.grad[0, 0, 0, 0].item()
        return {"grid_sample_ms": (time.perf_counter() - t0) * 1e3, "cpu_ms": (time.process_time() - c0) * 1e3}

    def profile(self, steps=2):
        """Top ops of a few training steps by self CPU time, from torch.profiler."""
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(steps):
                self.step()
        events = prof.key_averages()
        total = sum(e.self_cpu_time_total for e in events)
        rows = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:15]
        return [{"op": e.key, "percent": 100.0 * e.self_cpu_time_total / total} for e in rows]


def parser():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--width", type=int, default=256)
    p.add_argument("--height", type=int, default=192)
    p.add_argument("--base-channels", type=int, default=16)
    p.add_argument("--blocks", type=lambda s: [int(x) for x in s.split(",")], default=[1, 1, 1, 1])
    p.add_argument("--grid-iters", type=int, default=20)
    p.add_argument("--no-step", action="store_true")
    p.add_argument("--profile", action="store_true", help="add torch.profiler's top ops")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    return p


def setup(args):
    """Threads and device as `args` say; returns a warmed-up Bench."""
    global DEVICE
    DEVICE = torch.device(args.device)
    torch.set_num_threads(args.threads)
    bench = Bench(args)
    for _ in range(0 if args.no_step else args.warmup):
        bench.step()
    for _ in range(min(2, args.grid_iters)):
        bench.grid_sample()
    return bench


def main():
    args = parser().parse_args()
    bench = setup(args)
    report = {
        "framework": f"torch {torch.__version__}",
        "device": str(DEVICE),
        "threads": torch.get_num_threads(),
        "batch": args.batch, "width": args.width, "height": args.height,
        "base_channels": args.base_channels, "blocks": args.blocks,
        "params": bench.params, "bn_running_stats": bench.running,
        "params_with_bn_running_stats": bench.params + bench.running,
    }
    if not args.no_step:
        t = [bench.step() for _ in range(args.steps)]
        for key in ("step_ms", "forward_ms", "backward_ms", "optimizer_ms", "cpu_ms"):
            report[key] = median([x[key] for x in t])
        report["step_ms_all"] = [x["step_ms"] for x in t]
        report["loss_first_last"] = [t[0]["loss"], t[-1]["loss"]]
        if args.profile:
            report["profile_top"] = bench.profile()
    if args.grid_iters > 0:
        g = [bench.grid_sample()["grid_sample_ms"] for _ in range(args.grid_iters)]
        report["grid_sample_ms"] = median(g)
        report["grid_sample_ms_all"] = g
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
