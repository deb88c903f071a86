#!/usr/bin/env python3
"""The error-against-run-time report.

Renders, with build/afterglow, every configuration (spp x accumulate x alpha)
of each scene along each camera path, compares every frame with a converged
reference of the same pose (rendered by the engine itself, cached on disk), and
writes a CSV, PNG plots and docs/results.md with tables and the answers.

    python3 tools/report.py                 # the full report (docs/results.md)
    python3 tools/report.py --quick --out D # a tiny one, for the test suite

Errors: relMSE = mean((x - ref)^2 / (ref^2 + 0.01)) over pixels and RGB; RMSE;
PSNR of the tonemapped 8-bit image; FLIP (LDR) when flip-evaluator is
installed. Per mask too: pixels whose first hit is diffuse, whose first hit is
specular or refractive, and whose history was rejected this frame.
"""
import argparse
import csv
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

try:
    import OpenEXR
except ImportError:  # pragma: no cover
    sys.exit("report.py needs the OpenEXR Python package: python3 -m pip install -r tools/requirements.txt")

try:
    import flip_evaluator as flip
except ImportError:  # optional
    flip = None

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECOVERY_TRACK = 5  # frames a revealed pixel is followed in the recovery figure, the frame it appears included
# The binary's default reprojection: through specular chains, with extra samples for lost history.
DEFAULT_VARIANT = "chain+extra4"

# ----------------------------------------------------------------------------
# Camera and scene, as the engine defines them (engine/camera/*.cpp).


def normalize(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def rotate_y(v, deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]])


def path_pose(base, spec, frame):
    """camera_path.cpp's CameraPath::pose in double."""
    p = {k: np.array(v, dtype=np.float64) if k != "vfov" else v for k, v in base.items()}
    if spec == "static":
        return p
    kind, amount = spec.split(":")
    k = frame * float(amount)
    if kind == "orbit":
        p["position"] = p["look_at"] + rotate_y(p["position"] - p["look_at"], k)
        p["up"] = rotate_y(p["up"], k)
    elif kind == "pan":
        p["look_at"] = p["position"] + rotate_y(p["look_at"] - p["position"], k)
        p["up"] = rotate_y(p["up"], k)
    elif kind == "dolly":
        f = normalize(p["look_at"] - p["position"])
        p["position"] = p["position"] + k * f
        p["look_at"] = p["look_at"] + k * f
    elif kind == "truck":
        r = normalize(np.cross(p["look_at"] - p["position"], p["up"]))
        p["position"] = p["position"] + k * r
        p["look_at"] = p["look_at"] + k * r
    else:
        raise ValueError(spec)
    return p


def camera_rays(pose, w, h):
    """Unit directions through the pixel centres of pose, (h, w, 3)."""
    f = normalize(pose["look_at"] - pose["position"])
    r = normalize(np.cross(f, pose["up"]))
    u = np.cross(r, f)
    hh = math.tan(math.radians(pose["vfov"]) / 2)
    hw = hh * w / h
    px = (np.arange(w) + 0.5) / w
    py = (np.arange(h) + 0.5) / h
    d = (f - hw * r + hh * u)[None, None, :] + px[None, :, None] * (2 * hw * r) + py[:, None, None] * (-2 * hh * u)
    return normalize(d)


def first_hits(scene, o, d):
    """Nearest hit from the point o along unit directions d (..., 3): distance
    (inf for the sky) and class: 0 sky, 1 diffuse, 2 specular or refractive, 3 light."""
    best = np.full(d.shape[:-1], np.inf)
    cls = np.zeros(d.shape[:-1], dtype=np.int32)
    mats = scene["materials"]

    def klass(name):
        m = mats[name]
        return 1 if ("metal" not in m and "dielectric" not in m) else 2

    for obj in scene["objects"]:
        if obj["type"] == "sphere":
            c = np.array(obj["center"])
            fo = o - c
            b = d @ fo
            disc = b * b - (fo @ fo - obj["radius"] ** 2)
            sq = np.sqrt(np.maximum(disc, 0))
            t = np.where(-b - sq > 1e-6, -b - sq, -b + sq)
            t = np.where((disc >= 0) & (t > 1e-6), t, np.inf)
        else:
            n = normalize(np.array(obj["normal"], dtype=np.float64))
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (obj.get("offset", 0.0) - n @ o) / (d @ n)
            t = np.where(t > 1e-6, t, np.inf)
        closer = t < best
        best = np.where(closer, t, best)
        cls = np.where(closer, klass(obj["material"]), cls)
    for light in scene.get("lights", []):
        c = np.array(light["center"])
        fo = o - c
        b = d @ fo
        disc = b * b - (fo @ fo - light["radius"] ** 2)
        t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        t = np.where(t > 1e-6, t, np.inf)
        closer = t < best
        best = np.where(closer, t, best)
        cls = np.where(closer, 3, cls)
    return best, cls


def first_hit_classes(scene, pose, w, h):
    """Per pixel centre: 0 sky, 1 diffuse, 2 specular or refractive, 3 light."""
    return first_hits(scene, pose["position"], camera_rays(pose, w, h))[1]


# ----------------------------------------------------------------------------
# Images and metrics.


