#!/usr/bin/env python3
"""Soak: a long run of the frame loop, checked for what accumulates over time.

  render  10,000 frames (default) of a moving camera with reproject at 64x36,
          with --debug-inject-nonfinite: `afterglow dump` writes the pipeline's
          images every 100 frames, so each file marks a frame for the memory
          sample, and the last one's history is counted for non-finite values.
  view    2,000 frames (default) of the viewer under Xvfb, the window resized
          every 100 frames (at 50, 150, ...: both sizes are seen before frame
          100), a frame dump (F9) every 100 frames, the same checks.

Both also dump frame 20, so that the first use of the read-back and dump path
(its buffers, the debug pipeline variant) is behind the baseline.

The resident set (VmRSS) is sampled when each marker file appears; the first
sample at or after frame 100 is the baseline. It fails (exit 1) when a later
sample exceeds the baseline by more than --max-growth (default 1 %), or when
the last dump's history holds a non-finite value.

  python3 tools/bench/soak.py render build/afterglow
  python3 tools/bench/soak.py view build/afterglow --frames 2000
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "eval"))
import evalkit  # noqa: E402  (OpenEXR is imported there)

SCENE = os.path.join(evalkit.ROOT, "scenes", "paper.json")


def rss_kib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def watch(cmd, folder, pattern, env=None):
    """Runs cmd; each time a file matching pattern appears in folder, samples
    the process's RSS. Returns (exit code, [(frame, rss KiB)], stdout, stderr, seconds)."""
    rx = re.compile(pattern)
    out = tempfile.TemporaryFile()
    err = tempfile.TemporaryFile()
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=out, stderr=err, env=env)
    # The viewer runs under xvfb-run: sample the afterglow process itself.
    target = None
    seen, samples = set(), []
    while p.poll() is None:
        if target is None:
            target = find_afterglow(p.pid)
        names = os.listdir(folder) if os.path.isdir(folder) else []
        for n in sorted(names):
            m = rx.match(n)
            if m and n not in seen:
                seen.add(n)
                r = rss_kib(target) if target else None
                if r is not None:
                    samples.append((int(m.group(1)), r))
        time.sleep(0.005)
    out.seek(0)
    err.seek(0)
    return p.returncode, sorted(samples), out.read().decode(), err.read().decode(), time.monotonic() - t0


def find_afterglow(pid):
    """pid itself, or the afterglow process below it (xvfb-run starts it in a shell)."""
    try:
        with open(f"/proc/{pid}/comm") as f:
            if f.read().strip() == "afterglow":
                return pid
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            kids = [int(k) for k in f.read().split()]
    except OSError:
        return None
    for k in kids:
        found = find_afterglow(k)
        if found:
            return found
    return None


def history_nonfinite(exr_path):
    """Non-finite values in the dump's history layers (accumulated, history, count)."""
    import OpenEXR
    bad = 0
    with OpenEXR.File(exr_path) as f:
        for name, ch in f.channels().items():
            if name.split(".")[0] in ("accumulated", "history", "count"):
                bad += int(np.count_nonzero(~np.isfinite(np.asarray(ch.pixels, dtype=np.float64))))
    return bad


def verdict(kind, samples, nonfinite, max_growth, frames, seconds):
    base = next(((f, r) for f, r in samples if f >= 100), None)
    if base is None:
        print(f"soak {kind}: no memory sample at or after frame 100", file=sys.stderr)
        return 1
    later = [(f, r) for f, r in samples if f > base[0]]
    peak = max(later, key=lambda s: s[1]) if later else base
    last = samples[-1]
    growth = (peak[1] - base[1]) / base[1]
    print(f"soak {kind}: {frames} frames in {seconds:.0f} s; RSS {base[1] / 1024:.1f} MiB at frame {base[0]}, "
          f"peak {peak[1] / 1024:.1f} MiB at frame {peak[0]} ({100 * growth:+.2f} %), "
          f"{last[1] / 1024:.1f} MiB at frame {last[0]} ({len(samples)} samples); "
          f"{nonfinite} non-finite values in the last dump's history")
    ok = True
    if growth > max_growth:
        print(f"soak {kind}: FAILED: resident memory grew {100 * growth:.2f} % after frame {base[0]} "
              f"(limit {100 * max_growth:.1f} %)", file=sys.stderr)
        ok = False
    if nonfinite:
        print(f"soak {kind}: FAILED: {nonfinite} non-finite values in the history", file=sys.stderr)
        ok = False
    return 0 if ok else 1


