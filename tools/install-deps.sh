#!/usr/bin/env bash
# Installs the Debian 12 packages Afterglow builds, tests and renders with.
# Usage: tools/install-deps.sh [--headless] [--default-mesa] [--with-peer] [--with-fuzz] [--with-farm]
#   --headless      leaves out GLFW, Xvfb and xdotool (no window, no viewer tests)
#   --default-mesa  keeps Debian 12's own Mesa (22.3) instead of bookworm-backports' Mesa 25
#   --with-peer     also the peer renderer, Mitsuba 3 (tools/eval/mitsuba_peer.py), and its libllvm19
#   --with-farm     also Slurm and munge (slurm-wlm, munge) and PyYAML for the farm test, which
#                   starts its own single-node cluster (tests/farm, docs/farm.md)
#   --with-fuzz     also clang and libFuzzer (clang-14, libclang-rt-14-dev) for tools/fuzz.sh
#
# Lavapipe, the CPU Vulkan driver in mesa-vulkan-drivers, is about twice as fast in Mesa 25
# (bookworm-backports) as in Debian 12's Mesa 22.3: it skips branches no lane takes and it no
# longer stops loops after 65535 iterations. So the driver comes from Debian's official
# bookworm-backports suite, which this script enables when it is not enabled yet (docs/performance.md
# has the measurements). Running it again changes nothing.
set -euo pipefail

headless=0
default_mesa=0
peer=0
farm=0
fuzz=0
for arg in "$@"; do
  case "$arg" in
    --headless) headless=1 ;;
    --default-mesa) default_mesa=1 ;;
    --with-peer) peer=1 ;;
    --with-farm) farm=1 ;;
    --with-fuzz) fuzz=1 ;;
    *) echo "install-deps.sh: unknown option '$arg' (use --headless, --default-mesa, --with-peer, --with-fuzz, --with-farm)" >&2; exit 2 ;;
  esac
done

sudo_cmd=()
[[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
apt_install() {
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "$@"
}

packages=(
  cmake ninja-build g++ pkg-config
  libvulkan-dev vulkan-validationlayers glslang-tools
  libglm-dev libopenexr-dev nlohmann-json3-dev libcli11-dev libstb-dev libgtest-dev
  python3 python3-pip
  # Mesh files (engine/scene/mesh_file.cpp): the OBJ and glTF readers; gltfpack makes the
  # tests' .glb files, glmark2-data has the Stanford bunny they load (models/bunny.obj).
  libtinyobjloader-dev libtinygltf-dev gltfpack glmark2-data
)
if ((!headless)); then
  packages+=(libglfw3-dev xvfb xauth xdotool librenderdoc-dev)
fi
((default_mesa)) && packages+=(mesa-vulkan-drivers)
((peer)) && packages+=(libllvm19)
# Their daemons are not used as installed: the farm test starts its own, with its own key and config.
((farm)) && packages+=(slurm-wlm munge python3-yaml)
((fuzz)) && packages+=(clang-14 libclang-rt-14-dev)

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep "install ok installed" > /dev/null; }

missing=()
for p in "${packages[@]}"; do
  installed "$p" || missing+=("$p")
done

# Mesa 25 from bookworm-backports: is it there already?
mesa_wanted=25
need_mesa=0
if ((!default_mesa)); then
  have=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  if [[ -z "$have" ]] || ! installed mesa-vulkan-drivers || dpkg --compare-versions "$have" lt "$mesa_wanted"; then
    need_mesa=1
  fi
fi

# Enables bookworm-backports (main) with the mirror the machine already uses for bookworm.
enable_backports() {
  local files=(/etc/apt/sources.list)
  shopt -s nullglob
  files+=(/etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources)
  shopt -u nullglob
  local f
  for f in "${files[@]}"; do
    [[ -r "$f" ]] || continue
    # One-line format ("deb URI bookworm-backports main") or deb822 ("Suites: ... bookworm-backports").
    if grep -Eq '^[[:space:]]*deb[[:space:]].*[[:space:]]bookworm-backports([[:space:]]|$)' "$f" ||
       grep -Eq '^[[:space:]]*Suites:.*[[:space:]]bookworm-backports([[:space:]]|$)' "$f"; then
      return 0
    fi
  done
  # The URI of the main bookworm suite, from either format.
  local uri=""
  for f in "${files[@]}"; do
    [[ -r "$f" ]] || continue
    if [[ "$f" == *.sources ]]; then
      uri=$(awk 'BEGIN{RS=""; FS="\n"}
        { u=""; s=0; c=0
          for (i=1;i<=NF;i++) {
            if ($i ~ /^URIs:/) { u=$i; sub(/^URIs:[[:space:]]*/, "", u); sub(/[[:space:]].*/, "", u) }
            if ($i ~ /^Suites:/ && $i ~ /[[:space:]]bookworm([[:space:]]|$)/) s=1
            if ($i ~ /^Components:/ && $i ~ /[[:space:]]main([[:space:]]|$)/) c=1
          }
          if (u != "" && s && c) { print u; exit } }' "$f")
    else
      uri=$(awk '$1=="deb" { i=2; if ($2 ~ /^\[/) { while ($i !~ /\]$/) i++; i++ }
                 if ($(i+1)=="bookworm") { print $i; exit } }' "$f")
    fi
    [[ -n "$uri" ]] && break
  done
  if [[ -z "$uri" ]]; then
    echo "install-deps.sh: no bookworm suite found in /etc/apt/sources.list{,.d}: add bookworm-backports (main)" \
         "yourself, or run with --default-mesa to keep Debian 12's Mesa 22.3" >&2
    exit 1
  fi
  echo "install-deps.sh: enabling bookworm-backports (main) from $uri in /etc/apt/sources.list.d/bookworm-backports.sources"
  local tmp
  tmp=$(mktemp)
  printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' "$uri" >"$tmp"
  "${sudo_cmd[@]}" install -m 0644 "$tmp" /etc/apt/sources.list.d/bookworm-backports.sources
  rm -f "$tmp"
}

((need_mesa)) && enable_backports
if ((${#missing[@]} || need_mesa)); then
  "${sudo_cmd[@]}" apt-get update -qq
fi
((${#missing[@]})) && apt_install "${missing[@]}"
if ((need_mesa)); then
  # -t picks the suite for the driver and for what it needs from there (libdrm, libgbm, ...);
  # an installed 22.3 is upgraded in place.
  apt_install -t bookworm-backports mesa-vulkan-drivers
  have=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers)
  if dpkg --compare-versions "$have" lt "$mesa_wanted"; then
    echo "install-deps.sh: mesa-vulkan-drivers is $have after installing from bookworm-backports (wanted >= $mesa_wanted)" >&2
    exit 1
  fi
fi

# The report's Python packages (tools/eval/report.py), from PyPI. Debian 12 marks its own
# Python as externally managed (PEP 668): pip refuses to install into it without
# PIP_BREAK_SYSTEM_PACKAGES, which other Pythons ignore.
export PIP_BREAK_SYSTEM_PACKAGES=1
python3 -m pip install --quiet --disable-pip-version-check -r "$(dirname "$0")/requirements.txt"
if ((peer)); then
  python3 -m pip install --quiet --disable-pip-version-check -r "$(dirname "$0")/requirements-peer.txt"
fi
