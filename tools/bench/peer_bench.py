#!/usr/bin/env python3
"""Our raytrace stage against Mitsuba 3 on the same scene and cores, in one run.

For light sampling on (our NEE + MIS against Mitsuba's `path`) and off (our
paper tracer against Mitsuba following the BSDF's ray only), runs rounds of
`afterglow bench` and `tools/eval/mitsuba_peer.py --time`, interleaved, and prints
each renderer's samples per second (the median over rounds of each run's median
frame) and their ratio.

    python3 tools/bench/peer_bench.py --scene scenes/paper.json --size 1280x720 --spp 1 --rounds 3
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def ours(exe, scene, size, spp, lights, frames):
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([exe, "bench", scene, "--size", size, "--spp", str(spp), "--frames", str(frames),
                        "--repeat", "1", "--warmup", "2", "--light-sampling", lights, "--json", out.name],
                       check=True, stdout=subprocess.DEVNULL)
        d = json.load(open(out.name))
    return d["configs"][0]["raytrace_msamples_per_s"], d["driver"]


def peer(scene, size, spp, lights, frames):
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
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    res = {l: {"ours": [], "peer": []} for l in ("on", "off")}
    names = {}
    for r in range(a.rounds):
        for lights in ("on", "off"):
            s, names["ours"] = ours(a.exe, a.scene, a.size, a.spp, lights, a.frames)
            res[lights]["ours"].append(s)
            p, names["peer"], names["peer-" + lights] = peer(a.scene, a.size, a.spp, lights, a.frames)
            res[lights]["peer"].append(p)
        print("round %d/%d done" % (r + 1, a.rounds), file=sys.stderr)
    print("%s, %s, %d spp, %d rounds x %d frames, interleaved. Ours: raytrace stage (GPU timestamps) on %s; "
          "peer: %s (wall time of mi.render).\n" % (os.path.basename(a.scene), a.size, a.spp, a.rounds, a.frames,
                                                    names["ours"], names["peer"]))
    print("| light sampling | ours Msamples/s | Mitsuba integrator | Mitsuba Msamples/s | ours / Mitsuba |")
    print("|---|---:|---|---:|---:|")
    for lights in ("on", "off"):
        o, p = statistics.median(res[lights]["ours"]), statistics.median(res[lights]["peer"])
        print("| %s | %.2f | `%s` | %.2f | %.2fx |" % (lights, o, names["peer-" + lights], p, o / p))


if __name__ == "__main__":
    main()
