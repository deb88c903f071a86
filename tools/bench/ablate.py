#!/usr/bin/env python3
"""Where a stage's time goes: the bench with one piece of a shader taken out.

Each ablation is one textual edit of one shader (a store made conditional on an
impossible value, a load replaced by a constant, ...; a few are alternatives
rather than removals, such as another mapping of lanes to pixels), or a patch of
the shaders in tools/bench/patches/ (an alternative too large for one edit, kept
with its measurement: `git apply` applies it to a copy of shaders/). For each,
this copies the built executable next to its own SPIR-V, compiles the edited
shaders there (every .comp the edit reaches, through its includes) with
glslangValidator, and then runs `afterglow bench` for the unedited build and
every ablation, interleaved round by round (this machine's timings drift), and
prints each stage's median over rounds and the difference from the unedited
build. The images of an ablated build are wrong by design: only its times mean
anything.

    python3 tools/bench/ablate.py --list
    python3 tools/bench/ablate.py --build-only /tmp/ablated --ablation extra-partial-full-count   # a build for --bin
    python3 tools/bench/ablate.py --build-only /tmp/ablated --ablation all   # every one still applies and compiles
    python3 tools/bench/ablate.py --rounds 5 --ablation raytrace-no-store \\
        --ablation accumulate-no-history-store --ablation accumulate-no-count-store
    python3 tools/bench/ablate.py --scene scenes/bunny.json --bench-args "--size 640x360 --spp 4 --frames 8" \\
        --ablation raytrace-packet-traversal
"""
import argparse
import json
import os
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# name: (shader, text, replacement, what it measures), or for a patch
# ("patch", file under tools/bench/patches/, None, what it measures)
ABLATIONS = {
    "raytrace-no-store": (
        "raytrace.comp", "  raw[pixel_index] = vec4(colour, distance);",
        "  if (colour.r < -1e30) raw[pixel_index] = vec4(colour, distance);",
        "the raw colour's buffer store"),
    "raytrace-lanes-4x2": (
        "raytrace.comp", "  uvec2 cell = uvec2(gl_GlobalInvocationID.x, tile_row * kTileY + gl_LocalInvocationID.y);",
        """  uint li = gl_LocalInvocationIndex, c = li / 8u, l = li % 8u;
  uvec2 local = uvec2((c % 2u) * 4u + l % 4u, (c / 2u) * 2u + l / 4u);
  uvec2 cell = uvec2(gl_WorkGroupID.x * kTileX + local.x, tile_row * kTileY + local.y);""",
        "not taken out: lavapipe's 8 lanes as 4x2 pixel blocks instead of rows of 8 (same pixels, same bytes)"),
    "raytrace-lanes-2x4": (
        "raytrace.comp", "  uvec2 cell = uvec2(gl_GlobalInvocationID.x, tile_row * kTileY + gl_LocalInvocationID.y);",
        """  uint li = gl_LocalInvocationIndex, c = li / 8u, l = li % 8u;
  uvec2 local = uvec2((c % 4u) * 2u + l % 2u, (c / 4u) * 4u + l / 2u);
  uvec2 cell = uvec2(gl_WorkGroupID.x * kTileX + local.x, tile_row * kTileY + local.y);""",
        "not taken out: lavapipe's 8 lanes as 2x4 pixel blocks instead of rows of 8 (same pixels, same bytes)"),
    "accumulate-no-history-store": (
        "accumulate.comp",
        "imageStore(hist_out, pix, vec4(result, ",
        "if (result.r < -1e30) imageStore(hist_out, pix, vec4(result, ",
        "the history's rgba32f image store, colour and count (and what only it needs)"),
    "accumulate-no-features-store": (
        "accumulate.comp",
        "if (kDenoise != 0u) imageStore(features_out, pix, features);",
        "if (kDenoise != 0u && features.r < -1e30) imageStore(features_out, pix, features);",
        "the denoise stage's albedo and moment, the history's second rgba32f image store (with the denoise stage)"),
    "denoise-no-prepare": (
        "denoise_prepare.comp", "void denoise_pixel(ivec2 pix) {\n",
        "void denoise_pixel(ivec2 pix) {\n  if (u.width > 0u) return;\n",
        "the prepare pass, all of it (an early return)"),
    "denoise-no-variance": (
        "denoise_variance.comp", "void denoise_pixel(ivec2 pix) {\n",
        "void denoise_pixel(ivec2 pix) {\n  if (u.width > 0u) return;\n",
        "the variance pass, all of it (an early return)"),
    "denoise-no-down": (
        "denoise_down.comp", "  if (q.x >= int(pc.width) || q.y >= int(pc.height)) return;",
        "  if (q.x >= int(pc.width) || q.y >= int(pc.height) || u.width > 0u) return;",
        "the down pass of --denoise-resolution half, all of it (an early return)"),
    "denoise-no-up": (
        "denoise_up.comp", "void denoise_pixel(ivec2 pix) {\n",
        "void denoise_pixel(ivec2 pix) {\n  if (u.width > 0u) return;\n",
        "the up pass of --denoise-resolution half, all of it (an early return)"),
    "denoise-no-fused-tonemap-store": (
        "denoise_atrous.comp",
        "if (kTonemap != 0u) imageStore(out_ldr, p, display_colour(illum * albedo, u.exposure));",
        "if (kTonemap != 0u && illum.r < -1e30) imageStore(out_ldr, p, display_colour(illum * albedo, u.exposure));",
        "the rgba8 store of the tonemap fused into the denoise stage's last pass (and the sRGB encoding)"),
    "accumulate-no-fused-tonemap-store": (
        "accumulate.comp", "if (u.display.x != 0u) imageStore(out_ldr, pix, display_colour(result, u.exposure));",
        "if (u.display.x != 0u && result.r < -1e30) imageStore(out_ldr, pix, display_colour(result, u.exposure));",
        "the rgba8 store of the tonemap fused into accumulate without the denoise stage (and the sRGB encoding)"),
    "accumulate-no-history-length": (
        "accumulate.comp", "tap_len[k] = history_length(tap_xy[k]);",
        "tap_len[k] = 3.0 + 1e-3 * float(tap_xy[k].x);",
        "the four taps' distances, read from the previous frame's raw colour (and target)"),
    "accumulate-one-tap": (
        "accumulate.comp", "taps[k] = imageLoad(hist_in, tap_xy[k]);",
        "taps[k] = k == 0 ? imageLoad(hist_in, tap_xy[0]) : taps[0] * (1.0 + 1e-7 * float(k));",
        "three of the four bilinear history reads (rgba32f image)"),
    "accumulate-no-raw-load": (
        "accumulate.comp", "  vec4 raw = raw_colour[pix.y * u.width + pix.x];",
        "  vec4 raw = vec4(0.5, 0.5, 0.5, 3.0 + float(pix.x) * 1e-3);",
        "the raw colour's buffer read"),
    "extra-partial-full-count": (
        "accumulate.comp", "    partial_count = n * h.coverage;", "    partial_count = n;",
        "not taken out: a partial footprint's history, when kept, counts for all its frames (not for its matched part)"),
    "tonemap-no-store": (
        "tonemap.comp", "  imageStore(out_ldr, pix, display_colour(c, u.exposure));",
        "  vec4 o = display_colour(c, u.exposure);\n  if (o.r < -1.0) imageStore(out_ldr, pix, o);",
        "the rgba8 image store"),
    "tonemap-no-srgb": (
        "srgb.glsl", "  return vec4(srgb_encode(c), 1.0);", "  return vec4(clamp(c, 0.0, 1.0), 1.0);",
        "the sRGB transfer function (pow), in every stage that encodes the display colour"),
    "denoise-variance-row-taps": (
        "patch", "denoise-variance-row-taps.patch", None,
        "not taken out: the variance pass's row of four pixels sharing one 3x6 grid of taps (18 loads "
        "instead of 36; the same bytes)"),
    "raytrace-packet-traversal": (
        "patch", "raytrace-packet-traversal.patch", None,
        "not taken out: the closest-hit traversal as a packet (the subgroup's lanes walk the tree together, "
        "every node index uniform; the same bytes)"),
}