def revealed_mask(scene, pose, prev, w, h):
    """Pixels whose first hit was hidden from, or outside the view of, the previous camera."""
    d = camera_rays(pose, w, h)
    t, cls = first_hits(scene, pose["position"], d)
    hit = np.isfinite(t)
    p = pose["position"] + np.where(hit[..., None], t[..., None], 0.0) * d
    to = p - prev["position"]
    dist = np.linalg.norm(to, axis=-1)
    d_old = to / np.maximum(dist, 1e-30)[..., None]
    t_old, _ = first_hits(scene, prev["position"], d_old)
    hidden = t_old < dist * (1 - 1e-4)
    # Outside the previous view: project onto the old camera's image plane.
    f = normalize(prev["look_at"] - prev["position"])
    r = normalize(np.cross(f, prev["up"]))
    u = np.cross(r, f)
    hh = np.tan(np.radians(prev["vfov"]) / 2)
    hw = hh * w / h
    z = d_old @ f
    x = (d_old @ r) / np.maximum(z, 1e-30)
    y = (d_old @ u) / np.maximum(z, 1e-30)
    outside = (z <= 0) | (np.abs(x) > hw) | (np.abs(y) > hh)
    return hit & (hidden | outside)


def clipped_error(rgb, ref):
    return np.minimum(1.0, ((rgb - ref) ** 2 / (ref * ref + 0.01)).mean(-1))


def read_exr(path):
    with OpenEXR.File(path) as f:
        ch = f.channels()
        rgb = np.asarray(ch["RGB"].pixels, dtype=np.float64) if "RGB" in ch else np.stack(
            [ch[c].pixels for c in "RGB"], -1).astype(np.float64)
        mask = np.asarray(ch["mask"].pixels) if "mask" in ch else None
        count = np.asarray(ch["count"].pixels) if "count" in ch else None
    return rgb, mask, count


def tonemap(rgb):
    c = np.clip(rgb, 0, 1)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.round(s * 255) / 255


def metrics(x, ref, region):
    """relMSE, RMSE over the pixels of region (bool HxW)."""
    if region is not None and not region.any():
        return float("nan"), float("nan")
    d2 = (x - ref) ** 2
    rel = d2 / (ref * ref + 0.01)
    if region is not None:
        rel, d2 = rel[region], d2[region]
    return float(rel.mean()), float(math.sqrt(d2.mean()))


def psnr(x, ref):
    mse = float(((tonemap(x) - tonemap(ref)) ** 2).mean())
    return 99.0 if mse == 0 else 10 * math.log10(1.0 / mse)


def flip_error(x, ref):
    if flip is None:
        return float("nan")
    err, mean, _ = flip.evaluate(tonemap(ref).astype(np.float32), tonemap(x).astype(np.float32), "LDR")
    return float(mean)


# ----------------------------------------------------------------------------
# Driving the engine.


class Engine:
    def __init__(self, binary, cache, work):
        self.binary, self.cache, self.work = binary, cache, work
        os.makedirs(cache, exist_ok=True)
        self.reference_seconds = 0.0
        self.references_rendered = 0
        self.references_cached = 0

    def run(self, args):
        r = subprocess.run([self.binary] + args, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("afterglow %s failed (%d): %s" % (" ".join(args), r.returncode, r.stderr))
        return r

    def pose_file(self, pose, name):
        path = os.path.join(self.work, name)
        frame = {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in pose.items()}
        with open(path, "w") as f:
            json.dump({"format": "afterglow-camera-path", "version": 1, "frames": [frame]}, f)
        return path

    def reference(self, scene_path, pose, size, spp, max_depth, seed, lights="off"):
        """A converged image of one pose, cached under a key of everything that shapes it."""
        with open(scene_path, "rb") as f:
            scene_bytes = f.read()
        key_src = json.dumps({"scene": hashlib.sha256(scene_bytes).hexdigest(),
                              "pose": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in pose.items()},
                              "size": size, "spp": spp, "max_depth": max_depth, "seed": seed,
                              **({} if lights == "off" else {"light_sampling": lights})}, sort_keys=True)
        key = hashlib.sha256(key_src.encode()).hexdigest()[:24]
        path = os.path.join(self.cache, key + ".exr")
        if os.path.exists(path):
            self.references_cached += 1
            return read_exr(path)[0]
        t0 = time.time()
        cam = self.pose_file(pose, "ref-pose.json")
        self.run(["render", scene_path, "--camera-path", cam, "--size", size, "--spp", str(spp),
                  "--max-depth", str(max_depth), "--seed", str(seed), "--accumulate", "none",
                  "--light-sampling", lights, "--out", path])
        self.reference_seconds += time.time() - t0
        self.references_rendered += 1
        return read_exr(path)[0]

    def sequence(self, scene_path, path, frames, size, spp, mode, alpha, seed, lights="on", reproject=DEFAULT_VARIANT):
        out = os.path.join(self.work, "seq")
        os.makedirs(out, exist_ok=True)
        for f in os.listdir(out):
            os.remove(os.path.join(out, f))
        log = os.path.join(self.work, "frames.json")
        args = ["render", scene_path, "--camera-path", path, "--frames", str(frames), "--size", size,
                "--spp", str(spp), "--accumulate", mode, "--seed", str(seed), "--layers", "--light-sampling", lights,
                "--frame-log", log, "--out", os.path.join(out, "f_%04d.exr")]
        if mode != "none":
            args += ["--alpha", alpha]
        if mode == "reproject":
            # A "+extraN" part of the variant is --extra-spp N (docs/reprojection.md), the rest --reproject.
            parts = reproject.split("+")
            # Without it, none (--extra-spp 0), so that "chain" is the chain alone.
            extra = [x for x in parts if x.startswith("extra")]
            args += ["--reproject", "+".join(x for x in parts if not x.startswith("extra"))]
            args += ["--extra-spp", extra[-1][len("extra"):] if extra else "0"]
        t0 = time.time()
        self.run(args)
        wall = time.time() - t0
        with open(log) as f:
            stats = json.load(f)
        ms = [max(0, s["raytrace_ms"]) + max(0, s["accumulate_ms"]) + max(0, s.get("extra_ms", -1))
              for s in stats["frames"]]
        images = [read_exr(os.path.join(out, "f_%04d.exr" % i)) for i in range(frames)]
        device = stats["device"] + (" (%s)" % stats["driver"] if "driver" in stats else "")
        return images, ms, device, wall


