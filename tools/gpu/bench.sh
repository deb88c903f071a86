#!/usr/bin/env bash
# The GPU benchmark, run from a bundle (tools/gpu/bundle.sh) on a machine that
# has only a GPU driver: the bench matrix (paper and cover; 1920x1080; 1, 4 and
# 16 spp; no accumulation, reprojection, reprojection with the denoise stage),
# then `render --realtime` (the window's defaults; and with --trace-fraction 0.25)
# at 1920x1080. Writes every
# JSON, bench.txt (the raw tables) and table.md into the output folder.
#
#   ./bench.sh [--out DIR] [--device NAME_OR_INDEX] [--quick]
#
# --quick: 160x90 and a few frames, to check a bundle on any machine (lavapipe).
set -euo pipefail

dir="$(cd "$(dirname "$0")" && pwd)"
out="$dir/results"
device=()
size=1920x1080 spps=1,4,16 frames=16 warmup=8 rt_frames=64
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --device) device=(--device "$2"); shift 2 ;;
    --quick) size=160x90 spps=1,4 frames=2 warmup=1 rt_frames=4; shift ;;
    *) echo "bench.sh: unknown argument $1 (--out DIR, --device D, --quick)" >&2; exit 2 ;;
  esac
done
mkdir -p "$out"

# The bundle's libraries only; its C++ runtime where the machine's is older than the build's.
export LD_LIBRARY_PATH="$dir/lib"
need=$(sed -n 's/^needs GLIBCXX: //p' "$dir/MANIFEST")
# awk reads to the end: one that exits at the first match can leave ldconfig writing to a closed pipe
# (SIGPIPE), which pipefail and set -e turn into a silent exit of this script.
host_cxx=$(/sbin/ldconfig -p 2>/dev/null | awk '/libstdc\+\+\.so\.6 .*x86-64/ && !found {print $NF; found = 1}')
if [[ -z "$host_cxx" ]] || ! grep -qa "$need" "$host_cxx"; then
  LD_LIBRARY_PATH="$dir/lib:$dir/lib/cxx"
fi
ag="$dir/afterglow"
start=$(date +%s)

{
  echo "bundle: $(sed -n 's/^commit: //p' "$dir/MANIFEST")"
  echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //') (family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2 | tr -d ' '), model $(grep -m1 '^model[[:space:]]*:' /proc/cpuinfo | cut -d: -f2 | tr -d ' ')), $(nproc) CPUs"
  command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | sed 's/^/GPU: /'
  "$ag" devices
} | tee "$out/machine.txt"

: > "$out/bench.txt"
for scene in paper cover; do
  "$ag" bench "$dir/scenes/$scene.json" --size "$size" --spp "$spps" --accumulate none,reproject --denoise off,svgf \
    --camera-path orbit:1 --frames "$frames" --warmup "$warmup" --steady --json "$out/bench-$scene.json" \
    "${device[@]}" | tee -a "$out/bench.txt"
done
# The window's default frame (denoise, reprojection), headless; and with a quarter of the pixels traced.
"$ag" render "$dir/scenes/paper.json" --realtime --size "$size" --frames "$rt_frames" --camera-path orbit:1 \
  --frame-log "$out/realtime-paper.json" --out "$out/realtime-paper.exr" "${device[@]}"
"$ag" render "$dir/scenes/paper.json" --realtime --trace-fraction 0.25 --size "$size" --frames "$rt_frames" \
  --camera-path orbit:1 --frame-log "$out/realtime-paper-quarter.json" --out "$out/realtime-paper-quarter.exr" \
  "${device[@]}"

python3 - "$out" "$warmup" <<'PY' > "$out/table.md" || echo "bench.sh: no python3: the JSON files are in $out" >&2
import json, os, statistics, sys
out, warmup = sys.argv[1], int(sys.argv[2])
machine = open(os.path.join(out, "machine.txt")).read().strip().splitlines()
print("\n".join("- " + l for l in machine if l.startswith(("CPU", "GPU", "bundle"))))
for scene in ("paper", "cover"):
    b = json.load(open(os.path.join(out, "bench-%s.json" % scene)))
    print("\n%s, %dx%d, orbit 1 degree a frame, %s (%s): GPU ms a stage, median of %d frames\n" % (
        scene, b["size"][0], b["size"][1], b["device"], b.get("driver", ""), b["frames"]))
    print("| spp | accumulate | denoise | raytrace | accumulate | extra | denoise | tonemap | frame wall | Msamples/s |")
    print("|---:|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for c in b["configs"]:
        m = lambda k: ("%.3f" % c[k]["median"]) if c.get(k, {}).get("median", -1) >= 0 else "-"
        print("| %d | %s | %s | %s | %s | %s | %s | %s | %s | %.0f |" % (
            c["spp"], c["accumulate"], c["denoise"], m("raytrace_ms"), m("accumulate_ms"), m("extra_ms"),
            m("denoise_ms"), m("tonemap_ms"), m("frame_wall_ms"), c["raytrace_msamples_per_s"]))
def total(f):
    return sum(v for k, v in f.items() if k.endswith("_ms") and v is not None and v >= 0)
for name, what in (("realtime-paper", "the window's defaults"), ("realtime-paper-quarter", "a quarter traced")):
    log = json.load(open(os.path.join(out, name + ".json")))
    frames = log["frames"][min(warmup, len(log["frames"]) - 1):]
    ms = statistics.median(total(f) for f in frames)
    print("\nrender --realtime (%s), paper, %s: the frame's GPU time, median of %d frames: %.3f ms" % (
        what, "x".join(str(v) for v in log.get("size", [])), len(frames), ms))
PY
cat "$out/table.md"
echo "bench.sh: done in $(( $(date +%s) - start )) s; results in $out"
