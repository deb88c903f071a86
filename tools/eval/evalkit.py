"""What the evaluation scripts share: the engine's camera paths in double, first-hit
masks by a CPU ray cast, EXR reading, the error metrics (relMSE, RMSE, PSNR, FLIP)
and a driver of build/afterglow with an on-disk cache of converged references.

    sys.path.insert(0, os.path.join(ROOT, "tools", "eval")); import evalkit
"""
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
    sys.exit("the evaluation scripts need the OpenEXR Python package: python3 -m pip install -r tools/requirements.txt")

try:
    import flip_evaluator as flip
except ImportError:  # optional
    flip = None

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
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


def camera_rays(pose, w, h, offset=(0.5, 0.5)):
    """Unit directions through the points `offset` (x, y) inside the pixels of pose (the centres by
    default), (h, w, 3)."""
    f = normalize(pose["look_at"] - pose["position"])
    r = normalize(np.cross(f, pose["up"]))
    u = np.cross(r, f)
    hh = math.tan(math.radians(pose["vfov"]) / 2)
    hw = hh * w / h
    px = (np.arange(w) + offset[0]) / w
    py = (np.arange(h) + offset[1]) / h
    d = (f - hw * r + hh * u)[None, None, :] + px[None, :, None] * (2 * hw * r) + py[:, None, None] * (-2 * hh * u)
    return normalize(d)


def require_ray_cast(scene):
    """Exits with one line unless the CPU ray cast below knows every object of the scene (spheres and
    planes: the masks and guides of a mesh scene would need its triangles)."""
    for k, obj in enumerate(scene["objects"]):
        if obj["type"] not in ("sphere", "plane"):
            sys.exit("evalkit: the CPU ray cast knows spheres and planes only; object %d of the scene is a %s"
                     % (k, obj["type"]))


def first_hits(scene, o, d, ids=False):
    """Nearest hit from the point o along unit directions d (..., 3): distance
    (inf for the sky) and class: 0 sky, 1 diffuse, 2 specular or refractive, 3 light;
    with ids, also which object: 0 the sky, k + 1 the scene's k-th object, then the lights."""
    best = np.full(d.shape[:-1], np.inf)
    cls = np.zeros(d.shape[:-1], dtype=np.int32)
    which = np.zeros(d.shape[:-1], dtype=np.int32)
    mats = scene["materials"]

    def klass(name):
        m = mats[name]
        return 1 if ("metal" not in m and "dielectric" not in m) else 2

    def sphere(c, radius):
        fo = o - np.array(c)
        b = d @ fo
        disc = b * b - (fo @ fo - radius ** 2)
        sq = np.sqrt(np.maximum(disc, 0))
        return b, disc, sq

    require_ray_cast(scene)
    for k, obj in enumerate(scene["objects"]):
        if obj["type"] == "sphere":
            b, disc, sq = sphere(obj["center"], obj["radius"])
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
        which = np.where(closer, k + 1, which)
    for k, light in enumerate(scene.get("lights", [])):
        b, disc, sq = sphere(light["center"], light["radius"])
        t = np.where(disc >= 0, -b - sq, np.inf)
        t = np.where(t > 1e-6, t, np.inf)
        closer = t < best
        best = np.where(closer, t, best)
        cls = np.where(closer, 3, cls)
        which = np.where(closer, len(scene["objects"]) + k + 1, which)
    return (best, cls, which) if ids else (best, cls)


def first_hit_classes(scene, pose, w, h):
    """Per pixel centre: 0 sky, 1 diffuse, 2 specular or refractive, 3 light."""
    return first_hits(scene, pose["position"], camera_rays(pose, w, h))[1]


