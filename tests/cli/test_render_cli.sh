#!/usr/bin/env bash
# End-to-end checks of snapshots: `render:` scenes with and without a
# renderer, mesh errors located at their key, `keyhole render`. The checks that
# need pixels are skipped where no EGL renderer starts.
set -u
KEYHOLE="$1"
SRC="$2"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
show_on_fail() { if [ "$fail" -ne 0 ]; then cat "$WORK/stderr"; fi; }

cat >"$WORK/plain.yaml" <<'YAML'
name: plain
time: {duration: 0.6, dt: 0.002}
trials:
  - {name: a, delta_T: [0.010, 0, 0]}
  - {name: b, delta_T: [0, 0, 0.010]}
YAML
cp "$WORK/plain.yaml" "$WORK/snap.yaml"
cat >>"$WORK/snap.yaml" <<'YAML'
render:
  times: [0, 0.5]
  width: 160
  height: 120
  camera: {position: [0.75, -0.25, 0.05], look_at: [0.25, 0.2, -0.3], fov: 45}
YAML

# no renderer: a scene without render: runs, one with it fails before writing
KEYHOLE_RENDER=null "$KEYHOLE" run "$WORK/plain.yaml" --out "$WORK/plain" >"$WORK/stdout" 2>"$WORK/stderr"
check "null renderer, no render: runs" test $? -eq 0
check "null renderer, no render: output" test -s "$WORK/plain/summary.json"
KEYHOLE_RENDER=null "$KEYHOLE" run "$WORK/snap.yaml" --out "$WORK/snap" >"$WORK/stdout" 2>"$WORK/stderr"
check "null renderer, render: exit 1" test $? -eq 1
check "null renderer, render: message" grep -q "rendering unavailable: .*KEYHOLE_RENDER=null" "$WORK/stderr"
check "null renderer, render: nothing written" test ! -e "$WORK/snap"
check "null renderer, render: no staging" test -z "$(ls -A "$WORK" | grep tmp-)"
KEYHOLE_RENDER=null "$KEYHOLE" validate "$WORK/snap.yaml" >"$WORK/stdout" 2>"$WORK/stderr"
check "null renderer, validate ok" test $? -eq 0
show_on_fail

# a missing mesh is a scene error at its key, with its line
cp "$WORK/snap.yaml" "$WORK/mesh.yaml"
printf '  meshes:\n    instrument: no/such/probe.obj\n' >>"$WORK/mesh.yaml"
line=$(grep -n 'instrument: no/such' "$WORK/mesh.yaml" | cut -d: -f1)
"$KEYHOLE" run "$WORK/mesh.yaml" --out "$WORK/mesh" >"$WORK/stdout" 2>"$WORK/stderr"
check "missing mesh: exit 2" test $? -eq 2
check "missing mesh: message" grep -Eq "mesh.yaml:$line:[0-9]+: error: render.meshes.instrument: cannot load mesh '.*no/such/probe.obj'" "$WORK/stderr"
check "missing mesh: nothing written" test ! -e "$WORK/mesh"
show_on_fail

# keyhole render: argument errors, no renderer
"$KEYHOLE" render "$WORK/snap.yaml" --trial nope --time 0.1 --out "$WORK/x.png" >"$WORK/stdout" 2>"$WORK/stderr"
check "render unknown trial: exit 2" test $? -eq 2
check "render unknown trial: lists trials" grep -q "no trial named 'nope'.*trials: a, b" "$WORK/stderr"
"$KEYHOLE" render "$WORK/snap.yaml" --trial a --time 0.7 --out "$WORK/x.png" >"$WORK/stdout" 2>"$WORK/stderr"
check "render time out of range: exit 2" test $? -eq 2
check "render time out of range: message" grep -q -- "--time: must be within \[0, 0.6\]" "$WORK/stderr"
KEYHOLE_RENDER=null "$KEYHOLE" render "$WORK/plain.yaml" --trial a --time 0.1 --out "$WORK/x.png" >"$WORK/stdout" 2>"$WORK/stderr"
check "render null: exit 1" test $? -eq 1
check "render null: message" grep -q "rendering unavailable" "$WORK/stderr"
check "render: nothing written" test ! -e "$WORK/x.png"
show_on_fail

# with a renderer: snapshots in the output, and keyhole render draws the same frame
"$KEYHOLE" run "$WORK/snap.yaml" --out "$WORK/snap" >"$WORK/stdout" 2>"$WORK/stderr"
rc=$?
if [ "$rc" -eq 1 ] && grep -q "rendering unavailable" "$WORK/stderr"; then
  echo "skip rendered checks: $(cat "$WORK/stderr")"
  exit $fail
fi
check "run with snapshots: exit 0" test "$rc" -eq 0
for f in a_0.00s.png a_0.50s.png b_0.00s.png b_0.50s.png; do
  check "snapshot $f" test -s "$WORK/snap/snapshots/$f"
done
check "snapshot is a PNG" test "$(head -c 8 "$WORK/snap/snapshots/a_0.50s.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a"
check "run says 4 snapshots" grep -q "4 snapshots written" "$WORK/stdout"
"$KEYHOLE" render "$WORK/snap.yaml" --trial a --time 0.5 --out "$WORK/one/a.png" >"$WORK/stdout" 2>"$WORK/stderr"
check "render exit 0" test $? -eq 0
check "render same as the run's snapshot" cmp -s "$WORK/one/a.png" "$WORK/snap/snapshots/a_0.50s.png"
"$KEYHOLE" render "$WORK/plain.yaml" --trial b --time 0 --out "$WORK/plain.png" >"$WORK/stdout" 2>"$WORK/stderr"
check "render a scene without render:" test -s "$WORK/plain.png"
check "render leaves no temporary" test -z "$(ls -A "$WORK/one" | grep -v '^a.png$')"
show_on_fail
exit $fail
