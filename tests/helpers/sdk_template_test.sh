#!/usr/bin/env bash
# Sdk.TemplateBuildsAgainstTheInstallAndRuns: examples/component_template/README.md's steps, as
# written, against a fresh install of this build into a temporary prefix:
#   install, find_package(followball) with CMAKE_PREFIX_PATH only, build, run fbd and the
#   component, activate it with fbctl, check its output; and no Simbody, Cyclone DDS or iceoryx
#   header on the template's compile lines.
#   sdk_template_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD="$1" SRC="$2"
T="$(mktemp -d /tmp/fb-sdk-XXXXXX)"
NAME="sdk_$$"
cleanup() {
  [ -n "${COMP:-}" ] && kill "$COMP" 2>/dev/null || true
  [ -n "${FBD:-}" ] && kill "$FBD" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$T"
}
trap cleanup EXIT
fail() { echo "sdk_template_test: $*" >&2; exit 1; }

cmake --install "$BUILD" --prefix "$T/fb" > "$T/install.log" || { cat "$T/install.log"; fail "install failed"; }
for f in bin/fbd bin/fbctl bin/fb-launch include/fb/component.hpp include/fb/blackboard.hpp \
         include/fb/nao/io.hpp lib/cmake/followball/followballConfig.cmake lib/pkgconfig/followball.pc; do
  [ -e "$T/fb/$f" ] || fail "the install has no $f"
done
# The headers are the user SDK and nothing else (cmake/CMakeLists.txt's list): no fbd internals,
# no tool-only header, each one compiling on its own against the install (and Eigen, which the
# package's followball::nao_io asks for).
want="fb/activation.hpp fb/blackboard.hpp fb/blob.hpp fb/component.hpp fb/follower.hpp fb/log.hpp fb/logging.hpp fb/nao/actuators.hpp fb/nao/camera.hpp fb/nao/io.hpp fb/nao/joints.hpp fb/nao/nao_v6.hpp fb/os.hpp fb/result.hpp fb/subscription.hpp fb/typed_record.hpp fb/types.hpp fb/waitset.hpp"
got="$(cd "$T/fb/include" && find . -type f | sed 's|^\./||' | LC_ALL=C sort | tr '\n' ' ' | sed 's/ $//')"
[ "$got" = "$want" ] || fail "installed headers: '$got', expected '$want'"
EIGEN="$(pkg-config --cflags eigen3)"
for h in $want; do
  echo "#include \"$h\"" | c++ -std=c++20 -fsyntax-only -I"$T/fb/include" $EIGEN -x c++ - \
    || fail "$h does not compile on its own against the install"
done
cp -r "$SRC/examples/component_template" "$T/template"
cd "$T/template"
cmake -S . -B build -G Ninja -DCMAKE_PREFIX_PATH="$T/fb" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON \
  > "$T/configure.log" 2>&1 || { cat "$T/configure.log"; fail "the template does not configure"; }
cmake --build build > "$T/build.log" 2>&1 || { cat "$T/build.log"; fail "the template does not build"; }
if grep -Eiq 'simbody|simtk|cyclonedds|/dds/|iceoryx|opencv' build/compile_commands.json; then
  fail "the template's compile lines name a simulator, DDS or OpenCV path: $(cat build/compile_commands.json)"
fi
# pkg-config finds the same install.
PKG_CONFIG_PATH="$T/fb/lib/pkgconfig" pkg-config --cflags --libs followball > "$T/pc.txt" 2>&1 \
  || { cat "$T/pc.txt"; fail "pkg-config followball fails"; }
grep -q -- "-lfb_component" "$T/pc.txt" || fail "followball.pc: $(cat "$T/pc.txt")"

"$T/fb/bin/fbd" --name "$NAME" 2> "$T/fbd.log" & FBD=$!
for _ in $(seq 1 500); do # until fbd serves the name (bounded, not a fixed sleep)
  "$T/fb/bin/fbctl" -b "$NAME" daemon > /dev/null 2>&1 && break
  sleep 0.01
done
build/fb-counter -b "$NAME" 2> "$T/counter.log" & COMP=$!
"$T/fb/bin/fbctl" -b "$NAME" wait Counter/state --until '== inactive' --timeout 10 > /dev/null \
  || { cat "$T/counter.log"; fail "the counter did not register"; }
"$T/fb/bin/fbctl" -b "$NAME" activate Counter step=2 || fail "activate failed"
"$T/fb/bin/fbctl" -b "$NAME" wait Counter/count --until '>= 6' --timeout 10 > /dev/null \
  || fail "Counter/count did not reach 6"
count="$("$T/fb/bin/fbctl" -b "$NAME" get Counter/count)"
[ $((count % 2)) -eq 0 ] || fail "Counter/count $count is not a multiple of step=2"
# The Python package from the install (when this build has it): it reads the same blackboard.
if [ -e "$BUILD/python/followball/__init__.py" ]; then
  PY=$(sed -n "s/.*followball's Python package: PYTHONPATH=//p" "$T/install.log") # as printed
  got="$(PYTHONPATH="$PY" /usr/bin/python3 -c "import followball, sys
print(followball.__file__.startswith(sys.argv[1]), followball.attach(sys.argv[2]).get('Counter/count') % 2)" \
    "$PY" "$NAME")" || fail "the installed Python package does not import or attach"
  [ "$got" = "True 0" ] || fail "the installed Python package: '$got'"
fi
echo "sdk_template_test: installed, built against the install, ran: Counter/count = $count"
