#!/usr/bin/env python3
"""Checks the error-against-run-time report, on its own code: results.csv against the
per-frame and per-round data it summarises, every value of answers.json recomputed
from results.csv, rows that name every key and one light-sampling mode, no
extrapolation, and every answer's sentence on the page with its figures.

    check_report.py run BINARY OUT      # renders the --quick report into OUT, then checks it
    check_report.py check DIR PAGE      # checks a report already made (the committed one:
                                        # docs/results docs/results.md)
"""
import copy
import csv
import json
import math
import os
import re
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEYS = ("scene", "path", "size", "light_sampling", "spp", "accumulate", "alpha", "reproject", "extra_spp", "denoise")
ROUNDS = 3


def load(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def key(r):
    return tuple(str(r[k]) for k in KEYS)


def num(x):
    return float(x)


def close(a, b, tol=1e-9):
    if math.isnan(a) and math.isnan(b):
        return True
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def check_summaries(d, fail):
    """results.csv is what frames.csv and timings.csv say: means over the windows, the rounds'
    median, minimum and maximum."""
    results, frames, timings = (load(os.path.join(d, n)) for n in ("results.csv", "frames.csv", "timings.csv"))
    seen = set()
    for r in results:
        k = key(r)
        if k in seen:
            fail("results.csv: two rows for %s" % (k,))
        seen.add(k)
        rounds = [num(t["ms"]) for t in timings if key(t) == k]
        if len(rounds) < ROUNDS or int(r["rounds"]) != len(rounds):
            fail("results.csv: %s timed in %d rounds (at least %d)" % (k, len(rounds), ROUNDS))
        elif not (close(num(r["ms"]), statistics.median(rounds)) and close(num(r["ms_min"]), min(rounds))
                  and close(num(r["ms_max"]), max(rounds))):
            fail("results.csv: %s ms %s [%s-%s] is not the rounds' median [min-max] of %s" % (
                k, r["ms"], r["ms_min"], r["ms_max"], rounds))
        for col in r:
            m = re.match(r"(.+)_(steady|transient)$", col)
            if not m:
                continue
            vals = [num(f[m.group(1)]) for f in frames if key(f) == k and f["window"] == m.group(2)]
            vals = [v for v in vals if not math.isnan(v)]
            want = sum(vals) / len(vals) if vals else float("nan")
            if not close(num(r[col]), want):
                fail("results.csv: %s %s = %s, frames.csv's mean is %s" % (k, col, r[col], want))
    return results


def interp(points, target):
    """Log-log between the first consecutive pair that brackets target; None outside."""
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        if min(y0, y1) <= target <= max(y0, y1) and min(x0, x1, y0, y1, target) > 0:
            t = 0.0 if y0 == y1 else math.log(target / y0) / math.log(y1 / y0)
            return x0 * (x1 / x0) ** t
    return None


def evaluate(recipe, rows):
    """The value of a recipe of answers.json from the answer's rows (results.csv rows)."""
    def term(t):
        t = t.strip()
        m = re.fullmatch(r"r(\d+)\.(\w+)", t)
        if m:
            return num(rows[int(m.group(1))][m.group(2)])
        m = re.fullmatch(r"interp\((\w+) @ (\w+) = (r\d+\.\w+); ((?:r\d+ ?)+)\)", t)
        if m:
            xcol, ycol = m.group(1), m.group(2)
            along = [rows[int(x[1:])] for x in m.group(4).split()]
            spps = [int(r["spp"]) for r in along]
            if spps != sorted(spps):
                raise ValueError("interp along rows not in spp order: %s" % spps)
            v = interp([(num(r[xcol]), num(r[ycol])) for r in along], term(m.group(3)))
            if v is None:
                raise ValueError("extrapolation: %s" % t)
            return v
        try:
            return float(t)
        except ValueError:
            raise ValueError("unknown recipe %r" % t)

    # A term, or two joined by one operator; an interp( ... ) term holds no operator of its own.
    head, rest = (recipe[:recipe.index(")") + 1], recipe[recipe.index(")") + 1:]) if recipe.startswith("interp(") \
        else ("", recipe)
    m = re.fullmatch(r"(.*?)(?: ([/*]) (.*))?", rest)
    left, op, right = head + m.group(1), m.group(2), m.group(3)
    if op is None:
        return term(left)
    return term(left) / term(right) if op == "/" else term(left) * term(right)


def fmt(x):
    return "%.3g" % x


def check_answers(d, page, results, fail):
    by_key = {key(r): r for r in results}
    with open(os.path.join(d, "answers.json")) as f:
        answers = json.load(f)
    text = open(page).read() if page else None
    if not answers:
        fail("answers.json: no answers")
    for n, a in enumerate(answers):
        where = "answer %d (%s)" % (n, a.get("claim"))
        rows = []
        for r in a["rows"]:
            if sorted(r) != sorted(KEYS):
                fail("%s: a row names %s, not every key" % (where, sorted(r)))
                continue
            k = key(r)
            if k not in by_key:
                fail("%s: no row of results.csv is %s" % (where, k))
                continue
            rows.append(by_key[k])
        if len(rows) != len(a["rows"]):
            continue
        modes = {r["light_sampling"] for r in rows}
        if len(modes) > 1 and a["claim"] != "light-sampling":
            fail("%s: rows of light sampling %s in one answer" % (where, sorted(modes)))
        if not a["values"]:
            fail("%s: no values" % where)
        for recipe, value in a["values"].items():
            try:
                want = evaluate(recipe, rows)
            except (ValueError, IndexError, KeyError) as e:
                fail("%s: %s: %s" % (where, recipe, e))
                continue
            if not close(value, want, 1e-6):
                fail("%s: %s is %r in answers.json, %r from results.csv" % (where, recipe, value, want))
            if fmt(value) not in a["text"]:
                fail("%s: its sentence does not give %s (%s)" % (where, recipe, fmt(value)))
        if text is not None and a["text"] not in text:
            fail("%s: its sentence is not on the page %s" % (where, page))
    return answers


def check_quick(d, results, answers, fail):
    """Properties of the --quick report's numbers that hold whatever the noise."""
    def get(path, spp, acc, **kw):
        want = dict(scene="paper", path=path, size="64x36", light_sampling="on", spp=str(spp), accumulate=acc,
                    alpha="-", reproject="-", extra_spp="-", denoise="off")
        if acc != "none":
            want.update(alpha="0.1", reproject="chain", extra_spp="4")
        want.update(kw)
        return next(r for r in results if all(str(r[k]) == str(v) for k, v in want.items()))

    st = get("static", 1, "reproject")
    if not num(st["relmse_steady"]) < 0.5 * num(st["relmse_transient"]):
        fail("a still camera's accumulation converges: steady %s, transient %s" % (
            st["relmse_steady"], st["relmse_transient"]))
    if not num(st["relmse_steady"]) < num(get("static", 1, "none")["relmse_steady"]):
        fail("accumulated beats 1 spp without it on a still camera")
    if num(st["rejected_fraction_steady"]) != 0:
        fail("a still camera rejects nothing in the steady state: %s" % st["rejected_fraction_steady"])
    for path in ("static", "orbit:2"):
        if not num(get(path, 4, "none")["rmse_steady"]) < 0.75 * num(get(path, 1, "none")["rmse_steady"]):
            fail("RMSE falls with spp without accumulation on %s" % path)
    orb = get("orbit:2", 1, "reproject")
    if not 0 < num(orb["rejected_fraction_steady"]) < 0.5:
        fail("an orbit rejects some pixels, not most: %s" % orb["rejected_fraction_steady"])
    chain = get("orbit:2", 1, "reproject", extra_spp=0)
    paper = get("orbit:2", 1, "reproject", reproject="paper", extra_spp=0)
    if not num(chain["specular_steady"]) < 0.6 * num(paper["specular_steady"]):
        fail("mirror and glass: chain %s against paper %s" % (chain["specular_steady"], paper["specular_steady"]))
    claims = {(x["path"], x["claim"]) for x in answers}
    want = {("static", c) for c in ("accumulation", "denoise", "light-sampling")} | \
        {("orbit:2", c) for c in ("accumulation", "reprojection-diffuse", "reflections", "disocclusion", "denoise",
                                  "real-time")}
    if claims != want:
        fail("the claims answered: %s, expected %s" % (sorted(claims), sorted(want)))
    with open(os.path.join(d, "summary.json")) as f:
        meta = json.load(f)
    rec = meta["recovery"]
    if sorted(rec) != ["paper orbit:2 chain", "paper orbit:2 chain+extra4"] or any(
            "1" not in v or "0" not in v for v in rec.values()):
        fail("a recovery curve from age 1 and its converged level, without and with extra samples: %s" % rec)
    for name in ("error-vs-time-paper.png", "error-over-frames-paper.png", "light-off-paper.png", "recovery.png",
                 "strip-paper-static.png", "strip-paper-orbit-2.png"):
        p = os.path.join(d, name)
        if not os.path.exists(p) or os.path.getsize(p) < 1000:
            fail("%s written" % name)


def self_test(d, page, results, answers):
    """The check fails where it should: a changed value, a row of the other light-sampling mode, an
    extrapolation and a row that names too few keys are each caught."""
    caught = []
    for what in ("value", "mode", "extrapolation", "keys"):
        bad = copy.deepcopy(answers)
        a = next(x for x in bad if x["claim"] == "accumulation")
        if what == "value":
            k = next(iter(a["values"]))
            a["values"][k] *= 1.1
        elif what == "mode":
            other = next(r for r in results if r["light_sampling"] == "off")
            a["rows"].append({k: other[k] for k in KEYS})
            a["values"]["r%d.ms" % (len(a["rows"]) - 1)] = num(other["ms"])
        elif what == "extrapolation":
            r0 = a["rows"][0]
            a["values"]["interp(ms @ relmse_steady = r0.relmse_transient; r0)"] = 1.0
            del r0
        else:
            del a["rows"][0]["denoise"]
        path = os.path.join(d, "answers.json")
        os.replace(path, path + ".good")
        try:
            with open(path, "w") as f:
                json.dump(bad, f)
            found = []
            check_answers(d, page, results, found.append)
            caught.append((what, bool(found)))
        finally:
            os.replace(path + ".good", path)
    return [w for w, ok in caught if not ok]


def main():
    mode = sys.argv[1]
    if mode == "run":
        binary, out = sys.argv[2], sys.argv[3]
        page = os.path.join(out, "results.md")
        subprocess.run([sys.executable, os.path.join(ROOT, "tools", "eval", "report.py"), "--quick", "--bin", binary,
                        "--out", out, "--docs", page, "--cache", os.path.join(out, "cache")], check=True)
    else:
        out, page = sys.argv[2], sys.argv[3]
    failures = []
    results = check_summaries(out, failures.append)
    answers = check_answers(out, page, results, failures.append)
    if mode == "run":
        check_quick(out, results, answers, failures.append)
        missed = self_test(out, page, results, answers)
        if missed:
            failures.append("the check does not catch: %s" % ", ".join(missed))
    if failures:
        print("report check failed:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("report check: %d methods, %d answers, every value recomputed" % (len(results), len(answers)))


if __name__ == "__main__":
    main()
