#!/usr/bin/env python3
"""Compare two svdist datasets file by file: the ground truth must be identical, RGB may differ.

    python3 bench/compare_datasets.py BEFORE AFTER [--json OUT]

Every file of either folder is compared by content, not by bytes, where its encoding may change
without its content changing:
- PNG: decoded pixels. RGB images (rgb_images/, previous_images/) report PSNR and the mean and
  largest absolute difference; every other PNG (class, instance, colour labels) must be equal.
- EXR: every channel's samples, bit for bit.
- anything else (JSON, text): the bytes.
Exits 1 if any ground-truth file differs or either folder lacks a file the other has.
"""
import argparse
import json
import math
import os
import sys

import numpy as np
import OpenEXR
from PIL import Image

RGB_FOLDERS = ("rgb_images", "previous_images")


def files(root):
    out = set()
    for d, _, names in os.walk(root):
        for n in names:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out


def exr_channels(path):
    f = OpenEXR.InputFile(path)
    header = f.header()
    dw = header["dataWindow"]
    size = (dw.max.y - dw.min.y + 1, dw.max.x - dw.min.x + 1)
    # OpenEXR's pixel types: 0 UINT, 1 HALF, 2 FLOAT.
    dtypes = {0: np.uint32, 1: np.float16, 2: np.float32}
    return {
        name: np.frombuffer(f.channel(name), dtype=dtypes[header["channels"][name].type.v]).reshape(size)
        for name in sorted(header["channels"])
    }


def is_rgb(rel):
    parts = rel.split(os.sep)
    return parts[0] in RGB_FOLDERS and rel.endswith(".png")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--json")
    a = ap.parse_args()
    fa, fb = files(a.before), files(a.after)
    report = {"only_before": sorted(fa - fb), "only_after": sorted(fb - fa), "differ": [], "rgb": {}}
    sq_err, count, worst = 0.0, 0, 0
    for rel in sorted(fa & fb):
        pa, pb = os.path.join(a.before, rel), os.path.join(a.after, rel)
        if rel.endswith(".png"):
            x = np.asarray(Image.open(pa)).astype(np.int64)
            y = np.asarray(Image.open(pb)).astype(np.int64)
            if x.shape != y.shape:
                report["differ"].append(rel)
                continue
            if is_rgb(rel):
                d = x - y
                mse = float((d * d).mean())
                sq_err += float((d * d).sum())
                count += d.size
                worst = max(worst, int(np.abs(d).max()))
                report["rgb"][rel] = {
                    "psnr_db": math.inf if mse == 0 else 10 * math.log10(255 ** 2 / mse),
                    "mean_abs": float(np.abs(d).mean()),
                }
            elif not np.array_equal(x, y):
                report["differ"].append(rel)
        elif rel.endswith(".exr"):
            x, y = exr_channels(pa), exr_channels(pb)
            if x.keys() != y.keys() or any(x[k].tobytes() != y[k].tobytes() for k in x):
                report["differ"].append(rel)
        else:
            with open(pa, "rb") as f, open(pb, "rb") as g:
                if f.read() != g.read():
                    report["differ"].append(rel)
    mse = sq_err / max(count, 1)
    report["rgb_overall"] = {
        "images": len(report["rgb"]),
        "psnr_db": math.inf if mse == 0 else 10 * math.log10(255 ** 2 / mse),
        "max_abs": worst,
        "lowest_psnr_db": min((v["psnr_db"] for v in report["rgb"].values()), default=math.inf),
    }
    compared = len(fa & fb)
    ok = not (report["differ"] or report["only_before"] or report["only_after"])
    print(f"{compared} files compared; ground truth and other files "
          f"{'identical' if ok else 'DIFFER'}: {len(report['differ'])} differ, "
          f"{len(report['only_before'])} only in {a.before}, {len(report['only_after'])} only in {a.after}")
    for rel in report["differ"][:20]:
        print(f"  differs: {rel}")
    o = report["rgb_overall"]
    print(f"RGB: {o['images']} images, PSNR {o['psnr_db']:.2f} dB over all (lowest image {o['lowest_psnr_db']:.2f} dB), "
          f"largest difference {o['max_abs']} of 255")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2, default=str)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
