"""The report's answers and its page, computed from results.csv alone.

Every figure in an answer is a value with a recipe that tests/check_report.py
recomputes from results.csv on its own:
    rN.col                      column col of the answer's row N
    K                           a number
    A / B, A * B                the ratio or product of two such terms
    interp(X @ Y = T; rA rB ..) X where the rows' Y reaches T (a term), log-log between
                                consecutive rows (in spp order); inside the rows' range only
An answer's rows name every key (report.KEYS), and all of one light-sampling mode
except the answers about light sampling.
"""
import math
import os

KEYS = ("scene", "path", "size", "light_sampling", "spp", "accumulate", "alpha", "reproject", "extra_spp", "denoise")
FPS_GOAL = 60


class LookupError_(Exception):
    pass


def row(rows, **keys):
    """The one row with these keys; every key of KEYS must be given, and exactly one row match."""
    missing = [k for k in KEYS if k not in keys]
    unknown = [k for k in keys if k not in KEYS]
    if missing or unknown:
        raise LookupError_("row(): missing keys %s, unknown keys %s" % (missing, unknown))
    found = [r for r in rows if all(str(r[k]) == str(v) for k, v in keys.items())]
    if len(found) != 1:
        raise LookupError_("row(): %d rows match %s" % (len(found), keys))
    return found[0]


def find(rows, **keys):
    """row(), or None where the report did not measure it (a subset of scenes or paths)."""
    try:
        return row(rows, **keys)
    except LookupError_ as e:
        if str(e).startswith("row(): 0 rows"):
            return None
        raise


def bracket(points, target):
    """The first k whose pair points[k], points[k + 1] brackets target in y; None if none does."""
    for k, ((x0, y0), (x1, y1)) in enumerate(zip(points, points[1:])):
        if min(y0, y1) <= target <= max(y0, y1) and min(x0, x1, y0, y1, target) > 0:
            return k
    return None


def interp(points, target):
    """x where y reaches target along points [(x, y), ...] in spp order, log-log within the first
    consecutive pair that brackets it; None outside the measured range (no extrapolation)."""
    k = bracket(points, target)
    if k is None:
        return None
    (x0, y0), (x1, y1) = points[k], points[k + 1]
    t = 0.0 if y0 == y1 else (math.log(target) - math.log(y0)) / (math.log(y1) - math.log(y0))
    return math.exp(math.log(x0) + t * (math.log(x1) - math.log(x0)))


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "%.*g" % (digits, x)


class Answer:
    def __init__(self, claim, scene, path):
        self.claim, self.scene, self.path = claim, scene, path
        self.rows, self.values, self.text = [], {}, ""

    def r(self, row_):
        """The row's name in this answer's recipes (rN)."""
        keys = {k: row_[k] for k in KEYS}
        if keys not in self.rows:
            self.rows.append(keys)
        return "r%d" % self.rows.index(keys)

    def v(self, row_, col):
        name = "%s.%s" % (self.r(row_), col)
        self.values[name] = float(row_[col])
        return fmt(row_[col])

    def ratio(self, a, acol, b, bcol):
        name = "%s.%s / %s.%s" % (self.r(a), acol, self.r(b), bcol)
        value = float(a[acol]) / float(b[bcol])
        self.values[name] = value
        return fmt(value)

    def interp(self, xcol, ycol, target_row, target_col, along):
        """The interpolated x and its recipe, or (None, None) where not reached."""
        target = float(target_row[target_col])
        x = interp([(float(r[xcol]), float(r[ycol])) for r in along], target)
        if x is None:
            return None, None
        name = "interp(%s @ %s = %s.%s; %s)" % (xcol, ycol, self.r(target_row), target_col,
                                                " ".join(self.r(r) for r in along))
        self.values[name] = x
        return x, name

    def scaled(self, k, b, bcol, op):
        """k * b.bcol or k / b.bcol."""
        value = k * float(b[bcol]) if op == "*" else k / float(b[bcol])
        self.values["%g %s %s.%s" % (k, op, self.r(b), bcol)] = value
        return fmt(value)

    def over(self, name, value, b, bcol):
        """A recipe's value over a row's column."""
        full = "%s / %s.%s" % (name, self.r(b), bcol)
        self.values[full] = value / float(b[bcol])
        return fmt(value / float(b[bcol]))

    def as_json(self):
        return {"claim": self.claim, "scene": self.scene, "path": self.path, "text": self.text, "rows": self.rows,
                "values": self.values}


