#!/usr/bin/env python3
"""The error-against-run-time report.

Renders, with build/afterglow, every method of each scene along each camera path,
compares frames with converged references of the same pose (rendered by the engine
itself with light sampling, cached on disk), times every method in interleaved
rounds with `afterglow bench`, and writes CSVs, plots, answers.json and
docs/results.md.

    python3 tools/eval/report.py                          # the full report (docs/results.md)
    python3 tools/eval/report.py --scenes paper --paths static,orbit:1 --out D --docs D/results.md
    python3 tools/eval/report.py --quick --out D          # a tiny one, for the test suite
    python3 tools/eval/report.py --replot                 # page, plots and answers again from the CSVs

Errors are measured over two windows of each path: frames 1..W (the transient after a
start) and the last W frames (the steady state); the frames between are rendered,
not written. relMSE = mean((x - ref)^2 / (ref^2 + 0.01)) over pixels and RGB; PSNR
of the tonemapped 8-bit image; FLIP (LDR) when flip-evaluator is installed. Per
mask too: pixels whose first hit is diffuse, specular or refractive, whose history
the engine rejected, and which a CPU ray cast finds newly revealed.
"""
import argparse
import csv
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalkit as ek  # noqa: E402
import report_answers  # noqa: E402
import report_plots  # noqa: E402

RECOVERY_TRACK = 5  # frames a revealed pixel is followed in the recovery figure, the frame it appears included
REF_SEED = 1000003
# A method's row is named by all of these (report_answers.row requires every one).
KEYS = ("scene", "path", "size", "light_sampling", "spp", "accumulate", "alpha", "reproject", "extra_spp", "denoise")
METRICS = ("relmse", "rmse", "flip", "diffuse", "specular", "rejected", "rejected_fraction", "revealed")
FLIP_EVERY = 4  # FLIP costs about 0.3 s a 320x180 frame: every 4th frame of the steady window, from its last
WINDOWS = ("transient", "steady")


def config(scene, path, size, lights, spp, accumulate, alpha="-", reproject="-", extra_spp="-", denoise="off"):
    return {"scene": scene, "path": path, "size": size, "light_sampling": lights, "spp": spp,
            "accumulate": accumulate, "alpha": alpha, "reproject": reproject, "extra_spp": extra_spp,
            "denoise": denoise}


def plan(a):
    """Every method the report measures. The binary's defaults lead: light sampling on, reproject
    through the chain with 4 extra samples, alpha 0.1 (the paper's and the binary's)."""
    out = []
    al = a.alpha
    for scene in a.scenes:
        for path in a.paths:
            moving = path != "static"
            add = lambda *args, **kw: out.append(config(scene, path, a.size, *args, **kw))  # noqa: E731
            for spp in a.none_spp + (a.still_extra_spp if not moving else []):
                add("on", spp, "none")
            for spp in a.spp:
                add("on", spp, "reproject", al, "chain", 4)
            for spp in a.denoise_spp:
                add("on", spp, "reproject", al, "chain", 4, "svgf")
            if not moving:
                # auto: a running mean while still (while moving it is alpha 0.1's floor).
                add("on", 1, "reproject", "auto", "chain", 4)
            if moving:
                add("on", 1, "plain", al, "-", 0)
                add("on", 1, "reproject", al, "paper", 0)
                add("on", 1, "reproject", al, "chain", 0)
            if path in a.light_off_paths:
                for spp in a.off_spp:
                    add("off", spp, "none")
                add("off", 1, "reproject", al, "chain", 4)
            if path in a.realtime_paths:
                # The window's defaults (afterglow view): reproject, alpha 0.1, 1 spp, svgf.
                out.append(config(scene, path, a.realtime_size, "on", 1, "reproject", "0.1", "chain", 4, "svgf"))
                out.append(config(scene, path, a.realtime_size, "on", 1, "none"))
    return out


def method_of(c):
    return ek.method_args(c["accumulate"], c["alpha"], c["reproject"], c["extra_spp"], c["denoise"])


def windows(a):
    """{window: frame numbers}: the first W frames and the last W."""
    return {"transient": list(range(0, a.window)), "steady": list(range(a.frames - a.window, a.frames))}


