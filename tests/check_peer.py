#!/usr/bin/env python3
"""Mitsuba 3 renders our scene files like we do (tools/eval/mitsuba_peer.py).

Skips (exit 77) where Mitsuba is not installed. Otherwise: the paper scene and
its absorbing variant converge to the same image in both renderers (8x8 block
means within 4 %, the whole image within 1 %), with light sampling on and off,
and so does the cover scene (tools/make_cover.py --fuzz-zero, through the BVH);
so do the mesh scenes, the Cornell box (flat quads, a mesh light sampled by
area, one-sided) and the bunny (69,666 smooth triangles beside the paper's glass
and mirror spheres), within 0.5 % for the whole image and 2.5 % for 20x20 block
means; a scene Mitsuba cannot express (fuzz, a glTF mesh) is refused with exit 2
and one line naming the file and the field, and nothing is written.
"""
import json
import os
import subprocess
import sys
import tempfile
import time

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


blocks = evalkit.block_means  # (x, b=8): the means of x's b x b blocks


def render_both(scene, path, size, spp, args=()):
    """Our image and Mitsuba's of one scene file, with each side's wall time; None (a failure noted) if either fails."""
    ours, peer = os.path.join(work, "a.exr"), os.path.join(work, "m.exr")
    common = ["--size", size, "--spp", str(spp)] + list(args)
    t0 = time.time()
    r = subprocess.run([binary, "render", path] + common + ["--out", ours], stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    t1 = time.time()
    if r.returncode != 0:
        failures.append("%s: afterglow render failed (%d): %s" % (scene, r.returncode, r.stderr[-500:]))
        return None
    r = subprocess.run([sys.executable, os.path.join(root, "tools", "eval", "mitsuba_peer.py"), path] + common +
                       ["--out", peer], capture_output=True, text=True)
    t2 = time.time()
    if r.returncode != 0:
        failures.append("%s: mitsuba_peer.py failed: %s" % (scene, r.stderr[-500:]))
        return None
    return evalkit.read_exr(ours)[0], evalkit.read_exr(peer)[0], t1 - t0, t2 - t1


# The cover scene (its metals without fuzz, which Mitsuba has no equivalent for), through our BVH.
cover = os.path.join(work, "cover-fuzz0.json")
subprocess.run([sys.executable, os.path.join(root, "tools", "make_cover.py"), "--fuzz-zero", cover], check=True,
               stderr=subprocess.DEVNULL)

# Without light sampling the caustics and the light come from rare paths: 4x the samples.
for scene, lights, spp in (("paper", "on", 4096), ("paper", "off", 16384), ("paper-tinted", "on", 4096),
                           ("cover-fuzz0", "on", 4096)):
    path = cover if scene == "cover-fuzz0" else os.path.join(root, "scenes", scene + ".json")
    both = render_both(scene, path, "48x32", spp, ["--light-sampling", lights])
    if both is None:
        continue
    a, m = both[0], both[1]
    whole = float(m.mean() / a.mean())
    ratio = blocks(m) / np.maximum(blocks(a), 1e-6)
    worst = float(np.abs(ratio - 1).max())
    print("check_peer: %s, light sampling %s: whole image %.4f, worst 8x8 block off by %.2f %%" % (
        scene, lights, whole, 100 * worst))
    if abs(whole - 1) > 0.01 or worst > 0.04:
        failures.append("%s light sampling %s: whole %.4f, worst block %.3f" % (scene, lights, whole, worst))

# The mesh scenes: 20x20 block means within 2.5 %, the whole image within 0.5 %. At these sizes and sample
# counts two Mitsuba renders with different seeds (three pairs) agree within 0.38-0.56 % (worst block) and
# 0.03-0.14 % (whole image) on the Cornell box, 0.43-0.83 % and 0.01-0.03 % on the bunny. Both scenes take
# about 130 CPU seconds (ours 75-85 and 20-24, Mitsuba 21-24 and 10-11 on an AMD EPYC, family 26, model 2),
# about 70 s on 2 free cores.
for scene, size, spp in (("cornell", "100x100", 4096), ("bunny", "160x100", 4096)):
    both = render_both(scene, os.path.join(root, "scenes", scene + ".json"), size, spp)
    if both is None:
        continue
    whole, worst = evalkit.peer_agreement(both[0], both[1], b=20)
    print("check_peer: %s, %s, %d spp: whole image %.4f, worst 20x20 block off by %.2f %% (ours %.1f s, "
          "Mitsuba %.1f s)" % (scene, size, spp, whole, 100 * worst, both[2], both[3]))
    if abs(whole - 1) > 0.005 or worst > 0.025:
        failures.append("%s: whole %.4f, worst 20x20 block %.3f" % (scene, whole, worst))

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

# A glTF mesh (the peer converts OBJ only): the same.
gltf = os.path.join(work, "gltf.json")
with open(gltf, "w") as f:
    json.dump({"camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
               "materials": {"lamp": {"emission": [1, 1, 1]}, "white": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
               "objects": [{"type": "mesh", "file": "box.obj", "material": "white"},
                           {"type": "mesh", "file": "lamp.glb", "material": "lamp"}],
               "sky": {"type": "constant", "radiance": [0, 0, 0]}}, f)
with open(os.path.join(work, "box.obj"), "w") as f:
    f.write("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
r = subprocess.run([sys.executable, os.path.join(root, "tools", "eval", "mitsuba_peer.py"), gltf, "--size", "8x8",
                    "--spp", "1", "--out", out], capture_output=True, text=True)
if r.returncode != 2 or "objects[1].file" not in r.stderr or r.stderr.count("\n") != 1 or os.path.exists(out):
    failures.append("glTF refused with exit 2 and one line naming the field: got %d, %r" % (r.returncode, r.stderr))

if failures:
    print("check_peer failed:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("check_peer: all properties hold")
