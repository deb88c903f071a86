#!/usr/bin/env python3
"""The image checks of the farm test (tests/farm/run_farm_test.sh): the chunked sequences that came back
from Slurm against the unbroken runs, with the metrics of tools/farm/seams.py.

Bounds, from the measurements in docs/farm.md (paper scene, 64x64, 1 spp, 48 frames orbiting 1 degree a
frame, chunks of 12, lavapipe), each with its margin:
  - with the default pre-roll at alpha 0.25 (17 frames) every frame's rel RMSE <= REL_RMSE_BOUND (measured
    at most 0.0009, 5x under) and max rel <= MAX_REL_BOUND (measured at most 0.082, 3x under); pre-roll 11
    is already over both (0.0060, 0.495) and pre-roll 0 far over (0.42, 59);
  - a seam's step at most the largest step inside the two chunks around it, and at most SEAM_FACTOR times
    their median: the unbroken run's own steps at those frames are up to 1.07x the median (the steps inside
    a chunk range from 0.7x to 1.9x it), with the default pre-roll up to 1.06x, with pre-roll 0 1.48x to
    1.60x, so 1.25 passes the first two with a margin and sees every seam of the third.
"""
import argparse
import filecmp
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tools", "farm"))
import seams  # noqa: E402

REL_RMSE_BOUND = 0.005
MAX_REL_BOUND = 0.25
SEAM_FACTOR = 1.25

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


PATTERN = "f_%04d.exr"  # the sequences' --out names (run_farm_test.sh)


def frame(d, f):
    return os.path.join(d, PATTERN % f)


def same_bytes(d1, d2, frames):
    return [f for f in frames if not filecmp.cmp(frame(d1, f), frame(d2, f), shallow=False)]


