#!/usr/bin/env python3
"""The denoise stage (--denoise svgf) against none, and against Open Image Denoise.

For each scene and camera path, renders the sequence once at 1 spp a frame with
the defaults (chain reprojection, extra samples, alpha 0.1) and --denoise svgf
--layers, so that every frame's EXR holds the denoised colour (RGB), the
accumulated colour as --denoise off writes it (the stage does not touch the
history), this frame's raw 1-spp colour and the guide (albedo, normal). Each
frame of the chosen ranges is compared with a converged reference of the same
pose (light sampling on, cached like the report's): relMSE over the whole image,
the pixels whose first hit is a mirror or glass, the diffuse ones and those
newly revealed this frame (a CPU ray cast, as tools/eval/disocclusion_eval.py), and
FLIP. With --oidn (the pyoidn wheel, tools/install-deps.sh --with-peer), Open
Image Denoise filters the raw frame and the accumulated frame with the same
albedo and normal, and its time is taken per frame.

    python3 tools/eval/denoise_eval.py --scenes paper,glass-checker --paths orbit:1,truck:0.05 --oidn
    python3 tools/eval/denoise_eval.py --still 256     # a still camera: does the filter leave a converged image alone?
    python3 tools/eval/denoise_eval.py --edges         # the 10-90 % width of hard edges (scenes/edge.json)
    python3 tools/eval/denoise_eval.py --strips docs/results   # also an image strip per scene and path
    python3 tools/eval/denoise_eval.py --ref-noise --ref-spp 1024  # how far the references are from converged

Prints Markdown tables; --md FILE also writes them there.
"""
import argparse
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit  # noqa: E402

try:
    import OpenEXR
except ImportError:  # pragma: no cover
    sys.exit("denoise_eval.py needs the OpenEXR Python package: python3 -m pip install -r tools/requirements.txt")


def read_layers(path):
    """Every RGB(-like) layer of one of render --layers' EXR files, as float64 arrays."""
    out = {}
    with OpenEXR.File(path) as f:
        ch = f.channels()
        for name, c in ch.items():
            out[name] = np.asarray(c.pixels, dtype=np.float64)
    def rgb(prefix, names="RGB"):
        if prefix == "" and "RGB" in out:
            return out["RGB"]
        if prefix in out and out[prefix].ndim == 3:  # the package groups a layer's R, G, B
            return out[prefix]
        return np.stack([out[(prefix + "." if prefix else "") + c] for c in names], -1)
    return {"svgf": rgb(""), "off": rgb("accumulated"), "raw": rgb("raw"), "albedo": rgb("albedo"),
            "normal": rgb("normal", "XYZ")}


def base_pose(scene):
    c = scene["camera"]
    return {"position": c["position"], "look_at": c["look_at"], "up": c.get("up", [0, 1, 0]), "vfov": c["vfov"]}


def render_sequence(engine, scene_path, path, frames, size, args):
    out = os.path.join(engine.work, "seq")
    os.makedirs(out, exist_ok=True)
    for f in os.listdir(out):
        os.remove(os.path.join(out, f))
    log = os.path.join(engine.work, "frames.json")
    engine.run(["render", scene_path, "--camera-path", path, "--frames", str(frames), "--size", size, "--spp", "1",
                "--seed", "1", "--denoise", "svgf", "--layers", "--frame-log", log,
                "--out", os.path.join(out, "f_%04d.exr")] + args)
    with open(log) as f:
        stats = json.load(f)
    return out, stats


def oidn_filter(colour, albedo, normal):
    import pyoidn
    c = np.ascontiguousarray(np.maximum(colour, 0).astype(np.float32))
    t0 = time.perf_counter()
    y = pyoidn.denoise(c, np.ascontiguousarray(np.clip(albedo, 0, 1).astype(np.float32)),
                       np.ascontiguousarray(np.clip(normal, -1, 1).astype(np.float32)), hdr=True)
    return np.asarray(y, dtype=np.float64), time.perf_counter() - t0


def parse_ranges(text):
    ranges = []
    for r in text.split(","):
        a, b = map(int, r.split("-"))
        ranges.append((a, b))
    return ranges


