#!/usr/bin/env bash
# The output folder of `keyhole run`: what --out may replace, the crash-safe swap
# (a fault injected at every write, fsync and rename of the output phase), SIGINT and
# SIGTERM mid-run, streamed CSVs, and the caps on total work.
set -u
KEYHOLE="$1"
SRC="$2"
PART="${3:-all}"  # faults: only the fault injection; rest: all but it
want() { [ "$PART" = all ] || [ "$PART" = "$1" ]; }
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
SCENE="$SRC/scenes/paper/fig07.yaml"
SHORT=(--set time.duration=0.4)
# no staging or set-aside folder of keyhole's in folder $1
no_leftovers() { ! ls -A "$1" | grep -q '\.keyhole-\(staging\|old\)\.'; }
# the same files, byte for byte, but run.json (the date and host), which both have or lack
same() {
  diff -rq -x run.json "$1" "$2" >/dev/null 2>&1 || return 1
  [ -f "$1/run.json" ] && [ -f "$2/run.json" ] && return 0
  [ ! -e "$1/run.json" ] && [ ! -e "$2/run.json" ]
}

if want rest; then
# ---- what --out refuses: exit 2 before any trial runs, the path untouched ----------
mkdir -p "$WORK/d/docs"
echo keep >"$WORK/d/docs/n.txt"
"$KEYHOLE" run "$SCENE" --out "$WORK/d" >"$WORK/stdout" 2>"$WORK/stderr"
rc=$?
check "foreign folder: exit 2" test "$rc" -eq 2
check "foreign folder: message" grep -q "keyhole did not write" "$WORK/stderr"
check "foreign folder: file intact" grep -qx keep "$WORK/d/docs/n.txt"
check "foreign folder: nothing added" test "$(ls -A "$WORK/d")" = docs
check "foreign folder: no trial ran" test ! -s "$WORK/stdout"
check "foreign folder: no staging" no_leftovers "$WORK"

echo data >"$WORK/file"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/file" >/dev/null 2>"$WORK/stderr"
check "regular file: exit 2" test $? -eq 2
check "regular file: message" grep -q "not a folder" "$WORK/stderr"
check "regular file: intact" grep -qx data "$WORK/file"

"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/prev" >/dev/null 2>&1
check "first output: marker" grep -q '"writer": "keyhole run"' "$WORK/prev/.keyhole-output"
ln -s "$WORK/prev" "$WORK/link"
ln -s "$WORK/nowhere" "$WORK/dangling"
for l in link dangling; do
  "$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/$l" >/dev/null 2>"$WORK/stderr"
  check "symlink $l: exit 2" test $? -eq 2
  check "symlink $l: message" grep -q "symbolic link" "$WORK/stderr"
  check "symlink $l: still a link" test -L "$WORK/$l"
done
check "dangling symlink: target not made" test ! -e "$WORK/nowhere"

long=$(printf 'n%.0s' $(seq 200))
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/$long" >/dev/null 2>"$WORK/stderr"
check "long folder name: exit 2" test $? -eq 2
check "long folder name: message" grep -q "at most 191" "$WORK/stderr"

# ---- what --out accepts --------------------------------------------------------------
mkdir "$WORK/empty"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/empty" >/dev/null 2>&1
check "empty folder: accepted" test $? -eq 0
check "empty folder: output" test -s "$WORK/empty/summary.json" -a -f "$WORK/empty/.keyhole-output"

"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/slash/" >/dev/null 2>&1
check "trailing slash: accepted" test $? -eq 0
check "trailing slash: the folder itself" test -s "$WORK/slash/summary.json"
check "trailing slash: same output" same "$WORK/slash" "$WORK/prev"
"$KEYHOLE" run "$SCENE" --set time.duration=0.3 --out "$WORK/slash/" >/dev/null 2>&1
check "trailing slash: replaces" grep -q '"duration_s": 0.3' "$WORK/slash/summary.json"

"$KEYHOLE" run "$SCENE" --set time.duration=0.3 --out "$WORK/prev" >/dev/null 2>&1
check "previous output: replaced" grep -q '"duration_s": 0.3' "$WORK/prev/summary.json"
check "previous output: rows of the new run" test "$(wc -l <"$WORK/prev/trials/tip.csv")" -eq 32
check "replace: no staging left" no_leftovers "$WORK"

# a folder that appears at DIR during the run is not replaced: checked again at the swap
mkdir "$WORK/race"
"$KEYHOLE" run "$SCENE" --set time.duration=200 --out "$WORK/race/out" --threads 2 >/dev/null 2>"$WORK/stderr" &
pid=$!
for _ in $(seq 200); do ls -A "$WORK/race" | grep -q keyhole-staging && break; sleep 0.05; done
mkdir "$WORK/race/out"
echo mine >"$WORK/race/out/n.txt"
wait "$pid"
check "appeared meanwhile: exit 2" test $? -eq 2
check "appeared meanwhile: message" grep -q "keyhole did not write" "$WORK/stderr"
check "appeared meanwhile: intact" test "$(cat "$WORK/race/out/n.txt")" = mine -a "$(ls -A "$WORK/race/out")" = n.txt
check "appeared meanwhile: no staging left" no_leftovers "$WORK/race"