def includes(path):
    """The files a shader source includes (quoted, beside it), transitively."""
    out, todo = set(), [path]
    while todo:
        here = todo.pop()
        for line in open(here):
            m = re.match(r'\s*#include\s+"([^"]+)"', line)
            if m:
                inc = os.path.join(os.path.dirname(here), m.group(1))
                if inc not in out and os.path.exists(inc):
                    out.add(inc)
                    todo.append(inc)
    return out


def make_build(exe, name, edit, workdir):
    """A copy of the executable and its SPIR-V, with the shaders edited and the ones it reaches recompiled."""
    out, src = os.path.join(workdir, name), os.path.join(workdir, name + "-src")
    for d in (out, src):
        if os.path.exists(d):
            shutil.rmtree(d)
    os.makedirs(os.path.join(out, "shaders"))
    shutil.copy2(exe, out)
    src_spv = os.path.join(os.path.dirname(exe), "shaders")
    for f in os.listdir(src_spv):
        shutil.copy2(os.path.join(src_spv, f), os.path.join(out, "shaders", f))
    if not edit:
        return os.path.join(out, os.path.basename(exe))
    # The edit is made to a copy of the sources, so that includes resolve to the edited files.
    shutil.copytree(os.path.join(ROOT, "shaders"), os.path.join(src, "shaders"))
    shader, text, repl, _ = edit
    if shader == "patch":
        patch = os.path.join(ROOT, "tools", "bench", "patches", text)
        # Outside any repository (git apply in a work tree's ignored folder, such as build/, would
        # skip the paths silently): no repository is looked for above the copy.
        env = dict(os.environ, GIT_CEILING_DIRECTORIES=os.path.dirname(os.path.abspath(src)))
        done = subprocess.run(["git", "apply", "--numstat", "--apply", patch], cwd=src, env=env, capture_output=True,
                              text=True)
        if done.returncode != 0:
            raise SystemExit("ablate: %s: %s does not apply to shaders/: %s" % (name, patch, done.stderr.strip()))
        changed = {os.path.join(src, line.split("\t")[2]) for line in done.stdout.splitlines()}
        if not changed or any(open(f).read() == open(os.path.join(ROOT, os.path.relpath(f, src))).read()
                              for f in changed):
            raise SystemExit("ablate: %s: %s changed nothing in shaders/" % (name, patch))
    else:
        path = os.path.join(src, "shaders", shader)
        code = open(path).read()
        # Every occurrence (the traced and untraced pixels' stores are the same line); none is a stale ablation.
        if code.count(text) < 1:
            raise SystemExit("ablate: %s: the text of ablation %s is not in shaders/%s" % (name, name, shader))
        open(path, "w").write(code.replace(text, repl))
        changed = {path}
    for comp in sorted(os.listdir(os.path.join(src, "shaders"))):
        path = os.path.join(src, "shaders", comp)
        if not comp.endswith(".comp") or not (changed & ({path} | includes(path))):
            continue
        subprocess.run(["glslangValidator", "-V", "--target-env", "vulkan1.2", "-I" + os.path.join(src, "shaders"), "-o",
                        os.path.join(out, "shaders", comp + ".spv"), path], check=True, stdout=subprocess.DEVNULL)
    return os.path.join(out, os.path.basename(exe))


