#!/bin/bash
# orifice.no_clones: a short foam run by the network as shipped (its AVX2 and baseline
# clones, the loader picking AVX2 where the CPU has it) and by the same sources built
# with -DKEYHOLE_NO_CLONES (baseline alone): every trial's CSV and summary.json the
# same, byte for byte.
# usage: test_no_clones.sh ORIFICE_TRIAL ORIFICE_TRIAL_NO_CLONES SOURCE_DIR
set -euo pipefail
cloned=$1 plain=$2 src=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

if command -v nm > /dev/null; then
  # the baseline build must really be without clones, the shipped one with them
  # (GCC on x86-64 ELF; elsewhere both are the baseline build and nm finds none)
  clones() { nm -C "$1" | grep -c 'band::.*\[clone \.avx2\]' || true; }  # no grep -q: pipefail
  if [ "$(clones "$plain")" != 0 ]; then
    echo "FAIL: $plain has AVX2 clones"
    exit 1
  fi
  if [ "$(clones "$cloned")" != 0 ]; then
    grep -qw avx2 /proc/cpuinfo 2> /dev/null || echo "note: this CPU has no AVX2: both runs take the baseline code"
  else
    echo "note: $cloned has no AVX2 clones (not GCC on x86-64): both runs are the baseline build"
  fi
fi

# 3 s of the foam's five trials: contacts made and lost, rank updates, refactors
# (render.times within the shorter run: the driver draws no snapshots anyway)
sets=(time.duration=3 'render.times=[0]')
"$cloned" "$src/scenes/orifices/foam.yaml" "$work/cloned" "${sets[@]}"
"$plain" "$src/scenes/orifices/foam.yaml" "$work/plain" "${sets[@]}"
n=0
for f in "$work/cloned"/trials/*.csv "$work/cloned/summary.json"; do
  rel=${f#"$work/cloned/"}
  if ! cmp "$f" "$work/plain/$rel"; then
    echo "FAIL: $rel differs with and without the clones"
    exit 1
  fi
  n=$((n + 1))
done
[ "$n" -ge 2 ] || { echo "FAIL: no trial CSV written"; exit 1; }
echo "ok: $n files identical with and without the AVX2 clones"
