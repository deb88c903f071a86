#!/usr/bin/env python3
"""The window's frame (render --realtime) against tracing every pixel: error at
equal wall time and at equal frames, and the frames to recover after a cut.

Equal wall time is what a viewer sees: the camera moves at a fixed speed per
second, so a method that renders faster takes smaller steps and more frames in
the same seconds. For each method the frame time is measured first (`afterglow
bench --steady` with its flags: the frame's GPU time, its stages' medians over --bench-frames
after 16 of warm-up, in --rounds rounds over every path and method in turn, the
median of the rounds), then the path is rendered for --seconds of simulated time at
that rate, and its frames of the last --window seconds (every --stride-th)
are compared with converged references of their poses (light sampling on,
--ref-spp, cached): relMSE over the image, its median over those frames.

Equal frames: the same per-frame step for every method (orbit:1, truck:0.03),
frames --frames-16+1..--frames. After a cut (a jump of 90 degrees around the
orbit at frame 24, then orbit:1 on): relMSE per frame after it, and the frames
until it is within 25 % of the method's own error before the cut (frames 16-23).

    python3 tools/eval/realtime_eval.py --size 320x180
    python3 tools/eval/realtime_eval.py --quick     # a small run, for a try
"""
import argparse
import json
import os
import statistics
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit as ek  # noqa: E402

# name: (flags, what it is)
METHODS = {
    "window": (["--realtime"], "render --realtime: the window's defaults (denoise svgf, every pixel traced)"),
    "window-half": (["--realtime", "--trace-fraction", "0.5"], "the same with half the pixels traced"),
    "window-quarter": (["--realtime", "--trace-fraction", "0.25"], "the same with a quarter of the pixels traced"),
    "window-halfdn": (["--realtime", "--denoise-resolution", "half"],
                      "the window's defaults with the a-trous passes at half resolution"),
    "window-halfdn3": (["--realtime", "--denoise-resolution", "half", "--denoise-passes", "3"],
                       "the same with three a-trous passes"),
    "window-p3": (["--realtime", "--denoise-passes", "3"], "the window's defaults with three a-trous passes"),
    "full-off": (["--trace-fraction", "1", "--denoise", "off"], "every pixel traced, no denoise"),
    "quarter-off": (["--trace-fraction", "0.25", "--denoise", "off"], "a quarter traced, no denoise"),
}
SPEEDS = {"orbit": 15.0, "pan": 6.0, "truck": 0.4, "dolly": 0.4}  # degrees or metres a second
FIXED = ["orbit:1", "truck:0.03"]


def bench_ms(eng, scene, path, size, flags, frames):
    """A frame's GPU time (ms) of one method: the sum of its stages' medians, as `afterglow bench --steady`
    measures them (steadier than the frame's wall time, which adds the submit and the fence at each frame)."""
    f = list(flags)
    if "--realtime" in f:  # bench has no --realtime: the window's defaults, spelled out
        f.remove("--realtime")
        for k, v in {"--trace-fraction": "1", "--denoise": "svgf"}.items():
            if k not in f:
                f += [k, v]
    res, device = eng.bench(scene, path, size, [1], ["--accumulate", "reproject"] + f, "on", frames, 16)
    return sum(res[1][0].values()), device


def render(eng, scene, path, frames, size, flags, first, seed=1):
    """The colour of frames first..frames-1 (the ones before rendered unwritten, the history the same)."""
    got = eng.frames(scene, path, frames, size, 1, flags, seed, lights="on", first=first, layers=False)
    return {i: v[0] for i, v in got.items()}


def rel_mse(x, ref):
    return ek.metrics(x, ref, None)[0]


def both(xs, refs):
    """Median relMSE and median FLIP (tonemapped, as the window shows it) over pairs of frames."""
    return (statistics.median(rel_mse(x, r) for x, r in zip(xs, refs)),
            statistics.median(ek.flip_error(x, r) for x, r in zip(xs, refs)))


