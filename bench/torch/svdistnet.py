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

`load_svdist(path)` builds the network a svdist `model.safetensors` describes in its metadata
(`svdist.model_config`, `svdist.input`, `svdist.output`) and loads its weights, in eval mode
(batch norm on its running statistics, as svdist's inference); bench/torch/load_svdist.py checks
it against burn's output. Mirrored: the ResNet encoder, the distance decoder, the semantic
decoder, every camera input (`none` zeroes the camera channels, as svdist does); not mirrored:
SAN's encoder and the semantically guided (pixel-adaptive) decoder.
"""

import argparse
import json
import math
import re
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

CT_CHANNELS = 6
MIN_DISTANCE = 0.1
MAX_DISTANCE = 100.0
LOGIT_OFFSET = -3.0
CLASSES = 10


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
    """`camera_input`: svdist's `model.camera_input`; with "none" the camera channels are zeroed,
    whatever is passed. `semantic`: a semantic decoder (CLASSES logits) beside the distance one."""

    def __init__(self, base=16, blocks=(1, 1, 1, 1), camera_input="ct", semantic=False,
                 min_distance=MIN_DISTANCE, max_distance=MAX_DISTANCE, logit_offset=LOGIT_OFFSET):
        super().__init__()
        self.encoder = ResnetEncoder(3, base, blocks)
        self.distance = Decoder(base, 1)
        self.semantic = Decoder(base, CLASSES) if semantic else None
        self.camera_tensor = camera_input != "none"
        self.min_distance, self.max_distance, self.logit_offset = min_distance, max_distance, logit_offset

    def forward_all(self, image, ct):
        """(distance in metres [b, 1, h, w], class logits [b, CLASSES, h, w] or None)."""
        h, w = image.shape[-2:]
        if not self.camera_tensor:
            ct = [torch.zeros_like(t) for t in ct]
        feats = self.encoder(image, ct)
        logit = self.distance(feats, ct)
        sigma = torch.sigmoid(logit + self.logit_offset)
        sigma = F.interpolate(sigma, size=(h, w), mode="bilinear", align_corners=True)
        distance = sigma * (self.max_distance - self.min_distance) + self.min_distance
        semantic = None
        if self.semantic is not None:
            semantic = F.interpolate(self.semantic(feats, ct), size=(h, w), mode="bilinear", align_corners=True)
        return distance, semantic

    def forward(self, image, ct):
        return self.forward_all(image, ct)[0]


# svdist's safetensors metadata keys (trainer/src/checkpoint.rs).
META_MODEL_CONFIG = "svdist.model_config"
META_INPUT = "svdist.input"
META_OUTPUT = "svdist.output"
META_VERSION = "svdist.metadata_version"

# Names of weights written before svdist's encoder and decoders were modules of their own (svdist
# 0.1), as trainer/src/training.rs's `legacy_names` reads them.
LEGACY_NAMES = [
    (r"^stem\.", "encoder.Resnet.stem."),
    (r"^stages\.", "encoder.Resnet.stages."),
    (r"^decoder\.(\d+)\.up\.", r"distance.blocks.\1.up."),
    (r"^decoder\.(\d+)\.fuse\.", r"distance.blocks.\1.fuse.Conv."),
    (r"^head\.", "distance.head."),
]


def torch_name(name):
    """The name in DistanceNet's state_dict of a svdist (burn) weight. burn's Conv2d weight is
    [out, in, kh, kw] as torch's, so no tensor is transposed; batch norm's gamma and beta are
    torch's weight and bias, its running_mean and running_var keep their names; enum variants
    (`Resnet`, `Conv`) are path segments in burn and not in the mirror."""
    for pattern, replacement in LEGACY_NAMES:
        name = re.sub(pattern, replacement, name)
    if name.startswith("encoder.San."):
        raise NotImplementedError("SAN's encoder is not mirrored in PyTorch")
    if ".fuse.Pac." in name:
        raise NotImplementedError("the semantically guided (pixel-adaptive) decoder is not mirrored in PyTorch")
    name = name.replace("encoder.Resnet.", "encoder.", 1).replace(".fuse.Conv.", ".fuse.")
    return re.sub(r"\.bn\.gamma$", ".bn.weight", re.sub(r"\.bn\.beta$", ".bn.bias", name))


def read_metadata(path):
    """svdist's metadata of a model.safetensors: {"model_config", "input", "output"} (parsed
    JSON), or None for a file written before svdist stored it."""
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as f:
        meta = f.metadata() or {}
    if META_MODEL_CONFIG not in meta:
        return None
    return {
        "model_config": json.loads(meta[META_MODEL_CONFIG]),
        "input": json.loads(meta[META_INPUT]),
        "output": json.loads(meta[META_OUTPUT]),
        "version": meta.get(META_VERSION),
    }


def build_from_config(config, output=None):
    """The DistanceNet of a svdist model config (`svdist.model_config`, or config.json's
    `train.model`); `output`: `svdist.output` (the distance range; svdist's constants without)."""
    if config.get("encoder", "resnet") != "resnet":
        raise NotImplementedError("SAN's encoder is not mirrored in PyTorch")
    if config.get("guidance", False):
        raise NotImplementedError("the semantically guided (pixel-adaptive) decoder is not mirrored in PyTorch")
    output = output or {}
    return DistanceNet(
        base=config.get("base_channels", 16),
        blocks=config.get("blocks", [1, 1, 1, 1]),
        camera_input=config.get("camera_input", "ct"),
        semantic=config.get("semantic", False),
        min_distance=output.get("min_distance", MIN_DISTANCE),
        max_distance=output.get("max_distance", MAX_DISTANCE),
        logit_offset=output.get("logit_offset", LOGIT_OFFSET),
    )


def load_svdist(path, config=None, device="cpu"):
    """(model in eval mode, metadata) from a svdist `model.safetensors`. The network is built from
    the file's metadata; `config` (a model config dict, e.g. config.json's `train.model`) is
    needed only for files without it. Every weight must find its place and every place a weight
    (batch norm's num_batches_tracked aside, which svdist has not), shapes included."""
    from safetensors.torch import load_file

    meta = read_metadata(path)
    if config is None:
        if meta is None:
            raise ValueError(f"{path}: no svdist metadata (written before svdist stored it); pass "
                             "config= (the run's config.json, key train.model)")
        config = meta["model_config"]
    model = build_from_config(config, meta["output"] if meta else None)
    state = {torch_name(k): v for k, v in load_file(str(path)).items()}
    missing, unexpected = model.load_state_dict(state, strict=False)
    missing = [m for m in missing if not m.endswith("num_batches_tracked")]
    if missing or unexpected:
        raise ValueError(f"{path}: not the network its config describes: missing {missing}, unexpected {unexpected}")
    return model.to(device).eval(), meta


class OnnxDistance(nn.Module):
    """The network with its five camera scales as separate inputs (ONNX takes tensors, not lists)."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, image, ct0, ct1, ct2, ct3, ct4):
        return self.net(image, [ct0, ct1, ct2, ct3, ct4])


def export_onnx(model, path, width, height, batch=1, **kwargs):
    """Writes the network as ONNX: inputs `image` [b, 3, h, w] and `ct0` … `ct4` [b, 6, h/2^k,
    w/2^k], output `distance` [b, 1, h, w] in metres. Extra keyword arguments go to
    torch.onnx.export."""
    image = torch.zeros(batch, 3, height, width)
    ct = tuple(torch.zeros(batch, CT_CHANNELS, height >> k, width >> k) for k in range(5))
    torch.onnx.export(OnnxDistance(model.eval()).eval(), (image, *ct), str(path),
                      input_names=["image"] + [f"ct{k}" for k in range(5)], output_names=["distance"],
                      **kwargs)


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


def timed_step(loss_fn, opt):
    """One training step, timed: forward (`loss_fn`, read back with .item() as the training loop
    does), backward, the optimiser's step."""
    sync()
    c0, t0 = time.process_time(), time.perf_counter()
    loss = loss_fn()
    value = loss.item()
    t1 = time.perf_counter()
    loss.backward()
    sync()
    t2 = time.perf_counter()
    opt.step()
    opt.zero_grad(set_to_none=True)
    sync()
    c3, t3 = time.process_time(), time.perf_counter()
    return {"step_ms": (t3 - t0) * 1e3, "forward_ms": (t1 - t0) * 1e3, "backward_ms": (t2 - t1) * 1e3,
            "optimizer_ms": (t3 - t2) * 1e3, "cpu_ms": (c3 - c0) * 1e3, "loss": value}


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
        return timed_step(lambda: log_l1(self.net(self.image, self.ct), self.distance, self.valid), self.opt)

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


IMAGE_MEAN, IMAGE_STD = 0.45, 0.225
INVALID = 1e6


def unit_range(x):
    return x * IMAGE_STD + IMAGE_MEAN


def box(x, k):
    """k×k mean with reflection padding (svdist's `mu` in SSIM and the pyramid's blur)."""
    p = k // 2
    return F.avg_pool2d(F.pad(x, (p, p, p, p), mode="reflect"), k, stride=1)


def dssim(x, y):
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    mx, my = box(x, 3), box(y, 3)
    sx = box(x * x, 3) - mx * mx
    sy = box(y * y, 3) - my * my
    sxy = box(x * y, 3) - mx * my
    ssim = (2 * mx * my + c1) * (2 * sxy + c2) / ((mx * mx + my * my + c1) * (sx + sy + c2))
    return ((1 - ssim) / 2).clamp(0, 1)


def robust(x, alpha=1.0, c=0.01):
    """Barron's general loss ρ(x, α, c), as svdist's `rho_of_scaled`: at α = 1 (the default)
    Charbonnier's z² / (√(z² + 1) + 1), otherwise the general formula (α ∉ {0, 2, ±∞})."""
    z2 = (x / c) ** 2
    if alpha == 1.0:
        return z2 / (torch.sqrt(z2 + 1) + 1)
    b = abs(alpha - 2.0)
    return b / alpha * torch.expm1(alpha / 2 * torch.log1p(z2 / b))


def reconstruction_error(target, image, tau=0.85):
    return tau * dssim(target, image).mean(1, keepdim=True) + (1 - tau) * robust(target - image).mean(1, keepdim=True)


def reconstruction_loss(target, sources):
    """L_r over `sources` [(warped, unwarped, valid)]: per-pixel minimum over the warped sources,
    auto-masked by the unwarped ones, the mean over the counted pixels (svdist's
    `reconstruction_loss`)."""
    warped = torch.cat([reconstruction_error(target, w).masked_fill(v <= 0.5, INVALID) for w, _, v in sources], 1)
    identity = torch.cat([reconstruction_error(target, u) for _, u, _ in sources], 1)
    minimum = warped.min(1, keepdim=True).values
    counted = (minimum < INVALID) & (minimum < identity.min(1, keepdim=True).values)
    counted = counted.float()
    return (minimum * counted).sum() / counted.sum().clamp_min(1.0)


def smoothness(distance, image):
    inverse = 1.0 / distance
    disp = inverse / (inverse.mean((2, 3), keepdim=True) + 1e-7)

    def grads(x):
        return (x[..., :, :-1] - x[..., :, 1:]).abs(), (x[..., :-1, :] - x[..., 1:, :]).abs()

    (dx, dy), (ix, iy) = grads(disp), grads(image)
    return (dx * torch.exp(-ix.mean(1, keepdim=True))).mean() + (dy * torch.exp(-iy.mean(1, keepdim=True))).mean()


class Lens:
    """WoodScape's polynomial lens ρ(θ) = k1·θ + … + k4·θ⁴ with svdist's affine, from the `lens`
    that `train_step` reports; the unit ray of every pixel centre by Newton on ρ."""

    def __init__(self, lens, device):
        self.k, self.theta_max = lens["k"], lens["theta_max"]
        self.fx, self.fy, self.cx, self.cy = lens["fx"], lens["fy"], lens["cx"], lens["cy"]
        self.w, self.h = lens["width"], lens["height"]
        v, u = torch.meshgrid(torch.arange(self.h, dtype=torch.float64), torch.arange(self.w, dtype=torch.float64),
                              indexing="ij")
        mx, my = (u - self.cx) / self.fx, (v - self.cy) / self.fy
        rho = torch.sqrt(mx * mx + my * my)
        theta = rho / self.k[0]
        for _ in range(30):
            f = sum(k * theta ** (i + 1) for i, k in enumerate(self.k)) - rho
            df = sum((i + 1) * k * theta ** i for i, k in enumerate(self.k))
            theta = theta - f / df
        s = torch.where(rho > 0, torch.sin(theta) / rho.clamp_min(1e-12), torch.ones_like(rho))
        rays = torch.stack([mx * s, my * s, torch.cos(theta)])
        valid = (theta <= self.theta_max) & torch.isfinite(theta)
        self.rays = (rays * valid).float()[None].to(device)
        self.valid = valid.float()[None, None].to(device)

    def project(self, points):
        """Grid [n, h, w, 2] (align_corners false) and in-view mask [n, 1, h, w] of camera-frame
        points [n, 3, h, w], as svdist's `LensTensor::project`."""
        x, y, z = points[:, 0:1], points[:, 1:2], points[:, 2:3]
        chi2 = x * x + y * y
        on_axis = chi2 <= 1e-12
        chi = chi2.masked_fill(on_axis, 1.0).sqrt()
        theta = torch.atan2(chi.masked_fill(on_axis, 0.0), z)
        t = theta.clamp(0.0, self.theta_max)
        rho = t * (self.k[0] + t * (self.k[1] + t * (self.k[2] + t * self.k[3])))
        scale = torch.where(on_axis, self.k[0] / z.masked_fill(~on_axis, 1.0), rho / chi)
        u = x * scale * self.fx + self.cx
        v = y * scale * self.fy + self.cy
        in_view = (theta <= self.theta_max) & (u >= -0.5) & (u < self.w - 0.5) & (v >= -0.5) & (v < self.h - 0.5)
        grid = torch.cat([(2 * u + 1) / self.w - 1, (2 * v + 1) / self.h - 1], 1).permute(0, 2, 3, 1)
        return grid, in_view.float()


class SelfSupervised:
    """The self-supervised step of svdist's trainer with ground-truth poses and the default
    objective (bench/src/bin/train_step.rs, `ssl`): the distance network on I_t, both sources
    I_{t−1}, I_{t+1} warped into the target through the predicted distance, the three-level
    photometric pyramid (box blurs of 1, 3, 7 px) of the robust + DSSIM error with auto-masking
    and the per-pixel minimum over sources, and the edge-aware smoothness at 1e-3; backward, Adam."""

    def __init__(self, net, lens, batch, device, levels=3):
        self.net, self.levels = net, levels
        self.opt = torch.optim.Adam(net.parameters(), lr=4e-4, betas=(0.9, 0.999), eps=1e-5)
        self.lens = Lens(lens, device)
        h, w = self.lens.h, self.lens.w
        self.image = torch.randn(batch, 3, h, w, device=device)
        self.ct = [torch.rand(batch, CT_CHANNELS, h >> k, w >> k, device=device) * 2 - 1 for k in range(5)]
        self.sources = []
        for sign in (-1.0, 1.0):
            a = sign * 0.02
            r = torch.tensor([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]],
                             dtype=torch.float32, device=device)
            t = torch.tensor([0.0, 0.0, -sign * 0.5], device=device)
            self.sources.append((torch.randn(batch, 3, h, w, device=device), r.expand(batch, 3, 3), t.expand(batch, 3)))

    def loss(self):
        distance = self.net(self.image, self.ct)
        target = unit_range(self.image)
        n, _, h, w = distance.shape
        points = (self.lens.rays * distance).reshape(n, 3, h * w)
        per_level = [[] for _ in range(self.levels)]
        for image, r, t in self.sources:
            unwarped = unit_range(image)
            bands = [unwarped if l == 0 else box(unwarped, 2 ** (l + 1) - 1) for l in range(self.levels)]
            moved = (torch.bmm(r, points) + t[:, :, None]).reshape(n, 3, h, w)
            grid, in_view = self.lens.project(moved)
            warped = F.grid_sample(torch.cat(bands, 1), grid, mode="bilinear", padding_mode="zeros",
                                   align_corners=False)
            valid = in_view * self.lens.valid
            for l in range(self.levels):
                per_level[l].append((warped[:, 3 * l:3 * l + 3], bands[l], valid))
        photometric = torch.stack([
            reconstruction_loss(target if l == 0 else box(target, 2 ** (l + 1) - 1), s)
            for l, s in enumerate(per_level)]).mean()
        return photometric + 1e-3 * smoothness(distance, target)

    def step(self):
        return timed_step(self.loss, self.opt)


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
