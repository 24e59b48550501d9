#!/usr/bin/env bash
# What an output folder records (run.json, scene.resolved.yaml), --version, --trial,
# and sharded runs put together by `keyhole merge`, byte for byte.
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
# the same files and bytes in two outputs, run.json aside (it says when and where)
same_outputs() { diff -r -x run.json "$1" "$2" >/dev/null; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }
# expect_bad NAME REGEX OUT ARGS... : exit 2, the message on stderr, OUT not written
expect_bad() {
  local name="$1" pattern="$2" out="$3"; shift 3
  "$KEYHOLE" "$@" >"$WORK/stdout" 2>"$WORK/stderr"
  local rc=$?
  check "$name: exit 2" test "$rc" -eq 2
  check "$name: message" grep -Eq -- "$pattern" "$WORK/stderr"
  check "$name: nothing written" test ! -e "$out"
  if ! grep -Eq -- "$pattern" "$WORK/stderr"; then cat "$WORK/stderr"; fi
}
FIG7="$SRC/scenes/paper/fig07.yaml"
SHORT=(--set time.duration=0.4)

# ---- --version ----------------------------------------------------------------------
"$KEYHOLE" --version >"$WORK/version"
check "--version: exit 0" test $? -eq 0
check "--version: version and commit" grep -Eq '^keyhole [0-9]+\.[0-9]+\.[0-9]+ \(commit ([0-9a-f]{40}|unknown)' "$WORK/version"

# ---- run.json ------------------------------------------------------------------------
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --set controller.kp=50 --threads 2 --out "$WORK/a" >/dev/null
check "run: exit 0" test $? -eq 0
R="$WORK/a/run.json"
check "run.json: overrides as given" test "$(json "$R" "d['overrides']")" = "['time.duration=0.4', 'controller.kp=50']"
check "run.json: scene file" test "$(json "$R" "d['scene_file']")" = "$FIG7"
check "run.json: version = --version" grep -q "keyhole $(json "$R" "d['keyhole']['version']") (commit $(json "$R" "d['keyhole']['commit']")" "$WORK/version"
check "run.json: build type" test -n "$(json "$R" "d['keyhole']['build_type']")"
check "run.json: compiler" grep -Eq '"compiler": "(gcc|clang) [0-9]' "$R"
check "run.json: bullet" grep -Eq '"bullet": "[0-9]+\.[0-9]+ \(double precision\)"' "$R"
check "run.json: eigen" grep -Eq '"eigen": "3\.[0-9]+\.[0-9]+"' "$R"
check "run.json: threads" test "$(json "$R" "d['threads']")" = 2
check "run.json: date and host" test -n "$(json "$R" "d['started_utc'] + d['host']")"
# every file but run.json listed, with its SHA-256 (sha256sum as the reference)
(cd "$WORK/a" && find . -type f ! -name run.json | sed 's|^\./||' | LC_ALL=C sort) >"$WORK/listed.want"
json "$R" "'\n'.join(sorted(d['files_sha256']))" | LC_ALL=C sort >"$WORK/listed.got"
check "run.json: every file listed" diff "$WORK/listed.want" "$WORK/listed.got"
json "$R" "'\n'.join(v + '  ' + k for k, v in d['files_sha256'].items())" >"$WORK/sums"
check "run.json: SHA-256 of each file" sh -c "cd '$WORK/a' && sha256sum --quiet -c '$WORK/sums'"
check "summary.json: no file path" test -z "$(json "$WORK/a/summary.json" "d.get('file', '')")"

# outputs do not depend on the thread count, the scene's path or how it was given
cp "$FIG7" "$WORK/elsewhere.yaml"
"$KEYHOLE" run "$WORK/elsewhere.yaml" "${SHORT[@]}" --set controller.kp=50 --threads 1 --out "$WORK/a1" >/dev/null
check "same outputs: 1 thread, another path" same_outputs "$WORK/a" "$WORK/a1"

