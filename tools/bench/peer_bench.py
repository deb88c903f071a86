#!/usr/bin/env python3
"""Afterglow against Mitsuba 3 on the same scene and cores, at equal work, in one run.

For light sampling on (our NEE + MIS against Mitsuba's `path`) and off (our
paper tracer against Mitsuba following the BSDF's ray only), and for each spp of
--spp (1 and 16: one call at 1 spp carries Mitsuba's launch cost, 16 amortise it),
runs rounds of `afterglow bench` and `tools/eval/mitsuba_peer.py --time`,
interleaved, each after warm-up, and prints samples per second from the wall time
of a render on both sides (ours: a frame from submit to finish, without
accumulation; Mitsuba: one mi.render call), our raytrace stage's GPU time beside
it, and both ratios.

    python3 tools/bench/peer_bench.py --scene scenes/paper.json --size 1280x720 --spp 1,16 --rounds 3
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools", "eval"))
import evalkit  # noqa: E402  (cpu_model)


def ours(exe, scene, size, spp, lights, frames):
    """(Msamples/s from the frame's wall time, Msamples/s of the raytrace stage's GPU time, driver)."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([exe, "bench", scene, "--size", size, "--spp", str(spp), "--frames", str(frames),
                        "--repeat", "1", "--warmup", "2", "--light-sampling", lights, "--json", out.name],
                       check=True, stdout=subprocess.DEVNULL)
        d = json.load(open(out.name))
    c = d["configs"][0]
    w, h = map(int, size.split("x"))
    return w * h * spp / c["frame_wall_ms"]["median"] / 1e3, c["raytrace_msamples_per_s"], d["driver"]


def peer(scene, size, spp, lights, frames):
    """(Msamples/s from the wall time of mi.render, renderer, integrator)."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([sys.executable, os.path.join(ROOT, "tools", "eval", "mitsuba_peer.py"), scene, "--size", size,
                        "--spp", str(spp), "--light-sampling", lights, "--time", "--warmup", "2", "--repeat",
                        str(frames), "--json", out.name], check=True, stdout=subprocess.DEVNULL)
        d = json.load(open(out.name))
    return d["msamples_per_s"], d["renderer"], d["integrator"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", default=os.path.join(ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "scenes", "paper.json"))
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--spp", default="1,16", help="comma-separated spp of each call")
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    spps = [int(x) for x in a.spp.split(",")]
    cases = [(lights, spp) for lights in ("on", "off") for spp in spps]
    res = {c: {"wall": [], "gpu": [], "peer": []} for c in cases}
    names = {}
    for r in range(a.rounds):
        for c in cases:
            lights, spp = c
            wall, gpu, names["ours"] = ours(a.exe, a.scene, a.size, spp, lights, a.frames)
            res[c]["wall"].append(wall)
            res[c]["gpu"].append(gpu)
            p, names["peer"], names["peer-" + lights] = peer(a.scene, a.size, spp, lights, a.frames)
            res[c]["peer"].append(p)
        print("round %d/%d done" % (r + 1, a.rounds), file=sys.stderr)
    print("%s, %s, %d rounds x %d frames after 2 of warm-up, interleaved, medians over rounds; %s. Ours: %s "
          "(wall: a frame from submit to finish, without accumulation; GPU: the raytrace stage's timestamps); peer: "
          "%s (wall time of one mi.render call).\n" % (
              os.path.basename(a.scene), a.size, a.rounds, a.frames, evalkit.cpu_model(), names["ours"],
              names["peer"]))
    print("| light sampling | spp a call | ours Msamples/s, wall | ours Msamples/s, GPU | Mitsuba integrator | "
          "Mitsuba Msamples/s, wall | ours / Mitsuba, wall | ours (GPU) / Mitsuba |")
    print("|---|---:|---:|---:|---|---:|---:|---:|")
    for c in cases:
        w, g, p = (statistics.median(res[c][k]) for k in ("wall", "gpu", "peer"))
        print("| %s | %d | %.2f | %.2f | `%s` | %.2f | %.2fx | %.2fx |" % (
            c[0], c[1], w, g, names["peer-" + c[0]], p, w / p, g / p))


if __name__ == "__main__":
    main()
