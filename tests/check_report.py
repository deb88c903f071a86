#!/usr/bin/env python3
"""Runs the report in --quick mode and checks real properties of its output."""
import csv
import json
import math
import os
import subprocess
import sys

binary, out = sys.argv[1], sys.argv[2]
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
subprocess.run([sys.executable, os.path.join(root, "tools", "report.py"), "--quick", "--bin", binary, "--out", out,
                "--cache", os.path.join(out, "cache")], check=True)

rows = list(csv.DictReader(open(os.path.join(out, "results.csv"))))
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def series(path, spp, mode, variant=None):
    variant = variant or ("chain+extra4" if mode == "reproject" else "-")  # the default
    return [r for r in rows if r["path"] == path and int(r["spp"]) == spp and r["accumulate"] == mode
            and r["reproject"] == variant]


def mean(rs, key):
    v = [float(r[key]) for r in rs]
    return sum(v) / len(v)


# The grid (2 paths x 2 spp x 2 modes), and on the moving path plain accumulation, the paper's reprojection
# and the chain without extra samples.
check(len(rows) == (2 * 2 * 2 + 3) * 8, "one row per scene path, spp, mode, variant and frame: %d" % len(rows))
for r in rows:
    check(math.isfinite(float(r["relmse"])) and float(r["relmse"]) >= 0, "finite relMSE: %s" % r)
    check(float(r["gpu_ms"]) > 0, "GPU time recorded: %s" % r)
# Error falls with spp without accumulation (4x the samples: markedly lower).
for path in ("static", "orbit:2"):
    check(mean(series(path, 4, "none"), "rmse") < 0.75 * mean(series(path, 1, "none"), "rmse"),
          "RMSE falls with spp on %s" % path)
# Accumulation converges on a still camera: the last frame beats the first and 1 spp without it.
st = series("static", 1, "reproject")
check(float(st[-1]["rmse"]) < 0.6 * float(st[0]["rmse"]), "static accumulation converges")
check(float(st[-1]["rmse"]) < mean(series("static", 1, "none"), "rmse"), "accumulated beats raw 1 spp")
check(all(float(r["rejected_fraction"]) == 0 for r in st[1:]), "a still camera rejects nothing after frame 0")
check(float(st[0]["rejected_fraction"]) == 1, "frame 0 has no history")
orb = series("orbit:2", 1, "reproject")
check(all(0 < float(r["rejected_fraction"]) < 0.5 for r in orb[1:]), "an orbit rejects some pixels, not most")
check(float(orb[-1]["rmse"]) < mean(series("orbit:2", 1, "none"), "rmse"), "reprojection beats raw under orbit")
# Mirror and glass pixels under orbit: through the chain they beat the paper's reprojection.
late = lambda rs: [r for r in rs if int(r["frame"]) >= 4]
chain_s = mean(late(series("orbit:2", 1, "reproject", "chain")), "relmse_specular")
paper_s = mean(late(series("orbit:2", 1, "reproject", "paper")), "relmse_specular")
check(chain_s < 0.5 * paper_s, "mirror and glass: chain %.4g against paper %.4g" % (chain_s, paper_s))
for name in ("error-vs-time-paper.png", "error-over-frames-paper.png", "recovery.png", "summary.json"):
    check(os.path.getsize(os.path.join(out, name)) > 1000, "%s written" % name)
summary = json.load(open(os.path.join(out, "summary.json")))
check(summary["references_rendered"] + summary["references_cached"] >= 9, "references counted")
check(sorted(summary["recovery"]) == ["paper orbit:2 chain", "paper orbit:2 chain+extra4"],
      "a recovery curve for the moving path only, without and with extra samples: %s" % list(summary["recovery"]))
for k in ("paper orbit:2 chain", "paper orbit:2 chain+extra4"):
    check(len(summary["recovery"].get(k, {})) >= 1, "the recovery curve %s has points" % k)

if failures:
    print("report check failed:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("report check: %d rows, all properties hold" % len(rows))