def check_manifest(path):
    """The Kubernetes manifest: an Indexed Job with a per-index backoff and a pod failure policy that fails
    the index on 2 and retries 75, running chunk.sbatch with the variables it reads."""
    try:
        import yaml
    except ImportError:
        # CI requires the farm test (AFTERGLOW_TEST_REQUIRE_FARM=1): there a missing PyYAML is a failure.
        check(os.environ.get("AFTERGLOW_TEST_REQUIRE_FARM") != "1", "manifest: PyYAML is not installed")
        print("manifest: PyYAML is not installed, its check is left out")
        return
    job = yaml.safe_load(open(path))
    spec = job["spec"]
    check(job["kind"] == "Job" and spec["completionMode"] == "Indexed", "manifest: an Indexed Job")
    check(spec.get("backoffLimitPerIndex", 0) >= 1, "manifest: backoffLimitPerIndex set")
    pod = spec["template"]["spec"]
    check(pod["restartPolicy"] == "Never", "manifest: restartPolicy Never (the pod failure policy needs it)")
    actions = {}
    for rule in spec["podFailurePolicy"]["rules"]:
        if "onExitCodes" in rule:
            check(rule["onExitCodes"]["operator"] == "In", "manifest: exit-code rules are 'In' lists")
            for code in rule["onExitCodes"]["values"]:
                actions.setdefault(code, rule["action"])  # the first rule that matches decides
    check(actions.get(2) == "FailIndex", "manifest: exit 2 fails its index without a retry: %s" % actions.get(2))
    check(actions.get(75, "Count") in ("Count", "Ignore"), "manifest: exit 75 is retried: %s" % actions.get(75))
    c = pod["containers"][0]
    check(c["command"][-1].endswith("tools/farm/chunk.sbatch"), "manifest: the container runs chunk.sbatch")
    env = {e["name"]: e.get("value") for e in c.get("env", [])}
    for v in ("AFTERGLOW_BIN", "FARM_SCENE", "FARM_OUT", "FARM_FRAMES", "FARM_CHUNK", "LP_NUM_THREADS"):
        check(v in env, "manifest: sets %s" % v)
    if "FARM_FRAMES" in env and "FARM_CHUNK" in env:
        n = -(-int(env["FARM_FRAMES"]) // int(env["FARM_CHUNK"]))
        check(spec["completions"] == n, "manifest: completions %s = ceil(frames / chunk) = %d" % (spec["completions"], n))
    check(env.get("LP_NUM_THREADS") == str(c["resources"]["limits"]["cpu"]),
          "manifest: LP_NUM_THREADS matches the CPU limit")
    print("manifest: Indexed Job of %d, backoffLimitPerIndex %d, exit 2 -> %s, 75 -> %s" % (
        spec["completions"], spec["backoffLimitPerIndex"], actions.get(2), actions.get(75, "Count (default)")))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, required=True)
    ap.add_argument("--chunk", type=int, required=True)
    ap.add_argument("--single-a", required=True, help="the unbroken run, alpha 0.1")
    ap.add_argument("--a", required=True, help="chunks, alpha 0.1, the default pre-roll (44)")
    ap.add_argument("--single-b", required=True, help="the unbroken run, alpha 0.25")
    ap.add_argument("--b", required=True, help="chunks, alpha 0.25, the default pre-roll (17)")
    ap.add_argument("--c", required=True, help="chunks, alpha 0.25, pre-roll 0")
    ap.add_argument("--k", help="one chunk of B rendered in one go (as a Kubernetes pod)")
    ap.add_argument("--k-chunk", type=int, default=2)
    ap.add_argument("--manifest")
    a = ap.parse_args()
    frames = range(a.frames)
    bounds = seams.chunk_bounds(a.frames, a.chunk)

    # A: every chunk's pre-roll reaches frame 0, so every frame is the unbroken run's bytes.
    diff = same_bytes(a.a, a.single_a, frames)
    check(not diff, "A (default pre-roll 44): frames %s differ from the unbroken run's bytes" % diff)
    print("A, alpha 0.1, pre-roll 44: %d of %d frames are the unbroken run's bytes" % (a.frames - len(diff), a.frames))

    # B: chunk 0 is the unbroken run's bytes; every frame within the bound; no seam.
    first0, last0 = bounds[0]
    diff = same_bytes(a.b, a.single_b, range(first0, last0 + 1))
    check(not diff, "B: chunk 0's frames %s differ from the unbroken run's bytes" % diff)
    ref = seams.read_frames(os.path.join(a.single_b, PATTERN), a.frames)
    b_chunks, b_seams = seams.figures(seams.read_frames(os.path.join(a.b, PATTERN), a.frames), ref, a.chunk)
    seams.print_figures("B, alpha 0.25, default pre-roll (17)", b_chunks, b_seams)
    for k, c in enumerate(b_chunks):
        check(c["rel_rmse"] <= REL_RMSE_BOUND, "B: chunk %d's rel RMSE %.4g over the bound %g" % (
            k, c["rel_rmse"], REL_RMSE_BOUND))
        check(c["max_rel"] <= MAX_REL_BOUND, "B: chunk %d's max rel %.4g over the bound %g" % (
            k, c["max_rel"], MAX_REL_BOUND))
    for s in b_seams:
        check(s["step"] <= s["inner_max"], "B: the step after frame %d (%.4g) is larger than every step inside "
              "the chunks around it (at most %.4g)" % (s["frame"], s["step"], s["inner_max"]))
        check(s["ratio"] <= SEAM_FACTOR, "B: the step after frame %d is %.2fx the median inside, over %g" % (
            s["frame"], s["ratio"], SEAM_FACTOR))

    # The chunk that failed part-way and resumed is the same bytes as that chunk in one go.
    if a.k:
        kf, kl = bounds[a.k_chunk]
        diff = same_bytes(a.b, a.k, range(kf, kl + 1))
        check(not diff, "B: chunk %d (stopped, resubmitted, resumed) differs from it rendered in one go at %s" % (
            a.k_chunk, diff))
        print("B: chunk %d, stopped after 6 frames and resumed, is the bytes of the same chunk in one go: %s" % (
            a.k_chunk, "yes" if not diff else "no"))

    # C: without pre-roll the bound is broken at every chunk after the first, and every seam is seen.
    c_chunks, c_seams = seams.figures(seams.read_frames(os.path.join(a.c, PATTERN), a.frames), ref, a.chunk)
    seams.print_figures("C, alpha 0.25, pre-roll 0", c_chunks, c_seams)
    for k, c in enumerate(c_chunks[1:], 1):
        check(c["rel_rmse"] > REL_RMSE_BOUND and c["max_rel"] > MAX_REL_BOUND,
              "C (pre-roll 0): chunk %d is within the bound (rel RMSE %.4g, max rel %.4g): the test cannot see it" % (
                  k, c["rel_rmse"], c["max_rel"]))
    for s in c_seams:
        check(s["ratio"] > SEAM_FACTOR, "C (pre-roll 0): the seam after frame %d is not seen (%.2fx the median)" % (
            s["frame"], s["ratio"]))

    if a.manifest:
        check_manifest(a.manifest)

    if failures:
        print("farm check failed:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("farm check: bounds rel RMSE <= %g, max rel <= %g, seam step <= %gx the median inside: all hold" % (
        REL_RMSE_BOUND, MAX_REL_BOUND, SEAM_FACTOR))


if __name__ == "__main__":
    main()
