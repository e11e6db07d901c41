# Shared by scripts/demo, scripts/test, scripts/bench: install what is missing, configure, build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Debian packages: what the programs need to build (all of them, scripts/demo's first run), and
# what only the tests, the sanitizer and fuzz builds and the benchmarks need beside.
FB_BUILD_PACKAGES=(build-essential cmake ninja-build pkg-config
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev cyclonedds-dev cyclonedds-tools
  libopencv-dev libeigen3-dev libsimbody-dev python3 libzstd-dev liblz4-dev zlib1g-dev
  libwebsocketpp-dev libasio-dev pybind11-dev python3-dev python3-numpy libssl-dev
  libmsgpack-cxx-dev libfmt-dev)
FB_TEST_PACKAGES=(libgtest-dev iceoryx libiceoryx-posh-dev gnuplot-nox
  fastddsgen libfastrtps-dev clang libclang-rt-14-dev clang-format clang-tidy universal-ctags
  nodejs chromium python3-pytest python3-opencv
  iptables libnetfilter-queue-dev openssl python3-msgpack patchelf python3-venv)
FB_PACKAGES=("${FB_BUILD_PACKAGES[@]}" "${FB_TEST_PACKAGES[@]}")

# fb_install_deps [build]: every package (and npm), or with "build" what building needs only.
fb_install_deps() {
  local missing=() want=("${FB_PACKAGES[@]}")
  [ "${1:-}" = build ] && want=("${FB_BUILD_PACKAGES[@]}")
  for p in "${want[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "== installing: ${missing[*]}"
    local SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
  [ "${1:-}" = build ] && return 0
  # The tests' reference clients come from npm (tests/helpers/npm/): Debian's nodejs has npm apart,
  # NodeSource's nodejs has it inside.
  if ! command -v npm > /dev/null; then
    local SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends npm
  fi
}

# fb_build DIR [cmake args...]; $FB_TARGETS (space-separated): build only those (and what they
# need). A new DIR with $FB_PROGRAMS_ONLY set is configured without the tests and benchmarks
# (whose packages may be missing); scripts/test and scripts/bench turn them on again.
fb_build() {
  local dir="$1"; shift
  # The configure log lives in the build folder: a build never dirties the tree.
  [ -n "${FB_PROGRAMS_ONLY:-}" ] && [ ! -f "$dir/CMakeCache.txt" ] \
    && set -- -DFB_BUILD_TESTS=OFF -DFB_BUILD_BENCH=OFF "$@"
  mkdir -p "$dir"
  cmake -S "$ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" > "$dir/configure.log" 2>&1 \
    || { cat "$dir/configure.log"; return 1; }
  local targets=()
  for t in ${FB_TARGETS:-}; do targets+=(--target "$t"); done
  cmake --build "$dir" -j "$(nproc)" "${targets[@]}"
}