def moving(a, engine, emit):
    w, h = map(int, a.size.split("x"))
    ranges = parse_ranges(a.ranges)
    frames = max(b for _, b in ranges) + 1
    methods = ["off", "svgf"] + (["oidn-raw", "oidn-acc"] if a.oidn else [])
    emit(f"\n### Moving cameras: {a.size}, 1 spp, defaults, references {a.ref_spp} spp\n")
    emit("| scene | path | frames | method | relMSE | mirror + glass | diffuse | revealed | FLIP | ms a frame |")
    emit("|---|---|---|---|---:|---:|---:|---:|---:|---:|")
    summary = []
    for scene_name in a.scenes.split(","):
        scene_path = os.path.join(evalkit.ROOT, "scenes", scene_name + ".json")
        scene = json.load(open(scene_path))
        depth = scene.get("render", {}).get("max_depth", 8)
        base = base_pose(scene)
        for path in a.paths.split(","):
            out, stats = render_sequence(engine, scene_path, path, frames, a.size, a.extra.split())
            denoise_ms = statistics.median(max(0.0, s.get("denoise_ms", -1)) for s in stats["frames"][1:])
            poses = [evalkit.path_pose(base, path, i) for i in range(frames)]
            for lo, hi in ranges:
                err = {m: np.zeros(5) for m in methods}
                oidn_s = []
                for i in range(lo, hi + 1):
                    ref = engine.reference(scene_path, poses[i], a.size, a.ref_spp, depth, 1000003, "on")
                    cls = evalkit.first_hit_classes(scene, poses[i], w, h)
                    revealed = evalkit.revealed_mask(scene, poses[i], poses[i - 1], w, h)
                    img = read_layers(os.path.join(out, "f_%04d.exr" % i))
                    cand = {"off": img["off"], "svgf": img["svgf"]}
                    if a.oidn:
                        cand["oidn-raw"], t_raw = oidn_filter(img["raw"], img["albedo"], img["normal"])
                        cand["oidn-acc"], _ = oidn_filter(img["off"], img["albedo"], img["normal"])
                        oidn_s.append(t_raw)
                    for m, x in cand.items():
                        err[m] += [evalkit.metrics(x, ref, None)[0], evalkit.metrics(x, ref, cls == 2)[0],
                                   evalkit.metrics(x, ref, cls == 1)[0],
                                   evalkit.metrics(x, ref, revealed)[0] if revealed.any() else 0.0,
                                   evalkit.flip_error(x, ref)]
                    if a.strips and i == hi and lo == ranges[-1][0]:
                        write_strip(a.strips, scene_name, path, i, ref, cand)
                n = hi - lo + 1
                row = {"scene": scene_name, "path": path, "range": f"{lo}-{hi}"}
                for m in methods:
                    e = err[m] / n
                    ms = denoise_ms if m == "svgf" else (1e3 * statistics.median(oidn_s) if m.startswith("oidn") and oidn_s else float("nan"))
                    ms_text = "-" if m == "off" else f"{ms:.1f}"
                    emit(f"| {scene_name} | {path} | {lo}-{hi} | {m} | {e[0]:.4g} | {e[1]:.4g} | {e[2]:.4g} | "
                         f"{e[3]:.4g} | {e[4]:.4f} | {ms_text} |")
                    row[m] = e.tolist()
                    row[m + "_ms"] = ms
                summary.append(row)
    emit("\n| scene | path | frames | svgf / off: relMSE | mirror + glass | FLIP | goals (<= 0.3x, <= 0.5x, lower) |"
         + (" svgf / OIDN raw | svgf time / OIDN time |" if a.oidn else ""))
    emit("|---|---|---|---:|---:|---:|---|" + ("---:|---:|" if a.oidn else ""))
    for r in summary:
        s, o = np.array(r["svgf"]), np.array(r["off"])
        q = s / o
        ok = q[0] <= 0.3 and (not np.isfinite(q[1]) or q[1] <= 0.5) and s[4] < o[4]
        line = (f"| {r['scene']} | {r['path']} | {r['range']} | {q[0]:.3f}x | {q[1]:.3f}x | "
                f"{s[4]:.4f} / {o[4]:.4f} | {'met' if ok else 'missed'} |")
        if a.oidn:
            line += f" {s[0] / r['oidn-raw'][0]:.3f}x | {r['svgf_ms'] / r['oidn-raw_ms']:.4f}x |"
        emit(line)
    return summary


