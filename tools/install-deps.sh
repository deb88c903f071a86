#!/usr/bin/env bash
# Installs the Debian 12 packages Afterglow builds, tests and renders with.
# Usage: tools/install-deps.sh [--headless]   (--headless leaves out GLFW, Xvfb and xdotool)
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools
  libglm-dev libopenexr-dev nlohmann-json3-dev libcli11-dev libstb-dev libgtest-dev
  python3
)
if [[ "${1:-}" != "--headless" ]]; then
  packages+=(libglfw3-dev xvfb xauth xdotool librenderdoc-dev)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo_cmd=()
  [[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The report's Python packages (tools/report.py), from PyPI.
python3 -m pip install --quiet --disable-pip-version-check -r "$(dirname "$0")/requirements.txt"