def guided_upscale(lo, scene, pose, w, h, samples=2):
    """lo (an image of pose at w/2 x h/2) at w x h, by an exact guide: each of a pixel's
    samples x samples points takes the bilinear mean of the 4x4 half-size pixels nearest it that see
    the same object at their centres (the nearest of them if none of the four bilinear ones does; lo's
    own bilinear value if none of the sixteen does), and the pixel the mean of its points. The object at
    every point and every half-size centre is the CPU ray cast's (an upscale pass in a renderer would
    have its own rays' instead, at a cost)."""
    lh, lw = lo.shape[:2]
    low = first_hits(scene, pose["position"], camera_rays(pose, lw, lh), ids=True)[2]
    out = np.zeros((h, w, 3))
    for sy in range(samples):
        for sx in range(samples):
            off = ((sx + 0.5) / samples, (sy + 0.5) / samples)
            full = first_hits(scene, pose["position"], camera_rays(pose, w, h, off), ids=True)[2]
            # The point's place on the half-size grid, in pixel-centre units.
            ys = (np.arange(h) + off[1]) * lh / h - 0.5
            xs = (np.arange(w) + off[0]) * lw / w - 0.5
            y0, x0 = np.floor(ys).astype(int), np.floor(xs).astype(int)
            fy, fx = ys - y0, xs - x0
            acc, wsum, any_acc = np.zeros((h, w, 3)), np.zeros((h, w)), np.zeros((h, w, 3))
            near, near_d = np.zeros((h, w, 3)), np.full((h, w), np.inf)
            for dy in (-1, 0, 1, 2):
                for dx in (-1, 0, 1, 2):
                    yy, xx = np.clip(y0 + dy, 0, lh - 1), np.clip(x0 + dx, 0, lw - 1)
                    c = lo[yy][:, xx]
                    bil = np.maximum(0, 1 - np.abs(fy - dy))[:, None] * np.maximum(0, 1 - np.abs(fx - dx))[None, :]
                    same = low[yy][:, xx] == full
                    acc += (bil * same)[..., None] * c
                    wsum += bil * same
                    any_acc += bil[..., None] * c
                    d2 = np.where(same, (fy - dy)[:, None] ** 2 + (fx - dx)[None, :] ** 2, np.inf)
                    closer = d2 < near_d
                    near_d = np.where(closer, d2, near_d)
                    near = np.where(closer[..., None], c, near)
            point = np.where((wsum > 1e-9)[..., None], acc / np.maximum(wsum, 1e-9)[..., None],
                             np.where(np.isfinite(near_d)[..., None], near, any_acc))
            out += point
    return out / (samples * samples)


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


def rel_error(x, ref):
    """The relative squared error of every pixel (HxW): each channel's squared error over the
    reference's square (with 0.01 for dark pixels), the mean of the three. relMSE is its mean."""
    return ((x[..., :3] - ref[..., :3]) ** 2 / (ref[..., :3] ** 2 + 0.01)).mean(-1)


def metrics(x, ref, region):
    """relMSE, RMSE over the pixels of region (bool HxW)."""
    if region is not None and not region.any():
        return float("nan"), float("nan")
    rel, d2 = rel_error(x, ref), ((x[..., :3] - ref[..., :3]) ** 2).mean(-1)
    if region is not None:
        rel, d2 = rel[region], d2[region]
    return float(rel.mean()), float(math.sqrt(d2.mean()))


def psnr(x, ref):
    mse = float(((tonemap(x) - tonemap(ref)) ** 2).mean())
    return 99.0 if mse == 0 else 10 * math.log10(1.0 / mse)


def flip_map(x, ref):
    """FLIP's error of every pixel (HxW), on the images as the window shows them; None without flip."""
    if flip is None:
        return None
    err, _, _ = flip.evaluate(tonemap(ref).astype(np.float32), tonemap(x).astype(np.float32), "LDR",
                              applyMagma=False)
    return err.reshape(err.shape[:2])


def flip_error(x, ref):
    err = flip_map(x, ref)
    return float("nan") if err is None else float(err.mean())


