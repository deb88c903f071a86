#!/usr/bin/env python3
"""Assembles docs/results/denoise.md, the denoise section of docs/results.md, from the
Markdown tables tools/eval/denoise_eval.py wrote (--md) and the clamp's bias table
(tools/eval/clamp_bias.py --denoise), with the image strips found in docs/results.

    python3 tools/eval/denoise_eval.py --oidn --strips docs/results --md out/denoise-moving.md
    python3 tools/eval/denoise_eval.py --scenes cover --paths orbit:1,truck:0.05 --oidn --strips docs/results --md out/denoise-cover.md
    python3 tools/eval/denoise_eval.py --still 256 --scenes paper,glass-checker --md out/denoise-still.md
    python3 tools/eval/denoise_eval.py --edges --md out/denoise-edges.md
    python3 tools/eval/clamp_bias.py --denoise --ks 1,2,3 > out/denoise-bias.md
    python3 tools/eval/denoise_results.py --header docs/results/denoise-header.md --summary docs/results/denoise-summary.md

The header and the summary (what the numbers say) are written by hand, as they name the machine
and read the tables; this script only puts the pieces in order, so that a new run's tables replace
the old ones.
"""
import argparse
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--header", required=True)
    ap.add_argument("--summary", required=True)
    ap.add_argument("--tables", default="out/denoise-moving.md,out/denoise-cover.md,out/denoise-still.md,"
                    "out/denoise-edges.md,out/denoise-bias.md")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "results", "denoise.md"))
    a = ap.parse_args()
    parts = [open(a.header).read().rstrip() + "\n"]
    for t in a.tables.split(","):
        if os.path.exists(t):
            parts.append(open(t).read().strip() + "\n")
    strips = sorted(f for f in os.listdir(os.path.dirname(a.out)) if f.startswith("denoise-") and f.endswith(".png"))
    parts.append("Image strips at frame 44 (reference | off | svgf | OIDN on the raw frame):\n\n" +
                 "".join(f"- `{f[8:-4]}`: ![{f[8:-4]}](results/{f})\n" for f in strips))
    parts.append(open(a.summary).read().strip() + "\n")
    with open(a.out + ".tmp", "w") as f:
        f.write("\n".join(parts))
    os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
