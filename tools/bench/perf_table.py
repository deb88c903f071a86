#!/usr/bin/env python3
"""Every figure of the stage-cost goals, measured in one run, interleaved.

Each round measures, in turn: our render and Mitsuba 3 on the same scene at 16 spp a call
with light sampling on and off (as tools/bench/peer_bench.py), the stages of a
reprojecting sequence under camera motion (`afterglow bench`), and the viewer's
steady frame rate at two sizes under Xvfb (its `steady:` line, which leaves out
the first 10 frames). Prints the median over rounds next to each goal.

    python3 tools/bench/perf_table.py --rounds 3

Without Mitsuba (tools/install-deps.sh --with-peer) the peer rows are left out;
without xvfb-run the viewer rows are.
"""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "eval"))
import evalkit  # noqa: E402
import peer_bench  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def stages(exe, scene, size, frames):
    """Median stage times (ms) of a reprojecting sequence, orbit 1 degree a frame. The tonemap as a
    stage of its own (--fuse-tonemap off): fused, its store would be timed inside accumulate."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([exe, "bench", scene, "--size", size, "--spp", "1", "--frames", str(frames), "--warmup", "2",
                        "--repeat", "1", "--camera-path", "orbit:1", "--accumulate", "reproject", "--alpha", "0.1",
                        "--fuse-tonemap", "off", "--json", out.name], check=True, stdout=subprocess.DEVNULL)
        c = json.load(open(out.name))["configs"][0]
    return {k: c[k + "_ms"]["median"] for k in ("raytrace", "accumulate", "tonemap", "frame_wall")}


def viewer_fps(exe, scene, size, frames):
    """The window with its defaults (denoise svgf, trace fraction 0.25, reprojection through chains, extra
    samples), the camera moved by the path (orbit 0.5 degree a frame)."""
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1920x1080x24", exe, "view", scene, "--size", size, "--max-frames",
           str(frames), "--camera-path", "orbit:0.5", "--present", "immediate", "--out", tempfile.gettempdir()]
    r = subprocess.run(cmd, check=True, capture_output=True, text=True)
    m = re.search(r"steady: ([0-9.]+) fps.*?slot ([0-9.]+) ms.*?submit ([0-9.]+) ms, present ([0-9.]+) ms", r.stdout)
    if not m:
        raise SystemExit("perf_table: no steady line from the viewer:\n" + r.stdout + r.stderr)
    return float(m.group(1)), float(m.group(3)), float(m.group(4))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", default=os.path.join(ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "scenes", "paper.json"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=8, help="timed frames of each bench run")
    ap.add_argument("--view-frames", type=int, default=120)
    a = ap.parse_args()

    try:
        import mitsuba  # noqa: F401
        have_peer = True
    except ImportError:
        have_peer = False
    have_x = shutil.which("xvfb-run") is not None
    rows = {k: [] for k in ("peer_on", "peer_off", "acc", "tm", "rt", "acc_ms", "tm_ms",
                            "v360", "v720", "v360_submit", "v360_present", "v720_submit", "v720_present")}
    driver = ""
    for r in range(a.rounds):
        if have_peer:
            for lights in ("on", "off"):
                # At equal work: 16 spp a call on both sides (Mitsuba's launch cost amortised), wall time.
                o, _, driver = peer_bench.ours(a.exe, a.scene, "1280x720", 16, lights, a.frames)
                p = peer_bench.peer(a.scene, "1280x720", 16, lights, a.frames)[0]
                rows["peer_" + lights].append(o / p)
        s = stages(a.exe, a.scene, "1280x720", a.frames)
        rows["rt"].append(s["raytrace"])
        rows["acc_ms"].append(s["accumulate"])
        rows["tm_ms"].append(s["tonemap"])
        rows["acc"].append(s["accumulate"] / s["raytrace"])
        rows["tm"].append(s["tonemap"] / s["raytrace"])
        if have_x:
            for key, size in (("v360", "640x360"), ("v720", "1280x720")):
                fps, submit, present = viewer_fps(a.exe, a.scene, size, a.view_frames)
                rows[key].append(fps)
                rows[key + "_submit"].append(submit)
                rows[key + "_present"].append(present)
        print("round %d/%d done" % (r + 1, a.rounds), file=sys.stderr)

    med = {k: statistics.median(v) for k, v in rows.items() if v}
    print("%s, %d rounds, interleaved; CPU: %s; ours on %s; medians over rounds.\n" % (
        os.path.basename(a.scene), a.rounds, evalkit.cpu_model(), driver or "the default device"))
    print("| figure | now | goal | met |")
    print("|---|---:|---:|---|")

    def row(name, value, goal, ok):
        print("| %s | %s | %s | %s |" % (name, value, goal, "yes" if ok else "no"))

    if have_peer:
        row("samples/s with light sampling, against Mitsuba `path` (1280x720, 16 spp a call, wall on both sides)",
            "%.2fx" % med["peer_on"], ">= 2.0x", med["peer_on"] >= 2.0)
        row("samples/s without light sampling, against Mitsuba following the ray only (the same)",
            "%.2fx" % med["peer_off"], ">= 2.5x", med["peer_off"] >= 2.5)
    row("accumulate (reproject, every pixel traced, orbit 1 degree a frame, 1280x720) / raytrace",
        "%.0f %% (%.1f / %.1f ms)" % (100 * med["acc"], med["acc_ms"], med["rt"]), "<= 25 %", med["acc"] <= 0.25)
    row("tonemap (a stage of its own: --fuse-tonemap off) / raytrace", "%.1f %% (%.1f ms)" % (100 * med["tm"], med["tm_ms"]),
        "<= 5 %", med["tm"] <= 0.05)
    if have_x:
        row("viewer with its defaults (denoise on, every pixel traced), 640x360, 1 spp, orbit 0.5 degree a frame "
            "(steady fps)", "%.1f fps" % med["v360"], ">= 60 fps", med["v360"] >= 60)
        row("viewer, 1280x720", "%.1f fps" % med["v720"], ">= 20 fps", med["v720"] >= 20)
        print("\nViewer main thread per frame (median): 640x360 record + submit %.2f ms, present %.2f ms; "
              "1280x720 record + submit %.2f ms, present %.2f ms." % (
                  med["v360_submit"], med["v360_present"], med["v720_submit"], med["v720_present"]))


if __name__ == "__main__":
    main()