# ---- scene.resolved.yaml reproduces the run -------------------------------------------
"$KEYHOLE" run "$WORK/a/scene.resolved.yaml" --out "$WORK/b" >/dev/null
check "resolved fig07: exit 0" test $? -eq 0
check "resolved fig07: same outputs" same_outputs "$WORK/a" "$WORK/b"
check "resolved: name explicit" grep -q '^name: "fig07"' "$WORK/a/scene.resolved.yaml"
# a physical orifice (network keys, settle) and a campaign with snapshots off
FOAM="$SRC/scenes/orifices/foam.yaml"
"$KEYHOLE" run "$FOAM" --set time.duration=0.1 --set time.settle=0.1 --set 'render.times=[0.05]' \
  --trial tip_x --out "$WORK/foam" >/dev/null 2>&1
if [ -f "$WORK/foam/run.json" ]; then
  "$KEYHOLE" run "$WORK/foam/scene.resolved.yaml" --trial tip_x --out "$WORK/foam2" >/dev/null 2>&1
  check "resolved foam: same outputs" same_outputs "$WORK/foam" "$WORK/foam2"
else
  # no renderer here: the same without snapshots
  "$KEYHOLE" run "$FOAM" --set time.duration=0.1 --set time.settle=0.1 --set 'render=null' \
    --trial tip_x --out "$WORK/foam" >/dev/null 2>&1 || echo "FAIL foam run"
  "$KEYHOLE" run "$WORK/foam/scene.resolved.yaml" --trial tip_x --out "$WORK/foam2" >/dev/null 2>&1
  check "resolved foam (no render): same outputs" same_outputs "$WORK/foam" "$WORK/foam2"
fi
check "resolved foam: network" grep -q '^    sections:' "$WORK/foam/scene.resolved.yaml"

# ---- --trial ----------------------------------------------------------------------------
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --trial tip --out "$WORK/t" >"$WORK/stdout"
check "--trial: exit 0" test $? -eq 0
check "--trial: only its CSV" test "$(ls "$WORK/t/trials")" = tip.csv
check "--trial: one trial in the summary" test "$(json "$WORK/t/summary.json" "len(d['trials'])")" = 1
check "--trial: recorded" test "$(json "$WORK/t/run.json" "d['trials']")" = "['tip']"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/f7" >/dev/null
check "--trial: the same trial as in the whole run" cmp -s "$WORK/t/trials/tip.csv" "$WORK/f7/trials/tip.csv"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --trial tip --trial wrist --out "$WORK/t2" >/dev/null
check "--trial twice: both" test "$(ls "$WORK/t2/trials" | tr '\n' ' ')" = "tip.csv wrist.csv "
expect_bad "--trial unknown" "error: --trial: no trial named 'nope' in scene 'fig07' \(trials: wrist, tip\)" \
  "$WORK/tbad" run "$FIG7" --trial nope --out "$WORK/tbad"

# ---- which folders a run replaces ---------------------------------------------------------
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/a" >/dev/null
check "replaces its own output" test "$(json "$WORK/a/run.json" "d['overrides']")" = "['time.duration=0.4']"
# an output of an older keyhole: the marker, no run.json
mkdir "$WORK/old" && cp "$WORK/a/.keyhole-output" "$WORK/old/" && echo x >"$WORK/old/summary.json"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/old" >/dev/null
check "replaces an older output (marker only)" test -f "$WORK/old/run.json"
# a keyhole run.json alone is enough
rm "$WORK/a/.keyhole-output"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/a" >/dev/null
check "replaces an output by its run.json" test -f "$WORK/a/.keyhole-output"
# a run.json that keyhole did not write is no licence
mkdir "$WORK/foreign" && echo '{"format": 1}' >"$WORK/foreign/run.json"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/foreign" >/dev/null 2>"$WORK/stderr"
check "foreign run.json: exit 2" test $? -eq 2
check "foreign run.json: message" grep -q "keyhole did not write (no run.json)" "$WORK/stderr"
check "foreign run.json: untouched" test "$(ls -A "$WORK/foreign")" = run.json

# ---- shards and merge ------------------------------------------------------------------------
EXP="$SRC/scenes/paper/experiment.yaml"
CAMP=(--set time.duration=0.3 --set campaign.trials_per_controller=3 --set orifice.type=jacobian
      --set time.settle=0 --set output.log_dt=0.01)
"$KEYHOLE" run "$EXP" "${CAMP[@]}" --out "$WORK/full" >/dev/null
check "campaign: exit 0" test $? -eq 0
for k in 1 2 3 4; do
  "$KEYHOLE" run "$EXP" "${CAMP[@]}" --shard $k/4 --threads 1 --out "$WORK/s$k" >"$WORK/shard$k.out"
  check "shard $k/4: exit 0" test $? -eq 0