def write_strip(folder, scene, path, frame, ref, cand):
    from PIL import Image
    os.makedirs(folder, exist_ok=True)
    order = [ref, cand["off"], cand["svgf"]] + ([cand["oidn-raw"]] if "oidn-raw" in cand else [])
    tiles = [(evalkit.tonemap(x) * 255).astype(np.uint8) for x in order]
    strip = np.concatenate(tiles, axis=1)
    name = os.path.join(folder, f"denoise-{scene}-{path.replace(':', '-')}.png")
    Image.fromarray(strip).save(name + ".tmp.png")
    os.replace(name + ".tmp.png", name)


def still(a, engine, emit):
    """A still camera after N frames: svgf's relMSE against off's (the filter must leave a converged image alone)."""
    emit(f"\n### A still camera after {a.still} frames: {a.size}, 1 spp, references {a.ref_spp} spp\n")
    emit("| scene | alpha | off relMSE | svgf relMSE | svgf / off | the filter's change (relMSE of svgf against off) |")
    emit("|---|---|---:|---:|---:|---:|")
    for scene_name in a.scenes.split(","):
        scene_path = os.path.join(evalkit.ROOT, "scenes", scene_name + ".json")
        scene = json.load(open(scene_path))
        pose = evalkit.path_pose(base_pose(scene), "static", 0)
        ref = engine.reference(scene_path, pose, a.size, a.ref_spp, scene.get("render", {}).get("max_depth", 8),
                               1000003, "on")
        for alpha in ("0.1", "auto"):
            out = os.path.join(engine.work, "still.exr")
            engine.run(["render", scene_path, "--frames", str(a.still), "--size", a.size, "--spp", "1", "--seed", "1",
                        "--denoise", "svgf", "--alpha", alpha, "--layers", "--out", out] + a.extra.split())
            img = read_layers(out)
            e_off = evalkit.metrics(img["off"], ref, None)[0]
            e_svgf = evalkit.metrics(img["svgf"], ref, None)[0]
            change = evalkit.metrics(img["svgf"], img["off"], None)[0]
            emit(f"| {scene_name} | {alpha} | {e_off:.4g} | {e_svgf:.4g} | {e_svgf / e_off:.3f}x | {change:.4g} |")


def edge_width(profile, lo, hi):
    """The 10-90 % width (pixels) of a rising or falling edge in profile, between the levels lo and hi."""
    p = (np.asarray(profile) - lo) / (hi - lo)
    if p[0] > p[-1]:
        p = p[::-1]
    def crossing(level):
        for k in range(len(p) - 1):
            if p[k] < level <= p[k + 1]:
                return k + (level - p[k]) / (p[k + 1] - p[k])
        return float("nan")
    return crossing(0.9) - crossing(0.1)