# The stages of the table; one a run does not record (the denoise stage when off) shows as "-",
# and a column no run records is left out.
STAGES = ("raytrace", "accumulate", "extra", "denoise", "tonemap")


def bench(exe, scene, common):
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([exe, "bench", scene] + common + ["--repeat", "1", "--json", out.name], check=True,
                       stdout=subprocess.DEVNULL)
        data = json.load(open(out.name))
    c = data["configs"][0]
    return {k: c[k + "_ms"]["median"] for k in STAGES}, data


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", default=os.path.join(ROOT, "build", "afterglow"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "scenes", "paper.json"))
    ap.add_argument("--bench-args", default="--size 1280x720 --spp 1 --frames 8 --warmup 2 --camera-path orbit:1 "
                    "--accumulate reproject --alpha 0.1",
                    help="what every bench run gets; an ablation that breaks the history (accumulate-no-history-store) "
                         "needs --extra-spp 0 added, or every pixel it breaks goes to the extra-sample stage and is "
                         "timed there (the default keeps the extra samples, as the documented runs had them)")
    ap.add_argument("--ablation", action="append", default=[], help="a name from --list; repeatable; all: every one")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--list", action="store_true", help="list the ablations and exit")
    ap.add_argument("--build-only", metavar="DIR",
                    help="only write the edited builds to DIR/NAME/afterglow (for other tools' --bin) and exit")
    a = ap.parse_args()
    if a.list or not a.ablation:
        for k, v in ABLATIONS.items():
            print("%-30s %s: %s" % (k, v[0], v[3]))
        return
    if "all" in a.ablation:
        a.ablation = list(ABLATIONS)
    for name in a.ablation:
        if name not in ABLATIONS:
            raise SystemExit("ablate: --ablation: no ablation named %s (see --list)" % name)
    if a.build_only:
        for name in a.ablation:
            print(make_build(a.exe, name, ABLATIONS[name], a.build_only))
        return
    common = shlex.split(a.bench_args)
    with tempfile.TemporaryDirectory() as work:
        builds = {"(none)": make_build(a.exe, "base", None, work)}
        for name in a.ablation:
            builds[name] = make_build(a.exe, name, ABLATIONS[name], work)
        times = {k: [] for k in builds}
        meta = {}
        for r in range(a.rounds):
            for k, exe in builds.items():
                t, meta = bench(exe, a.scene, common)
                times[k].append(t)
            print("round %d/%d done" % (r + 1, a.rounds), file=sys.stderr)
    print("Device: %s (%s); %s, `%s`; %d rounds, interleaved; ms, median over rounds of each run's median frame.\n"
          % (meta["device"], meta["driver"], os.path.basename(a.scene), a.bench_args, a.rounds))
    med = {k: {s: statistics.median(t[s] for t in v) for s in STAGES} for k, v in times.items()}
    stages = [s for s in STAGES if any(m[s] >= 0 for m in med.values())]
    print("| taken out | %s |" % " | ".join(stages))
    print("|---|%s" % ("---:|" * len(stages)))
    base = med["(none)"]
    for k, m in med.items():
        cells = []
        for s in stages:
            if m[s] < 0:
                cells.append("-")
            elif k == "(none)":
                cells.append("%.1f" % m[s])
            else:
                cells.append("%.1f (%+.1f)" % (m[s], m[s] - base[s]))
        what = "nothing" if k == "(none)" else "%s: %s" % (k, ABLATIONS[k][3])
        print("| %s | %s |" % (what, " | ".join(cells)))


if __name__ == "__main__":
    main()