def method_text(r, spp=True):
    """A method in words, every setting named."""
    parts = ["light sampling %s" % r["light_sampling"]]
    if spp:
        parts.append("%d spp" % int(r["spp"]))
    if r["accumulate"] == "none":
        parts.append("no accumulation")
    elif r["accumulate"] == "plain":
        parts.append("plain accumulation, alpha %s" % r["alpha"])
    else:
        extra = "%s extra samples" % r["extra_spp"] if str(r["extra_spp"]) not in ("0", "-") else "no extra samples"
        parts.append("reproject `%s` with %s, alpha %s" % (r["reproject"], extra, r["alpha"]))
    if r["denoise"] != "off":
        parts.append("denoise %s" % r["denoise"])
    return ", ".join(parts)


def answers(a, rows, meta):
    out = []
    win = meta["window"]
    n = meta["frames"]
    steady = "steady state, frames %d-%d" % (n - win + 1, n)
    size = meta["size"]
    alpha = meta["alpha"]
    for scene in meta["scenes"]:
        for path in meta["paths"]:
            def get(**kw):
                base = dict(scene=scene, path=path, size=size, light_sampling="on", spp=1, accumulate="reproject",
                            alpha=alpha, reproject="chain", extra_spp=4, denoise="off")
                base.update(kw)
                if base["accumulate"] == "none":
                    base.update(alpha="-", reproject="-", extra_spp="-")
                if base["accumulate"] == "plain":
                    base.update(reproject="-")
                return find(rows, **base)

            nones = [r for r in sorted((x for x in rows if x["scene"] == scene and x["path"] == path and
                                        x["size"] == size and x["light_sampling"] == "on" and
                                        x["accumulate"] == "none"), key=lambda x: int(x["spp"]))]
            default = get()
            moving = path != "static"
            where = "%s, `%s`" % (scene, path)
            # 1. Accumulation against more samples at equal error.
            if default and len(nones) >= 2:
                x = Answer("accumulation", scene, path)
                t, name = x.interp("ms", "relmse_steady", default, "relmse_steady", nones)
                lo, hi = int(nones[0]["spp"]), int(nones[-1]["spp"])
                head = ("**%s: accumulation against more samples** (%s; %s): %s reaches relMSE %s at %s ms per "
                        "frame" % (where, steady, "the camera moving" if moving else "a still camera",
                                   method_text(default), x.v(default, "relmse_steady"), x.v(default, "ms")))
                for r in nones:
                    x.r(r)
                if t is None:
                    x.text = head + ("; without accumulation (light sampling on) that error is not reached between "
                                     "%d and %d spp: %d spp has relMSE %s at %s ms, %s times the time. Holds here."
                                     % (lo, hi, hi, x.v(nones[-1], "relmse_steady"), x.v(nones[-1], "ms"),
                                        x.ratio(nones[-1], "ms", default, "ms"))
                                     if float(nones[-1]["relmse_steady"]) > float(default["relmse_steady"]) else
                                     "; without accumulation (light sampling on) every spp from %d to %d has a lower "
                                     "error (%d spp: relMSE %s at %s ms). Does not hold here." % (
                                         lo, hi, lo, x.v(nones[0], "relmse_steady"), x.v(nones[0], "ms")))
                else:
                    k = bracket([(float(r["ms"]), float(r["relmse_steady"])) for r in nones],
                                float(default["relmse_steady"]))
                    ratio = x.over(name, t, default, "ms")
                    x.text = head + ("; without accumulation (light sampling on) the same error costs %s ms per frame "
                                     "(interpolated between %d and %d spp), %s times as much. %s" % (
                                         fmt(t), int(nones[k]["spp"]), int(nones[k + 1]["spp"]), ratio,
                                         "Holds here." if t > float(default["ms"]) else "Does not hold here."))
                out.append(x)
            if moving:
                chain0, plain, none1 = get(extra_spp=0), get(accumulate="plain", extra_spp=0), get(accumulate="none")
                paper0 = get(reproject="paper", extra_spp=0)
                # 2. Reprojection keeps accumulation valid on diffuse surfaces.
                if chain0 and plain and none1:
                    x = Answer("reprojection-diffuse", scene, path)
                    holds = float(chain0["diffuse_steady"]) < min(float(plain["diffuse_steady"]),
                                                                  float(none1["diffuse_steady"]))
                    x.text = ("**%s: reprojection on diffuse surfaces** (%s; pixels whose first hit is diffuse; "
                              "light sampling on, 1 spp, alpha %s, no extra samples on either side): relMSE %s "
                              "reprojected (`chain`), %s with plain accumulation (%s times as much), %s without "
                              "accumulation (%s times as much). %s" % (
                                  where, steady, alpha, x.v(chain0, "diffuse_steady"), x.v(plain, "diffuse_steady"),
                                  x.ratio(plain, "diffuse_steady", chain0, "diffuse_steady"),
                                  x.v(none1, "diffuse_steady"),
                                  x.ratio(none1, "diffuse_steady", chain0, "diffuse_steady"),
                                  "Holds here." if holds else "Does not hold here."))
                    out.append(x)
                # 3. Reflections and refractions: the paper's method and the chain.
                if chain0 and paper0 and none1:
                    x = Answer("reflections", scene, path)
                    gain_p = float(none1["specular_steady"]) / float(paper0["specular_steady"])
                    gain_c = float(none1["specular_steady"]) / float(chain0["specular_steady"])
                    gain_d = float(none1["diffuse_steady"]) / float(chain0["diffuse_steady"])
                    x.text = ("**%s: reflections and refractions** (%s; pixels whose first hit is a mirror or glass; "
                              "light sampling on, 1 spp, alpha %s, no extra samples): relMSE %s with the paper's "
                              "reprojection by the first hit (`paper`), %s through the specular chain (`chain`), %s "
                              "without accumulation, which has %s times the error of `paper` and %s times that of "
                              "`chain`, against %s times on diffuse pixels (`chain`). The paper's limit %s; %s." % (
                                  where, steady, alpha, x.v(paper0, "specular_steady"), x.v(chain0, "specular_steady"),
                                  x.v(none1, "specular_steady"),
                                  x.ratio(none1, "specular_steady", paper0, "specular_steady"),
                                  x.ratio(none1, "specular_steady", chain0, "specular_steady"),
                                  x.ratio(none1, "diffuse_steady", chain0, "diffuse_steady"),
                                  "shows here (`paper` gains less than diffuse pixels do)" if gain_p < gain_d else
                                  "does not show here",
                                  "the chain gains more than `paper`" if gain_c > gain_p else
                                  "the chain does not gain more than `paper`"))
                    out.append(x)
                # 4. Disoccluded pixels and what extra samples buy.
                if chain0 and default and none1 and not math.isnan(float(default["revealed_steady"])):
                    x = Answer("disocclusion", scene, path)
                    better = float(default["revealed_steady"]) < float(chain0["revealed_steady"])
                    x.text = ("**%s: disoccluded pixels** (%s; light sampling on, 1 spp, reproject `chain`, alpha %s): "
                              "%s %% of the pixels lose their history a frame; the pixels a CPU ray cast finds newly "
                              "revealed have relMSE %s (clipped at 1 a pixel) in the frame they appear without extra "
                              "samples, %s with 4 extra samples, and %s without accumulation. The paper's limit "
                              "(they stay noisy) %s; the extra samples %s, at %s times the GPU time (%s ms against "
                              "%s)." % (
                                  where, steady, alpha, x.scaled(100, default, "rejected_fraction_steady", "*"),
                                  x.v(chain0, "revealed_steady"), x.v(default, "revealed_steady"),
                                  x.v(none1, "revealed_steady"),
                                  "shows here" if float(chain0["revealed_steady"]) > 0.5 * float(
                                      none1["revealed_steady"]) else "is smaller here",
                                  ("lower it %s times" % x.ratio(chain0, "revealed_steady", default, "revealed_steady"))
                                  if better else "do not lower it",
                                  x.ratio(default, "ms", chain0, "ms"), x.v(default, "ms"), x.v(chain0, "ms")))
                    out.append(x)
            # 5. Denoising.
            den = get(denoise="svgf")
            if default and den:
                x = Answer("denoise", scene, path)
                lower = float(den["relmse_steady"]) < float(default["relmse_steady"])
                x.text = ("**%s: denoising** (%s; light sampling on, 1 spp, reproject `chain` with 4 extra samples, "
                          "alpha %s): the svgf stage takes relMSE from %s to %s (%s times), FLIP from %s to %s, and "
                          "in frames 1-%d from %s to %s; the frame's GPU time from %s to %s ms. %s" % (
                              where, steady, alpha, x.v(default, "relmse_steady"), x.v(den, "relmse_steady"),
                              x.ratio(den, "relmse_steady", default, "relmse_steady"), x.v(default, "flip_steady"),
                              x.v(den, "flip_steady"), win, x.v(default, "relmse_transient"),
                              x.v(den, "relmse_transient"), x.v(default, "ms"), x.v(den, "ms"),
                              "It lowers the error here." if lower else "It does not lower the error here."))
                out.append(x)
            # 6. Real time: the window's defaults at its size.
            rs = meta["realtime_size"]
            rt = find(rows, scene=scene, path=path, size=rs, light_sampling="on", spp=1, accumulate="reproject",
                      alpha="0.1", reproject="chain", extra_spp=4, denoise="svgf")
            rt0 = find(rows, scene=scene, path=path, size=rs, light_sampling="on", spp=1, accumulate="none",
                       alpha="-", reproject="-", extra_spp="-", denoise="off")
            if rt and rt0:
                x = Answer("real-time", scene, path)
                fps = 1000.0 / float(rt["wall_ms"])
                x.text = ("**%s: real time with reasonable quality** (the window's defaults at %s: light sampling on, "
                          "1 spp, reproject `chain` with 4 extra samples, alpha 0.1, denoise svgf; %s): %s ms of GPU "
                          "time a frame with the tonemap, %s ms wall from submit to finish (%s frames a second, the "
                          "goal %d); relMSE %s and FLIP %s, against relMSE %s for 1 spp without accumulation (%s "
                          "times as much). %s" % (
                              where, rs, steady, x.v(rt, "frame_ms"), x.v(rt, "wall_ms"),
                              x.scaled(1000, rt, "wall_ms", "/"), FPS_GOAL,
                              x.v(rt, "relmse_steady"), x.v(rt, "flip_steady"), x.v(rt0, "relmse_steady"),
                              x.ratio(rt0, "relmse_steady", rt, "relmse_steady"),
                              "Real time here." if fps >= FPS_GOAL else
                              "Not real time here."))
                out.append(x)
            # 7. Light sampling, at equal time.
            offs = sorted((x_ for x_ in rows if x_["scene"] == scene and x_["path"] == path and x_["size"] == size and
                           x_["light_sampling"] == "off" and x_["accumulate"] == "none"), key=lambda r: int(r["spp"]))
            on1 = get(accumulate="none")
            if on1 and len(offs) >= 2:
                x = Answer("light-sampling", scene, path)
                for r in offs:
                    x.r(r)
                e, name = x.interp("relmse_steady", "ms", on1, "ms", offs)
                head = ("**%s: light sampling** (%s; no accumulation): with light sampling 1 spp costs %s ms and gives "
                        "relMSE %s" % (where, steady, x.v(on1, "ms"), x.v(on1, "relmse_steady")))
                if e is None:
                    text = head + ("; without it that time is not reached between %d and %d spp (%s to %s ms)" % (
                        int(offs[0]["spp"]), int(offs[-1]["spp"]), x.v(offs[0], "ms"), x.v(offs[-1], "ms")))
                else:
                    text = head + ("; without it the same time gives relMSE %s (interpolated along spp), %s times as "
                                   "much" % (fmt(e), x.over(name, e, on1, "relmse_steady")))
                off_r = get(light_sampling="off")
                if default and off_r:
                    text += ("; reprojected (`chain` with 4 extra samples, alpha %s, 1 spp) relMSE %s at %s ms with "
                             "light sampling and %s at %s ms without" % (
                                 alpha, x.v(default, "relmse_steady"), x.v(default, "ms"),
                                 x.v(off_r, "relmse_steady"), x.v(off_r, "ms")))
                x.text = text + "."
                out.append(x)
    return out