class Scenes:
    """Scene files, their references and CPU-cast masks per pose, computed once."""

    def __init__(self, a, engine):
        self.a, self.engine = a, engine
        self.scene, self.refs, self.classes, self.revealed = {}, {}, {}, {}

    def load(self, name):
        if name not in self.scene:
            p = os.path.join(ek.ROOT, "scenes", name + ".json")
            with open(p) as f:
                s = json.load(f)
            base, max_depth = ek.scene_camera(s)
            self.scene[name] = (p, s, base, max_depth)
        return self.scene[name]

    def pose(self, name, path, frame):
        return ek.path_pose(self.load(name)[2], path, 0 if path == "static" else frame)

    def reference(self, name, path, size, frame):
        key = (name, path, size, 0 if path == "static" else frame)
        if key not in self.refs:
            p, _, _, max_depth = self.load(name)
            self.refs[key] = self.engine.reference(p, self.pose(name, path, frame), size, self.a.ref_spp, max_depth,
                                                   REF_SEED, "on")
        return self.refs[key]

    def classes_of(self, name, path, size, frame):
        key = (name, path, size, 0 if path == "static" else frame)
        if key not in self.classes:
            w, h = map(int, size.split("x"))
            self.classes[key] = ek.first_hit_classes(self.load(name)[1], self.pose(name, path, frame), w, h)
        return self.classes[key]

    def revealed_at(self, name, path, size, frame):
        """Pixels newly revealed in this frame (a CPU ray cast against the pose before); None when
        there is no frame before or the camera stands still."""
        if path == "static" or frame == 0:
            return None
        key = (name, path, size, frame)
        if key not in self.revealed:
            w, h = map(int, size.split("x"))
            self.revealed[key] = ek.revealed_mask(self.load(name)[1], self.pose(name, path, frame),
                                                  self.pose(name, path, frame - 1), w, h)
        return self.revealed[key]


def frame_errors(a, sc, c, frame, image, ref, with_flip):
    rgb, mask, _ = image
    cls = sc.classes_of(c["scene"], c["path"], c["size"], frame)
    rejected = (mask < 0.5) if mask is not None else None
    revealed = sc.revealed_at(c["scene"], c["path"], c["size"], frame)
    rel, rmse = ek.metrics(rgb, ref, None)
    return {
        "relmse": rel, "rmse": rmse,
        "flip": ek.flip_error(rgb, ref) if a.flip and with_flip else float("nan"),
        "diffuse": ek.metrics(rgb, ref, cls == 1)[0], "specular": ek.metrics(rgb, ref, cls == 2)[0],
        "rejected": ek.metrics(rgb, ref, rejected)[0] if rejected is not None else float("nan"),
        "rejected_fraction": float(rejected.mean()) if rejected is not None else float("nan"),
        # Clipped at 1 per pixel, so that one firefly among few pixels does not decide.
        "revealed": float(ek.clipped_error(rgb, ref)[revealed].mean())
        if revealed is not None and revealed.sum() >= 5 else float("nan"),
    }


def tracked(a, c):
    """The recovery figure's methods: reproject through the chain without and with extra samples."""
    return (c["path"] != "static" and c["size"] == a.size and c["light_sampling"] == "on" and c["spp"] == 1
            and c["accumulate"] == "reproject" and c["alpha"] == a.alpha and c["reproject"] == "chain"
            and c["denoise"] == "off")


