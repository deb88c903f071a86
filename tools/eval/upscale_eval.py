#!/usr/bin/env python3
"""Would rendering at half the size and upscaling make the window's frame both fast and good?

The window's frame (render --realtime) at --size against the same frame rendered at half the width
and height and brought to --size by an upscale with an exact guide: evalkit.guided_upscale, whose guide is
the exact object at every point of the full-size pixels (a CPU ray cast, 2x2 points a pixel), taken
to cost nothing. So the half-size rows are a bound for a spatial upscale guided by what the pixels
see: a pass in the engine would take time, and its guide would be its own rays'.

At equal wall time, as realtime_eval.py measures it: the camera moves at a fixed speed per second, a
method's frame time (its stages' GPU time, `afterglow bench --steady`, median of --rounds interleaved
rounds) sets its step, and the error is over the frames of the last --window seconds of --seconds.
The floor row is what the upscale alone loses: the half-size reference (converged) upscaled, against
the full-size reference.

    python3 tools/eval/upscale_eval.py --size 640x360
"""
import argparse
import json
import os
import statistics
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit as ek  # noqa: E402
import realtime_eval as rt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    rt.equal_time_args(ap, "640x360", "orbit,truck")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    if w % 2 or h % 2:
        sys.exit("upscale_eval.py: --size %s: the width and height must be even" % a.size)
    half = "%dx%d" % (w // 2, h // 2)
    with open(a.scene) as f:
        scene = json.load(f)
    ek.require_ray_cast(scene)  # the guide is its ray cast: before minutes of benches
    base, max_depth = ek.scene_camera(scene)
    sizes = {"full": a.size, "half": half}
    lines = []
    say = lambda s="": (print(s), lines.append(s), sys.stdout.flush())
    with tempfile.TemporaryDirectory() as work:
        eng = ek.Engine(a.bin, a.cache, work)
        ref = lambda pose, size=a.size: eng.reference(a.scene, pose, size, a.ref_spp, max_depth, 0, lights="on")
        paths = a.paths.split(",")
        times, device = {}, "?"
        for _ in range(a.rounds):
            for kind in paths:
                for m, size in sizes.items():
                    ms, device = rt.bench_ms(eng, a.scene, "%s:%g" % (kind, rt.SPEEDS[kind] / 60.0), size,
                                             ["--realtime"], a.bench_frames)
                    times.setdefault((kind, m), []).append(ms)
        say("CPU: %s; device: %s; %s, the half size %s, paper scene, 1 spp a frame, the window's defaults "
            "(render --realtime), references %d spp (light sampling)" % (ek.cpu_model(), device, a.size, half,
                                                                        a.ref_spp))
        say()
        say("| path | %s, every pixel | %s, upscaled (a bound) |" % (a.size, half))
        say("|---|---:|---:|")
        for kind in paths:
            cells = []
            for m, size in sizes.items():
                ms = statistics.median(times[(kind, m)])
                spec = "%s:%.6g" % (kind, rt.SPEEDS[kind] * ms / 1000.0)
                n = max(8, int(round(a.seconds * 1000.0 / ms)))
                first = max(0, n - max(1, int(round(a.window * 1000.0 / ms))))
                got = rt.render(eng, a.scene, spec, n, size, ["--realtime"], first)
                poses = {i: ek.path_pose(base, spec, i) for i in range(first, n, a.stride)}
                xs = [got[i] if m == "full" else ek.guided_upscale(got[i], scene, p, w, h) for i, p in poses.items()]
                e, fl = rt.both(xs, [ref(p) for p in poses.values()])
                cells.append("%.1f ms (%d frames), relMSE %.4f, FLIP %.3f" % (ms, n, e, fl))
            say("| %s | %s |" % (kind, " | ".join(cells)))
        # The floor: a converged half-size image upscaled, one second along each path.
        # Where its error lies: the shares of the pixels that see each kind of surface (and of those beside
        # another kind: the edges), and how far two references of other seeds are apart (their own noise).
        floor, shares, noise = [], {}, []
        kinds = {"diffuse": 1, "mirror and glass": 2, "the light": 3, "sky": 0}
        for kind in paths:
            pose = ek.path_pose(base, "%s:%g" % (kind, rt.SPEEDS[kind] / 60.0), 60)
            full = ref(pose)
            up = ek.guided_upscale(ref(pose, half), scene, pose, w, h)
            floor.append(rt.both([up], [full]))
            fl, rel = ek.flip_map(up, full), ek.rel_error(up, full)
            cls = ek.first_hit_classes(scene, pose, w, h)
            pad = np.pad(cls, 1, mode="edge")
            edge = np.zeros_like(cls, dtype=bool)
            for dy in range(3):
                for dx in range(3):
                    edge |= pad[dy:dy + h, dx:dx + w] != cls
            for name, m in list({k: cls == c for k, c in kinds.items()}.items()) + [("edges", edge)]:
                shares.setdefault(name, []).append((m.mean(), fl[m].sum() / fl.sum() if fl is not None else float("nan"),
                                                    rel[m].sum() / rel.sum()))
            other = eng.reference(a.scene, pose, a.size, a.ref_spp, max_depth, 1, lights="on")
            noise.append(rt.both([other], [full]))
        say("| the upscale alone (the half-size reference upscaled) | - | relMSE %.4f, FLIP %.3f |" % (
            statistics.median(f[0] for f in floor), statistics.median(f[1] for f in floor)))
        say("| two references of other seeds (their own noise) | relMSE %.4f, FLIP %.3f | - |" % (
            statistics.median(f[0] for f in noise), statistics.median(f[1] for f in noise)))
        say()
        say("The upscale alone: where its error lies (the mean over the paths' poses):")
        say()
        say("| pixels that see | of the image | of its FLIP | of its relMSE |")
        say("|---|---:|---:|---:|")
        for name, v in shares.items():
            say("| %s | %s |" % (name, " | ".join("%.1f %%" % (100 * statistics.mean(x[i] for x in v)) for i in range(3))))
        say()
        say("Equal wall time: the camera at %s a second, %.1f s of frames, the error (median relMSE and FLIP) "
            "over every %dth frame of the last %.2f s; the upscale's own time taken as 0." % (
                ", ".join("%s %g" % (k, rt.SPEEDS[k]) for k in paths), a.seconds, a.stride, a.window))
    if a.md:
        with open(a.md, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