# ----------------------------------------------------------------------------


def run_report(a):
    w, h = map(int, a.size.split("x"))
    work = tempfile.mkdtemp(prefix="afterglow-report-")
    engine = Engine(a.bin, a.cache, work)
    os.makedirs(a.out, exist_ok=True)
    rows = []
    recovery = {}  # (scene, path, variant) -> {age: [relmse values]}
    device = ""
    t_start = time.time()
    for scene_name in a.scenes:
        scene_path = os.path.join(ROOT, "scenes", scene_name + ".json")
        with open(scene_path) as f:
            scene = json.load(f)
        base = {"position": scene["camera"]["position"], "look_at": scene["camera"]["look_at"],
                "up": scene["camera"].get("up", [0, 1, 0]), "vfov": scene["camera"]["vfov"]}
        max_depth = scene.get("render", {}).get("max_depth", 8)
        # The main grid on every path, then the reprojection variants on the moving paths.
        jobs = {}
        for path in a.paths:
            jobs[path] = [(l, s, m, al, DEFAULT_VARIANT if m == "reproject" else "-") for l in a.lights for s in a.spp
                          for m in a.modes for al in (a.alphas if m != "none" else ["-"])]
        for path in a.variant_paths:
            have = set(jobs.get(path, []))
            extra = [("on", 1, "none", "-", "-")] + [("on", 1, "plain", al, "-") for al in a.variant_alphas] + \
                    [("on", 1, "reproject", al, v) for al in a.variant_alphas for v in a.variants]
            jobs.setdefault(path, []).extend(j for j in extra if j not in have)
        for path, configs in jobs.items():
            poses = [path_pose(base, path, i) for i in range(a.frames)]
            distinct = 1 if path == "static" else a.frames
            refs = [engine.reference(scene_path, poses[min(i, distinct - 1)], a.size, a.ref_spp, max_depth, 1000003)
                    for i in range(distinct)]
            classes = [first_hit_classes(scene, poses[min(i, distinct - 1)], w, h) for i in range(distinct)]
            # Pixels newly revealed in frame i (a CPU ray cast against the pose before), the same for
            # every variant, followed for RECOVERY_TRACK frames: the recovery figure's population.
            reveal = range(max(1, a.frames // 4), a.frames - RECOVERY_TRACK + 1) if path != "static" else range(0)
            revealed = {i: revealed_mask(scene, poses[i], poses[i - 1], w, h) for i in reveal}
            print("%s %s: references ready (%d rendered so far, %.0f s)" % (
                scene_name, path, engine.references_rendered, engine.reference_seconds), flush=True)
            for lights, spp, mode, alpha, variant in configs:
                images, ms, device, _ = engine.sequence(scene_path, path, a.frames, a.size, spp, mode,
                                                        alpha, 1, lights, variant)
                track = (mode == "reproject" and variant in a.recovery_variants and alpha == a.alphas[-1]
                         and spp == 1 and lights == a.lights[0] and path in a.paths and revealed)
                errs = {}  # clipped per-pixel error of each frame, for the recovery
                converged = []
                for i, (rgb, mask, count) in enumerate(images):
                    ref = refs[min(i, distinct - 1)]
                    cls = classes[min(i, distinct - 1)]
                    rejected = (mask < 0.5) if mask is not None else None
                    rel_all, rmse_all = metrics(rgb, ref, None)
                    rel_d, _ = metrics(rgb, ref, cls == 1)
                    rel_s, _ = metrics(rgb, ref, cls == 2)
                    rel_r, _ = metrics(rgb, ref, rejected) if rejected is not None else (float("nan"), 0)
                    rows.append({
                        "scene": scene_name, "path": path, "light_sampling": lights, "spp": spp,
                        "accumulate": mode, "alpha": alpha, "reproject": variant,
                        "frame": i, "gpu_ms": ms[i], "relmse": rel_all, "rmse": rmse_all,
                        "psnr": psnr(rgb, ref), "flip": flip_error(rgb, ref) if a.flip else float("nan"),
                        "relmse_diffuse": rel_d, "relmse_specular": rel_s, "relmse_rejected": rel_r,
                        "rejected_fraction": float(rejected.mean()) if rejected is not None else float("nan"),
                    })
                    if track:
                        errs[i] = clipped_error(rgb, ref)
                        if i >= a.frames // 2 and count is not None and (count >= 10).any():
                            converged.append(float(errs[i][count >= 10].mean()))
                if track:
                    # Recovery of the revealed pixels: their error at age k (1: the frame they appear), at
                    # the same screen pixels, clipped per pixel at 1 so that one firefly does not decide;
                    # key 0 holds the converged error (pixels with 10 frames of history or more, second half).
                    rec = recovery.setdefault((scene_name, path, variant), {})
                    for i, m in revealed.items():
                        if m.sum() >= 5:
                            for k in range(RECOVERY_TRACK):
                                rec.setdefault(k + 1, []).append(float(errs[i + k][m].mean()))
                    if converged:
                        rec[0] = converged
                print("  %s %s light sampling %s spp %d %s%s alpha %s: relMSE (last frame) %.4g, %.2f ms/frame" % (
                    scene_name, path, lights, spp, mode, "" if variant == "-" else " " + variant, alpha,
                    rows[-1]["relmse"], np.median(ms)), flush=True)
    total = time.time() - t_start
    write_outputs(a, rows, recovery, device, total, engine)


def mean_over(rows, key, frames_from):
    vals = [r[key] for r in rows if r["frame"] >= frames_from and not math.isnan(r[key])]
    return float(np.mean(vals)) if vals else float("nan")


def write_outputs(a, rows, recovery, device, total, engine):
    csv_path = os.path.join(a.out, "results.csv")
    with open(csv_path + ".tmp", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        wr.writeheader()
        wr.writerows(rows)
    os.replace(csv_path + ".tmp", csv_path)

    # One summary per configuration: errors over the second half of the path
    # (accumulation has had time to converge), median GPU ms per frame.
    tail = a.frames // 2
    configs = {}
    for r in rows:
        configs.setdefault((r["scene"], r["path"], r["light_sampling"], r["spp"], r["accumulate"], r["alpha"],
                            r.get("reproject", "-")), []).append(r)
    summary = []
    for (scene, path, lights, spp, mode, alpha, variant), rs in configs.items():
        summary.append({
            "scene": scene, "path": path, "light_sampling": lights, "spp": spp, "accumulate": mode, "alpha": alpha,
            "reproject": variant,
            "ms": float(np.median([r["gpu_ms"] for r in rs])),
            "relmse": mean_over(rs, "relmse", tail), "psnr": mean_over(rs, "psnr", tail),
            "flip": mean_over(rs, "flip", tail),
            "diffuse": mean_over(rs, "relmse_diffuse", tail), "specular": mean_over(rs, "relmse_specular", tail),
            "rejected": mean_over(rs, "relmse_rejected", tail),
            "rejected_fraction": mean_over(rs, "rejected_fraction", tail),
        })
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump({"device": device, "size": a.size, "frames": a.frames, "ref_spp": a.ref_spp,
                   "seconds": total, "reference_seconds": engine.reference_seconds,
                   "references_rendered": engine.references_rendered, "references_cached": engine.references_cached,
                   "summary": summary, "recovery": {" ".join(k): {str(age): float(np.mean(v)) for age, v in rec.items()}
                                                    for k, rec in recovery.items()}}, f, indent=1)
    figures = make_plots(a, rows, summary, recovery)
    if a.docs:
        write_markdown(a, summary, recovery, device, total, engine, figures)
    print("report: %d rows, %.0f s (references: %d rendered in %.0f s, %d cached) -> %s" % (
        len(rows), total, engine.references_rendered, engine.reference_seconds, engine.references_cached, a.out))


def make_plots(a, rows, summary, recovery):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plots")
        return {}
    figs = {}
    colours = {"none": "tab:red", "plain": "tab:blue", "reproject": "tab:green"}
    markers = {"-": "o", "0.1": "s", "0.2": "^", "auto": "D"}
    for scene in a.scenes:
        fig, axes = plt.subplots(1, len(a.paths), figsize=(4.2 * len(a.paths), 3.8), squeeze=False)
        for ax, path in zip(axes[0], a.paths):
            for s in summary:
                if s["scene"] != scene or s["path"] != path:
                    continue
                hollow = s["light_sampling"] == "off" and len(a.lights) > 1
                ax.loglog(s["ms"], s["relmse"], markers.get(s["alpha"], "o"), color=colours[s["accumulate"]],
                          mfc="none" if hollow else colours[s["accumulate"]], alpha=0.85)
                ax.annotate(str(s["spp"]), (s["ms"], s["relmse"]), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
            ax.set_title("%s, %s" % (scene, path), fontsize=9)
            ax.set_xlabel("GPU ms per frame")
            ax.set_ylabel("relMSE (second half of the path)")
            ax.grid(True, which="both", alpha=0.3)
        handles = [plt.Line2D([], [], color=c, marker="o", ls="", label=m) for m, c in colours.items()]
        handles += [plt.Line2D([], [], color="k", marker=mk, ls="", label="alpha " + al) for al, mk in markers.items()
                    if al != "-"]
        if len(a.lights) > 1:
            handles.append(plt.Line2D([], [], color="k", marker="o", mfc="none", ls="", label="no light sampling"))
        fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
        fig.suptitle("Error against run time (%s, %s, numbers are spp; filled: light sampling)" % (
            a.size, a.device_note), fontsize=9)
        fig.tight_layout(rect=(0, 0.08, 1, 0.95))
        name = "error-vs-time-%s.png" % scene
        fig.savefig(os.path.join(a.out, name), dpi=110)
        plt.close(fig)
        figs["time-" + scene] = name

        fig, axes = plt.subplots(1, len(a.paths), figsize=(4.2 * len(a.paths), 3.6), squeeze=False)
        for ax, path in zip(axes[0], a.paths):
            for mode in a.modes:
                for alpha in ([a.alphas[0], a.alphas[-1]] if mode != "none" else ["-"]):
                    rs = [r for r in rows if r["scene"] == scene and r["path"] == path and r["spp"] == a.spp[0]
                          and r["accumulate"] == mode and r["alpha"] == alpha and r["light_sampling"] == a.lights[-1]]
                    if rs:
                        ax.semilogy([r["frame"] for r in rs], [r["relmse"] for r in rs],
                                    color=colours[mode], ls="-" if alpha in ("-", a.alphas[0]) else "--",
                                    label="%s %s" % (mode, "" if alpha == "-" else "alpha " + alpha))
            ax.set_title("%s, %s, %d spp, light sampling %s" % (scene, path, a.spp[0], a.lights[-1]), fontsize=9)
            ax.set_xlabel("frame")
            ax.set_ylabel("relMSE")
            ax.grid(True, which="both", alpha=0.3)
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        name = "error-over-frames-%s.png" % scene
        fig.savefig(os.path.join(a.out, name), dpi=110)
        plt.close(fig)
        figs["frames-" + scene] = name

    if recovery:
        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        for (scene, path, variant), rec in recovery.items():
            ages = sorted(k for k in rec if k > 0)
            ax.semilogy(ages, [np.mean(rec[k]) for k in ages], marker=".", linestyle="--" if "extra" in variant else "-",
                        label="%s %s %s" % (scene, path, variant))
        ax.set_xlabel("frames since the pixels were revealed (1: the frame they appear)")
        ax.set_ylabel("relMSE of those pixels, clipped at 1 per pixel")
        ax.set_title("Recovery of revealed pixels (reproject, 1 spp, alpha %s; dashed: extra samples)" % a.alphas[-1],
                     fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "recovery.png"), dpi=110)
        plt.close(fig)
        figs["recovery"] = "recovery.png"
    return figs


def fmt(x, digits=3):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else ("%.*g" % (digits, x))


def variant_answers(a, summary, scene, L, answers):
    """The reprojection variants on the moving paths: a table per scene and what each part buys."""
    def get(path, alpha, mode, variant="-"):
        for s in summary:
            if (s["scene"] == scene and s["path"] == path and s["light_sampling"] == "on" and s["spp"] == 1
                    and s["accumulate"] == mode and s["alpha"] == alpha and s.get("reproject", "-") == variant):
                return s
        return None

    if not a.variant_paths:
        return
    L.append("\n### %s: reprojection variants\n" % scene)
    L.append("1 spp, light sampling on. `paper`: the paper's reprojection by the first hit; `chain`: mirror and glass "
             "pixels reprojected through their specular chain; `+clip`: the history clipped to a short "
             "history's box; `+clamp`: the firefly clamp; `+extra4`: up to 4 extra samples in the frame for pixels "
             "that lose their history or have little (`--extra-spp 4`, docs/reprojection.md); `chain+extra4` is the "
             "default, and the reproject rows of the tables above. GPU ms include the "
             "extra stage. Ratios are to no accumulation on the same path and pixels.\n")
    L.append("| path | accumulate | alpha | GPU ms/frame | relMSE | mirror + glass | diffuse | whole / none | "
             "mirror + glass / none | diffuse / none |")
    L.append("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for path in a.variant_paths:
        no = get(path, "-", "none")
        if not no:
            continue
        rows = [("none", no)] + [("plain", get(path, al, "plain")) for al in a.variant_alphas] + \
               [(v, get(path, al, "reproject", v)) for al in a.variant_alphas for v in a.variants]
        for name, s in rows:
            if not s:
                continue
            L.append("| %s | %s | %s | %s | %s | %s | %s | %.2fx | %.2fx | %.2fx |" % (
                path, name, s["alpha"], fmt(s["ms"]), fmt(s["relmse"]), fmt(s["specular"]), fmt(s["diffuse"]),
                s["relmse"] / no["relmse"], s["specular"] / no["specular"], s["diffuse"] / no["diffuse"]))
    for alpha in a.variant_alphas:
        lines = []
        for path in a.variant_paths:
            no, pa, ch = get(path, "-", "none"), get(path, alpha, "reproject", "paper"), \
                get(path, alpha, "reproject", "chain")
            if not (no and pa and ch):
                continue
            lines.append("`%s`: mirror and glass %.2fx no accumulation with the paper's method, %.2fx through the chain "
                         "(whole image %.2fx and %.2fx)" % (path, pa["specular"] / no["specular"],
                                                            ch["specular"] / no["specular"], pa["relmse"] / no["relmse"],
                                                            ch["relmse"] / no["relmse"]))
        if lines:
            worst_chain = max(get(p, alpha, "reproject", "chain")["specular"] / get(p, "-", "none")["specular"]
                              for p in a.variant_paths if get(p, alpha, "reproject", "chain") and get(p, "-", "none"))
            answers.append("- **%s, is the paper's limitation gone?** (alpha %s) %s. %s" % (
                scene, alpha, "; ".join(lines),
                ("Yes: through the chain mirror and glass pixels gain from history on every path (at worst %.2fx "
                 "no accumulation)." % worst_chain) if worst_chain < 1 else
                ("Not everywhere: at worst %.2fx no accumulation." % worst_chain)))
        parts = []
        for v in a.variants:
            if v in ("paper", "chain") or "extra" in v:
                continue
            ratios = []
            for path in a.variant_paths:
                ch, x = get(path, alpha, "reproject", "chain"), get(path, alpha, "reproject", v)
                if ch and x:
                    ratios.append(x["relmse"] / ch["relmse"])
            if ratios:
                parts.append("`%s` %.2fx-%.2fx the error of `chain`" % (v, min(ratios), max(ratios)))
        if parts:
            answers.append("- **%s, what the colour tests buy** (alpha %s, whole image, over the paths): %s "
                           "(below 1: better; the clamp's bias on the converged image is measured by "
                           "`tools/clamp_bias.py`, docs/reprojection.md)." % (scene, alpha, "; ".join(parts)))
        extra = []
        for v in a.variants:
            if "extra" not in v:
                continue
            for path in a.variant_paths:
                ch, x = get(path, alpha, "reproject", "chain"), get(path, alpha, "reproject", v)
                if ch and x:
                    extra.append("`%s` %.2fx the error of `chain` (GPU ms %.2fx)" % (
                        path, x["relmse"] / ch["relmse"], x["ms"] / ch["ms"]))
        if extra:
            answers.append("- **%s, what extra samples for lost history buy** (`chain+extra4`, alpha %s, whole "
                           "image): %s; at the newly revealed pixels themselves, `tools/disocclusion_eval.py` "
                           "(docs/reprojection.md)." % (scene, alpha, "; ".join(extra)))


def write_markdown(a, summary, recovery, device, total, engine, figures):
    def find(**kw):
        # The paper's comparisons are made with its own tracer (no light sampling) where it was run.
        kw.setdefault("light_sampling", "off" if "off" in a.lights else a.lights[0])
        # Reprojection means the default variant unless one is asked for.
        if kw.get("accumulate") == "reproject":
            kw.setdefault("reproject", DEFAULT_VARIANT)
        for s in summary:
            if all(s[k] == v for k, v in kw.items()):
                return s
        return None

    rel_dir = os.path.relpath(a.out, os.path.dirname(os.path.abspath(a.docs)))
    L = []
    L.append("# Results: error against run time\n")
    L.append("Generated by `%s` on **%s** at **%s**, %d frames per camera path, references %d spp (cached). "
             "Errors are the mean over the second half of each path (frames %d..%d); time is the median GPU ms per "
             "frame (raytrace + accumulate, timestamp queries). The report took %.0f s; the %d references it had to "
             "render took %.0f s (%d came from the cache).\n" % (
                 a.command, device, a.size, a.frames, a.ref_spp, a.frames // 2, a.frames - 1, total,
                 engine.references_rendered, engine.reference_seconds, engine.references_cached))
    L.append("relMSE = mean((x - ref)^2 / (ref^2 + 0.01)); PSNR is of the tonemapped 8-bit image; FLIP is "
             "flip-evaluator's mean LDR-FLIP%s. Raw data: [`results.csv`](%s/results.csv), "
             "[`summary.json`](%s/summary.json).\n" % ("" if flip is not None and a.flip else " (not installed: -)",
                                                       rel_dir, rel_dir))
    answers = []
    for scene in a.scenes:
        L.append("\n## %s\n" % scene)
        for key, title in (("time-" + scene, "Error against GPU time per frame"),
                           ("frames-" + scene, "Error over the frames of each path")):
            if key in figures:
                L.append("![%s](%s/%s)\n" % (title, rel_dir, figures[key]))
        for path in a.paths:
            L.append("\n### %s, camera path `%s`\n" % (scene, path))
            L.append("| light sampling | spp | accumulate | alpha | GPU ms/frame | relMSE | PSNR dB | FLIP | "
                     "relMSE diffuse | relMSE specular/refractive | relMSE rejected | rejected % |")
            L.append("|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            for s in summary:
                if s["scene"] == scene and s["path"] == path and s.get("reproject", "-") in ("-", DEFAULT_VARIANT):
                    L.append("| %s | %d | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                        s["light_sampling"], s["spp"], s["accumulate"], s["alpha"], fmt(s["ms"]), fmt(s["relmse"]),
                        fmt(s["psnr"]),
                        fmt(s["flip"]), fmt(s["diffuse"]), fmt(s["specular"]), fmt(s["rejected"]),
                        fmt(100 * s["rejected_fraction"], 2) if not math.isnan(s["rejected_fraction"]) else "-"))
        # Answers, computed from the table.
        static_acc = find(scene=scene, path="static", spp=1, accumulate="reproject", alpha="auto") or \
            find(scene=scene, path="static", spp=1, accumulate="reproject")
        if static_acc:
            nones = sorted([s for s in summary if s["scene"] == scene and s["path"] == "static"
                            and s["accumulate"] == "none"], key=lambda s: s["spp"])
            match = next((s for s in nones if s["relmse"] <= static_acc["relmse"]), None)
            answers.append(
                "- **%s, accumulation at 1 spp against N spp without it** (static camera, figure "
                "`error-vs-time-%s.png`): 1 spp with reproject and alpha %s reaches relMSE %s at %s ms per frame; "
                "%s" % (scene, scene, static_acc["alpha"], fmt(static_acc["relmse"]), fmt(static_acc["ms"]),
                        ("no spp without accumulation up to %d matches it (%d spp: relMSE %s at %s ms)" % (
                            nones[-1]["spp"], nones[-1]["spp"], fmt(nones[-1]["relmse"]), fmt(nones[-1]["ms"])))
                        if match is None else
                        ("%d spp without accumulation is needed to match it (relMSE %s) and costs %s ms per frame, "
                         "%.1f times as much." % (match["spp"], fmt(match["relmse"]), fmt(match["ms"]),
                                                  match["ms"] / static_acc["ms"]))))
        variant_answers(a, summary, scene, L, answers)
        for path in a.paths:
            if path == "static":
                continue
            rp = find(scene=scene, path=path, spp=1, accumulate="reproject", alpha=a.alphas[0])
            pl = find(scene=scene, path=path, spp=1, accumulate="plain", alpha=a.alphas[0])
            no = find(scene=scene, path=path, spp=1, accumulate="none")
            if rp and pl and no:
                gain_d, gain_s = no["diffuse"] / rp["diffuse"], no["specular"] / rp["specular"]
                answers.append(
                    "- **%s, reprojection against plain accumulation under `%s`** (1 spp, alpha %s, figure "
                    "`error-over-frames-%s.png`): relMSE %s with reprojection, %s with plain accumulation (%.1fx "
                    "lower with reprojection), %s without accumulation. By first hit: diffuse pixels %s against %s "
                    "without accumulation (%.1fx lower), specular and refractive pixels %s against %s (%.1fx lower). "
                    "%s" % (
                        scene, path, a.alphas[0], scene, fmt(rp["relmse"]), fmt(pl["relmse"]),
                        pl["relmse"] / rp["relmse"], fmt(no["relmse"]), fmt(rp["diffuse"]), fmt(no["diffuse"]),
                        gain_d, fmt(rp["specular"]), fmt(no["specular"]), gain_s,
                        "Reflections and refractions still gain less than diffuse surfaces." if gain_s < gain_d else
                        "Reflections and refractions gain as much or more than diffuse surfaces."))
            if rp and no and not math.isnan(rp["rejected"]):
                answers.append(
                    "- **%s, disoccluded pixels under `%s`**: %s %% of the pixels are rejected per frame; their "
                    "relMSE is %s, against %s over the whole image with reprojection and %s for 1 spp without "
                    "accumulation (figure `recovery.png`)." % (
                        scene, path, fmt(100 * rp["rejected_fraction"], 2), fmt(rp["rejected"]), fmt(rp["relmse"]),
                        fmt(no["relmse"])))
        for (sc, path, variant), rec in recovery.items():
            ages = sorted(k for k in rec if k > 0)
            if sc != scene or len(ages) < 2 or 0 not in rec:
                continue
            curve = {k: float(np.mean(rec[k])) for k in ages}
            steady = float(np.mean(rec[0]))
            within = next((k for k in ages if curve[k] <= 2 * steady), None)
            answers.append(
                "- **%s, recovery of revealed pixels under `%s`** (reproject `%s`, 1 spp, alpha %s, figure "
                "`recovery.png`): the pixels a CPU ray cast finds newly revealed have relMSE %s (clipped at 1 per "
                "pixel) in the frame they appear, %s of the %s of pixels with 10 frames of history or more; %s." % (
                    scene, path, variant, a.alphas[-1], fmt(curve[ages[0]]),
                    "%.1fx" % (curve[ages[0]] / steady) if steady > 0 else "-", fmt(steady),
                    ("within 2x of it at age %d (1: the frame they appear)" % within) if within else
                    "not within 2x of it in %d frames" % ages[-1]))
        if "on" in a.lights and "off" in a.lights:
            for path in a.paths:
                for mode, alpha in (("none", "-"), ("reproject", a.alphas[-1])):
                    def curve(lights):
                        pts = sorted((x["ms"], x["relmse"]) for x in summary if x["scene"] == scene and
                                     x["path"] == path and x["accumulate"] == mode and x["alpha"] == alpha and
                                     x["light_sampling"] == lights)
                        return pts
                    on, off = curve("on"), curve("off")
                    if len(on) < 2 or len(off) < 2:
                        continue
                    # Error at equal time: the paper tracer's error interpolated (log-log, along spp) at the
                    # time light sampling takes for 1 spp.
                    t = on[0][0]
                    lx = np.log([p[0] for p in off])
                    ly = np.log([p[1] for p in off])
                    k = int(np.clip(np.searchsorted(lx, math.log(t)), 1, len(lx) - 1))
                    slope = (ly[k] - ly[k - 1]) / (lx[k] - lx[k - 1])
                    off_at_t = math.exp(ly[k - 1] + slope * (math.log(t) - lx[k - 1]))
                    answers.append(
                        "- **%s, light sampling under `%s`** (%s%s, figure `error-vs-time-%s.png`): at %s ms per "
                        "frame (1 spp with light sampling) the error is %s with light sampling and %s without "
                        "(interpolated along spp): **%.1f times lower at equal time**." % (
                            scene, path, mode, "" if mode == "none" else " alpha " + alpha, scene, fmt(t),
                            fmt(on[0][1]), fmt(off_at_t), off_at_t / on[0][1]))
    if "recovery" in figures:
        L.append("\n## Recovery of disoccluded pixels\n")
        L.append("![Recovery](%s/%s)\n" % (rel_dir, figures["recovery"]))
    L.append("\n## What the numbers say\n")
    L.extend(answers)
    L.append("")
    # The denoise stage's section comes from tools/denoise_eval.py (its own references and frames),
    # kept beside the report's figures, so that a regenerated report keeps it.
    denoise = os.path.join(os.path.dirname(a.docs), "results", "denoise.md")
    if not a.quick and os.path.exists(denoise):
        with open(denoise) as f:
            L.append(f.read())
    with open(a.docs + ".tmp", "w") as f:
        f.write("\n".join(L) + "\n")
    os.replace(a.docs + ".tmp", a.docs)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="a tiny report (64x36, few configurations) for the tests")
    p.add_argument("--bin", default=os.path.join(ROOT, "build", "afterglow"))
    p.add_argument("--size", default=None)
    p.add_argument("--frames", type=int, default=None)
    p.add_argument("--ref-spp", type=int, default=None)
    p.add_argument("--out", default=None, help="folder for CSV, JSON and plots (default docs/results)")
    p.add_argument("--docs", default=None, help="the Markdown page (default docs/results.md; none with --quick)")
    p.add_argument("--cache", default=os.path.join(ROOT, "out", "reference-cache"))
    p.add_argument("--no-flip", dest="flip", action="store_false")
    p.add_argument("--replot", action="store_true",
                   help="rebuild the tables, plots and page from the CSV and JSON of the last run (no rendering)")
    a = p.parse_args()
    a.command = "python3 tools/report.py" + (" --quick" if a.quick else "")
    if a.quick:
        a.size, a.frames, a.ref_spp = a.size or "64x36", a.frames or 8, a.ref_spp or 512
        a.scenes, a.paths = ["paper"], ["static", "orbit:2"]
        a.spp, a.modes, a.alphas, a.lights = [1, 4], ["none", "reproject"], ["auto"], ["on"]
        a.variant_paths, a.variants, a.variant_alphas = ["orbit:2"], ["paper", "chain", "chain+extra4"], ["auto"]
        a.out = a.out or os.path.join(ROOT, "out", "report-quick")
    else:
        a.size, a.frames, a.ref_spp = a.size or "320x180", a.frames or 16, a.ref_spp or 4096
        a.scenes, a.paths = ["paper", "glass-checker"], ["static", "orbit:1", "pan:1", "dolly:0.05"]
        a.spp, a.modes, a.alphas = [1, 2, 4, 8, 16], ["none", "plain", "reproject"], ["0.1", "0.2", "auto"]
        a.lights = ["on", "off"]  # light sampling, and the paper's tracer
        a.variant_paths = ["orbit:1", "pan:1", "truck:0.05", "dolly:0.05"]
        a.variants = ["paper", "chain", "chain+clip", "chain+clamp", "chain+clip+clamp", "chain+extra4"]
        a.variant_alphas = ["0.1", "auto"]
        a.out = a.out or os.path.join(ROOT, "docs", "results")
        a.docs = a.docs or os.path.join(ROOT, "docs", "results.md")
    a.device_note = "lavapipe" if not a.quick else "quick"
    a.recovery_variants = ["chain", "chain+extra4"]  # the recovery figure: without and with extra samples
    if a.ref_spp < 4096 and not a.quick:
        sys.exit("--ref-spp: the report's references need at least 4096 spp")
    if a.replot:
        replot(a)
    else:
        run_report(a)


def replot(a):
    """The page and plots again from results.csv and summary.json (e.g. after editing this script's text)."""
    rows = []
    with open(os.path.join(a.out, "results.csv")) as f:
        for r in csv.DictReader(f):
            r.setdefault("light_sampling", "off")
            r.setdefault("reproject", "chain" if r["accumulate"] == "reproject" else "-")
            for k in ("spp", "frame"):
                r[k] = int(r[k])
            for k in ("gpu_ms", "relmse", "rmse", "psnr", "flip", "relmse_diffuse", "relmse_specular",
                      "relmse_rejected", "rejected_fraction"):
                r[k] = float(r[k])
            rows.append(r)
    with open(os.path.join(a.out, "summary.json")) as f:
        old = json.load(f)
    recovery = {tuple(k.split(" ", 2)) if k.count(" ") >= 2 else tuple(k.split(" ", 1)) + ("chain",):
                {int(age): [v] for age, v in rec.items()}
                for k, rec in old["recovery"].items() if " static" not in k}

    class Past:
        reference_seconds = old["reference_seconds"]
        references_rendered = old["references_rendered"]
        references_cached = old["references_cached"]

    write_outputs(a, rows, recovery, old["device"], old["seconds"], Past)


if __name__ == "__main__":
    main()
