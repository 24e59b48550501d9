#!/usr/bin/env bash
# Byte-identical outputs: a few shipped scenes run, and every file each run writes
# (CSVs, summary.json, scene.resolved.yaml, plots, snapshots; not run.json, which
# holds the commit and the clock) hashed with SHA-256.
#
#   check_outputs.sh KEYHOLE SOURCE_DIR            compare with tests/golden/outputs.sha256
#   check_outputs.sh KEYHOLE SOURCE_DIR --update   rewrite that file (a change of results
#                                                   that is meant: commit it with the change)
#   check_outputs.sh KEYHOLE SOURCE_DIR --against OTHER_KEYHOLE
#                                                   compare two builds (before and after a
#                                                   refactoring) on the same scenes, file by file
#
# A refactoring must leave every hash as it was; ctest runs the first form.
set -euo pipefail
keyhole=$1 src=$2 mode=${3:-check} other=${4:-}
golden=$src/tests/golden/outputs.sha256
fail() { echo "FAIL: $*"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# name | scene | overrides (each a --set)
cases=(
  "minimal|scenes/examples/minimal.yaml|"
  "fulcrum|scenes/orifices/fulcrum.yaml|"
  "foam|scenes/orifices/foam.yaml|"
  "breathing|scenes/tracking/breathing.yaml|"
  "experiment|scenes/paper/experiment.yaml|campaign.trials_per_controller=3 time.duration=5"
)

# hashes of every output of each case run by binary $1, into file $2
run_all() {
  local bin=$1 into=$2 tag=$3
  : >"$into"
  for c in "${cases[@]}"; do
    IFS='|' read -r name scene overrides <<<"$c"
    local args=()
    for o in $overrides; do args+=(--set "$o"); done
    local out=$work/$tag/$name
    "$bin" run "$src/$scene" --out "$out" "${args[@]}" >"$work/$tag-$name.log" 2>&1 ||
      { cat "$work/$tag-$name.log"; fail "$bin run $scene exited $?"; }
    (cd "$work/$tag" && find "$name" -type f ! -name run.json -print0 | LC_ALL=C sort -z |
      xargs -0 sha256sum) >>"$into"
  done
}

run_all "$keyhole" "$work/now.sha256" now
case $mode in
  --update)
    cp "$work/now.sha256" "$golden"
    echo "wrote $golden ($(wc -l <"$golden") files)"
    ;;
  --against)
    [[ -n $other ]] || fail "--against needs the other keyhole binary"
    run_all "$other" "$work/other.sha256" other
    if ! diff <(awk '{print $2, $1}' "$work/other.sha256") <(awk '{print $2, $1}' "$work/now.sha256") >"$work/diff"; then
      cat "$work/diff"
      fail "the two builds' outputs differ ($(grep -c '^[<>]' "$work/diff") lines above: < $other, > $keyhole)"
    fi
    echo "ok: $(wc -l <"$work/now.sha256") output files identical between $other and $keyhole"
    ;;
  check)
    [[ -f $golden ]] || fail "no $golden: run with --update"
    if ! diff <(awk '{print $2, $1}' "$golden") <(awk '{print $2, $1}' "$work/now.sha256") >"$work/diff"; then
      cat "$work/diff"
      fail "outputs differ from tests/golden/outputs.sha256 (< golden, > now). A refactoring must not change them; a change of results that is meant: scripts/check_outputs.sh KEYHOLE . --update, and say why in the commit"
    fi
    echo "ok: $(wc -l <"$golden") output files of ${#cases[@]} scenes byte-identical to tests/golden/outputs.sha256"
    ;;
  *) fail "unknown mode '$mode'" ;;
esac
