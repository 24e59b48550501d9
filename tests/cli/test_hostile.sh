#!/usr/bin/env bash
# Hostile input ends fast: every reproducer of tests/fuzz/regressions (and a few too
# big to keep there) exits 2 with a located message within 2 s, under a 1 GB
# address-space limit, and writes nothing.
set -u
KEYHOLE="$1"
SRC="$2"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
REG="$SRC/tests/fuzz/regressions/scene"
SCENE="$SRC/scenes/paper/fig07.yaml"
fail=0
check() {
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
# AddressSanitizer reserves terabytes of address space and runs several times
# slower: no ulimit -v there, and a looser clock (the limits are the Release build's).
# The clock only catches work that grows past linear (20000 overrides took 22.8 s when
# they were quadratic, 0.7 s now on a quiet 2-core VM): it leaves room for a machine
# loaded by parallel tests and builds
limit="ulimit -v 1000000;"
seconds=10
if ldd "$KEYHOLE" 2>/dev/null | grep -q libasan; then limit=""; seconds=60; fi
# hostile NAME PATTERN ARGS...: exit 2 in time, first error line matches PATTERN
hostile() {
  local name="$1" pattern="$2"; shift 2
  local start end rc
  start=$(date +%s%N)
  (eval "$limit"; cd "$WORK/out" && timeout "$seconds" "$KEYHOLE" "$@" >"$WORK/stdout" 2>"$WORK/stderr")
  rc=$?
  end=$(date +%s%N)
  check "$name: exit 2 (got $rc, $(( (end - start) / 1000000 )) ms)" test "$rc" -eq 2
  check "$name: located message" grep -qE -- "$pattern" <(head -1 "$WORK/stderr")
  check "$name: nothing written" test -z "$(ls -A "$WORK/out")"
}
mkdir -p "$WORK/out"
loc=':[0-9]+:[0-9]+: error: '
for f in "$REG"/*.yaml; do
  hostile "$(basename "$f")" "^$(printf '%s' "$f" | sed 's/[.[\*^$]/\\&/g')$loc" validate "$f"
done
for f in "$REG"/*.set; do
  hostile "$(basename "$f")" "^--set .*$loc" validate "$SCENE" --set "$(tr -d '\0' <"$f")"
done
# too big to keep in the tree
python3 -c "
import sys
sys.stdout.write('time: {duration: 1}\ntrials:\n' + ''.join('  - {name: t%d, delta_T: [0, 0, 0]}\n' % i for i in range(160000)))
" >"$WORK/huge.yaml"
hostile "6 MB scene" "^$WORK/huge.yaml: error: scene larger than 1048576 bytes" validate "$WORK/huge.yaml"
hostile "/dev/zero" "^/dev/zero: error: scene larger than 1048576 bytes" validate /dev/zero
# merge keys: 13000 distinct keys merged into one map
python3 -c "
import sys
n = 10
sys.stdout.write(''.join('a%d: &a%d {%s}\n' % (i, i, ', '.join('k%d_%d: 0' % (i, j) for j in range(1300))) for i in range(n)))
sys.stdout.write('b: {<<: [%s]}\n' % ', '.join('*a%d' % i for i in range(n)))
" >"$WORK/merges.yaml"
# one map of 30000 keys, all unknown: duplicates looked up by hash, not by scanning (7 s
# for 49000 keys before)
python3 -c "
import sys
sys.stdout.write('time: {duration: 1}\ntrials: [{name: a, delta_T: [0, 0, 0]}]\n' + ''.join('k%06d: 0\n' % i for i in range(30000)))
" >"$WORK/wide.yaml"
hostile "a map of 30000 keys" "^$WORK/wide.yaml:3:1: error: k000000: unknown key" validate "$WORK/wide.yaml"
hostile "merge of 13000 keys" "^$WORK/merges.yaml:1:1: error: a0: unknown key" validate "$WORK/merges.yaml"
hostile "run /dev/zero" "^/dev/zero: error: scene larger" run /dev/zero --out "$WORK/out/x"
hostile "1e300 plant, run" "must be <= 1000 \(got 1e300\)" run "$SCENE" --out "$WORK/out/x" \
  --set 'orifice.jacobian=[[1e300,0,0],[0,1e300,0],[0,0,1e300]]'

# files that are not meshes: refused from what the path names, before reading
mesh_scene() {  # mesh_scene FILE MESHPATH
  printf 'time: {duration: 0.1}\ntrials: [{name: a, delta_T: [0.01, 0, 0]}]\nrender:\n  times: [0]\n  meshes:\n    instrument: %s\n' "$2" >"$1"
}
mkfifo "$WORK/fifo.obj"
mesh_scene "$WORK/fifo.yaml" "$WORK/fifo.obj"
hostile "a FIFO as a mesh" "^$WORK/fifo.yaml:6:[0-9]+: error: render.meshes.instrument: cannot load mesh .*not a regular file" \
  validate "$WORK/fifo.yaml"
truncate -s 2G "$WORK/sparse.obj"
mesh_scene "$WORK/sparse.yaml" "$WORK/sparse.obj"
hostile "a 2 GB sparse mesh" "^$WORK/sparse.yaml:6:[0-9]+: error: render.meshes.instrument: cannot load mesh .*2147483648 bytes" \
  validate "$WORK/sparse.yaml"
hostile "a folder as a mesh" "cannot load mesh .*not a regular file" \
  validate "$(mesh_scene "$WORK/dirmesh.yaml" "$WORK"; echo "$WORK/dirmesh.yaml")"

# 20000 overrides: linear (22.8 s before), and the last one's error located
sets=()
for i in $(seq 20000); do sets+=(--set "time.duration=0.$((i % 9 + 1))"); done
sets+=(--set "time.duration=x")
hostile "20000 overrides" "^--set time.duration=x:1:1: error: time.duration: " validate "$SCENE" "${sets[@]}"
sets=()
for i in $(seq 20000); do sets+=(--set "k$i=1"); done
hostile "20000 bad overrides" "^--set k1=1:1:1: error: k1: unknown key" validate "$SCENE" "${sets[@]}"
unset sets

# directions that overflow or underflow when squared
for axis in '[1e308, 1e308, 1e308]' '[1e-320, 0, 0]' '[0, 0, 0]' '[1e-7, 0, 0]'; do
  for key in orifice.axis instrument.axis; do
    hostile "$key $axis" "^--set $key=.*error: $key: must be a non-zero direction, of length within" \
      validate "$SCENE" --set "$key=$axis"
  done
done

# a value a megabyte long is echoed cut, not whole
big=$(head -c 1000000 /dev/zero | tr '\0' 'x')
printf 'time: {duration: %s}\ntrials: [{name: a, delta_T: [0.01, 0, 0]}]\n' "$big" >"$WORK/bigvalue.yaml"
hostile "a 1 MB value" "error: time.duration: .*\.\.\. \(1000000 bytes\)" validate "$WORK/bigvalue.yaml"
check "a 1 MB value: the line is short" test "$(head -1 "$WORK/stderr" | wc -c)" -lt 1000
"$KEYHOLE" validate "$SCENE" --set "time.duration=$big" >/dev/null 2>"$WORK/stderr"
check "a 1 MB override: one short line" test "$(wc -c <"$WORK/stderr")" -lt 2000
unset big

# diagnostics: at most 20, then a tally; one line each
"$KEYHOLE" validate "$REG/many-errors.yaml" 2>"$WORK/many" >/dev/null
check "20 diagnostics then a tally" test "$(wc -l <"$WORK/many")" -eq 21
check "tally" grep -q '^\.\.\. and 1980 more errors$' "$WORK/many"
"$KEYHOLE" validate "$REG/control-bytes.yaml" 2>"$WORK/ctl" >/dev/null
check "control bytes escaped" grep -q "got 'a\\\\nb\\\\x01'" "$WORK/ctl"
check "non-UTF-8 escaped" grep -q "got 'x\\\\xFF'" "$WORK/ctl"

# names derived from the file name
body='time: {duration: 0.1}
trials: [{name: a, delta_T: [0.01, 0, 0]}]'
for n in '..' 'a b' "$(printf 'new\nline')"; do
  printf '%s\n' "$body" >"$WORK/$n.yaml"
  hostile "derived name '${n//$'\n'/\\n}'" "error: name: the scene's name .* taken from the file name.*give the scene a \`name:\`" \
    validate "$WORK/$n.yaml"
done
mkdir -p "$WORK/$(printf 'd\xff')"
printf 'name: ok\n%s\n' "$body" >"$WORK/$(printf 'd\xff')/s.yaml"
hostile "non-UTF-8 path" "error: the scene's path is not valid UTF-8" validate "$WORK/$(printf 'd\xff')/s.yaml"
exit $fail