def equal_time_args(ap, size, paths):
    """The options of an equal-wall-time run, for this script and upscale_eval.py."""
    ap.add_argument("--bin", default=os.path.join(ek.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(ek.ROOT, "scenes", "paper.json"))
    ap.add_argument("--size", default=size)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--window", type=float, default=0.5)
    ap.add_argument("--stride", type=int, default=4)
    ap.add_argument("--bench-frames", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3, help="timing rounds, interleaved over paths and methods")
    ap.add_argument("--ref-spp", type=int, default=512)
    ap.add_argument("--paths", default=paths)
    ap.add_argument("--cache", default=os.path.join(ek.ROOT, "out", "reference-cache"))
    ap.add_argument("--md", help="also write the tables to this file")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    equal_time_args(ap, "320x180", ",".join(SPEEDS))
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    if a.quick:
        a.size, a.seconds, a.window, a.stride, a.frames, a.ref_spp, a.bench_frames = "96x54", 0.5, 0.25, 4, 24, 128, 8
    methods = a.methods.split(",")
    with open(a.scene) as f:
        base, max_depth = ek.scene_camera(json.load(f))
    lines = []
    say = lambda s="": (print(s), lines.append(s), sys.stdout.flush())
    with tempfile.TemporaryDirectory() as work:
        eng = ek.Engine(a.bin, a.cache, work)
        ref = lambda pose: eng.reference(a.scene, pose, a.size, a.ref_spp, max_depth, 0, lights="on")

        # Equal wall time: the frame times first, interleaved over rounds.
        rows = {}
        device = "?"
        times = {}
        for _ in range(a.rounds):
            for kind in a.paths.split(","):
                for m in methods:
                    ms, device = bench_ms(eng, a.scene, "%s:%g" % (kind, SPEEDS[kind] / 60.0), a.size, METHODS[m][0],
                                          a.bench_frames)
                    times.setdefault((kind, m), []).append(ms)
        for kind in a.paths.split(","):
            for m in methods:
                flags = METHODS[m][0]
                ms = statistics.median(times[(kind, m)])
                step = SPEEDS[kind] * ms / 1000.0
                spec = "%s:%.6g" % (kind, step)
                n = max(8, int(round(a.seconds * 1000.0 / ms)))
                first = max(0, n - max(1, int(round(a.window * 1000.0 / ms))))
                got = render(eng, a.scene, spec, n, a.size, flags, first)
                frames = range(first, n, a.stride)
                rows[(kind, m)] = (ms, n) + both([got[i] for i in frames],
                                                 [ref(ek.path_pose(base, spec, i)) for i in frames])
        say("CPU: %s; device: %s; %s, paper scene, 1 spp a frame, references %d spp (light sampling)" % (
            ek.cpu_model(), device, a.size, a.ref_spp))
        say()
        say("Equal wall time: the camera at %s a second; %.1f s of frames, error over the last %.2f s "
            "(median relMSE of every %dth frame); frame times the median of %d interleaved rounds." % (
                ", ".join("%s %g" % kv for kv in SPEEDS.items()), a.seconds, a.window, a.stride, a.rounds))
        say()
        say("| path | " + " | ".join(methods) + " |")
        say("|---|" + "---:|" * len(methods))
        for kind in a.paths.split(","):
            cells = ["%.2f ms, %.4f, %.3f" % (rows[(kind, m)][0], rows[(kind, m)][2], rows[(kind, m)][3])
                     for m in methods]
            say("| %s | %s |" % (kind, " | ".join(cells)))
        say()
        say("Cells: a frame's GPU time, relMSE, FLIP. Methods: " + "; ".join("%s = %s" % (m, METHODS[m][1]) for m in methods))

        # Equal frames.
        say()
        say("Equal frames (same step a frame), median relMSE and FLIP of frames %d-%d (every 2nd):" % (
            a.frames - 15, a.frames))
        say()
        say("| path | " + " | ".join(methods) + " |")
        say("|---|" + "---:|" * len(methods))
        for spec in FIXED:
            cells = []
            for m in methods:
                got = render(eng, a.scene, spec, a.frames, a.size, METHODS[m][0], a.frames - 16)
                frames = range(a.frames - 16, a.frames, 2)
                cells.append("%.4f, %.3f" % both([got[i] for i in frames], [ref(ek.path_pose(base, spec, i))
                                                                             for i in frames]))
            say("| %s | %s |" % (spec, " | ".join(cells)))

        # Recovery after a cut: orbit:1, a 90-degree jump at frame 24, orbit:1 on.
        cut = 24
        poses = [ek.path_pose(base, "orbit:1", i if i < cut else i + 90) for i in range(cut + 24)]
        path_file = os.path.join(work, "cut.json")
        with open(path_file, "w") as f:
            json.dump({"format": "afterglow-camera-path", "version": 1,
                       "frames": [{k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in p.items()}
                                  for p in poses]}, f)
        refs = {i: ref(poses[i]) for i in range(16, cut + 24)}
        say()
        say("After a cut (frame %d: 90 degrees around the orbit, then orbit:1): relMSE at frames +0, +1, +2, +4, "
            "+8 after it, the error before it (frames 16-23) and the frames until within 25 %% of that:" % cut)
        say()
        say("| method | +0 | +1 | +2 | +4 | +8 | before the cut | frames to recover |")
        say("|---|---:|---:|---:|---:|---:|---:|---:|")
        for m in methods:
            got = render(eng, a.scene, path_file, cut + 24, a.size, METHODS[m][0], 16)
            steady = statistics.median(rel_mse(got[i], refs[i]) for i in range(16, cut))
            e = [rel_mse(got[cut + k], refs[cut + k]) for k in range(24)]
            rec = next((k for k in range(24) if e[k] <= 1.25 * steady), None)
            say("| %s | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %s |" % (
                m, e[0], e[1], e[2], e[4], e[8], steady, rec if rec is not None else "> 23"))
    if a.md:
        with open(a.md, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
