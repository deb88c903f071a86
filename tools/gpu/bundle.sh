#!/usr/bin/env bash
# Packs a built afterglow into one folder that runs on a machine with only a
# GPU driver: the executable, the shared libraries `ldd` finds for it (the
# Vulkan loader included; no Vulkan driver, which the machine brings), the
# SPIR-V, the scenes and bench.sh (docs/performance.md, "On a GPU").
#
#   tools/gpu/bundle.sh [--build build] OUT_DIR
#
# glibc (libc, libm, libdl, libpthread, librt, the dynamic loader) always
# comes from the machine: it cannot be carried. The C++ runtime (libstdc++,
# libgcc_s) goes into lib/cxx, which bench.sh adds only where the machine's is
# older than the build's. MANIFEST says what the folder holds and needs.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="$root/build"
if [[ "${1:-}" == "--build" ]]; then build="$2"; shift 2; fi
if [[ $# -ne 1 ]]; then echo "usage: tools/gpu/bundle.sh [--build DIR] OUT_DIR" >&2; exit 2; fi
out="$1"
exe="$build/afterglow"
[[ -x "$exe" ]] || { echo "bundle.sh: $exe: not built (cmake --preset release && cmake --build --preset release)" >&2; exit 2; }
[[ -f "$build/shaders/raytrace.comp.spv" ]] || { echo "bundle.sh: $build/shaders: no SPIR-V" >&2; exit 2; }
if [[ -e "$out" && -n "$(ls -A "$out" 2>/dev/null)" ]]; then
  echo "bundle.sh: $out exists and is not empty" >&2
  exit 2
fi

# Made under a temporary name beside the target and renamed at the end: no half bundle.
parent="$(dirname "$out")"
mkdir -p "$parent"
tmp="$(mktemp -d "$parent/.bundle.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/lib/cxx" "$tmp/shaders" "$tmp/scenes"

cp "$exe" "$tmp/afterglow"
cp "$build"/shaders/*.spv "$tmp/shaders/"
cp "$root"/scenes/*.json "$tmp/scenes/"
cp -r "$root"/scenes/meshes "$tmp/scenes/"  # the Cornell box's quads (bunny.json names a system file: not bundled)
cp "$here/bench.sh" "$tmp/bench.sh"
chmod +x "$tmp/bench.sh" "$tmp/afterglow"

# Every library ldd resolves, but glibc's, copied under its soname.
glibc='^(libc|libm|libdl|libpthread|librt|libresolv|libutil|ld-linux[^ ]*)\.so'
while read -r name _ path _; do
  [[ "$path" == /* && -f "$path" ]] || continue
  if [[ "$name" =~ $glibc ]]; then continue; fi
  case "$name" in
    libstdc++.so.*|libgcc_s.so.*) cp -L "$path" "$tmp/lib/cxx/$name" ;;
    *) cp -L "$path" "$tmp/lib/$name" ;;
  esac
done < <(ldd "$exe" | grep '=>')

need_glibc() {  # the newest GLIBC_ symbol version the files ask for
  objdump -T "$@" 2>/dev/null | grep -o 'GLIBC_[0-9.]*' | sed 's/GLIBC_//' | sort -V | tail -1
}
{
  echo "afterglow bundle"
  echo "commit: $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "built on: $(. /etc/os-release && echo "$PRETTY_NAME"), glibc $(ldd --version | sed -n '1s/.* \([0-9.]*\)$/\1/p')"
  echo "needs glibc: $(need_glibc "$tmp/afterglow" "$tmp"/lib/*.so*) (with the machine's C++ runtime), $(need_glibc "$tmp/afterglow" "$tmp"/lib/*.so* "$tmp"/lib/cxx/*) (with lib/cxx)"
  echo "needs GLIBCXX: $(objdump -T "$tmp/afterglow" "$tmp"/lib/*.so* | grep -o 'GLIBCXX_[0-9.]*' | sort -V | tail -1)"
  echo "libraries: $(cd "$tmp/lib" && ls *.so* | tr '\n' ' ')"
  echo "C++ runtime (lib/cxx): $(cd "$tmp/lib/cxx" && ls | tr '\n' ' ')"
} > "$tmp/MANIFEST"

size_kib=$(du -sk "$tmp" | cut -f1)
if (( size_kib > 64 * 1024 )); then
  echo "bundle.sh: the bundle is $((size_kib / 1024)) MiB, more than 64" >&2
  exit 1
fi
rm -rf "$out"
mv "$tmp" "$out"
trap - EXIT
echo "bundled into $out: $((size_kib / 1024)) MiB ($(ls "$out/lib" | wc -l) libraries); run: $out/bench.sh"