# a stale staging folder of a dead process is removed; other look-alikes are not
mkdir -p "$WORK/.prev.keyhole-staging.999999999.1.ab" "$WORK/.prev.keyhole-staging.999999998.1.cd"
cp "$WORK/prev/.keyhole-output" "$WORK/.prev.keyhole-staging.999999999.1.ab/"
echo mine >"$WORK/.prev.keyhole-staging.999999998.1.cd/n.txt"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/prev" >/dev/null 2>&1
check "stale staging: removed" test ! -e "$WORK/.prev.keyhole-staging.999999999.1.ab"
check "unmarked look-alike: kept" test -f "$WORK/.prev.keyhole-staging.999999998.1.cd/n.txt"
rm -rf "$WORK/.prev.keyhole-staging.999999998.1.cd"
fi


# ---- a crash at every operation of the output phase -----------------------------
# DIR holds a complete output; the run crashes before its k-th write, fsync or rename.
# DIR must then be the old output or the new one, file for file (with the fallback
# swap: after a next run that crashes at its first operation, after its recovery);
# and a clean run after that
# leaves the new output and no staging folder. Without gnuplot (fewer, faster files).
if want faults; then
NOPLOT=(env PATH=/nonexistent)
"${NOPLOT[@]}" "$KEYHOLE" run "$SCENE" --set time.duration=0.3 --out "$WORK/ref_old" --threads 1 >/dev/null 2>&1
"${NOPLOT[@]}" "$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/ref_new" --threads 1 >/dev/null 2>&1
check "fault refs differ" test -n "$(diff -rq "$WORK/ref_old" "$WORK/ref_new")"
mkdir "$WORK/f"
for mode in exchange fallback; do
  hook=()
  [ "$mode" = fallback ] && hook=(KEYHOLE_TEST_NO_EXCHANGE=1)
  k=1
  bad=0
  while :; do
    rm -rf "$WORK/f/out"
    cp -a "$WORK/ref_old" "$WORK/f/out"
    "${NOPLOT[@]}" "${hook[@]}" KEYHOLE_TEST_FAULT_AT=$k "$KEYHOLE" run "$SCENE" "${SHORT[@]}" \
      --out "$WORK/f/out" --threads 1 >/dev/null 2>&1
    rc=$?
    if [ "$rc" -eq 0 ]; then break; fi
    if [ "$rc" -ne 86 ]; then echo "  $mode: op $k: exit $rc"; bad=1; break; fi
    # the exchange never leaves DIR missing; the fallback may, between its renames
    if ! same "$WORK/f/out" "$WORK/ref_old" && ! same "$WORK/f/out" "$WORK/ref_new" &&
       ! { [ "$mode" = fallback ] && [ ! -e "$WORK/f/out" ]; }; then
      echo "  $mode: op $k: DIR is neither output"; bad=1
    fi
    if [ "$mode" = fallback ]; then  # the exchange's DIR was complete already
      "${NOPLOT[@]}" "${hook[@]}" KEYHOLE_TEST_FAULT_AT=1 "$KEYHOLE" run "$SCENE" "${SHORT[@]}" \
        --out "$WORK/f/out" --threads 1 >/dev/null 2>&1
      if ! same "$WORK/f/out" "$WORK/ref_old" && ! same "$WORK/f/out" "$WORK/ref_new"; then
        echo "  $mode: op $k: not recovered by the next run"; bad=1
      fi
    fi
    "${NOPLOT[@]}" "${hook[@]}" "$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/f/out" --threads 1 >/dev/null 2>&1
    if ! same "$WORK/f/out" "$WORK/ref_new" || ! no_leftovers "$WORK/f"; then
      echo "  $mode: op $k: the next run did not end clean"; ls -A "$WORK/f"; bad=1
    fi
    k=$((k + 1))
    [ "$k" -gt 200 ] && { echo "  $mode: no run completed"; bad=1; break; }
  done
  echo "  $mode: $((k - 1)) fault points"
  check "faults ($mode): every crash point leaves a complete output" test "$bad" -eq 0
  check "faults ($mode): enough operations counted" test "$k" -gt 10
  check "faults ($mode): completed run is the new output" same "$WORK/f/out" "$WORK/ref_new"
  check "faults ($mode): no staging left" no_leftovers "$WORK/f"
done
fi

if want rest; then