def write_page(a, rows, meta, answers_, figures):
    rel = os.path.relpath(a.out, os.path.dirname(os.path.abspath(a.docs)))
    win, n, size = meta["window"], meta["frames"], meta["size"]
    L = ["# Results: error against run time\n"]
    L.append(
        "Generated by `%s` on **%s**, on %s, %s, %d frames a camera path, references %d spp with light sampling (cached). "
        "Errors are means over two windows of each path: the **steady state** (frames %d-%d, counted from 1) and the "
        "**transient** after a start (frames 1-%d); the frames between are rendered, not written. Times are GPU ms "
        "a frame (raytrace + accumulate + extra + denoise; timestamp queries) of `afterglow bench --steady`: the "
        "median of %d rounds, interleaved over all methods, each round the median of %d frames after %d frames of "
        "warm-up along the path (3 without accumulation); the bars and the `[min-max]` are the rounds' extremes. "
        "The report took %.0f s (%.0f s of it the error renders); %d references were rendered (%.0f s) and %d came "
        "from the cache. The references' own noise, from two seeds: relMSE %s.\n" % (
            meta["command"], meta["device"], meta.get("cpu", "an unrecorded CPU"), size, n, meta["ref_spp"], n - win + 1, n, win, meta["rounds"],
            meta["time_frames"], meta["time_warmup"], meta["seconds"], meta["error_seconds"],
            meta["references_rendered"], meta["reference_seconds"], meta["references_cached"],
            ", ".join("%s %s" % (k, fmt(v, 2)) for k, v in meta["reference_noise"].items())))
    L.append("relMSE = mean((x - ref)^2 / (ref^2 + 0.01)); FLIP is flip-evaluator's mean LDR-FLIP, over every 4th frame of "
             "the steady window counted from its last (it costs about 0.3 s a 320x180 frame). Masks: *diffuse* "
             "and *mirror + glass* by the first hit of a CPU ray cast; *revealed*: pixels that ray cast finds hidden "
             "from, or outside, the previous camera, in the frame they appear (clipped at 1 a pixel). The defaults "
             "lead: light sampling on, reproject `chain` with 4 extra samples (`--extra-spp 4`), alpha 0.1. Data: "
             "[`results.csv`](%s/results.csv) (one row a method), [`frames.csv`](%s/frames.csv), "
             "[`timings.csv`](%s/timings.csv), [`answers.json`](%s/answers.json) (every figure below with its rows "
             "and recipe; `tests/check_report.py` recomputes them).\n" % (rel, rel, rel, rel))
    L.append("\n## What the numbers say\n")
    L.append("The paper claims that accumulation lowers noise more cheaply than more samples a pixel; that "
             "reprojection keeps accumulation valid while the camera moves; that reflections and refractions "
             "reproject badly and disoccluded pixels stay noisy (its own limits); and that the method suits real "
             "time. Each answer below is one claim on one scene and camera path, from rows of one mode (light "
             "sampling on, the default, unless the answer is about light sampling), and says whether it holds "
             "here. Denoising and light sampling go past the paper. Equal-error and equal-time figures are "
             "interpolated in log-log along one method's spp, only between measured points.\n")
    for scene in meta["scenes"]:
        L.append("\n### %s\n" % scene)
        for x in answers_:
            if x.scene == scene:
                L.append("- " + x.text)
    for scene in meta["scenes"]:
        L.append("\n## %s\n" % scene)
        for key, title in (("time-" + scene, "Error against GPU time, light sampling on"),
                           ("frames-" + scene, "Error over the frames of each path"),
                           ("off-" + scene, "Light sampling off against on")):
            if key in figures:
                L.append("![%s](%s/%s)\n" % (title, rel, figures[key]))
        for path in meta["paths"]:
            L.append("\n### %s, camera path `%s`\n" % (scene, path))
            if ("strip", scene, path) in figures:
                L.append("![%s %s](%s/%s)\n" % (scene, path, rel, figures[("strip", scene, path)]))
            L.append("| light sampling | spp | method | GPU ms [min-max] | relMSE steady | relMSE 1-%d | FLIP steady | "
                     "diffuse | mirror + glass | revealed | rejected %% |" % win)
            L.append("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            for r in rows:
                if r["scene"] != scene or r["path"] != path:
                    continue
                L.append("| %s | %d | %s%s | %s [%s-%s] | %s | %s | %s | %s | %s | %s | %s |" % (
                    r["light_sampling"], int(r["spp"]), method_text(r, spp=False).split(", ", 1)[1],
                    "" if r["size"] == size else " (at %s)" % r["size"], fmt(r["ms"]), fmt(r["ms_min"]),
                    fmt(r["ms_max"]), fmt(r["relmse_steady"]), fmt(r["relmse_transient"]), fmt(r["flip_steady"]),
                    fmt(r["diffuse_steady"]), fmt(r["specular_steady"]), fmt(r["revealed_steady"]),
                    fmt(100 * r["rejected_fraction_steady"], 2)))
    if "recovery" in figures:
        L.append("\n## Recovery of revealed pixels\n")
        L.append("![Recovery](%s/%s)\n" % (rel, figures["recovery"]))
    L.append("")
    denoise = os.path.join(os.path.dirname(os.path.abspath(a.docs)), "results", "denoise.md")
    if not a.quick and os.path.exists(denoise):
        # The denoise stage's own evaluation (tools/eval/denoise_eval.py), kept beside the report's figures.
        with open(denoise) as f:
            L.append(f.read())
    with open(a.docs + ".tmp", "w") as f:
        f.write("\n".join(L) + "\n")
    os.replace(a.docs + ".tmp", a.docs)
