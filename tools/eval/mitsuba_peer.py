#!/usr/bin/env python3
"""Renders an Afterglow scene file with Mitsuba 3, the independent peer renderer.

Converts what has an exact equivalent in Mitsuba: Lambertian diffuse, perfect
mirrors (metal with fuzz 0), smooth dielectrics, absorption inside an object
(Beer's law, as a homogeneous absorbing medium), lobe mixtures (blendbsdf),
spheres, infinite planes (a very large rectangle), sphere lights (emitting,
reflecting nothing), constant and gradient skies. Anything else (fuzz, the 3D
checkerboard) is refused with one line naming the file and the field.

    python3 tools/eval/mitsuba_peer.py scenes/paper.json --size 320x180 --spp 256 --out out/peer.exr
    python3 tools/eval/mitsuba_peer.py scenes/paper.json --size 1280x720 --spp 1 --time --repeat 8

--light-sampling on uses Mitsuba's `path` integrator (next-event estimation with
MIS, like ours); off uses a path tracer written here on Mitsuba's API that only
follows the BSDF's ray, like the paper's tracer. With --time, renders warm-up
frames and then --repeat timed frames, and prints the median samples per second
(the JIT compile happens in the warm-up). Needs Mitsuba 3 (`pip install -r
tools/requirements-peer.txt`) and, for its LLVM variant, Debian's libllvm19.
"""
import argparse
import json
import math
import os
import statistics
import sys
import time

import numpy as np


class Unsupported(Exception):
    pass


mi = dr = None  # Mitsuba and Dr.Jit, once imported (module globals: @dr.syntax looks names up here)


def import_mitsuba(variant):
    global mi, dr
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError:
        sys.exit("mitsuba_peer.py: Mitsuba 3 is not installed (python3 -m pip install -r tools/requirements-peer.txt)")
    try:
        mi.set_variant(variant)
    except Exception as e:  # e.g. no LLVM library for llvm_ad_rgb
        sys.exit("mitsuba_peer.py: cannot use Mitsuba's %s variant (%s); on Debian, apt-get install libllvm19" % (
            variant, e))
    return mi, dr


def vec(v):
    return [float(x) for x in v]


