#!/usr/bin/env python3
"""Variants of a render measured against each other in one run, interleaved.

Each --variant is a set of extra `afterglow bench` arguments, optionally led by
environment assignments: "LP_NUM_THREADS=2 --tile-order linear", and by
exe=PATH to run another build (an earlier commit's, to measure a change). Every round runs
every scene with every variant once, in turn, so that the machine's drift falls on
all of them alike (this machine's timings swing 20-50 % between runs). Prints a
Markdown table of each stage's median over rounds of the runs' median frames, the
fastest run, and the speed-up against the first variant.

    python3 tools/bench/bench_compare.py --scenes scenes/paper.json --rounds 4 \\
        --variant "LP_NUM_THREADS=2 --tile-order linear" --variant "LP_NUM_THREADS=2 --tile-order spread"
    python3 tools/bench/bench_compare.py --variant=--generic --variant= --scenes scenes/diffuse.json
"""
import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile


def split_variant(text):
    env, args = {}, []
    for tok in shlex.split(text):
        if not args and "=" in tok and not tok.startswith("-"):
            k, v = tok.split("=", 1)
            env[k] = v
        else:
            args.append(tok)
    return env, args


def bench(exe, scene, common, variant):
    env_extra, args = split_variant(variant)
    exe = env_extra.pop("exe", exe)
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        env = dict(os.environ, **env_extra)
        cmd = [exe, "bench", scene] + common + args + ["--repeat", "1", "--json", out.name]
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
        data = json.load(open(out.name))
    c = data["configs"][0]
    return {k: c[k + "_ms"]["median"] for k in ("raytrace", "accumulate", "tonemap", "extra", "denoise", "frame_wall")
            if k + "_ms" in c}, data


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", default="build/afterglow")
    ap.add_argument("--scenes", default="scenes/paper.json", help="comma-separated scene files")
    ap.add_argument("--bench-args", default="--size 1280x720 --spp 1 --frames 8 --warmup 2",
                    help="arguments every run gets")
    ap.add_argument("--variant", action="append", required=True,
                    help="extra bench arguments; write --variant=--generic for one that starts with a dash")
    ap.add_argument("--stages", default="raytrace",
                    help="comma-separated: raytrace, accumulate, tonemap, frame_wall (the first gives the speed-up)")
    ap.add_argument("--rounds", type=int, default=4)
    args = ap.parse_args()

    common = shlex.split(args.bench_args)
    scenes = args.scenes.split(",")
    times = {(s, v): [] for s in scenes for v in args.variant}
    drivers = {}
    meta = {}
    for r in range(args.rounds):
        for s in scenes:
            for v in args.variant:
                t, meta = bench(args.exe, s, common, v)
                times[(s, v)].append(t)
                drivers[v] = meta["driver"].replace("llvmpipe ", "")
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)

    print(f"Device: {meta['device']}; `{args.bench_args}`, camera path {meta['camera_path']}; "
          f"{args.rounds} rounds, interleaved.\n")
    stages = args.stages.split(",")
    head = " | ".join(f"{st} ms median (fastest run)" for st in stages)
    print(f"| scene | variant | driver | {head} | speed-up vs first ({stages[0]}) |")
    print("|---|---|---|" + "---:|" * (len(stages) + 1))
    for s in scenes:
        base = None
        for v in args.variant:
            cells = []
            for st in stages:
                # A stage the variant does not run (extra without extra samples) has no time.
                runs = [t.get(st, -1.0) for t in times[(s, v)]]
                med = statistics.median(runs)
                cells.append("-" if med < 0 else f"{med:.1f} ({min(runs):.1f})")
            first = statistics.median([t[stages[0]] for t in times[(s, v)]])
            base = base or (first if first > 0 else None)
            speed = f"{base / first:.2f}x" if base and first > 0 else "-"
            print(f"| {os.path.basename(s)} | `{v or '(none)'}` | {drivers[v]} | {' | '.join(cells)} | {speed} |")


if __name__ == "__main__":
    main()