def block_means(x, b=8):
    """The means of the b x b blocks of an (h, w, 3) image, (h // b, w // b, 3); a rest at the right or the
    bottom narrower than b is left out."""
    h, w = x.shape[0] // b * b, x.shape[1] // b * b
    return x[:h, :w].reshape(h // b, b, w // b, b, 3).mean(axis=(1, 3))


def peer_agreement(ours, peer, b=20):
    """How a peer's image (Mitsuba's) agrees with ours: the ratio of the whole images' means (peer / ours),
    and the worst |ratio - 1| of the b x b blocks' means, channel by channel."""
    whole = float(peer.mean() / ours.mean())
    ratio = block_means(peer, b) / np.maximum(block_means(ours, b), 1e-6)
    return whole, float(np.abs(ratio - 1).max())


def cpu_model():
    """lscpu's model name, family and model, from /proc/cpuinfo, and the count of CPUs."""
    info = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                k, _, v = line.partition(":")
                info.setdefault(k.strip(), v.strip())
    except OSError:
        return "unknown CPU"
    return "%s (family %s, model %s), %d CPUs" % (info.get("model name", "?"), info.get("cpu family", "?"),
                                                  info.get("model", "?"), os.cpu_count() or 0)


# ----------------------------------------------------------------------------
# Driving the engine.


def scene_camera(scene):
    """The scene file's camera as a pose, and its path segments."""
    cam = scene["camera"]
    base = {"position": cam["position"], "look_at": cam["look_at"], "up": cam.get("up", [0, 1, 0]),
            "vfov": cam["vfov"]}
    return base, scene.get("render", {}).get("max_depth", 8)


def method_args(accumulate, alpha="-", reproject="-", extra_spp="-", denoise="off"):
    """The flags of one method (render and bench take the same): a reprojection variant "chain+extra4"
    is --reproject chain --extra-spp 4; without "+extraN" the variant has none (--extra-spp 0)."""
    args = ["--accumulate", accumulate]
    if accumulate != "none":
        args += ["--alpha", alpha, "--extra-spp", "0" if extra_spp == "-" else str(extra_spp)]
    if accumulate == "reproject":
        args += ["--reproject", reproject]
    if denoise != "off":
        args += ["--denoise", denoise]
    return args


def split_variant(variant):
    """"chain+clip+extra4" -> ("chain+clip", 4); "paper" -> ("paper", 0)."""
    parts = variant.split("+")
    extra = [x for x in parts if x.startswith("extra")]
    return "+".join(x for x in parts if not x.startswith("extra")), int(extra[-1][len("extra"):]) if extra else 0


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
        tmp = os.path.join(self.work, "ref-" + key + ".exr")
        self.run(["render", scene_path, "--camera-path", cam, "--size", size, "--spp", str(spp),
                  "--max-depth", str(max_depth), "--seed", str(seed), "--accumulate", "none",
                  "--light-sampling", lights, "--out", tmp])
        os.replace(tmp, path)  # the cache never holds half an image
        self.reference_seconds += time.time() - t0
        self.references_rendered += 1
        return read_exr(path)[0]

    def frames(self, scene_path, path, frames, size, spp, method, seed, lights="on", first=0, preroll=None,
               layers=True):
        """Renders frames 0..frames-1 of a camera path and returns {frame: (rgb, mask, count)} for
        frames first..frames-1 (the earlier ones rendered unwritten, so that the history is the same;
        `preroll` of them, all by default). method: the flags of method_args."""
        out = os.path.join(self.work, "seq")
        os.makedirs(out, exist_ok=True)
        for f in os.listdir(out):
            os.remove(os.path.join(out, f))
        args = ["render", scene_path, "--camera-path", path, "--frames", str(frames), "--size", size,
                "--spp", str(spp), "--seed", str(seed), "--light-sampling", lights,
                "--out", os.path.join(out, "f_%04d.exr")] + method + (["--layers"] if layers else [])
        if first > 0:
            args += ["--frame-range", "%d:%d" % (first, frames - 1), "--preroll", str(first if preroll is None else preroll)]
        self.run(args)
        return {i: read_exr(os.path.join(out, "f_%04d.exr" % i)) for i in range(first, frames)}

    def bench(self, scene_path, path, size, spps, method, lights, frames, warmup):
        """One timing run of `afterglow bench --steady` for each spp of the list: {spp: (each stage's
        median ms over `frames` frames after `warmup` along the path, the frame's wall time)}, and
        the device."""
        with tempfile.NamedTemporaryFile(suffix=".json", dir=self.work) as out:
            self.run(["bench", scene_path, "--camera-path", path, "--size", size,
                      "--spp", ",".join(str(s) for s in spps), "--light-sampling", lights, "--frames", str(frames),
                      "--warmup", str(warmup), "--steady", "--repeat", "1", "--json", out.name] + method)
            with open(out.name) as f:
                data = json.load(f)
        res = {}
        for c in data["configs"]:
            stage = {k: max(0.0, c[k + "_ms"]["median"]) for k in ("raytrace", "accumulate", "extra", "denoise",
                                                                  "tonemap") if k + "_ms" in c}
            res[c["spp"]] = (stage, c["frame_wall_ms"]["median"])
        device = data["device"] + (" (%s)" % data["driver"] if "driver" in data else "")
        return res, device
