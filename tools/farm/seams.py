#!/usr/bin/env python3
"""The seams a chunked sequence leaves against the unbroken run (docs/farm.md).

Renders a sequence once whole and once as chunks of --chunk frames (each with --frame-range and the
given --preroll, one after another on this machine: the same commands a farm runs), and prints per
pre-roll and chunk, against the unbroken run's same frames:

  rel RMSE  sqrt(mean((x - y)^2) / mean(y^2)) over the RGB of a frame, the worst frame of the chunk;
  max rel   max over pixels and channels of |x - y| / (|y| + 0.01), the worst frame of the chunk;

and the steps at the seams: step(f) is the RMSE between frames f and f+1 of one sequence after both are
tonemapped to display sRGB in [0, 1] (evalkit.tonemap) and averaged over 4x4-pixel blocks (which leaves
the change one sees, not the 1-spp noise that differs in every frame); a seam's step, between the last
frame of a chunk and the first of the next, is given as a ratio to the median of the steps inside the
two chunks around it.

    python3 tools/farm/seams.py --alpha 0.25 --preroll default,0,4,11
    python3 tools/farm/seams.py --preroll default,0        # alpha 0.1: the default pre-roll is 44
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "eval"))
import evalkit  # noqa: E402

BLOCK = 4  # the box of the step's average, in pixels


def rel_rmse(x, y):
    """Relative RMSE of x against y over RGB (as tools/eval/preroll_eval.py)."""
    return float(np.sqrt(((x - y) ** 2).mean() / max(float((y * y).mean()), 1e-30)))


def max_rel(x, y):
    """The largest |x - y| / (|y| + 0.01) over pixels and channels."""
    return float((np.abs(x - y) / (np.abs(y) + 0.01)).max())


def _display(x):
    """Tonemapped sRGB averaged over BLOCK x BLOCK pixels (edges that do not fill a block dropped)."""
    t = evalkit.tonemap(x)
    h, w = (t.shape[0] // BLOCK) * BLOCK, (t.shape[1] // BLOCK) * BLOCK
    return t[:h, :w].reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, -1).mean((1, 3))


def step(x0, x1):
    """The step from frame x0 to x1: RMSE of their tonemapped, block-averaged images."""
    return float(np.sqrt(((_display(x1) - _display(x0)) ** 2).mean()))


def read_frames(pattern, frames):
    return [evalkit.read_exr(pattern % f)[0] for f in range(frames)]


def chunk_bounds(frames, chunk):
    """[(first, last)] of every chunk."""
    return [(a, min(a + chunk, frames) - 1) for a in range(0, frames, chunk)]


def figures(seq, ref, chunk):
    """Per chunk the worst rel RMSE and max rel against ref; per seam its step and that step over the
    median of the inner steps of the two chunks around it."""
    frames = len(ref)
    errs = [(rel_rmse(seq[f], ref[f]), max_rel(seq[f], ref[f])) for f in range(frames)]
    steps = [step(seq[f], seq[f + 1]) for f in range(frames - 1)]
    chunks = []
    for a, b in chunk_bounds(frames, chunk):
        chunks.append({"first": a, "last": b, "rel_rmse": max(e[0] for e in errs[a:b + 1]),
                       "max_rel": max(e[1] for e in errs[a:b + 1]), "inner_steps": steps[a:b]})
    seams = []
    for k in range(len(chunks) - 1):
        inner = chunks[k]["inner_steps"] + chunks[k + 1]["inner_steps"]
        s = steps[chunks[k]["last"]]
        seams.append({"frame": chunks[k]["last"], "step": s, "inner_median": float(np.median(inner)),
                      "inner_max": max(inner), "ratio": s / float(np.median(inner))})
    return chunks, seams


def print_figures(label, chunks, seams):
    print("%s: per chunk, the worst frame against the unbroken run" % label)
    print("| chunk | frames | rel RMSE | max rel |")
    print("|---:|---|---:|---:|")
    for k, c in enumerate(chunks):
        print("| %d | %d-%d | %.4f | %.3f |" % (k, c["first"], c["last"], c["rel_rmse"], c["max_rel"]))
    print("%s: seams, step (tonemapped, %dx%d blocks) against the median and largest inside the chunks around" % (
        label, BLOCK, BLOCK))
    print("| after frame | step | inner median | inner max | step / median |")
    print("|---:|---:|---:|---:|---:|")
    for s in seams:
        print("| %d | %.4f | %.4f | %.4f | %.2f |" % (s["frame"], s["step"], s["inner_median"], s["inner_max"],
                                                      s["ratio"]))
    print(flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(evalkit.ROOT, "scenes", "paper.json"))
    ap.add_argument("--size", default="64x64")
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--chunk", type=int, default=12)
    ap.add_argument("--camera-path", default="orbit:1")
    ap.add_argument("--spp", default="1")
    ap.add_argument("--alpha", default="0.1", help="a weight, or auto")
    ap.add_argument("--preroll", default="default,0", help="comma-separated; default: the renderer's")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="afterglow-seams-")
    common = [a.bin, "render", a.scene, "--size", a.size, "--frames", str(a.frames), "--camera-path", a.camera_path,
              "--spp", a.spp, "--alpha", a.alpha]
    env = dict(os.environ, LP_NUM_THREADS=os.environ.get("LP_NUM_THREADS", "1"))
    single = os.path.join(work, "single_%04d.exr")
    subprocess.run(common + ["--out", single], check=True, stderr=subprocess.DEVNULL, env=env)
    ref = read_frames(single, a.frames)
    print("%s, %s, %s spp, %d frames, %s, alpha %s, chunks of %d\n" % (
        os.path.basename(a.scene), a.size, a.spp, a.frames, a.camera_path, a.alpha, a.chunk))
    print_figures("the unbroken run itself (its steps at the same frames)", *figures(ref, ref, a.chunk))
    for p in a.preroll.split(","):
        out = os.path.join(work, "p%s_%%04d.exr" % p)
        for first, last in chunk_bounds(a.frames, a.chunk):
            pre = [] if p == "default" else ["--preroll", p]
            subprocess.run(common + ["--frame-range", "%d:%d" % (first, last)] + pre + ["--out", out], check=True,
                           stderr=subprocess.DEVNULL, env=env)
        print_figures("pre-roll %s" % p, *figures(read_frames(out, a.frames), ref, a.chunk))


if __name__ == "__main__":
    main()
