#!/usr/bin/env bash
# What an output folder records (run.json, scene.resolved.yaml), --version, --trial,
# and sharded runs put together by `keyhole merge`, byte for byte.
set -u
KEYHOLE="$1"
SRC="$2"
PART="${3:-all}"  # records: run.json, resolved scenes, --trial, --out; shards: shards, merge, sweeps
want() { [ "$PART" = all ] || [ "$PART" = "$1" ]; }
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

if want records; then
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

# ---- progress: nothing on a non-terminal, unless --progress N ---------------------------------
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/p" >/dev/null 2>"$WORK/stderr"
check "progress: silent on a non-terminal" test ! -s "$WORK/stderr"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --progress 1 --out "$WORK/p" >/dev/null 2>"$WORK/stderr"
check "--progress 1: a line per trial" test "$(grep -cE '^keyhole: [12]/2 trials, [0-9.e+]+ trials/s, ETA [0-9]+ s$' "$WORK/stderr")" -eq 2
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --progress 5 --out "$WORK/p" >/dev/null 2>"$WORK/stderr"
check "--progress 5: the last line only" test "$(grep -c 'trials/s' "$WORK/stderr")" -eq 1

# ---- which folders a run replaces ---------------------------------------------------------
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/a" >/dev/null
check "replaces its own output" test "$(json "$WORK/a/run.json" "d['overrides']")" = "['time.duration=0.4']"
# an output of an older keyhole: the marker, no run.json
mkdir "$WORK/old" && cp "$WORK/a/.keyhole-output" "$WORK/old/" && echo x >"$WORK/old/summary.json"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/old" >/dev/null
check "replaces an older output (marker only)" test -f "$WORK/old/run.json"
check "an older output: its files at the new run's paths replaced" test "$(cat "$WORK/old/summary.json")" != x
mkdir "$WORK/old2" && cp "$WORK/a/.keyhole-output" "$WORK/old2/" && echo n >"$WORK/old2/notes.txt"
"$KEYHOLE" run "$FIG7" "${SHORT[@]}" --out "$WORK/old2" >/dev/null
check "an older output: the rest kept" grep -qx n "$WORK/old2/notes.txt"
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

fi

if want shards; then
# ---- shards and merge ------------------------------------------------------------------------
mkdir -p "$WORK/foreign" && echo '{"format": 1}' >"$WORK/foreign/run.json"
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
# fields read from a shard's files are input: out-of-range k and n, non-finite numbers
# (the SHA-256 recomputed, so only the range checks stand between them and the merge)
tamper() {  # tamper DIR PYTHON: edit DIR/run.json's dict d, then rehash every listed file
  python3 - "$1" "$2" <<'PY'
import hashlib, json, os, sys
d_dir, code = sys.argv[1], sys.argv[2]
p = os.path.join(d_dir, "run.json")
d = json.load(open(p))
exec(code)
for rel in d["files_sha256"]:
    d["files_sha256"][rel] = hashlib.sha256(open(os.path.join(d_dir, rel), "rb").read()).hexdigest()
json.dump(d, open(p, "w"), indent=2)
PY
}
for case in "k=5:d['shard']['k'] = 5" "k=0:d['shard']['k'] = 0" "k=-1:d['shard']['k'] = -1" \
            "n=0:d['shard']['n'] = 0" "k=2.5:d['shard']['k'] = 2.5" "k=1e30:d['shard']['k'] = 10**30"; do
  rm -rf "$WORK/s2t"
  cp -r "$WORK/s2" "$WORK/s2t"
  tamper "$WORK/s2t" "${case#*:}"
  expect_bad "merge: shard ${case%%:*}" "error: merge: $WORK/s2t: not a keyhole shard folder: run.json is damaged: shard\.[kn]" \
    "$WORK/mx" merge "$WORK/mx" "$WORK/s1" "$WORK/s2t" "$WORK/s3" "$WORK/s4"
done
rm -rf "$WORK/s2t" && cp -r "$WORK/s2" "$WORK/s2t"
python3 -c "
import json, sys
p = sys.argv[1] + '/run.json'
d = json.load(open(p))
d['files_sha256']['../../etc/passwd'] = '0' * 64
json.dump(d, open(p, 'w'), indent=2)" "$WORK/s2t"
expect_bad "merge: a listed path outside the folder" "error: merge: $WORK/s2t: .*files_sha256 names '\.\./\.\./etc/passwd'" \
  "$WORK/mx" merge "$WORK/mx" "$WORK/s1" "$WORK/s2t" "$WORK/s3" "$WORK/s4"
