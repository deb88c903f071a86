#!/usr/bin/env python3
"""Newly revealed pixels under camera motion: their error in the frame they
appear and how fast they recover, with and without extra samples.

For each camera path, renders the scene's sequence (1 spp a frame) without
accumulation, with reprojection, and with reprojection plus each --extra-spp
value, and compares it with converged references of the same poses (cached like
the report's). A pixel is revealed in frame i when the point its centre's
camera ray hits first was hidden from the camera of frame i-1 (a CPU ray cast
from that camera to the point finds something nearer) or lay outside its view.
The error is the per-pixel relMSE clipped at 1 (so that one firefly does not
decide). Prints, per path and variant: the mean error at the pixels revealed in
frames FROM..FROM+4, in the frame they appear (and its ratio to no
accumulation); the age (1: the frame they appear) at which those pixels are within 2x of the
converged error (that of the pixels with at least 10 frames of history, same
frames, same variant); the whole image's relMSE (unclipped, as in the report)
over frames FROM..end; and the raytrace work (rays counted, extra stage
included) against no accumulation.

    python3 tools/eval/disocclusion_eval.py --paths truck:0.05 --extra-spp 4,8 --seeds 4

With --seeds N every sequence is rendered with seeds 1..N and the errors are
averaged: the unclipped error over the image swings with the seed (a caustic
firefly or two) by as much as the variants differ.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit  # noqa: E402

TRACK = 5  # frames a revealed pixel is followed, the frame it appears included


def run_sequence(engine, scene_path, path, frames, size, args, seed=1):
    out = os.path.join(engine.work, "seq")
    os.makedirs(out, exist_ok=True)
    for f in os.listdir(out):
        os.remove(os.path.join(out, f))
    engine.run(["render", scene_path, "--camera-path", path, "--frames", str(frames), "--size", size, "--spp", "1",
                "--seed", str(seed), "--layers", "--out", os.path.join(out, "f_%04d.exr")] + args)
    return [evalkit.read_exr(os.path.join(out, "f_%04d.exr" % i)) for i in range(frames)]


def rays_per_frame(exe, scene_path, path, frames, size, args):
    """Rays a frame the raytrace and extra stages cast, over the sequence."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        bench = [a for a in args if a != "--layers"]
        mode = "none"
        if "--accumulate" in bench:
            k = bench.index("--accumulate")
            mode = bench[k + 1]
            del bench[k:k + 2]
        subprocess.run([exe, "bench", scene_path, "--camera-path", path, "--frames", str(frames), "--size", size,
                               "--seed", "1", "--warmup", "0", "--repeat", "1", "--accumulate", mode, "--count-rays",
                               "--json", out.name] + bench, check=True, stdout=subprocess.DEVNULL)
        rays = json.load(open(out.name))["configs"][0]["rays_per_frame"]
    return rays["path"] + rays["shadow"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default="paper")
    ap.add_argument("--paths", default="orbit:1,pan:1,truck:0.05,dolly:0.05")
    ap.add_argument("--size", default="160x90")
    ap.add_argument("--from-frame", type=int, default=11)
    ap.add_argument("--extra-spp", default="8", help="comma-separated --extra-spp values to compare")
    ap.add_argument("--extra-budget", default="0.15")
    ap.add_argument("--alpha", default="0.1")
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--seeds", type=int, default=1,
                    help="render every sequence with seeds 1..N and average the errors (an unclipped error over the "
                         "image swings with the seed by as much as the variants differ)")
    ap.add_argument("--cache", default=os.path.join(evalkit.ROOT, "out", "reference-cache"))
    ap.add_argument("--args", default="", help="more render arguments for the reprojecting variants, e.g. "
                    "\"--reproject chain+nclip\"")
    ap.add_argument("--per-frame", action="store_true",
                    help="also print, per frame, the revealed pixels' summed error split by whether their history "
                         "was rejected, against no accumulation's at the same pixels")
    a = ap.parse_args()

    w, h = map(int, a.size.split("x"))
    frames = a.from_frame + 5 + TRACK - 1  # revealed in FROM..FROM+4, followed TRACK frames
    scene_path = os.path.join(evalkit.ROOT, "scenes", a.scene + ".json")
    scene = json.load(open(scene_path))
    base = {"position": scene["camera"]["position"], "look_at": scene["camera"]["look_at"],
            "up": scene["camera"].get("up", [0, 1, 0]), "vfov": scene["camera"]["vfov"]}
    depth = scene.get("render", {}).get("max_depth", 8)
    engine = evalkit.Engine(a.bin, a.cache, tempfile.mkdtemp(prefix="afterglow-disocclusion-"))
    more = a.args.split()
    label = "reproject" + (" " + a.args if a.args else "")
    variants = [("none", ["--accumulate", "none"]),
                (label, ["--accumulate", "reproject", "--alpha", a.alpha, "--extra-spp", "0"] + more)]
    for n in a.extra_spp.split(","):
        variants.append(("%s, --extra-spp %s" % (label, n), ["--accumulate", "reproject", "--alpha", a.alpha,
                                                             "--extra-spp", n, "--extra-budget", a.extra_budget] + more))
    print("scene %s, %s, 1 spp, alpha %s, pixels revealed in frames %d-%d followed for %d frames, references %d spp, "
          "extra budget %s of the frame's samples, %d seed(s); whole image: relMSE (unclipped) over frames %d-%d\n" % (
              a.scene, a.size, a.alpha, a.from_frame, a.from_frame + 4, TRACK, a.ref_spp, a.extra_budget, a.seeds,
              a.from_frame, frames - 1))
    print("| path | variant | revealed px / frame | error when revealed | / none | frames to 2x converged "
          "| converged error | whole image | rays / none |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for path in a.paths.split(","):
        poses = [evalkit.path_pose(base, path, i) for i in range(frames)]
        first = range(a.from_frame, a.from_frame + 5)
        refs = {i: engine.reference(scene_path, poses[i], a.size, a.ref_spp, depth, 1000003, "on")
                for i in range(a.from_frame, frames)}
        masks = {i: evalkit.revealed_mask(scene, poses[i], poses[i - 1], w, h) for i in first}
        none_err = none_rays = none_px = None
        for name, args in variants:
            err = {i: 0.0 for i in range(a.from_frame, frames)}
            whole = 0.0
            for seed in range(a.seeds, 0, -1):  # seed 1 last: its images give the masks below
                images = run_sequence(engine, scene_path, path, frames, a.size, args, seed)
                for i in err:
                    err[i] = err[i] + evalkit.clipped_error(images[i][0], refs[i]) / a.seeds
                    whole += evalkit.metrics(images[i][0], refs[i], None)[0] / (a.seeds * len(err))
            none_px = none_px if none_px is not None else err
            if a.per_frame and name != "none":
                for i in first:
                    rej = masks[i] & (images[i][1] < 0.5)
                    acc = masks[i] & (images[i][1] >= 0.5)
                    print("    %s %s frame %d: revealed %d; rejected %d, summed error %.2f (none %.2f); accepted %d, "
                          "%.2f (none %.2f); pixels at the clipped error 1: %d (none %d)" % (
                              path, name, i, masks[i].sum(), rej.sum(), err[i][rej].sum(), none_px[i][rej].sum(),
                              acc.sum(), err[i][acc].sum(), none_px[i][acc].sum(),
                              (err[i][masks[i]] >= 1).sum(), (none_px[i][masks[i]] >= 1).sum()), flush=True)
            at_reveal = float(np.mean([err[i][masks[i]].mean() for i in first]))
            curve = [float(np.mean([err[i + j][masks[i]].mean() for i in first])) for j in range(TRACK)]
            if images[0][2] is not None and name != "none":
                converged = float(np.mean([err[i][images[i][2] >= 10].mean() for i in first]))
                within = next((j for j, e in enumerate(curve) if e <= 2 * converged), None)
                within_text = ("%d" % (within + 1)) if within is not None else "> %d" % TRACK
            else:
                converged, within_text = float("nan"), "-"
            rays = rays_per_frame(a.bin, scene_path, path, frames, a.size, args)
            none_err = none_err if none_err is not None else at_reveal
            none_rays = none_rays if none_rays is not None else rays
            print("| %s | %s | %.0f | %.4f | %.2fx | %s | %.4f | %.4f | %.2fx |" % (
                path, name, np.mean([masks[i].sum() for i in first]), at_reveal, at_reveal / none_err, within_text,
                converged, whole, rays / none_rays), flush=True)


if __name__ == "__main__":
    main()
