#!/bin/sh
# pip install from the clone's root, as docs/python.md says: a virtual environment of
# Debian's /usr/bin/python3 that sees Debian's numpy, Debian's pip offline
# (--no-build-isolation --no-index); then, from a folder outside the clone, the package
# imported from the venv, a shipped scene run from the venv's share/keyhole and the
# meshes read from there. The venv is removed at the end; build-pip/ (CMake's build
# for pip) stays, for the next install. scripts/test.sh runs it in its Release pass.
set -eu
cd "$(dirname "$0")/.."
src=$(pwd)
fail() { echo "test_pip.sh: FAIL: $*" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
venv=$work/venv

/usr/bin/python3 -m venv --system-site-packages "$venv"
"$venv/bin/pip" install --no-build-isolation --no-index "$src" >"$work/pip.log" 2>&1 ||
  { tail -n 40 "$work/pip.log"; fail "pip install --no-build-isolation --no-index ."; }
echo "ok: pip installed keyhole into a venv ($(sed -n 's/^Successfully installed //p' "$work/pip.log"))"

cd "$work"
out=$(env -u PYTHONPATH "$venv/bin/python" -c '
import sys, keyhole
s = keyhole.load_scene(sys.prefix + "/share/keyhole/scenes/examples/minimal.yaml")
r = keyhole.run(s)
print(keyhole.__file__)
print(keyhole.asset_dir())
print("%.3f" % r.trials[0].summary["convergence_time_s"])' 2>&1) || fail "the venv's keyhole: $out"
expected="$venv/lib/python3.$(/usr/bin/python3 -c 'import sys; print(sys.version_info[1])')/site-packages/keyhole/__init__.py
$venv/share/keyhole/assets
5.017"
[ "$out" = "$expected" ] || fail "the venv's keyhole printed
$out
expected
$expected"
echo "ok: the venv's python imports keyhole from its site-packages, reads its share/keyhole/assets and runs minimal.yaml (5.017 s)"