rm -rf "$WORK/s2t" && cp -r "$WORK/s2" "$WORK/s2t"
bin=$(cd "$WORK/s2t" && ls results/*.bin | head -1)
# end_time: after the magic, the format, the name, the campaign slot, four enums and
# the stop reason (see src/io/results_file.cpp)
python3 -c "
import struct, sys
p = sys.argv[1]
b = bytearray(open(p, 'rb').read())
o = 16
o += 8 + struct.unpack_from('<q', b, o)[0]   # name
o += 1 + 8 + 8 + 4 * 8                        # campaign flag, group, index, enums
o += 8 + struct.unpack_from('<q', b, o)[0]   # stop reason
b[o:o + 8] = struct.pack('<d', float('nan'))  # end_time
open(p, 'wb').write(b)" "$WORK/s2t/$bin"
tamper "$WORK/s2t" ""
expect_bad "merge: NaN in a results file" "error: merge: .*$bin: damaged \(a non-finite number\)" \
  "$WORK/mx" merge "$WORK/mx" "$WORK/s1" "$WORK/s2t" "$WORK/s3" "$WORK/s4"
rm -rf "$WORK/s2t" && cp -r "$WORK/s2" "$WORK/s2t"
csv=$(cd "$WORK/s2t" && ls trials/*.csv | head -1)
sed -i '2s/^[^,]*,/nan,/' "$WORK/s2t/$csv"
tamper "$WORK/s2t" ""
expect_bad "merge: NaN in a trial's CSV" "error: merge: $WORK/s2t: $csv holds a non-finite number" \
  "$WORK/mx" merge "$WORK/mx" "$WORK/s1" "$WORK/s2t" "$WORK/s3" "$WORK/s4"
expect_bad "--shard 5/4" "error: --shard: K must be within \[1, N\] = \[1, 4\], got 5" "$WORK/sx" \
  run "$EXP" "${CAMP[@]}" --shard 5/4 --out "$WORK/sx"
expect_bad "--shard abc" "error: --shard: expected K/N" "$WORK/sx" run "$EXP" "${CAMP[@]}" --shard abc --out "$WORK/sx"

# ---- sweeps ----------------------------------------------------------------------------------
cat >"$WORK/sweep.yaml" <<'YAML'
name: sw
seed: 3
time: {duration: 0.4, dt: 0.002}
orifice:
  type: jacobian
  jacobian: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
controller:
  J_hat0: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
trials:
  - {name: tip, delta_T: [0.002, 0, 0], controller: {type: tip}}
  - {name: adaptive, delta_T: [0.002, 0, 0], controller: {type: adaptive, kd: 20}}
sweep:
  grid:
    controller.kp: [60, 120]
    controller.broyden.alpha: [0.1, 0.5]
  variants:
    - {controller.kp: 200}
YAML
"$KEYHOLE" run "$WORK/sweep.yaml" --out "$WORK/sw" >"$WORK/stdout"
check "sweep: exit 0" test $? -eq 0
check "sweep: the variants' folders, grid first (first key slowest)" test "$(ls "$WORK/sw/variants" | tr '\n' ' ')" = \
  "0_kp-60_alpha-0.1 1_kp-60_alpha-0.5 2_kp-120_alpha-0.1 3_kp-120_alpha-0.5 4_kp-200 "
check "sweep: one line per variant" test "$(grep -c '^  [0-4]_kp' "$WORK/stdout")" -eq 5
check "sweep.csv: header and one row per variant" test "$(wc -l <"$WORK/sw/sweep.csv")" -eq 6
check "sweep.csv: columns" grep -q '^variant,controller.kp,controller.broyden.alpha,tip_trials,tip_converged,tip_median_convergence_time_s,' "$WORK/sw/sweep.csv"
check "sweep.csv: an unset value is empty" grep -q '^4_kp-200,200,,' "$WORK/sw/sweep.csv"
check "sweep.json: variants" test "$(json "$WORK/sw/sweep.json" "len(d['variants'])")" = 5
check "sweep: plots against each swept key" test -f "$WORK/sw/plots/sweep_0.gp" -a -f "$WORK/sw/plots/sweep_1.gp"
"$KEYHOLE" run "$WORK/sweep.yaml" --set 'plots.formats=[svg, pdf]' --out "$WORK/swf" >/dev/null
if command -v gnuplot >/dev/null; then
  check "sweep: plots.formats for the sweep's plots" test -f "$WORK/swf/plots/sweep_0.svg" -a -f "$WORK/swf/plots/sweep_1.pdf" -a ! -e "$WORK/swf/plots/sweep_0.png"
  check "sweep: plots.formats for each variant's plots" test -f "$WORK/swf/variants/0_kp-60_alpha-0.1/plots/tip.svg" -a -f "$WORK/swf/variants/0_kp-60_alpha-0.1/plots/tip.pdf"
fi
# a variant is the scene with its values set: the same as a run with those overrides
sed '/^sweep:/,$d' "$WORK/sweep.yaml" >"$WORK/nosweep.yaml"
"$KEYHOLE" run "$WORK/nosweep.yaml" --set controller.kp=120 --set controller.broyden.alpha=0.1 --out "$WORK/v2" >/dev/null
check "sweep variant = the scene with its overrides" \
  diff -r -x run.json -x scene.resolved.yaml -x .keyhole-output "$WORK/v2" "$WORK/sw/variants/2_kp-120_alpha-0.1"
"$KEYHOLE" run "$WORK/sw/variants/2_kp-120_alpha-0.1/scene.resolved.yaml" --out "$WORK/v2r" >/dev/null
check "sweep variant's resolved scene reproduces it" diff -r -x run.json -x .keyhole-output "$WORK/v2r" "$WORK/sw/variants/2_kp-120_alpha-0.1"
# the table's numbers are the variants' summaries' (one trial per group: the median is its time)
check "sweep.csv = the variants' summaries" python3 - "$WORK/sw" <<'PY'
import csv, json, sys, os
root = sys.argv[1]
for row in csv.DictReader(open(os.path.join(root, "sweep.csv"))):
    s = json.load(open(os.path.join(root, "variants", row["variant"], "summary.json")))
    for t in s["trials"]:
        g = t["controller"]
        want = t["convergence_time_s"] if t["status"] == "converged" else None
        got = row[g + "_median_convergence_time_s"]
        assert (float(got) if got else None) == want, (row["variant"], g, got, want)
        assert float(row[g + "_median_final_error_mm"]) == t["final_error_mm"]
        assert int(row[g + "_converged"]) == (t["status"] == "converged")
PY
"$KEYHOLE" run "$WORK/sw/scene.resolved.yaml" --out "$WORK/swr" >/dev/null
check "sweep: resolved scene reproduces the sweep" same_outputs "$WORK/sw" "$WORK/swr"
for k in 1 2 3; do "$KEYHOLE" run "$WORK/sweep.yaml" --shard $k/3 --out "$WORK/sws$k" >/dev/null; done
"$KEYHOLE" merge "$WORK/swm" "$WORK/sws1" "$WORK/sws2" "$WORK/sws3" >/dev/null
check "sweep: merged shards byte-identical" same_outputs "$WORK/sw" "$WORK/swm"
# a variant that fails validation fails the sweep before anything runs, at the sweep's line
sed 's/controller.kp: \[60, 120\]/controller.kp: [60, -5]/' "$WORK/sweep.yaml" >"$WORK/badsweep.yaml"
line=$(grep -n 'controller.kp: \[60, -5\]' "$WORK/badsweep.yaml" | cut -d: -f1)
expect_bad "sweep: bad value" "badsweep.yaml:$line:[0-9]+: error: controller.kp: must be >= 0 \(got -5\) \(in sweep variant 2: controller.kp = -5, controller.broyden.alpha = 0.1\)" \
  "$WORK/swx" run "$WORK/badsweep.yaml" --out "$WORK/swx"
check "sweep: bad value reported once" test "$(grep -c 'must be >= 0' "$WORK/stderr")" -eq 1
sed 's/controller.broyden.alpha:/controller.broyden.alfa:/' "$WORK/sweep.yaml" >"$WORK/badkey.yaml"
line=$(grep -n 'controller.broyden.alfa' "$WORK/badkey.yaml" | cut -d: -f1)
expect_bad "sweep: bad path" "badkey.yaml:$line:[0-9]+: error: controller.broyden.alfa: unknown key 'alfa'" \
  "$WORK/swx" run "$WORK/badkey.yaml" --out "$WORK/swx"
"$KEYHOLE" validate "$WORK/sweep.yaml" >"$WORK/stdout"
check "sweep: validate counts the variants" grep -q "5 sweep variants of 2 trials" "$WORK/stdout"

fi

exit $fail
