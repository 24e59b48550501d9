#!/bin/sh
# Runs the libFuzzer harnesses of tests/fuzz (built by scripts/test.sh in build-fuzz):
#   scripts/fuzz.sh [SECONDS]   fuzz each harness for SECONDS (default 60), then
#                               replay every seed and regression input
# With FUZZ_MODE=runs (scripts/test.sh) each harness runs a fixed seed and number of
# inputs instead, so the run is the same every time. Crashes are written to
# build-fuzz/crashes/; copy each, once fixed, into tests/fuzz/regressions/.
# FUZZ_ONLY="merge ws" limits the run to those harnesses. For depth:
#   FUZZ_MODE=time scripts/fuzz.sh 600     (10 minutes each; see docs/reliability.md)
set -eu
cd "$(dirname "$0")/.."
seconds="${1:-60}"
bin=build-fuzz/tests/fuzz
if [ ! -x "$bin/fuzz_scene" ] || [ ! -x "$bin/fuzz_console" ] || [ ! -x "$bin/fuzz_merge" ] || [ ! -x "$bin/fuzz_ws" ]; then
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DKEYHOLE_FUZZ=ON -DBUILD_TESTING=OFF -DKEYHOLE_BENCH=OFF
  cmake --build build-fuzz --target fuzz_scene fuzz_console fuzz_merge fuzz_ws
fi
mkdir -p build-fuzz/crashes
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# working corpora: libFuzzer adds to the first folder it is given
mkdir -p "$work/scene" "$work/console" "$work/merge" "$work/ws"
cp scenes/*/*.yaml "$work/scene/"
cp tests/fuzz/corpus/console/* "$work/console/"
cp tests/fuzz/corpus/merge/* "$work/merge/"
cp tests/fuzz/corpus/ws/* "$work/ws/"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
run() {  # run HARNESS RUNS MAX_LEN
  name="$1"
  case " ${FUZZ_ONLY:-$name} " in *" $name "*) ;; *) return 0 ;; esac
  if [ "${FUZZ_MODE:-time}" = runs ]; then
    limit="-seed=1 -runs=$2"
  else
    limit="-max_total_time=$seconds"
  fi
  echo "fuzz_$name: $limit"
  # shellcheck disable=SC2086
  "$bin/fuzz_$name" $limit -max_len="$3" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix=build-fuzz/crashes/ "$work/$name" 2>"$work/$name.log" ||
    { tail -50 "$work/$name.log"; exit 1; }
  grep -E '^(Done|stat::number_of_executed_units)' "$work/$name.log" || true
  # every seed (and what the run added to the corpus) and every regression, once each
  "$bin/fuzz_$name" -timeout=10 -rss_limit_mb=2048 "$work/$name"/* "tests/fuzz/regressions/$name"/* \
    2>"$work/$name.replay.log" || { tail -50 "$work/$name.replay.log"; exit 1; }
  echo "fuzz_$name: replayed $(ls "$work/$name" "tests/fuzz/regressions/$name" | grep -c .) inputs"
}
run scene 8000 4096
run console 500000 256
run merge 100000 16384
run ws 400000 4096
