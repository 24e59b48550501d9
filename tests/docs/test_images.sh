#!/usr/bin/env bash
# docs/images are today's pictures: scripts/docs_images.sh makes them again from the
# shipped scenes into a temporary folder, and each must be docs/images' file byte for
# byte (an out-of-date picture fails: run the script to rewrite them).
set -euo pipefail
keyhole=$1 src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
bash "$src/scripts/docs_images.sh" "$keyhole" "$src" "$work" >/dev/null 2>"$work/log" || { cat "$work/log"; exit 1; }
fail=0
for f in "$work"/*.png; do
  name=$(basename "$f")
  if ! cmp -s "$f" "$src/docs/images/$name"; then
    echo "FAIL: docs/images/$name is not what the renderer draws today (scripts/docs_images.sh rewrites it)"
    fail=1
  fi
done
[[ $(ls "$work"/*.png | wc -l) -eq 5 ]] || { echo "FAIL: expected 5 pictures"; fail=1; }
[[ $fail -eq 0 ]] && echo "ok: the 5 pictures of docs/images are today's"
exit $fail
