# Shared by scripts/demo, scripts/test, scripts/bench: install what is missing, configure, build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Debian packages the build, the tests and the benchmarks need.
FB_PACKAGES=(build-essential cmake ninja-build pkg-config
  libgtest-dev libcli11-dev nlohmann-json3-dev libtomlplusplus-dev
  cyclonedds-dev cyclonedds-tools libopencv-dev libeigen3-dev libsimbody-dev
  iceoryx libiceoryx-posh-dev gnuplot-nox python3
  fastddsgen libfastrtps-dev clang libclang-rt-14-dev clang-format clang-tidy universal-ctags
  libzstd-dev liblz4-dev zlib1g-dev nodejs libwebsocketpp-dev libasio-dev chromium
  pybind11-dev python3-dev python3-numpy python3-pytest python3-opencv
  iptables libnetfilter-queue-dev openssl libssl-dev libmsgpack-cxx-dev python3-msgpack patchelf)

fb_install_deps() {
  local missing=()
  for p in "${FB_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "== installing: ${missing[*]}"
    local SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
  # The tests' reference clients come from npm (tests/helpers/npm/): Debian's nodejs has npm apart,
  # NodeSource's nodejs has it inside.
  if ! command -v npm > /dev/null; then
    local SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends npm
  fi
}

# fb_build DIR [cmake args...]; $FB_TARGETS (space-separated): build only those (and what they need)
fb_build() {
  local dir="$1"; shift
  # The configure log lives in the build folder: a build never dirties the tree.
  mkdir -p "$dir"
  cmake -S "$ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" > "$dir/configure.log" 2>&1 \
    || { cat "$dir/configure.log"; return 1; }
  local targets=()
  for t in ${FB_TARGETS:-}; do targets+=(--target "$t"); done
  cmake --build "$dir" -j "$(nproc)" "${targets[@]}"
}
