#!/usr/bin/env python3
"""What a chunk's pre-roll leaves against the unbroken run (docs/farm.md).

Renders a sequence once whole, then the chunk --frame-range A:B with each
--preroll N, and prints, per N, the relative RMSE of the chunk's first frame
(and the worst over the chunk) against the unbroken run's same frames:
sqrt(mean((x - y)^2) / mean(y^2)), RGB. The chunk converges to the unbroken
run as N grows; the default pre-roll is the first N of ceil(ln 0.01 / ln(1 - alpha)).

    python3 tools/eval/preroll_eval.py --alpha 0.1 --preroll 0,4,11,22,44
"""
import argparse
import os
import subprocess
import sys
import tempfile


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "farm"))
import evalkit  # noqa: E402
import seams  # noqa: E402  (the farm test's metrics)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(evalkit.ROOT, "scenes", "paper.json"))
    ap.add_argument("--size", default="64x64")
    ap.add_argument("--frames", type=int, default=72)
    ap.add_argument("--range", default="48:59", help="the chunk, A:B")
    ap.add_argument("--camera-path", default="orbit:1")
    ap.add_argument("--alpha", default="0.1", help="a weight, or auto")
    ap.add_argument("--preroll", default="0,4,11,22,44")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="afterglow-preroll-")
    common = [a.bin, "render", a.scene, "--size", a.size, "--frames", str(a.frames), "--camera-path", a.camera_path,
              "--alpha", a.alpha, "--spp", "1"]
    subprocess.run(common + ["--out", os.path.join(work, "full_%04d.exr")], check=True, stderr=subprocess.DEVNULL)
    first, last = map(int, a.range.split(":"))
    full = seams.read_frames(os.path.join(work, "full_%04d.exr"), a.frames)  # read once, for every pre-roll
    print("%s, %s, %d frames, %s, alpha %s, chunk %s; relative RMSE against the unbroken run\n" % (
        os.path.basename(a.scene), a.size, a.frames, a.camera_path, a.alpha, a.range))
    print("| pre-roll | first frame | worst frame of the chunk |")
    print("|---:|---:|---:|")
    for n in a.preroll.split(","):
        out = os.path.join(work, "p%s_%%04d.exr" % n)
        subprocess.run(common + ["--frame-range", a.range, "--preroll", n, "--out", out], check=True,
                       stderr=subprocess.DEVNULL)
        errs = [seams.rel_rmse(evalkit.read_exr(out % f)[0], full[f]) for f in range(first, last + 1)]
        print("| %s | %.4f | %.4f |" % (n, errs[0], max(errs)), flush=True)


if __name__ == "__main__":
    main()