def measure_errors(a, engine, sc, configs):
    """Renders each method's two windows and returns per-frame rows, the recovery curves and the
    strip images."""
    frame_rows, recovery, strips = [], {}, {}
    win = windows(a)
    for n, c in enumerate(configs):
        p = sc.load(c["scene"])[0]
        m = method_of(c)
        spp, lights = c["spp"], c["light_sampling"]
        layers = c["accumulate"] != "none"  # the mask and count of the history
        # The window's size: the steady window only (its references cost 4x). Without accumulation the
        # frames are independent, so the transient is the steady state: the steady window only too.
        wins = win if c["size"] == a.size and c["accumulate"] != "none" else {"steady": win["steady"]}
        images = {}
        if "transient" in wins:
            images.update(engine.frames(p, c["path"], win["transient"][-1] + 1, c["size"], spp, m, 1, lights,
                                        layers=layers))
        # The steady window with the same seed: the frames before it are the same frames, rendered unwritten
        # (none without them: its frames are independent).
        images.update(engine.frames(p, c["path"], a.frames, c["size"], spp, m, 1, lights, first=win["steady"][0],
                                    preroll=0 if c["accumulate"] == "none" else None, layers=layers))
        errs = {}
        for wname, frames in wins.items():
            for i in frames:
                ref = sc.reference(c["scene"], c["path"], c["size"], i)
                e = frame_errors(a, sc, c, i, images[i], ref,
                                 wname == "steady" and (win["steady"][-1] - i) % FLIP_EVERY == 0)
                frame_rows.append(dict(c, window=wname, frame=i, **e))
                if tracked(a, c):
                    errs[i] = ek.clipped_error(images[i][0], ref)
        if tracked(a, c):
            variant = "chain+extra%s" % c["extra_spp"] if c["extra_spp"] not in ("-", 0) else "chain"
            rec = recovery.setdefault(" ".join((c["scene"], c["path"], variant)), {})
            for frames in wins.values():
                for i in frames:
                    mask = sc.revealed_at(c["scene"], c["path"], c["size"], i)
                    if mask is None or mask.sum() < 5 or i + RECOVERY_TRACK - 1 > frames[-1]:
                        continue
                    for k in range(RECOVERY_TRACK):
                        rec.setdefault(str(k + 1), []).append(float(errs[i + k][mask].mean()))
            # Age 0: the steady window's pixels with 10 frames of history or more, the level to recover to.
            conv = [float(errs[i][images[i][2] >= 10].mean()) for i in win["steady"]
                    if images[i][2] is not None and (images[i][2] >= 10).any()]
            if conv:
                rec["0"] = conv
        last = win["steady"][-1]
        if c["size"] == a.size and c["light_sampling"] == "on" and c["spp"] == 1 and c["alpha"] in ("-", a.alpha) \
                and c["reproject"] in ("-", "chain") and c["extra_spp"] in ("-", 4):
            key = {"none": "none", "reproject": "reproject" if c["denoise"] == "off" else "denoise"}.get(c["accumulate"])
            if key:
                strips.setdefault((c["scene"], c["path"]), {"frame": last,
                                                            "reference": sc.reference(c["scene"], c["path"],
                                                                                      c["size"], last)})[key] = \
                    images[last][0]
        s = [r["relmse"] for r in frame_rows[-len(win["steady"]):]]
        print("  [%d/%d] %s: relMSE steady %.4g" % (n + 1, len(configs), label(c), float(np.mean(s))), flush=True)
    recovery = {k: {age: float(np.mean(v)) for age, v in rec.items()} for k, rec in recovery.items()}
    return frame_rows, recovery, strips


def label(c):
    return " ".join(str(c[k]) for k in KEYS)


def measure_times(a, engine, sc, configs):
    """Each method timed in `a.rounds` rounds, every round over all methods in turn (this machine's
    timings drift 20-50 % between runs, so that the drift falls on all alike). A round's figure is the
    median over a.time_frames frames after warm-up (long enough for the history to settle)."""
    rows, device = [], ""
    groups = {}  # one bench run times a method at each of its spp
    for c in configs:
        groups.setdefault(tuple(c[k] for k in KEYS if k != "spp"), []).append(c)
    for r in range(a.rounds):
        t0 = time.time()
        for cs in groups.values():
            c = cs[0]
            warmup = 3 if c["accumulate"] == "none" else a.time_warmup
            # The tonemap as a stage of its own, left out of every method's time alike (fused, it
            # would be timed inside accumulate or the denoise stage, and not without accumulation).
            res, device = engine.bench(sc.load(c["scene"])[0], c["path"], c["size"], [x["spp"] for x in cs],
                                       method_of(c) + ["--fuse-tonemap", "off"], c["light_sampling"],
                                       a.time_frames, warmup)
            for x in cs:
                stage, wall = res[x["spp"]]
                ms = sum(v for k, v in stage.items() if k != "tonemap")
                rows.append(dict(x, round=r, ms=ms, frame_ms=ms + stage.get("tonemap", 0.0), wall_ms=wall))
        print("timing round %d/%d: %.0f s" % (r + 1, a.rounds, time.time() - t0), flush=True)
    return rows, device