def edges(a, engine, emit):
    """The 10-90 % widths of a sphere's silhouette against the sky and of a checker edge (scenes/edge.json)."""
    w, h = map(int, a.size.split("x"))
    scene_path = os.path.join(evalkit.ROOT, "scenes", "edge.json")
    scene = json.load(open(scene_path))
    base = base_pose(scene)
    emit(f"\n### Edge widths (10-90 %, pixels): scenes/edge.json, {a.size}, 1 spp, references {a.ref_spp} spp\n")
    emit("| path | frame | edge | reference | off | svgf | svgf - reference |")
    emit("|---|---|---|---:|---:|---:|---:|")
    for path in ("static", "truck:0.05"):
        frames = 45
        out, _ = render_sequence(engine, scene_path, path, frames, a.size, a.extra.split())
        for i in (15, 44):
            pose = evalkit.path_pose(base, path, i)
            ref = engine.reference(scene_path, pose, a.size, a.ref_spp, 8, 1000003, "on")
            img = read_layers(os.path.join(out, "f_%04d.exr" % i))
            cls = evalkit.first_hit_classes(scene, pose, w, h)
            lum = {k: (v * [0.2126, 0.7152, 0.0722]).sum(-1) for k, v in
                   (("reference", ref), ("off", img["off"]), ("svgf", img["svgf"]))}
            # The sphere's right silhouette, a few rows above its widest row, where the sky is behind it.
            rows = [y for y in range(h) if (cls[y, : w // 2] == 1).any() and (cls[y, w // 2:] == 1).sum() == 0
                    and (cls[y, :w // 2] == 0).any()]
            sphere_rows = [y for y in rows if y < h // 2]
            cases = []
            if sphere_rows:
                widths = [(cls[y, : w // 2] == 1).sum() for y in sphere_rows]
                y0 = sphere_rows[int(np.argmax(widths))] - 4
                xs = np.where(cls[y0, : w // 2] == 1)[0]
                x_edge = xs.max()
                cases.append(("sphere / sky", slice(y0 - 1, y0 + 2), slice(x_edge - 6, x_edge + 7)))
            # The checker edge down the middle, near the bottom (found in the reference: the camera
            # may have moved it): the strongest step in the middle half of the row.
            ys = slice(h - 24, h - 21)
            row = lum["reference"][ys].mean(0)
            mid = np.arange(w // 4, 3 * w // 4)
            x_step = int(mid[np.argmax(np.abs(row[mid + 1] - row[mid]))])
            cases.append(("checker", ys, slice(x_step - 6, x_step + 8)))
            for name, ys, xs in cases:
                prof = {k: v[ys, xs].mean(0) for k, v in lum.items()}
                r = prof["reference"]
                lo, hi = r[:3].mean(), r[-3:].mean()
                wd = {k: edge_width(v, lo, hi) for k, v in prof.items()}
                emit(f"| {path} | {i} | {name} | {wd['reference']:.2f} | {wd['off']:.2f} | {wd['svgf']:.2f} | "
                     f"{wd['svgf'] - wd['reference']:+.2f} |")


def ref_noise(a, engine, emit):
    """The references' own noise: two of one pose (frame 42 of the first path) with different seeds."""
    emit(f"\n### The references' noise: two {a.ref_spp}-spp references of one pose, other seeds\n")
    emit("| scene | pose | relMSE between the two (each reference: about half) |")
    emit("|---|---|---:|")
    path = a.paths.split(",")[0]
    for scene_name in a.scenes.split(","):
        scene_path = os.path.join(evalkit.ROOT, "scenes", scene_name + ".json")
        scene = json.load(open(scene_path))
        pose = evalkit.path_pose(base_pose(scene), path, 42)
        depth = scene.get("render", {}).get("max_depth", 8)
        x = engine.reference(scene_path, pose, a.size, a.ref_spp, depth, 1000003, "on")
        y = engine.reference(scene_path, pose, a.size, a.ref_spp, depth, 7, "on")
        emit(f"| {scene_name} | {path} frame 42 | {evalkit.metrics(x, y, None)[0]:.5f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(evalkit.ROOT, "build", "afterglow"))
    ap.add_argument("--scenes", default="paper,glass-checker")
    ap.add_argument("--paths", default="orbit:1,pan:1,truck:0.05,dolly:0.05")
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--ranges", default="11-15,40-44", help="frame ranges A-B, inclusive, comma-separated")
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--oidn", action="store_true", help="also Open Image Denoise (the pyoidn wheel)")
    ap.add_argument("--still", type=int, default=0, help="only the still-camera check, after this many frames")
    ap.add_argument("--edges", action="store_true", help="only the edge widths")
    ap.add_argument("--ref-noise", action="store_true", help="only the references' own noise")
    ap.add_argument("--strips", default="", help="folder for one image strip a scene and path (reference | off | "
                    "svgf | OIDN raw) at the last frame")
    ap.add_argument("--extra", default="", help="more render arguments for every sequence")
    ap.add_argument("--md", default="", help="also write the tables to this Markdown file")
    ap.add_argument("--cache", default=os.path.join(evalkit.ROOT, "out", "reference-cache"))
    a = ap.parse_args()
    engine = evalkit.Engine(a.bin, a.cache, tempfile.mkdtemp(prefix="afterglow-denoise-"))
    lines = []

    def emit(text):
        print(text, flush=True)
        lines.append(text)

    if a.still:
        still(a, engine, emit)
    elif a.edges:
        edges(a, engine, emit)
    elif a.ref_noise:
        ref_noise(a, engine, emit)
    else:
        moving(a, engine, emit)
    if a.md:
        with open(a.md + ".tmp", "w") as f:
            f.write("\n".join(lines) + "\n")
        os.replace(a.md + ".tmp", a.md)


if __name__ == "__main__":
    main()
