#!/usr/bin/env python3
"""One frame of a camera path against its converged reference, for several methods: the relMSE of
each, and where the difference between the first two lies (the 8x8 tiles that hold most of it, and
with --map a PNG: the reference, the first method's error, the second's minus the first's).

A quick look at one frame, not a measurement over a sequence (realtime_eval.py, denoise_eval.py):

    python3 tools/eval/frame_error.py --path orbit:1 --frame 40 --size 320x180 \\
        --method "full=--realtime" --method "half=--realtime --denoise-resolution half" --map out/map.png
"""
import argparse
import json
import os
import shlex
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit as ek  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ek.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(ek.ROOT, "scenes", "paper.json"))
    ap.add_argument("--path", default="orbit:1")
    ap.add_argument("--frame", type=int, default=40)
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--ref-spp", type=int, default=512)
    ap.add_argument("--method", action="append", required=True, help="NAME=FLAGS of afterglow render")
    ap.add_argument("--map", help="also write the error maps of the first two methods to this PNG")
    ap.add_argument("--cache", default=os.path.join(ek.ROOT, "out", "reference-cache"))
    a = ap.parse_args()
    with open(a.scene) as f:
        base, max_depth = ek.scene_camera(json.load(f))
    with tempfile.TemporaryDirectory() as work:
        eng = ek.Engine(a.bin, a.cache, work)
        ref = eng.reference(a.scene, ek.path_pose(base, a.path, a.frame), a.size, a.ref_spp, max_depth, 0,
                            lights="on")
        errs = []
        for m in a.method:
            name, _, flags = m.partition("=")
            got = eng.frames(a.scene, a.path, a.frame + 1, a.size, 1, shlex.split(flags), 1, lights="on",
                             first=a.frame, layers=False)[a.frame][0]
            e = ek.rel_error(got, ref)
            errs.append((name, e))
            print("%s: relMSE %.5f" % (name, e.mean()))
    print("CPU: %s; %s, frame %d of %s, %s, reference %d spp" % (ek.cpu_model(), os.path.basename(a.scene), a.frame,
                                                                a.path, a.size, a.ref_spp))
    if len(errs) < 2:
        return
    d = errs[1][1] - errs[0][1]
    h, w = d.shape
    t = d[: h // 8 * 8, : w // 8 * 8].reshape(h // 8, 8, w // 8, 8).sum((1, 3))
    top = np.dstack(np.unravel_index(np.argsort(-t.ravel())[:8], t.shape))[0]
    print("%s - %s: %.4f in all; the tiles (x, y) holding most of it, with their shares: %s" % (
        errs[1][0], errs[0][0], d.sum(),
        ", ".join("(%d, %d) %.0f %%" % (c * 8, r * 8, 100 * t[r, c] / d.sum()) for r, c in top)))
    if a.map:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 3, figsize=(15, 3.5))
        ax[0].imshow(np.clip(ref[..., :3] / (1 + ref[..., :3]), 0, 1))
        ax[0].set_title("reference")
        ax[1].imshow(np.log10(errs[0][1] + 1e-5), vmin=-4, vmax=0)
        ax[1].set_title("%s: log10 relative error" % errs[0][0])
        ax[2].imshow(d, cmap="bwr", vmin=-0.05, vmax=0.05)
        ax[2].set_title("%s minus %s (red: %s worse)" % (errs[1][0], errs[0][0], errs[1][0]))
        plt.savefig(a.map, dpi=80)


if __name__ == "__main__":
    main()