def summarise(frame_rows, time_rows):
    """One row per method: each metric's mean over each window, the median of the rounds' times
    and the rounds' extremes."""
    by = {}
    for r in frame_rows:
        by.setdefault(tuple(r[k] for k in KEYS), {}).setdefault(r["window"], []).append(r)
    times = {}
    for r in time_rows:
        times.setdefault(tuple(r[k] for k in KEYS), []).append(r)
    out = []
    for key, wins in by.items():
        row = dict(zip(KEYS, key))
        t = times.get(key, [])
        for col in ("ms", "frame_ms", "wall_ms"):
            v = [x[col] for x in t]
            row[col] = statistics.median(v) if v else float("nan")
        row["ms_min"] = min(x["ms"] for x in t) if t else float("nan")
        row["ms_max"] = max(x["ms"] for x in t) if t else float("nan")
        row["rounds"] = len(t)
        for wname in WINDOWS:
            for m in METRICS:
                v = [x[m] for x in wins.get(wname, []) if not np.isnan(x[m])]
                row["%s_%s" % (m, wname)] = float(np.mean(v)) if v else float("nan")
        out.append(row)
    return out


def write_csv(path, rows):
    with open(path + ".tmp", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        wr.writeheader()
        wr.writerows(rows)
    os.replace(path + ".tmp", path)


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k == "spp" or k == "frame" or k == "round" or k == "rounds":
                r[k] = int(v)
            elif k not in KEYS and k != "window":
                r[k] = float(v)
    return rows


def run(a):
    work = tempfile.mkdtemp(prefix="afterglow-report-")
    engine = ek.Engine(a.bin, a.cache, work)
    sc = Scenes(a, engine)
    os.makedirs(a.out, exist_ok=True)
    configs = plan(a)
    t_start = time.time()
    print("report: %d methods, %d frames a path (windows of %d), %d timing rounds" % (
        len(configs), a.frames, a.window, a.rounds), flush=True)
    frame_rows, recovery, strips = measure_errors(a, engine, sc, configs)
    t_err = time.time() - t_start
    time_rows, device = measure_times(a, engine, sc, configs)
    # The references' own noise: two references of one pose from different seeds differ by twice it.
    floor = {}
    for name in a.scenes:
        p, _, base, max_depth = sc.load(name)
        r1 = sc.reference(name, "static", a.size, 0)
        r2 = engine.reference(p, ek.path_pose(base, "static", 0), a.size, a.ref_spp, max_depth, REF_SEED + 1, "on")
        floor[name] = ek.metrics(r1, r2, None)[0] / 2
    total = time.time() - t_start
    meta = {"device": device, "cpu": ek.cpu_model(), "size": a.size, "realtime_size": a.realtime_size, "frames": a.frames,
            "window": a.window, "ref_spp": a.ref_spp, "rounds": a.rounds, "time_frames": a.time_frames,
            "time_warmup": a.time_warmup, "alpha": a.alpha, "scenes": a.scenes, "paths": a.paths,
            "seconds": total, "error_seconds": t_err, "reference_seconds": engine.reference_seconds,
            "references_rendered": engine.references_rendered, "references_cached": engine.references_cached,
            "reference_noise": floor, "recovery": recovery, "command": a.command}
    write_csv(os.path.join(a.out, "frames.csv"), frame_rows)
    write_csv(os.path.join(a.out, "timings.csv"), time_rows)
    write_csv(os.path.join(a.out, "results.csv"), summarise(frame_rows, time_rows))
    with open(os.path.join(a.out, "summary.json") + ".tmp", "w") as f:
        json.dump(meta, f, indent=1)
    os.replace(os.path.join(a.out, "summary.json") + ".tmp", os.path.join(a.out, "summary.json"))
    report_plots.strips(a, strips)
    publish(a)
    print("report: %d methods in %.0f s (errors %.0f s; references: %d rendered in %.0f s, %d cached) -> %s" % (
        len(configs), total, t_err, engine.references_rendered, engine.reference_seconds,
        engine.references_cached, a.out))


def publish(a):
    """Plots, answers.json and the page, from the CSVs and summary.json alone."""
    rows = read_csv(os.path.join(a.out, "results.csv"))
    frame_rows = read_csv(os.path.join(a.out, "frames.csv"))
    with open(os.path.join(a.out, "summary.json")) as f:
        meta = json.load(f)
    figures = report_plots.figures(a, rows, frame_rows, meta)
    answers = report_answers.answers(a, rows, meta)
    with open(os.path.join(a.out, "answers.json") + ".tmp", "w") as f:
        json.dump([x.as_json() for x in answers], f, indent=1)
    os.replace(os.path.join(a.out, "answers.json") + ".tmp", os.path.join(a.out, "answers.json"))
    if a.docs:
        report_answers.write_page(a, rows, meta, answers, figures)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="a tiny report (64x36, one scene) for the test suite")
    p.add_argument("--bin", default=os.path.join(ek.ROOT, "build", "afterglow"))
    p.add_argument("--scenes", help="comma-separated scene names (default paper,glass-checker)")
    p.add_argument("--paths", help="comma-separated camera paths (default static,orbit:1,truck:0.03)")
    p.add_argument("--out", default=None, help="folder of the CSVs, JSON and plots (default docs/results)")
    p.add_argument("--docs", default=None, help="the Markdown page (default docs/results.md; none with --quick "
                                                "or a subset unless given)")
    p.add_argument("--cache", default=os.path.join(ek.ROOT, "out", "reference-cache"))
    p.add_argument("--rounds", type=int, default=3,
                   help="timing rounds, interleaved over all methods (at least 3; a whole round can run at half "
                        "speed on a shared machine, where 4 or 5 give a steadier median)")
    p.add_argument("--no-flip", dest="flip", action="store_false")
    p.add_argument("--replot", action="store_true",
                   help="the plots, answers and page again from the CSVs of the last run (no rendering)")
    a = p.parse_args(argv)
    if a.rounds < 3:
        p.error("--rounds: at least 3 (a configuration's time is the median of its rounds)")
    subset = bool(a.scenes or a.paths)
    a.command = "python3 tools/eval/report.py" + (" --quick" if a.quick else "") + \
        ("" if not a.scenes else " --scenes " + a.scenes) + ("" if not a.paths else " --paths " + a.paths) + \
        ("" if a.rounds == 3 else " --rounds %d" % a.rounds)
    if a.quick:
        a.size, a.realtime_size, a.frames, a.window, a.ref_spp = "64x36", "96x54", 16, 6, 256
        a.scenes, a.paths = ["paper"], ["static", "orbit:2"]
        a.none_spp, a.still_extra_spp, a.spp, a.off_spp = [1, 2, 4], [], [1, 2], [1, 4]
        a.denoise_spp = [1, 2]
        a.light_off_paths, a.realtime_paths = ["static"], ["orbit:2"]
        a.time_frames = 8
        a.out = a.out or os.path.join(ek.ROOT, "out", "report-quick")
    else:
        a.size, a.realtime_size, a.frames, a.window, a.ref_spp = "320x180", "640x360", 64, 16, 1024
        a.scenes = a.scenes.split(",") if a.scenes else ["paper", "glass-checker"]
        a.paths = a.paths.split(",") if a.paths else ["static", "orbit:1", "truck:0.03"]
        a.none_spp, a.still_extra_spp, a.spp, a.off_spp = [1, 2, 4, 8, 16], [32], [1, 2, 4], [1, 4, 16]
        a.denoise_spp = [1, 2]
        a.light_off_paths = [p for p in a.paths if p in ("static", "orbit:1")]
        a.realtime_paths = [p for p in a.paths if p in ("static", "orbit:1")]
        a.time_frames = 8
        a.out = a.out or os.path.join(ek.ROOT, "docs", "results")
        if not subset:
            a.docs = a.docs or os.path.join(ek.ROOT, "docs", "results.md")
    a.alpha = "0.1"  # the binary's default, and the paper's
    # The timed frames follow a window's worth of frames along the path: by then the history that the
    # extra stage looks at has settled (bench --steady after 16 and after 48 frames: about the same extra ms).
    a.time_warmup = a.window
    return a


def main():
    a = parse_args()
    if a.replot:
        publish(a)
    else:
        run(a)


if __name__ == "__main__":
    main()
