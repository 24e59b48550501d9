#!/usr/bin/env bash
# find_package(keyhole) from an installed tree: the dev component installed into a
# scratch prefix holds the physics library, its headers and the package's config;
# examples/physics_only configured against that prefix alone (not the build tree)
# builds, links keyhole::physics and prints what keyhole run gives the same scene.
#
# usage: test_find_package.sh BUILD_DIR SOURCE_DIR EXPECTED_OUTPUT [CXX_COMPILER]
set -euo pipefail
build=$1 src=$2 expected=$3 cxx=${4:-c++}
fail() { echo "FAIL: $*"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix

cmake --install "$build" --component dev --prefix "$prefix" >"$work/install.log" 2>&1 ||
  { cat "$work/install.log"; fail "cmake --install failed"; }

# what was installed: one static library, the config, the physics' headers only
libs=$(cd "$prefix" && find . -name '*.a' | sort)
[[ $(wc -l <<<"$libs") == 1 && $libs == */libkeyhole_physics.a ]] || fail "installed libraries: $libs"
for f in keyholeConfig.cmake keyholeConfigVersion.cmake keyholeTargets.cmake; do
  [[ -n $(find "$prefix" -name "$f") ]] || fail "no $f installed"
done
inc=$prefix/include/keyhole
[[ -f $inc/sim/trial.hpp && -f $inc/scene/laws.def ]] || fail "headers missing under $inc"
[[ ! -e $inc/parse/parse.hpp && ! -e $inc/parse/tree.hpp && ! -e $inc/scene/parse.hpp ]] || fail "the parser's headers were installed"
# an installed header may include only the physics' own headers, the standard
# library, Eigen and Bullet
while IFS= read -r line; do
  header=${line#*<}; header=${header%%>*}
  case $header in
    Eigen/* | bullet/* | Bullet*/* | BulletDynamics/* | LinearMath/*) ;;
    */*) fail "an installed header includes <$header>: $line" ;;
  esac
done < <(grep -rhE '^\s*#\s*include\s*<' "$inc" | sort -u)
while IFS= read -r line; do
  header=${line#*\"}; header=${header%%\"*}
  [[ -f $inc/$header ]] || fail "an installed header includes \"$header\", which is not installed: $line"
done < <(grep -rhE '^\s*#\s*include\s*"' "$inc" | sort -u)
echo "ok: installed $libs, the package config and $(find "$inc" -type f | wc -l) headers"

# the example, from the installed prefix alone
cmake -S "$src/examples/physics_only" -B "$work/example" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Release >"$work/configure.log" 2>&1 ||
  { cat "$work/configure.log"; fail "configuring examples/physics_only against $prefix failed"; }
grep -q "keyhole_DIR:PATH=$prefix/" "$work/example/CMakeCache.txt" ||
  fail "find_package(keyhole) did not come from $prefix: $(grep keyhole_DIR "$work/example/CMakeCache.txt")"
cmake --build "$work/example" >"$work/build.log" 2>&1 || { cat "$work/build.log"; fail "building the example failed"; }
out=$("$work/example/physics_only") || fail "physics_only exited $?: $out"
[[ $out == "$expected" ]] || fail "output '$out', expected '$expected'"
echo "ok: examples/physics_only built against the installed keyhole prints '$out'"
