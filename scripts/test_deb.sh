#!/bin/sh
# The Debian package, installed as a user installs it: builds build/keyhole_*.deb
# (CPack), installs it with apt-get, then, from a folder outside the clone, runs a
# shipped scene from /usr/share/keyhole with /usr/bin/keyhole (its snapshots drawn with
# the installed meshes), imports the Python package with Debian's /usr/bin/python3 and
# no PYTHONPATH, and builds examples/physics_only against the installed
# find_package(keyhole) and pkg-config's keyhole-physics; finally removes the package
# (also when a check fails). Needs root (or sudo) and the packages of
# scripts/install-deps.sh; scripts/test.sh runs it in its Release pass.
#
# usage: scripts/test_deb.sh [BUILD_DIR]
set -eu
cd "$(dirname "$0")/.."
src=$(pwd)
build=${1:-build}
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
fail() { echo "test_deb.sh: FAIL: $*" >&2; exit 1; }

if dpkg-query -W -f='${Status}' keyhole 2>/dev/null | grep -q "install ok installed"; then
  fail "a keyhole package is installed already: this test installs and removes its own (apt-get remove keyhole first)"
fi
cmake --build "$build" --target package >/dev/null
deb=$(ls "$build"/keyhole_*_amd64.deb | head -n 1)
[ -f "$deb" ] || fail "no package in $build"
deb=$(cd "$(dirname "$deb")" && pwd)/$(basename "$deb")

work=$(mktemp -d)
cleanup() {
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get remove -y -qq keyhole >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "$deb" >"$work/apt.log" 2>&1 ||
  { cat "$work/apt.log"; fail "apt-get install $deb"; }
echo "ok: apt-get installed $(basename "$deb")"

cd "$work"
[ "$(command -v keyhole)" = /usr/bin/keyhole ] || fail "keyhole on PATH is $(command -v keyhole), not /usr/bin/keyhole"
# the installed meshes, not the clone's (which is on this machine too)
keyhole --version | grep -qx "meshes: /usr/share/keyhole/assets" ||
  fail "the installed keyhole's meshes: $(keyhole --version)"
keyhole run /usr/share/keyhole/scenes/examples/minimal.yaml --out minimal >run.log 2>&1 ||
  { cat run.log; fail "keyhole run minimal.yaml"; }
grep -q "move_x .*t_conv 5.017 s" run.log || { cat run.log; fail "minimal.yaml: not the convergence time of the build tree"; }
keyhole run /usr/share/keyhole/scenes/orifices/foam.yaml --trial tip_x --out foam >foam.log 2>&1 ||
  { cat foam.log; fail "keyhole run foam.yaml"; }
n=$(ls foam/snapshots/*.png | wc -l)
[ "$n" -ge 1 ] || fail "foam.yaml wrote no snapshots"
echo "ok: /usr/bin/keyhole ran the installed scenes (minimal: t_conv 5.017 s; foam: $n snapshots)"

# the page from /usr/share/keyhole/web: keyhole serve on a free port, its URL fetched
keyhole serve /usr/share/keyhole/scenes/orifices/foam.yaml --port 0 >serve.log 2>&1 &
serve_pid=$!
url=""
for _ in $(seq 1 100); do
  url=$(sed -n 's/^keyhole serve: \(http[^ ]*\).*/\1/p' serve.log | head -n 1)
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || { kill "$serve_pid" 2>/dev/null; cat serve.log; fail "keyhole serve printed no URL"; }
page=$(/usr/bin/python3 -c 'import sys, urllib.request; print(urllib.request.urlopen(sys.argv[1], timeout=10).read().decode())' "$url" 2>&1) ||
  { kill "$serve_pid" 2>/dev/null; fail "fetching $url: $page"; }
kill "$serve_pid" 2>/dev/null || true
wait "$serve_pid" 2>/dev/null || true
echo "$page" | grep -q "keyhole.js" || fail "the page at $url is not web/index.html: $(echo "$page" | head -c 300)"
echo "ok: keyhole serve served the installed page ($url)"

out=$(env -u PYTHONPATH /usr/bin/python3 -c '
import keyhole
s = keyhole.load_scene("/usr/share/keyhole/scenes/examples/minimal.yaml")
r = keyhole.run(s)
print(keyhole.__file__, keyhole.asset_dir(), "%.3f" % r.trials[0].summary["convergence_time_s"])' 2>&1) ||
  fail "import keyhole: $out"
case $out in
  "/usr/lib/python3/dist-packages/keyhole/__init__.py /usr/share/keyhole/assets 5.017") ;;
  *) fail "the installed Python package: $out" ;;
esac
echo "ok: /usr/bin/python3 imports keyhole from /usr/lib/python3/dist-packages, reads /usr/share/keyhole/assets and runs minimal.yaml (5.017 s)"

cmake -S "$src/examples/physics_only" -B example -DCMAKE_BUILD_TYPE=Release >configure.log 2>&1 ||
  { cat configure.log; fail "configuring examples/physics_only against /usr"; }
grep -q "keyhole_DIR:PATH=/usr/lib/cmake/keyhole" example/CMakeCache.txt ||
  fail "find_package(keyhole) did not find /usr/lib/cmake/keyhole"
cmake --build example >build.log 2>&1 || { cat build.log; fail "building examples/physics_only"; }
[ "$(example/physics_only)" = "move_x: convergence_time 5.017000 s" ] || fail "physics_only: $(example/physics_only)"
c++ -std=c++20 -O1 "$src/examples/physics_only/physics_only.cpp" -o pc_example $(pkg-config --cflags --libs keyhole-physics) ||
  fail "building with pkg-config keyhole-physics"
[ "$(./pc_example)" = "move_x: convergence_time 5.017000 s" ] || fail "the pkg-config build: $(./pc_example)"
echo "ok: examples/physics_only built against the installed package (find_package and pkg-config)"

cd /
cleanup
trap - EXIT
[ ! -e /usr/bin/keyhole ] || fail "/usr/bin/keyhole is still there after apt-get remove"
echo "ok: apt-get removed keyhole"
