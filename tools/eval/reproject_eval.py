#!/usr/bin/env python3
"""Reprojection variants against no accumulation, per mask, on moving cameras.

For each camera path, renders the scene's sequence (1 spp a frame) without
accumulation, with plain accumulation and with each reprojection variant, and
compares frames FROM..end with converged references of the same poses (light
sampling on, cached like the report's). Prints the mean relMSE over those
frames of the whole image, of the pixels whose first hit is a mirror or glass
(a CPU ray cast) and of the others, each also as a ratio to no accumulation.

    python3 tools/eval/reproject_eval.py --paths orbit:2,truck:0.05 --size 160x90
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default="paper")
    ap.add_argument("--paths", default="orbit:2,truck:0.05,pan:1,dolly:0.05")
    ap.add_argument("--size", default="160x90")
    ap.add_argument("--frames", type=int, default=16)
    ap.add_argument("--from-frame", type=int, default=11)
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--alpha", default="0.1")
    ap.add_argument("--variants", default="none,plain,paper,chain",
                    help="none, plain, reproject (the default variant), or a --reproject value")
    ap.add_argument("--extra", default="", help="more render arguments for every variant")
    ap.add_argument("--cache", default=os.path.join(evalkit.ROOT, "out", "reference-cache"))
    a = ap.parse_args()

    import json
    import tempfile
    w, h = map(int, a.size.split("x"))
    scene_path = os.path.join(evalkit.ROOT, "scenes", a.scene + ".json")
    scene = json.load(open(scene_path))
    base = {"position": scene["camera"]["position"], "look_at": scene["camera"]["look_at"],
            "up": scene["camera"].get("up", [0, 1, 0]), "vfov": scene["camera"]["vfov"]}
    depth = scene.get("render", {}).get("max_depth", 8)
    engine = evalkit.Engine(a.bin, a.cache, tempfile.mkdtemp(prefix="afterglow-eval-"))
    print(f"scene {a.scene}, {a.size}, 1 spp, alpha {a.alpha}, frames {a.from_frame}-{a.frames - 1}, "
          f"references {a.ref_spp} spp with light sampling\n")
    print("| path | variant | relMSE whole | mirror + glass | other | whole / none | mirror + glass / none | other / none |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for path in a.paths.split(","):
        poses = [evalkit.path_pose(base, path, i) for i in range(a.frames)]
        frames = range(a.from_frame, a.frames)
        refs = {i: engine.reference(scene_path, poses[i], a.size, a.ref_spp, depth, 1000003, "on") for i in frames}
        cls = {i: evalkit.first_hit_classes(scene, poses[i], w, h) for i in frames}
        base_err = None
        for v in a.variants.split(","):
            mode = v if v in ("none", "plain") else "reproject"
            # "reproject": the binary's default variant (no --reproject flag)
            extra = a.extra.split() + ([] if v in ("none", "plain", "reproject") else ["--reproject", v])
            # The variants alone: no extra samples unless --extra asks for them.
            if mode == "reproject" and "--extra-spp" not in extra:
                extra += ["--extra-spp", "0"]
            engine_args = extra
            images = sequence(engine, scene_path, path, a.frames, a.size, mode, a.alpha, engine_args)
            err = np.zeros(3)
            for i in frames:
                rgb = images[i][0]
                err += [evalkit.metrics(rgb, refs[i], None)[0], evalkit.metrics(rgb, refs[i], cls[i] == 2)[0],
                        evalkit.metrics(rgb, refs[i], (cls[i] != 2))[0]]
            err /= len(frames)
            base_err = base_err if base_err is not None else err
            r = err / base_err
            print(f"| {path} | {v} | {err[0]:.4g} | {err[1]:.4g} | {err[2]:.4g} | {r[0]:.2f}x | {r[1]:.2f}x | {r[2]:.2f}x |",
                  flush=True)


def sequence(engine, scene_path, path, frames, size, mode, alpha, extra):
    out = os.path.join(engine.work, "seq")
    os.makedirs(out, exist_ok=True)
    for f in os.listdir(out):
        os.remove(os.path.join(out, f))
    args = ["render", scene_path, "--camera-path", path, "--frames", str(frames), "--size", size, "--spp", "1",
            "--accumulate", mode, "--seed", "1", "--layers", "--out", os.path.join(out, "f_%04d.exr")] + extra
    if mode != "none":
        args += ["--alpha", alpha]
    engine.run(args)
    return [evalkit.read_exr(os.path.join(out, "f_%04d.exr" % i)) for i in range(frames)]


if __name__ == "__main__":
    main()