def lobe_bsdf(mi, name, kind, lobe, scene_file):
    where = "%s: materials.%s.%s" % (scene_file, name, kind)
    if kind == "diffuse":
        if "checker" in lobe:
            raise Unsupported(where + ".checker: Mitsuba has no 3D world-space checkerboard")
        # Ours reflects on the side the ray came from, so two-sided.
        return {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": vec(lobe["albedo"])}}}
    if kind == "metal":
        if float(lobe.get("fuzz", 0.0)) > 0.0:
            raise Unsupported(where + ".fuzz: Mitsuba has no equivalent of the book's fuzzed mirror")
        return {"type": "conductor", "material": "none",
                "specular_reflectance": {"type": "rgb", "value": vec(lobe["albedo"])}}
    if kind == "dielectric":
        return {"type": "dielectric", "int_ior": float(lobe["ior"]), "ext_ior": 1.0}
    raise Unsupported(where + ": unknown lobe")


def material_bsdf(mi, name, m, scene_file):
    lobes = [(k, m[k], float(m[k].get("weight", 1.0))) for k in ("diffuse", "metal", "dielectric") if k in m]
    lobes = [l for l in lobes if l[2] > 0]
    bsdfs = [(lobe_bsdf(mi, name, k, l, scene_file), w) for k, l, w in lobes]
    # A weighted mixture as nested blends: blend(a, rest) with weight of rest.
    bsdf, weight = bsdfs[-1]
    for b, w in reversed(bsdfs[:-1]):
        total = w + weight
        bsdf = {"type": "blendbsdf", "weight": weight / total, "bsdf_0": b, "bsdf_1": bsdf}
        weight = total
    return bsdf


def medium(m):
    a = m.get("absorption")
    if a is None or all(float(x) == 1.0 for x in a):
        return None
    # Beer's law alpha^d: sigma_t = -ln(alpha), a purely absorbing medium.
    # (a tiny sigma_t for a clear channel: volpath samples distances by sigma_t and divides by it)
    sigma = [max(-math.log(max(float(x), 1e-30)), 1e-6) for x in a]
    return {"type": "homogeneous", "albedo": {"type": "rgb", "value": [0.0, 0.0, 0.0]},
            "sigma_t": {"type": "rgb", "value": sigma}, "scale": 1.0}


def plane_to_world(mi, normal, offset, half=1e4):
    n = np.array(normal, dtype=np.float64)
    n /= np.linalg.norm(n)
    # A rectangle lies in z = 0 with normal +z: rotate +z onto n, move it to offset * n, make it huge.
    z = np.array([0.0, 0.0, 1.0])
    t = mi.ScalarTransform4f().translate(vec(n * float(offset)))
    axis = np.cross(z, n)
    s = np.linalg.norm(axis)
    c = float(np.dot(z, n))
    if s > 1e-12:
        t = t @ mi.ScalarTransform4f().rotate(vec(axis / s), math.degrees(math.atan2(s, c)))
    elif c < 0:
        t = t @ mi.ScalarTransform4f().rotate([1, 0, 0], 180.0)
    return t @ mi.ScalarTransform4f().scale([half, half, 1.0])


def gradient_envmap(mi, horizon, zenith, w=512, h=256):
    # Mitsuba's envmap: latitude-longitude, +Y up; row 0 looks straight up.
    theta = (np.arange(h) + 0.5) / h * math.pi
    y = np.cos(theta)[:, None, None]
    t = np.clip(y, 0.0, 1.0)
    img = (1 - t) * np.array(horizon)[None, None, :] + t * np.array(zenith)[None, None, :]
    img = np.broadcast_to(img, (h, w, 3)).astype(np.float32).copy()
    return {"type": "envmap", "bitmap": mi.Bitmap(img)}


def convert(mi, scene_file, size, spp, max_depth, light_sampling):
    with open(scene_file) as f:
        s = json.load(f)
    w, h = size
    cam = s["camera"]
    d = {"type": "scene"}
    d["sensor"] = {
        "type": "perspective", "fov_axis": "y", "fov": float(cam["vfov"]),
        # Mitsuba's camera looks along +z with +x to the left of the image; our right is forward x up.
        "to_world": mi.ScalarTransform4f().look_at(origin=vec(cam["position"]), target=vec(cam["look_at"]),
                                                   up=vec(cam.get("up", [0, 1, 0]))),
        "film": {"type": "hdrfilm", "width": w, "height": h, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent", "sample_count": spp},
    }
    uses_media = any(medium(m) for m in s["materials"].values())
    if light_sampling:
        d["integrator"] = {"type": "volpath" if uses_media else "path", "max_depth": max_depth}
    else:
        if uses_media:
            raise Unsupported("%s: materials: absorption needs the volumetric path tracer, which samples lights "
                              "(use --light-sampling on)" % scene_file)
        d["integrator"] = {"type": "ray_only", "max_depth": max_depth}
    for i, o in enumerate(s["objects"]):
        m = s["materials"][o["material"]]
        shape = {"bsdf": material_bsdf(mi, o["material"], m, scene_file)}
        med = medium(m)
        if med:
            shape["interior"] = med
        if o["type"] == "sphere":
            shape.update({"type": "sphere", "center": vec(o["center"]), "radius": float(o["radius"])})
        else:
            shape.update({"type": "rectangle",
                          "to_world": plane_to_world(mi, o["normal"], o.get("offset", 0.0))})
        d["object_%d" % i] = shape
    for i, l in enumerate(s.get("lights", [])):
        d["light_%d" % i] = {"type": "sphere", "center": vec(l["center"]), "radius": float(l["radius"]),
                             "emitter": {"type": "area", "radiance": {"type": "rgb", "value": vec(l["radiance"])}},
                             "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}}
    sky = s["sky"]
    if sky["type"] == "constant":
        d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": vec(sky["radiance"])}}
    else:
        d["sky"] = gradient_envmap(mi, sky["horizon"], sky["zenith"])
    return d


def register_ray_only(mi, dr):
    """A path tracer that follows the BSDF's sampled ray only (no light sampling): the paper's tracer."""

    class RayOnly(mi.SamplingIntegrator):
        def __init__(self, props):
            super().__init__(props)
            self.max_depth = props.get("max_depth", 8)

        @dr.syntax
        def sample(self, scene, sampler, ray, medium=None, active=True):
            ray = mi.Ray3f(ray)
            L = mi.Spectrum(0.0)
            beta = mi.Spectrum(1.0)
            active = mi.Bool(active)
            depth = mi.UInt32(0)
            ctx = mi.BSDFContext()
            while dr.hint(active, max_iterations=-1):
                si = scene.ray_intersect(ray, active)
                L += beta * si.emitter(scene, active).eval(si, active)
                active &= si.is_valid() & (depth + 1 < self.max_depth)
                bsdf = si.bsdf(ray)
                bs, weight = bsdf.sample(ctx, si, sampler.next_1d(active), sampler.next_2d(active), active)
                beta *= weight
                ray = si.spawn_ray(si.to_world(bs.wo))
                depth += 1
                active &= dr.any(beta != 0.0)
            return L, mi.Bool(True), []

    mi.register_integrator("ray_only", lambda props: RayOnly(props))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--size", default=None, help="WIDTHxHEIGHT (default: the scene's)")
    ap.add_argument("--spp", type=int, default=None)
    ap.add_argument("--max-depth", type=int, default=None)
    ap.add_argument("--light-sampling", default="on", choices=["on", "off"])
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="an .exr to write (linear RGB)")
    ap.add_argument("--time", action="store_true", help="time the render: --warmup then --repeat frames")
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=8)
    ap.add_argument("--json", default=None, help="write the timing as JSON")
    a = ap.parse_args()

    with open(a.scene) as f:
        render = json.load(f).get("render", {})
    w, h = map(int, (a.size or "%dx%d" % (render.get("width", 1280), render.get("height", 720))).split("x"))
    spp = a.spp or render.get("spp", 1)
    depth = a.max_depth or render.get("max_depth", 8)
    mi, dr = import_mitsuba(a.variant)
    register_ray_only(mi, dr)
    try:
        desc = convert(mi, a.scene, (w, h), spp, depth, a.light_sampling == "on")
    except Unsupported as e:
        print("mitsuba_peer.py: %s" % e, file=sys.stderr)
        sys.exit(2)
    scene = mi.load_dict(desc)
    times = []
    img = None
    for i in range((a.warmup + a.repeat) if a.time else 1):
        t0 = time.perf_counter()
        img = mi.render(scene, spp=spp, seed=a.seed + i)
        dr.eval(img)
        dr.sync_thread()
        times.append(time.perf_counter() - t0)
    if a.out:
        tmp = a.out + ".tmp.exr"
        mi.Bitmap(img).write(tmp)
        os.replace(tmp, a.out)
    if a.time:
        timed = times[a.warmup:]
        med = statistics.median(timed)
        result = {"renderer": "mitsuba %s %s" % (mi.__version__, a.variant), "scene": a.scene, "size": [w, h],
                  "spp": spp, "max_depth": depth, "light_sampling": a.light_sampling,
                  "integrator": desc["integrator"]["type"], "frames": len(timed), "median_s": med,
                  "min_s": min(timed), "msamples_per_s": w * h * spp / med / 1e6}
        print("mitsuba %s %s, %s: %dx%d, %d spp, %s: median %.1f ms (min %.1f) over %d frames, %.2f Msamples/s" % (
            mi.__version__, a.variant, a.scene, w, h, spp, desc["integrator"]["type"], med * 1e3, min(timed) * 1e3,
            len(timed), result["msamples_per_s"]))
        if a.json:
            with open(a.json + ".tmp", "w") as f:
                json.dump(result, f, indent=1)
            os.replace(a.json + ".tmp", a.json)


if __name__ == "__main__":
    main()
