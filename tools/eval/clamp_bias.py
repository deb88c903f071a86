#!/usr/bin/env python3
"""The bias of the firefly clamp (--reproject ...+clamp) on the converged image.

Renders the same long, slowly moving sequence (so every frame takes the
reprojection and the clamp) without and with the clamp, with the same seeds,
averages the output over the frames after the warm-up, and compares the two
averages in blocks of 8x8 pixels: the difference is what the clamp takes away
(paired, so the noise of the samples cancels). Prints the worst and the mean
relative block difference for each k.

    python3 tools/eval/clamp_bias.py --ks 2,4,8,16
    python3 tools/eval/clamp_bias.py --denoise --ks 1,2,3,4   # the denoise stage's firefly clamp (--denoise-firefly-k)

With --denoise both sides run --denoise svgf, without the stage's firefly
clamp (k 0) and with it (--denoise-firefly-k k): the difference is what that
clamp takes away.
"""
import argparse
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit  # noqa: E402


def average(engine, scene, size, frames, warmup, variant, k, path, denoise_k=None):
    out = os.path.join(engine.work, "seq")
    os.makedirs(out, exist_ok=True)
    for f in os.listdir(out):
        os.remove(os.path.join(out, f))
    engine.run(["render", scene, "--camera-path", path, "--frames", str(frames), "--size", size, "--spp", "1",
                "--accumulate", "reproject", "--alpha", "0.1", "--reproject", variant, "--clamp-k", str(k),
                "--seed", "3", "--out", os.path.join(out, "f_%04d.exr")] +
               ([] if denoise_k is None else ["--denoise", "svgf", "--denoise-firefly-k", str(denoise_k)]))
    return np.mean([evalkit.read_exr(os.path.join(out, "f_%04d.exr" % i))[0] for i in range(warmup, frames)], axis=0)


def blocks(img, b=8):
    h, w = (img.shape[0] // b) * b, (img.shape[1] // b) * b
    y = img[:h, :w].mean(-1)
    return y.reshape(h // b, b, w // b, b).mean(axis=(1, 3))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default="paper")
    ap.add_argument("--size", default="96x56")
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--warmup", type=int, default=40)
    ap.add_argument("--path", default="truck:0.0002")
    ap.add_argument("--ks", default="2,4,8,16")
    ap.add_argument("--denoise", action="store_true", help="the denoise stage's firefly clamp instead")
    a = ap.parse_args()
    engine = evalkit.Engine(a.bin, tempfile.mkdtemp(), tempfile.mkdtemp(prefix="afterglow-bias-"))
    scene = os.path.join(evalkit.ROOT, "scenes", a.scene + ".json")
    base = blocks(average(engine, scene, a.size, a.frames, a.warmup, "chain", 8, a.path, 0 if a.denoise else None))
    print(f"{a.scene}, {a.size}, 1 spp, alpha 0.1, camera {a.path}, mean of frames {a.warmup}-{a.frames - 1}, "
          f"8x8 blocks\n")
    print("| k | worst block: clamp / no clamp - 1 | mean over blocks | blocks beyond 1 % |")
    print("|---:|---:|---:|---:|")
    for k in a.ks.split(","):
        if a.denoise:
            m = blocks(average(engine, scene, a.size, a.frames, a.warmup, "chain", 8, a.path, float(k)))
        else:
            m = blocks(average(engine, scene, a.size, a.frames, a.warmup, "chain+clamp", float(k), a.path))
        rel = m / np.maximum(base, 1e-6) - 1
        print(f"| {k} | {rel.min() * 100:+.2f} % | {rel.mean() * 100:+.3f} % | {(np.abs(rel) > 0.01).sum()} of {rel.size} |",
              flush=True)


if __name__ == "__main__":
    main()