# ---- a rerun replaces what keyhole wrote, and only that ------------------------------
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/keep" >/dev/null 2>&1
echo n >"$WORK/keep/notes.txt"
mkdir -p "$WORK/keep/analysis/empty" "$WORK/keep/trials/mine"
echo fit >"$WORK/keep/analysis/fit.py"
echo row >"$WORK/keep/trials/mine/extra.csv"
cp "$SCENE" "$WORK/keep/my.yaml"
ln -s notes.txt "$WORK/keep/link"
"$KEYHOLE" run "$WORK/keep/my.yaml" --set time.duration=0.3 --out "$WORK/keep" >/dev/null 2>"$WORK/stderr"
check "rerun: exit 0" test $? -eq 0
check "rerun: the new output" grep -q '"duration_s": 0.3' "$WORK/keep/summary.json"
check "rerun: notes.txt kept" grep -qx n "$WORK/keep/notes.txt"
check "rerun: a folder of the user's kept" grep -qx fit "$WORK/keep/analysis/fit.py"
check "rerun: an empty folder kept" test -d "$WORK/keep/analysis/empty"
check "rerun: a file in keyhole's folder kept" grep -qx row "$WORK/keep/trials/mine/extra.csv"
check "rerun: the scene in its own output folder kept" cmp -s "$SCENE" "$WORK/keep/my.yaml"
check "rerun: a symlink kept" test -L "$WORK/keep/link"
check "rerun: the user's files are not in run.json" test "$(python3 -c "
import json, sys
d = json.load(open(sys.argv[1]))['files_sha256']
print(sorted(k for k in d if k.split('/')[-1] in ('notes.txt', 'fit.py', 'my.yaml', 'extra.csv', 'link')))" "$WORK/keep/run.json")" = "[]"
check "rerun: no staging left" no_leftovers "$WORK"
# a file keyhole wrote, changed by the user since: refused before any trial, untouched
echo edited >>"$WORK/keep/summary.json"
cp -a "$WORK/keep" "$WORK/keep_before"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/keep" >"$WORK/stdout" 2>"$WORK/stderr"
check "changed output: exit 2" test $? -eq 2
check "changed output: names the file" grep -q "summary.json was written by keyhole and changed since" "$WORK/stderr"
check "changed output: no trial ran" test ! -s "$WORK/stdout"
check "changed output: untouched" diff -r "$WORK/keep" "$WORK/keep_before"
# a file of the user's where this run writes one: refused, untouched
rm -rf "$WORK/keep" "$WORK/keep_before"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/keep" >/dev/null 2>&1
rm "$WORK/keep/trials/tip.csv"
echo mine >"$WORK/keep/trials/tip.csv.mine"
mv "$WORK/keep/trials/tip.csv.mine" "$WORK/keep/trials/tip.csv"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/keep" >/dev/null 2>"$WORK/stderr"
check "user file at an output path: exit 2" test $? -eq 2
check "user file at an output path: names it" grep -q "trials/tip.csv was written by keyhole and changed since" "$WORK/stderr"
check "user file at an output path: intact" grep -qx mine "$WORK/keep/trials/tip.csv"
# a file the previous run did not write, at a path this run writes (a new trial)
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --trial wrist --out "$WORK/one" >/dev/null 2>&1
mkdir -p "$WORK/one/trials"
echo mine >"$WORK/one/trials/tip.csv"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --out "$WORK/one" >"$WORK/stdout" 2>"$WORK/stderr"
check "unlisted file at an output path: exit 2" test $? -eq 2
check "unlisted file at an output path: names it" grep -q "holds trials/tip.csv, which keyhole did not write" "$WORK/stderr"
check "unlisted file at an output path: intact" grep -qx mine "$WORK/one/trials/tip.csv"
check "unlisted file at an output path: old output kept" test -s "$WORK/one/trials/wrist.csv" -a -s "$WORK/one/run.json"
check "unlisted file at an output path: no staging left" no_leftovers "$WORK"

# ---- caps that are not numbers -------------------------------------------------------
for cap in --max-steps --max-log-bytes; do
  for v in nan inf -inf -1 0; do
    "$KEYHOLE" validate "$SCENE" "$cap" "$v" >/dev/null 2>"$WORK/stderr"
    check "$cap $v: exit 2" test $? -eq 2
    check "$cap $v: message" grep -q "positive, finite number" "$WORK/stderr"
  done
  "$KEYHOLE" run "$SCENE" "${SHORT[@]}" "$cap" nan --out "$WORK/nancap" >/dev/null 2>&1
  check "$cap nan: run exit 2, nothing written" test $? -eq 2 -a ! -e "$WORK/nancap"
done

