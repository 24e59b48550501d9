#!/usr/bin/env bash
# keyhole_physics links only Eigen, Bullet and threads: the example program built on it
# alone runs a trial and prints the CLI's convergence time for the same scene
# (scenes/examples/minimal.yaml), and neither its shared libraries (ldd) nor the
# library's link closure read at configure time name the parser's, the renderer's or
# the outputs' dependencies.
#
# usage: test_physics_only.sh PHYSICS_ONLY EXPECTED_OUTPUT LINK_CLOSURE
#   LINK_CLOSURE: keyhole_physics's link items, '|'-separated (tests/CMakeLists.txt)
set -euo pipefail
bin=$1 expected=$2 closure=$3
fail() { echo "FAIL: $*"; exit 1; }

out=$("$bin") || fail "$bin exited $?: $out"
[[ $out == "$expected" ]] || fail "output '$out', expected '$expected'"
echo "ok: $out"

# what must not come with the physics (as ldd and the closure name them)
forbidden='yaml|assimp|png|EGL|OpenGL|libGL|GLX|GLdispatch|ssl|crypto|CLI11|nlohmann|json|Boost'
libs=$(ldd "$bin")
# ldd must see the link at all: Bullet is there
grep -q 'Bullet' <<<"$libs" || fail "ldd names no Bullet library (is $bin dynamic?): $libs"
if bad=$(grep -Ei "$forbidden" <<<"$libs"); then fail "ldd $bin: $bad"; fi
echo "ok: ldd names none of $forbidden"

IFS='|' read -ra items <<<"$closure"
(( ${#items[@]} > 0 )) || fail "empty link closure"
for i in "${items[@]}"; do
  if grep -Eqi "$forbidden" <<<"$i"; then fail "keyhole_physics links $i"; fi
done
echo "ok: keyhole_physics's link closure: ${items[*]}"
