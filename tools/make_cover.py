#!/usr/bin/env python3
"""Writes the final scene of Ray Tracing in One Weekend (Shirley, section 14,
"Where Next?"): a large ground sphere, a 22x22 grid of small spheres jittered in
their cells, each of its own random material (80 % diffuse, 15 % metal with
fuzz, 5 % glass), and three large spheres (glass, diffuse brown, polished
metal), under the book's sky gradient, with the book's camera. The layout is
our own draw (Python's random, seeded), not the book's image.

The book's sky is mix(white, (0.5, 0.7, 1.0), 0.5 (dir.y + 1)); ours is linear
in max(dir.y, 0) from the horizon, so the horizon is the book's value at
dir.y = 0 and the zenith its value straight up: the same sky above the
horizon. The book's defocus blur (aperture 0.6 degrees) is left out: the
camera is a pinhole. Its 50 bounces are our 8 segments.

    python3 tools/make_cover.py scenes/cover.json
    python3 tools/make_cover.py --fuzz-zero out/cover-fuzz0.json   # for Mitsuba, which has no fuzz
    python3 tools/make_cover.py --field 100000 out/field.json      # 10^5 small spheres, for the BVH
    python3 tools/make_cover.py --field 64 --lights 256 out/lights.json   # and 256 small lights over them
"""
import argparse
import json
import math
import os
import random
import sys


def cover(rng, fuzz_zero):
    materials = {"ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}},
                 "glass": {"dielectric": {"ior": 1.5}},
                 "brown": {"diffuse": {"albedo": [0.4, 0.2, 0.1]}},
                 "polished": {"metal": {"albedo": [0.7, 0.6, 0.5], "fuzz": 0}}}
    objects = [{"type": "sphere", "center": [0, -1000, 0], "radius": 1000, "material": "ground"}]
    for a in range(-11, 11):
        for b in range(-11, 11):
            choose = rng.random()
            c = [a + 0.9 * rng.random(), 0.2, b + 0.9 * rng.random()]
            if math.dist(c, (4, 0.2, 0)) <= 0.9:
                continue
            name = "m%d_%d" % (a + 11, b + 11)
            if choose < 0.8:
                albedo = [rng.random() * rng.random() for _ in range(3)]
                materials[name] = {"diffuse": {"albedo": [round(x, 4) for x in albedo]}}
            elif choose < 0.95:
                albedo = [0.5 + 0.5 * rng.random() for _ in range(3)]
                fuzz = 0.5 * rng.random()
                materials[name] = {"metal": {"albedo": [round(x, 4) for x in albedo],
                                             "fuzz": 0 if fuzz_zero else round(fuzz, 4)}}
            else:
                name = "glass"
            objects.append({"type": "sphere", "center": [round(x, 4) for x in c], "radius": 0.2, "material": name})
    objects += [{"type": "sphere", "center": [0, 1, 0], "radius": 1, "material": "glass"},
                {"type": "sphere", "center": [-4, 1, 0], "radius": 1, "material": "brown"},
                {"type": "sphere", "center": [4, 1, 0], "radius": 1, "material": "polished"}]
    return {"description": "The final scene of Ray Tracing in One Weekend (our own random layout, "
                           "tools/make_cover.py%s)." % (" --fuzz-zero: metals without fuzz" if fuzz_zero else ""),
            "camera": {"position": [13, 2, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "vfov": 20},
            "materials": materials, "objects": objects,
            "sky": {"type": "gradient", "horizon": [0.75, 0.85, 1.0], "zenith": [0.5, 0.7, 1.0]},
            "render": {"width": 1280, "height": 720, "spp": 1, "max_depth": 8}}


def field(rng, n):
    """n small spheres on the ground, in a square whose density is the cover's, with 63 materials (and the
    ground's: the uniform block's 64, so that small fields can take either layout)."""
    side = math.sqrt(n) * 1.0  # the cover has about one sphere per unit square
    materials = {"ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}}
    for k in range(63):
        if k % 8 == 7:
            materials["m%d" % k] = {"metal": {"albedo": [0.8, 0.8, 0.8], "fuzz": 0}}
        else:
            materials["m%d" % k] = {"diffuse": {"albedo": [round(rng.random() * rng.random(), 4) for _ in range(3)]}}
    objects = [{"type": "sphere", "center": [0, -100000, 0], "radius": 100000, "material": "ground"}]
    for _ in range(n - 1):
        x, z = (rng.random() - 0.5) * side, (rng.random() - 0.5) * side
        objects.append({"type": "sphere", "center": [round(x, 4), 0.2, round(z, 4)], "radius": 0.2,
                        "material": "m%d" % rng.randrange(63)})
    return {"description": "%d spheres on the ground, for the BVH (tools/make_cover.py --field %d)." % (n, n),
            "camera": {"position": [13, 2, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "vfov": 20},
            "materials": materials, "objects": objects,
            "sky": {"type": "gradient", "horizon": [0.75, 0.85, 1.0], "zenith": [0.5, 0.7, 1.0]},
            "render": {"width": 1280, "height": 720, "spp": 1, "max_depth": 8}}


def add_lights(rng, scene, n):
    """n small sphere lights at random over the scene, 3 to 5 above the ground, of one total power."""
    side = 20.0
    scene["lights"] = [{"type": "sphere", "center": [round((rng.random() - 0.5) * side, 4), round(3 + 2 * rng.random(), 4),
                                                     round((rng.random() - 0.5) * side, 4)],
                        "radius": 0.1, "radiance": [round(4000.0 / n, 4)] * 3} for _ in range(n)]
    scene["description"] += " With %d small lights (--lights %d)." % (n, n)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, default=2020)
    ap.add_argument("--fuzz-zero", action="store_true", help="metals without fuzz (Mitsuba has no equivalent)")
    ap.add_argument("--field", type=int, default=0, metavar="N", help="instead, N small spheres on the ground")
    ap.add_argument("--lights", type=int, default=0, metavar="N", help="N small sphere lights over the scene (at most 256)")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    scene = field(rng, a.field) if a.field else cover(rng, a.fuzz_zero)
    if a.lights:
        add_lights(rng, scene, a.lights)
    # A material and an object per line: diffable, and readable at this size.
    mats = ",\n".join("    %s: %s" % (json.dumps(k), json.dumps(v)) for k, v in scene["materials"].items())
    objs = ",\n".join("    " + json.dumps(o) for o in scene["objects"])
    lights = "".join(',\n  "lights": [\n%s\n  ]' % ",\n".join("    " + json.dumps(l) for l in scene["lights"])
                     for _ in [0] if scene.get("lights"))
    text = ('{\n  "description": %s,\n  "camera": %s,\n  "materials": {\n%s\n  },\n  "objects": [\n%s\n  ]%s,\n'
            '  "sky": %s,\n  "render": %s\n}\n' % (json.dumps(scene["description"]), json.dumps(scene["camera"]), mats,
                                                  objs, lights, json.dumps(scene["sky"]), json.dumps(scene["render"])))
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, a.out)
    print("%s: %d spheres, %d materials, %d lights" % (a.out, len(scene["objects"]), len(scene["materials"]),
                                                       len(scene.get("lights", []))), file=sys.stderr)


if __name__ == "__main__":
    main()
