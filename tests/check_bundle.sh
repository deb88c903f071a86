#!/usr/bin/env bash
# The GPU bundle (tools/gpu/bundle.sh) from an empty folder: at most 64 MiB,
# every library but glibc's (and the C++ runtime, which it carries apart)
# found in the bundle with LD_LIBRARY_PATH its own alone, no Vulkan driver in
# it, and bench.sh --quick runs in a clean environment on this machine's
# driver and writes its JSON and table.
#   tests/check_bundle.sh BUILD_DIR
set -euo pipefail
build="$1"
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
fail() { echo "check_bundle: $*" >&2; exit 1; }

"$root/tools/gpu/bundle.sh" --build "$build" "$work/bundle"
kib=$(du -sk "$work/bundle" | cut -f1)
(( kib <= 64 * 1024 )) || fail "the bundle is $kib KiB"
# grep without -q reads all of ls's output (an early exit would be SIGPIPE, under pipefail a pass).
if ls "$work/bundle/lib" | grep -i -E 'lvp|mesa|nvidia|icd' > /dev/null; then fail "a Vulkan driver is in the bundle"; fi
[[ -f "$work/bundle/lib/libvulkan.so.1" ]] || fail "no Vulkan loader in the bundle"

# Resolution with the bundle's folder alone: nothing but glibc and the C++ runtime from the system.
while read -r name _ path _; do
  case "$name" in
    libc.so.*|libm.so.*|libdl.so.*|libpthread.so.*|librt.so.*|ld-linux*|libstdc++.so.*|libgcc_s.so.*) continue ;;
  esac
  [[ "$path" == "$work/bundle/lib/"* ]] || fail "$name resolves to $path, outside the bundle"
done < <(LD_LIBRARY_PATH="$work/bundle/lib" ldd "$work/bundle/afterglow" | grep '=>')

# Run from an empty folder with a clean environment (the loader finds the system's driver).
mkdir "$work/run"
cd "$work/run"
env -i PATH=/usr/bin:/bin HOME="$work/run" "$work/bundle/bench.sh" --quick --out "$work/run/results" > "$work/log.txt" 2>&1 \
  || { cat "$work/log.txt"; fail "bench.sh failed"; }
python3 - "$work/run/results" <<'PY'
import json, os, sys
out = sys.argv[1]
for scene in ("paper", "cover"):
    b = json.load(open(os.path.join(out, "bench-%s.json" % scene)))
    kinds = sorted((c["spp"], c["accumulate"], c["denoise"]) for c in b["configs"])
    want = sorted((s, a, d) for s in (1, 4) for a, d in (("none", "off"), ("reproject", "off"), ("reproject", "svgf")))
    assert kinds == want, (scene, kinds)
    assert all(c["raytrace_ms"]["median"] > 0 for c in b["configs"]), scene
table = open(os.path.join(out, "table.md")).read()
rows = [l for l in table.splitlines() if l.startswith("| ") and l[2].isdigit()]
assert len(rows) == 12 and not any(l.startswith("| 16 |") for l in rows), table
assert table.count("| 1 | reproject | svgf |") == 2, table
assert "render --realtime" in table and " ms" in table.split("render --realtime")[1], table
log = json.load(open(os.path.join(out, "realtime-paper.json")))
assert len(log["frames"]) == 4 and all(f["denoise_ms"] > 0 for f in log["frames"]), log
print("check_bundle: ok")
PY
