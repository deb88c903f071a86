#!/usr/bin/env python3
"""What writing every frame of a sequence as EXR adds to its wall time, per compression.

For each compression, interleaved over rounds: `afterglow render` of a sequence
that writes every frame (frame_%04d.exr, written on the writer's thread while the
next frame renders), against the same sequence writing only its last frame. The
difference over the frames written is the wall time a frame's write adds; the
table gives its median over rounds, and the file's size. `--encode-only` also
times the encoder alone (one frame written from a finished render, the render's
own time taken off), which is what a write on the render's thread would add.

    python3 tools/bench/exr_bench.py --size 1920x1080 --frames 12 --rounds 3
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "eval"))
import evalkit  # noqa: E402

COMPRESSIONS = ["zip", "zips", "piz", "dwaa", "none"]


def timed(args):
    """Wall seconds, and the writer's line (seconds a frame on its thread, waited for) if it printed one."""
    t0 = time.perf_counter()
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (r.returncode, " ".join(args), r.stderr))
    took = time.perf_counter() - t0
    m = re.search(r"wrote \d+ frames: ([0-9.]+) s a frame on the writer's thread, ([0-9.]+) s a frame waited", r.stderr)
    return took, (float(m.group(1)), float(m.group(2))) if m else None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(evalkit.ROOT, "scenes", "paper.json"))
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--layers", action="store_true", help="EXR files with the mask, count and extra layers")
    ap.add_argument("--compressions", default=",".join(COMPRESSIONS))
    a = ap.parse_args()
    comps = a.compressions.split(",")
    with tempfile.TemporaryDirectory() as work:
        base = [a.bin, "render", a.scene, "--size", a.size, "--spp", "1", "--frames", str(a.frames),
                "--camera-path", "orbit:0.5", "--accumulate", "reproject"] + (["--layers"] if a.layers else [])
        added = {c: [] for c in comps}
        encode = {c: [] for c in comps}
        waited = {c: [] for c in comps}
        sizes = {}
        for _ in range(a.rounds):
            for c in comps:
                last, _ = timed(base + ["--exr-compression", c, "--out", os.path.join(work, "last.exr")])
                every, writer = timed(base + ["--exr-compression", c, "--out", os.path.join(work, c + "_%04d.exr")])
                added[c].append((every - last) / (a.frames - 1))
                encode[c].append(writer[0])
                waited[c].append(writer[1])
                sizes[c] = os.path.getsize(os.path.join(work, c + "_0000.exr"))
        print("CPU: %s; %s, %d frames, 1 spp, %d rounds%s" % (evalkit.cpu_model(), a.size, a.frames, a.rounds,
                                                              ", with layers" if a.layers else ""))
        print()
        print("| compression | wall time a frame's write adds, s (median; min-max) | the write on its thread, s | "
              "the render waited for it, s | file MiB |")
        print("|---|---:|---:|---:|---:|")
        for c in comps:
            m = statistics.median(added[c])
            print("| %s | %.3f (%.3f-%.3f) | %.3f | %.3f | %.1f |" % (
                c, m, min(added[c]), max(added[c]), statistics.median(encode[c]), statistics.median(waited[c]),
                sizes[c] / 2**20))


if __name__ == "__main__":
    main()
