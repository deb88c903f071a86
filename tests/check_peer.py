#!/usr/bin/env python3
"""Mitsuba 3 renders our scene files like we do (tools/eval/mitsuba_peer.py).

Skips (exit 77) where Mitsuba is not installed. Otherwise: the paper scene and
its absorbing variant converge to the same image in both renderers (8x8 block
means within 4 %, the whole image within 1 %), with light sampling on and off,
and so does the cover scene (tools/make_cover.py --fuzz-zero, through the BVH);
a scene Mitsuba cannot express is refused with exit 2 and one line naming the
file and the field, and nothing is written.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(root, "tools", "eval"))
import evalkit  # noqa: E402

try:
    import mitsuba  # noqa: F401
except ImportError:
    print("check_peer: Mitsuba 3 is not installed (python3 -m pip install -r tools/requirements-peer.txt): skipped")
    sys.exit(77)

binary = sys.argv[1]
work = tempfile.mkdtemp(prefix="afterglow-peer-")
failures = []


def blocks(x, b=8):
    h, w = x.shape[0] // b * b, x.shape[1] // b * b
    return x[:h, :w].reshape(h // b, b, w // b, b, 3).mean(axis=(1, 3))


# The cover scene (its metals without fuzz, which Mitsuba has no equivalent for), through our BVH.
cover = os.path.join(work, "cover-fuzz0.json")
subprocess.run([sys.executable, os.path.join(root, "tools", "make_cover.py"), "--fuzz-zero", cover], check=True,
               stderr=subprocess.DEVNULL)

# Without light sampling the caustics and the light come from rare paths: 4x the samples.
for scene, lights, spp in (("paper", "on", 4096), ("paper", "off", 16384), ("paper-tinted", "on", 4096),
                           ("cover-fuzz0", "on", 4096)):
    path = cover if scene == "cover-fuzz0" else os.path.join(root, "scenes", scene + ".json")
    ours, peer = os.path.join(work, "a.exr"), os.path.join(work, "m.exr")
    subprocess.run([binary, "render", path, "--size", "48x32", "--spp", str(spp), "--light-sampling", lights,
                    "--out", ours], check=True, stdout=subprocess.DEVNULL)
    r = subprocess.run([sys.executable, os.path.join(root, "tools", "eval", "mitsuba_peer.py"), path, "--size", "48x32",
                        "--spp", str(spp), "--light-sampling", lights, "--out", peer], capture_output=True, text=True)
    if r.returncode != 0:
        failures.append("%s: mitsuba_peer.py failed: %s" % (scene, r.stderr[-500:]))
        continue
    a, m = evalkit.read_exr(ours)[0], evalkit.read_exr(peer)[0]
    whole = float(m.mean() / a.mean())
    ratio = blocks(m) / np.maximum(blocks(a), 1e-6)
    worst = float(np.abs(ratio - 1).max())
    print("check_peer: %s, light sampling %s: whole image %.4f, worst 8x8 block off by %.2f %%" % (
        scene, lights, whole, 100 * worst))
    if abs(whole - 1) > 0.01 or worst > 0.04:
        failures.append("%s light sampling %s: whole %.4f, worst block %.3f" % (scene, lights, whole, worst))

# What Mitsuba has no equivalent for: one line, exit 2, nothing written.
out = os.path.join(work, "fuzz.exr")
fuzz = os.path.join(work, "fuzz.json")
with open(os.path.join(root, "scenes", "paper.json")) as f:
    text = f.read().replace('"fuzz": 0', '"fuzz": 0.3')
with open(fuzz, "w") as f:
    f.write(text)
r = subprocess.run([sys.executable, os.path.join(root, "tools", "eval", "mitsuba_peer.py"), fuzz, "--size", "8x8", "--spp", "1",
                    "--out", out], capture_output=True, text=True)
if r.returncode != 2 or "materials.mirror.metal.fuzz" not in r.stderr or r.stderr.count("\n") != 1 or os.path.exists(out):
    failures.append("fuzz refused with exit 2 and one line naming the field: got %d, %r" % (r.returncode, r.stderr))

if failures:
    print("check_peer failed:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("check_peer: all properties hold")