done
check "shard 1/4: 2 of 6 trials" grep -q "shard 1/4: wrote .* (2 of 6 trials" "$WORK/shard1.out"
check "shard 4/4: 1 of 6 trials" test "$(ls "$WORK/s4/trials" | wc -l)" -eq 1
check "shards: every trial once" test "$(ls "$WORK"/s?/trials | grep -c csv)" -eq 6
check "shard: its run.json says so" test "$(json "$WORK/s2/run.json" "(d['shard']['k'], d['shard']['n'])")" = "(2, 4)"
"$KEYHOLE" merge "$WORK/m" "$WORK/s3" "$WORK/s1" "$WORK/s4" "$WORK/s2" >"$WORK/stdout"
check "merge: exit 0" test $? -eq 0
check "merge: says what" grep -q "merged 4 shards (6 trials) into $WORK/m" "$WORK/stdout"
check "merge: byte-identical to one run" same_outputs "$WORK/full" "$WORK/m"
check "merge: run.json lists the shards" test "$(json "$WORK/m/run.json" "len(d['merged_from'])")" = 4
# --trial and shards together
"$KEYHOLE" run "$EXP" "${CAMP[@]}" --trial tip_01 --trial adaptive_02 --out "$WORK/tfull" >/dev/null
"$KEYHOLE" run "$EXP" "${CAMP[@]}" --trial tip_01 --trial adaptive_02 --shard 1/2 --out "$WORK/ts1" >/dev/null
"$KEYHOLE" run "$EXP" "${CAMP[@]}" --trial tip_01 --trial adaptive_02 --shard 2/2 --out "$WORK/ts2" >/dev/null
"$KEYHOLE" merge "$WORK/tm" "$WORK/ts1" "$WORK/ts2" >/dev/null
check "merge of --trial shards: byte-identical" same_outputs "$WORK/tfull" "$WORK/tm"

expect_bad "merge: missing shard" "error: merge: missing shard 3 of 4" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/s1" "$WORK/s2" "$WORK/s4"
expect_bad "merge: duplicated shard" "error: merge: shard 2/4 given 2 times: $WORK/s2, $WORK/s2b" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/s1" "$WORK/s2" "$WORK/s3" "$WORK/s4" "$(cp -r "$WORK/s2" "$WORK/s2b"; echo "$WORK/s2b")"
"$KEYHOLE" run "$EXP" "${CAMP[@]}" --set controller.kp=61 --shard 3/4 --out "$WORK/other3" >/dev/null
expect_bad "merge: shard of another scene" "error: merge: $WORK/other3: from another scene than $WORK/s1" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/s1" "$WORK/s2" "$WORK/other3" "$WORK/s4"
"$KEYHOLE" run "$EXP" "${CAMP[@]}" --shard 1/3 --out "$WORK/third" >/dev/null
expect_bad "merge: another shard count" "error: merge: $WORK/third: shard 1/3 of 3 shards" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/s1" "$WORK/s2" "$WORK/s3" "$WORK/s4" "$WORK/third"
expect_bad "merge: not a shard" "error: merge: $WORK/full: a complete output, not a shard" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/full"
expect_bad "merge: not keyhole's" "error: merge: $WORK/foreign: not a keyhole shard folder" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/foreign"
cp -r "$WORK/s3" "$WORK/s3bad"
printf '1' >>"$WORK/s3bad/trials/$(ls "$WORK/s3bad/trials" | head -1)"
expect_bad "merge: damaged shard" "error: merge: $WORK/s3bad: trials/.*\.csv does not match its SHA-256" "$WORK/mx" \
  merge "$WORK/mx" "$WORK/s1" "$WORK/s2" "$WORK/s3bad" "$WORK/s4"
expect_bad "--shard 5/4" "error: --shard: K must be within \[1, N\] = \[1, 4\], got 5" "$WORK/sx" \
  run "$EXP" "${CAMP[@]}" --shard 5/4 --out "$WORK/sx"
expect_bad "--shard abc" "error: --shard: expected K/N" "$WORK/sx" run "$EXP" "${CAMP[@]}" --shard abc --out "$WORK/sx"

exit $fail
