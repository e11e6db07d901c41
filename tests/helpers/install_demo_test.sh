#!/usr/bin/env bash
# Install.TheDemoRunsFromThePrefixByNameAnywhere: [daily-use] 1, as a user meets it. This build
# installed into a temporary prefix, then, from an unrelated folder with no source tree in
# sight, `PREFIX/bin/fb-launch followball_sim` (found by name in PREFIX/share/followball) runs
# the simulated session: its scenario read from beside the installed launch file, its outputs
# in the default run directory ($HOME/.local/state/followball/runs/NAME), nothing written into
# the folder it was started from. The installed scenario's ball is moved first, so the
# trajectory shows which scenario file was read.
#   install_demo_test.sh BUILD_DIR
set -euo pipefail
BUILD="$1"
T="$(mktemp -d /tmp/fb-install-XXXXXX)"
FBD=""
trap '{ [ -n "$FBD" ] && kill "$FBD"; } 2>/dev/null || true; rm -rf "$T"' EXIT
fail() { echo "install_demo_test: $*" >&2; exit 1; }

cmake --install "$BUILD" --prefix "$T/fb" > "$T/install.log" || { cat "$T/install.log"; fail "install failed"; }
for f in share/followball/launch/followball_sim.toml share/followball/launch/demo_scenario.toml \
         share/followball/examples/python/ball_perception.py; do
  [ -e "$T/fb/$f" ] || fail "the install has no $f"
done
[ -x "$T/fb/share/followball/examples/python/ball_perception.py" ] || fail "an example lost its x bit"
sed -i 's/^ball = .*/ball = { x = 1.5, y = -0.25 }/' "$T/fb/share/followball/launch/demo_scenario.toml"
mkdir -p "$T/elsewhere" "$T/home"
cd "$T/elsewhere"
"$T/fb/bin/fb-launch" --list | grep -qx followball_sim || fail "--list does not name followball_sim"
NAME="inst_$$"
HOME="$T/home" "$T/fb/bin/fb-launch" followball_sim --name "$NAME" --duration 4 2> "$T/launch.log" \
  || { cat "$T/launch.log"; fail "fb-launch followball_sim failed"; }
OUT="$T/home/.local/state/followball/runs/$NAME"
grep -q "outputs in $OUT" "$T/launch.log" || { cat "$T/launch.log"; fail "no 'outputs in $OUT' line"; }
[ -f "$OUT/followball_demo.png" ] || { ls -R "$T/home" >&2; fail "no trajectory PNG in the run directory"; }
ROWS=$(wc -l < "$OUT/followball_demo.csv")
[ "$ROWS" -gt 20 ] || fail "the trajectory CSV has $ROWS lines"
BALL=$(sed -n 2p "$OUT/followball_demo.csv" | cut -d, -f7,8)
[ "$BALL" = "1.5,-0.25" ] || fail "the ball at $BALL: not the installed scenario's (1.5,-0.25)"
[ -z "$(ls -A "$T/elsewhere")" ] || fail "files written into the working directory: $(ls -A)"
# [daily-use] 9: the Python package from the same install, imported by an interpreter that is
# not the distribution's (a venv of it: its own prefix, no dist-packages) through the PYTHONPATH
# the install printed.
PYDIR=$(sed -n "s/.*followball's Python package: PYTHONPATH=//p" "$T/install.log")
[ -d "$PYDIR/followball" ] || fail "the install log names no Python folder with the package ('$PYDIR')"
/usr/bin/python3 -m venv --without-pip "$T/venv" || fail "no venv"
"$T/fb/bin/fbd" --name "$NAME" 2> "$T/fbd.log" &
FBD=$!
for _ in $(seq 100); do [ -e "/dev/shm/fb.$NAME" ] && break; sleep 0.05; done
"$T/fb/bin/fbctl" -b "$NAME" set --declare Py/x 1.5
GOT=$(PYTHONPATH="$PYDIR" "$T/venv/bin/python" -c "import followball, sys
from followball import nao
assert followball.__file__.startswith('$T/fb/'), followball.__file__
assert nao.BallGate(pitch=-0.4).check(0, 0, 300) == 'above_horizon'
assert sys.prefix == '$T/venv', sys.prefix
print(followball.attach('$NAME').get('Py/x'))")
kill "$FBD"; wait "$FBD" || true
[ "$GOT" = 1.5 ] || fail "the venv's Python read '$GOT', not 1.5"
echo "install_demo_test: followball_sim from the install ran; $ROWS trajectory rows in $OUT; a venv's Python imported the installed package"