# ---- caps on total work --------------------------------------------------------
sed 's/^  duration: 20.0/  duration: 1e5/' "$SCENE" >"$WORK/long.yaml"
line=$(grep -n '^  duration: 1e5' "$WORK/long.yaml" | cut -d: -f1)
start=$(date +%s)
"$KEYHOLE" run "$WORK/long.yaml" --out "$WORK/long" >/dev/null 2>"$WORK/stderr"
rc=$?
check "cap: exit 2" test "$rc" -eq 2
check "cap: located at time.duration" grep -Eq "long.yaml:$line:[0-9]+: error: time.duration: .*--max-log-bytes" "$WORK/stderr"
check "cap: names the keys" grep -q "output.log_dt" "$WORK/stderr"
check "cap: quick" test $(( $(date +%s) - start )) -le 5
check "cap: nothing written" test ! -e "$WORK/long"
"$KEYHOLE" validate "$WORK/long.yaml" >/dev/null 2>"$WORK/stderr"
check "cap: validate refuses too" grep -Eq "long.yaml:$line:[0-9]+: error: time.duration: " "$WORK/stderr"
"$KEYHOLE" validate "$WORK/long.yaml" --max-log-bytes 1e11 >/dev/null 2>&1
check "cap: the flag lets it through validation" test $? -eq 0
"$KEYHOLE" run "$SCENE" --set time.duration=1e5 --out "$WORK/long" >/dev/null 2>"$WORK/stderr"
check "cap via --set: located at the override" grep -q "^--set time.duration=1e5:1:1: error: time.duration: " "$WORK/stderr"
"$KEYHOLE" run "$SCENE" "${SHORT[@]}" --max-steps 1000 --out "$WORK/long" >/dev/null 2>"$WORK/stderr"
check "step cap: exit 2" test $? -eq 2
check "step cap: names the flag" grep -q "error: time.duration: .*--max-steps" "$WORK/stderr"
"$KEYHOLE" run "$SCENE" --max-steps abc --out "$WORK/long" >/dev/null 2>&1
check "step cap: bad flag exit 2" test $? -eq 2
check "step cap: nothing written" test ! -e "$WORK/long"

# ---- signals mid-run: exit 128 + signal, no staging, DIR untouched ------------------
# the 1e5 s scene, let through by the flag, streams its CSVs while it runs
set -m  # background jobs keep SIGINT (a shell without job control ignores it for them)
for sig in TERM INT; do
  rm -rf "$WORK/s"
  mkdir "$WORK/s"
  cp -a "$WORK/prev" "$WORK/s/out"
  "$KEYHOLE" run "$SCENE" --set time.duration=1e5 --max-log-bytes 1e11 --out "$WORK/s/out" \
    --threads 2 >/dev/null 2>"$WORK/stderr" &
  pid=$!
  grown=0
  for _ in $(seq 100); do  # until the streamed CSVs reach the disk
    if [ -n "$(find "$WORK/s" -path '*keyhole-staging*' -name '*.csv' -size +100k 2>/dev/null)" ]; then grown=1; break; fi
    sleep 0.1
  done
  check "SIG$sig: CSV rows stream to disk during the run" test "$grown" -eq 1
  kill -s "$sig" "$pid"
  wait "$pid"
  rc=$?
  want=$([ "$sig" = TERM ] && echo 143 || echo 130)
  check "SIG$sig: exit $want" test "$rc" -eq "$want"
  check "SIG$sig: no staging left" no_leftovers "$WORK/s"
  check "SIG$sig: DIR untouched" same "$WORK/s/out" "$WORK/prev"
done
# where nothing polls the flag: reading a scene from a FIFO no one writes; the long
# first steps of a fine foam network (its settle and its J probe). Exit within 1 s.
# interrupt NAME SIGNAL WANT DELAY OUT ARGS...: run ARGS, send SIGNAL after DELAY s;
# exit WANT within 1 s, OUT not made
interrupt() {
  local name="$1" sig="$2" want="$3" delay="$4" out="$5"; shift 5
  "$KEYHOLE" run "$@" --out "$out" >/dev/null 2>"$WORK/stderr" &
  local pid=$! t0 rc took
  sleep "$delay"
  t0=$(date +%s%N)
  kill -s "$sig" "$pid"
  wait "$pid"
  rc=$?
  took=$(( ($(date +%s%N) - t0) / 1000000 ))
  check "$name: exit $want (got $rc)" test "$rc" -eq "$want"
  check "$name: within 1 s (${took} ms)" test "$took" -le 1000
  check "$name: nothing written" test ! -e "$out"
}
mkfifo "$WORK/fifo.yaml"
interrupt "SIGINT while loading" INT 130 0.5 "$WORK/s/fifo" "$WORK/fifo.yaml"
interrupt "SIGTERM in a fine network's trial" TERM 143 2 "$WORK/s/fine" "$SRC/scenes/orifices/foam.yaml" \
  --set orifice.network.spacing=0.0025 --set orifice.network.spokes=16 --threads 2
set +m
fi

exit $fail