def soak_render(a, work):
    frames = a.frames
    # Frame 20's dump warms the read-back path up before the baseline at 100.
    listed = sorted({20, frames - 1, *range(100, frames, 100)})
    folder = os.path.join(work, "dump")
    cmd = [a.afterglow, "dump", a.scene, "--size", a.size, "--frames", ",".join(map(str, listed)),
           "--camera-path", "orbit:0.5", "--accumulate", "reproject", "--debug-inject-nonfinite",
           "--cache-dir", "none", "--out", folder]
    code, samples, out, err, seconds = watch(cmd, folder, r"frame_(\d+)\.exr$")
    if code != 0:
        print(f"soak render: afterglow exited {code}\n{err}", file=sys.stderr)
        return 1
    last = re.findall(r"(\d+) non-finite values in the history", out)
    printed = int(last[-1]) if last else -1
    injected = re.findall(r"(\d+) non-finite samples replaced", out)
    if not injected or int(injected[-1]) == 0:
        print("soak render: the debug switch injected nothing", file=sys.stderr)
        return 1
    counted = history_nonfinite(os.path.join(folder, f"frame_{frames - 1:04d}.exr"))
    if printed != counted:
        print(f"soak render: the dump printed {printed} non-finite values, its file has {counted}", file=sys.stderr)
        return 1
    if a.verbose:
        print(" ".join(f"{f}:{r}" for f, r in samples))
    return verdict("render", samples, counted, a.max_growth, frames, seconds)


def soak_view(a, work):
    frames = a.frames
    w, h = (int(v) for v in a.size.split("x"))
    lines = []
    for f in range(50, frames, 100):
        big = (f // 100) % 2 == 0
        lines.append(f"{f} resize {w + 32 if big else w} {h + 18 if big else h}")
    # Frame 20's dump warms the dump path up before the baseline at 100.
    for f in sorted({20, frames - 1, *range(100, frames, 100)}):
        lines.append(f"{f} key F9")
    lines.append(f"{frames} quit")
    script = os.path.join(work, "script.txt")
    with open(script, "w") as s:
        s.write("\n".join(sorted(lines, key=lambda l: int(l.split()[0]))) + "\n")
    folder = os.path.join(work, "shots")
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", a.afterglow, "view", a.scene, "--size", a.size,
           "--camera-path", "orbit:0.5", "--accumulate", "reproject", "--debug-inject-nonfinite",
           "--present", "immediate", "--cache-dir", "none", "--script", script, "--out", folder]
    code, samples, out, err, seconds = watch(cmd, folder, r"view-(\d+)-dump\.exr$")
    if code != 0:
        print(f"soak view: the viewer exited {code}\n{out}\n{err}", file=sys.stderr)
        return 1
    if f"viewed {frames} frames" not in out:
        print(f"soak view: the viewer did not run {frames} frames\n{out}", file=sys.stderr)
        return 1
    resizes = sum(1 for l in lines if " resize " in l)
    if out.count("resized to") != resizes:
        print(f"soak view: {out.count('resized to')} of {resizes} resizes happened\n{out}", file=sys.stderr)
        return 1
    dumps = sorted(n for n in os.listdir(folder) if n.endswith("-dump.exr"))
    counted = history_nonfinite(os.path.join(folder, dumps[-1]))
    if a.verbose:
        print(" ".join(f"{f}:{r}" for f, r in samples))
    return verdict("view", samples, counted, a.max_growth, frames, seconds)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=["render", "view"])
    ap.add_argument("afterglow")
    ap.add_argument("--scene", default=SCENE)
    ap.add_argument("--frames", type=int, default=None, help="default 10000 (render), 2000 (view)")
    ap.add_argument("--size", default="64x36")
    ap.add_argument("--max-growth", type=float, default=0.01, help="allowed RSS growth after frame 100 (fraction)")
    ap.add_argument("--verbose", action="store_true", help="print every (frame, RSS KiB) sample")
    a = ap.parse_args()
    if a.frames is None:
        a.frames = 10000 if a.kind == "render" else 2000
    if a.frames < 300:
        ap.error("--frames: at least 300 (the baseline is at frame 100)")
    with tempfile.TemporaryDirectory(prefix="afterglow-soak-") as work:
        return soak_render(a, work) if a.kind == "render" else soak_view(a, work)


if __name__ == "__main__":
    sys.exit(main())
