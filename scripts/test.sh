#!/bin/sh
# The whole test suite: installs what keyhole needs, builds it, runs ctest, then
# builds again with AddressSanitizer + UndefinedBehaviorSanitizer and runs ctest there,
# then builds the libFuzzer harnesses with clang and runs each deterministically.
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
jobs=$(nproc)
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=ON
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"
# the Python package's tests must have been part of it: never skipped silently
python_tests_ran() {
  n=$(ctest --test-dir "$1" -N -L python | sed -n 's/^Total Tests: //p')
  if [ "${n:-0}" -lt 3 ]; then
    echo "test.sh: the Python tests are missing from $1 (pybind11-dev or Debian's python3 not found?)" >&2
    exit 1
  fi
}
python_tests_ran build
# the Debian package, installed with apt-get, used from outside the clone, removed
./scripts/test_deb.sh build
# pip install . into a venv of Debian's python3, offline
./scripts/test_pip.sh
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DKEYHOLE_SANITIZE=ON -DKEYHOLE_BENCH=OFF \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g"
cmake --build build-asan -j "$jobs"
# The 40-trial experiment campaigns (Experiment.*) run in the Release pass only: under
# the sanitizers they alone would take tens of minutes, and the single foam trials of
# the orifice tests run the same code there. So does the real Slurm test (slurm.*,
# label slurm): its daemons are Debian's, and the keyhole it drives is the Release one.
# So do the timing tests of `keyhole serve` (label release: the state rate, the browser).
# Gmsh (uninstrumented, reading a scene's tissue mesh) keeps a few bytes of its parser
# to the end: tests/lsan.supp leaves its leaks out, no one else's.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  LSAN_OPTIONS=suppressions="$PWD/tests/lsan.supp" \
  ctest --test-dir build-asan --output-on-failure -j "$jobs" -E '^(Experiment|slurm)\.' -LE '^(slurm|release)$'
python_tests_ran build-asan

# Fuzzers (tests/fuzz): a fixed seed and run count (about 30 s each on a 2-core
# machine), then every seed and regression input once.
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DKEYHOLE_FUZZ=ON -DBUILD_TESTING=OFF -DKEYHOLE_BENCH=OFF
cmake --build build-fuzz -j "$jobs" --target fuzz_scene fuzz_console fuzz_merge fuzz_ws
FUZZ_MODE=runs ./scripts/fuzz.sh
