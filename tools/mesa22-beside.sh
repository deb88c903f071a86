#!/usr/bin/env bash
# Unpacks Debian 12's own lavapipe (mesa-vulkan-drivers 22.3 from bookworm main) into a
# folder, beside the installed Mesa 25, without installing it, and prints the path of an
# ICD file that points at it. For comparisons and the outdated-driver test:
#
#   icd=$(tools/mesa22-beside.sh build/mesa22)
#   VK_ICD_FILENAMES=$icd build/afterglow bench scenes/paper.json
#   AFTERGLOW_TEST_OLD_LAVAPIPE_ICD=$icd ctest --preset release -R Outdated
#
# Idempotent: an unpacked folder is reused. Needs apt's lists (apt-get update).
set -euo pipefail
dir=${1:?usage: tools/mesa22-beside.sh FOLDER}
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
icd="$dir/lvp_icd.json"
lib="$dir/root/usr/lib/x86_64-linux-gnu/libvulkan_lvp.so"
if [[ ! -f "$icd" || ! -f "$lib" ]]; then
  (cd "$dir" && rm -f mesa-vulkan-drivers_*.deb && apt-get download -q mesa-vulkan-drivers/bookworm >/dev/null 2>&1) || {
    echo "mesa22-beside.sh: apt-get download mesa-vulkan-drivers/bookworm failed (run apt-get update?)" >&2
    exit 1
  }
  dpkg-deb -x "$dir"/mesa-vulkan-drivers_*.deb "$dir/root"
  # The packaged ICD names the system path; this one names the unpacked library.
  printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "%s", "api_version": "1.3.230"}}\n' "$lib" >"$icd.tmp"
  mv "$icd.tmp" "$icd"
fi
echo "$icd"
