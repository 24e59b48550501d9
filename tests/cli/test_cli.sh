#!/usr/bin/env bash
# End-to-end checks of the keyhole binary: exit codes, error format with the right
# line, nothing written on bad input, byte-identical outputs for the same scene.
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
# expect_bad NAME EXPECTED_STDERR_REGEX ARGS... : exit 2, message matches, no output folder
expect_bad() {
  local name="$1" pattern="$2"; shift 2
  rm -rf "$WORK/out"
  "$KEYHOLE" "$@" >"$WORK/stdout" 2>"$WORK/stderr"
  local rc=$?
  check "$name: exit 2" test "$rc" -eq 2
  check "$name: message" grep -Eq -- "$pattern" "$WORK/stderr"
  check "$name: nothing written" test ! -e "$WORK/out"
  if ! grep -Eq -- "$pattern" "$WORK/stderr"; then cat "$WORK/stderr"; fi
}

cp "$SRC/scenes/paper/fig07.yaml" "$WORK/good.yaml"

# bad scene files: the error names file, line, column and key path
sed 's/^  kp: 60 .*/  kp: fast/' "$WORK/good.yaml" >"$WORK/type.yaml"
line=$(grep -n '^  kp: fast' "$WORK/type.yaml" | cut -d: -f1)
expect_bad "wrong type" "type.yaml:$line:[0-9]+: error: controller.kp: " run "$WORK/type.yaml" --out "$WORK/out"

sed 's/^  dt: 0.002 .*/  dt: 0.002\n  speed: 3/' "$WORK/good.yaml" >"$WORK/unknown.yaml"
line=$(grep -n '^  speed: 3' "$WORK/unknown.yaml" | cut -d: -f1)
expect_bad "unknown key" "unknown.yaml:$line:[0-9]+: error: time.speed: " run "$WORK/unknown.yaml" --out "$WORK/out"

sed 's/delta_T: \[0.010, 0, 0\]/delta_T: [0.010, 0]/' "$WORK/good.yaml" >"$WORK/shape.yaml"
line=$(grep -n 'delta_T: \[0.010, 0\]' "$WORK/shape.yaml" | head -1 | cut -d: -f1)
expect_bad "wrong shape" "shape.yaml:$line:[0-9]+: error: trials.0.delta_T: " run "$WORK/shape.yaml" --out "$WORK/out"

sed 's/^  ki: 20 .*/  ki: .nan/' "$WORK/good.yaml" >"$WORK/nan.yaml"
line=$(grep -n '^  ki: .nan' "$WORK/nan.yaml" | cut -d: -f1)
expect_bad "non-finite" "nan.yaml:$line:[0-9]+: error: controller.ki: .*finite" run "$WORK/nan.yaml" --out "$WORK/out"

sed 's/^  dt: 0.002 .*/  dt: -1/' "$WORK/good.yaml" >"$WORK/range.yaml"
line=$(grep -n '^  dt: -1' "$WORK/range.yaml" | cut -d: -f1)
expect_bad "out of range" "range.yaml:$line:[0-9]+: error: time.dt: " run "$WORK/range.yaml" --out "$WORK/out"

sed 's/^  J_hat0: .*/  J_hat0: [[1, 0, 0], [0, 1, 0], [0, 0, 0]]/' "$WORK/good.yaml" >"$WORK/singular.yaml"
line=$(grep -n '^  J_hat0:' "$WORK/singular.yaml" | cut -d: -f1)
expect_bad "singular J_hat0" "singular.yaml:$line:[0-9]+: error: controller.J_hat0: .*singular" run "$WORK/singular.yaml" --out "$WORK/out"

# bad overrides
expect_bad "override value" "error: controller.kp: " run "$WORK/good.yaml" --out "$WORK/out" --set controller.kp=abc
expect_bad "override path" "error: trials.7" run "$WORK/good.yaml" --out "$WORK/out" --set trials.7.delta_T=[0,0,0]
expect_bad "override unknown key" "error: controller.gain" run "$WORK/good.yaml" --out "$WORK/out" --set controller.gain=3
expect_bad "override matrix" "error: controller.J_hat0" run "$WORK/good.yaml" --out "$WORK/out" --set 'controller.J_hat0=[[1,0],[0,1]]'
# bad arguments
expect_bad "unknown subcommand" "error" fly "$WORK/good.yaml"
expect_bad "missing scene file" "nope.yaml" run "$WORK/nope.yaml" --out "$WORK/out"
expect_bad "validate bad" "error: controller.kp" validate "$WORK/type.yaml"

# validate writes nothing and says ok
"$KEYHOLE" validate "$WORK/good.yaml" --set controller.kp=50 >"$WORK/stdout" 2>&1
check "validate ok" test $? -eq 0
check "validate message" grep -q "ok" "$WORK/stdout"

# validate --print: the resolved scene alone on stdout; it validates to itself and runs
# to the same outputs as the scene it came from
"$KEYHOLE" validate --print "$SRC/scenes/examples/minimal.yaml" >"$WORK/printed.yaml" 2>"$WORK/stderr"
check "validate --print exit 0" test $? -eq 0
check "validate --print: the resolved scene" grep -q '^name: "minimal"' "$WORK/printed.yaml"
check "validate --print: every default" grep -q '^  joint_damping: ' "$WORK/printed.yaml"
"$KEYHOLE" validate --print "$WORK/printed.yaml" >"$WORK/printed2.yaml" 2>&1
check "validate --print: a fixed point" cmp -s "$WORK/printed.yaml" "$WORK/printed2.yaml"
"$KEYHOLE" run "$SRC/scenes/examples/minimal.yaml" --out "$WORK/min1" >/dev/null 2>&1
"$KEYHOLE" run "$WORK/printed.yaml" --out "$WORK/min2" >/dev/null 2>&1
check "validate --print: the same outputs" diff -r -x run.json "$WORK/min1" "$WORK/min2"
expect_bad "validate --print bad" "error: controller.kp" validate --print "$WORK/type.yaml"
check "validate --print bad: no YAML" test ! -s "$WORK/stdout"

# export: the scene's robot as URDF (checked by check_urdf where installed) or MJCF
"$KEYHOLE" export "$SRC/scenes/orifices/foam.yaml" --format urdf --out "$WORK/foam.urdf" >/dev/null 2>&1
check "export urdf exit 0" test $? -eq 0
check "export urdf: the scene's robot" grep -q '<robot name="foam">' "$WORK/foam.urdf"
if command -v check_urdf >/dev/null 2>&1; then
  check "export urdf: check_urdf" sh -c "check_urdf '$WORK/foam.urdf' >/dev/null"
fi
"$KEYHOLE" export "$WORK/good.yaml" --format mjcf --set instrument.length=0.35 >"$WORK/fig07.xml" 2>&1
check "export mjcf to stdout" grep -q '<site name="T" pos="0 0 0.34999999999999998"/>' "$WORK/fig07.xml"
expect_bad "export format" "format" export "$WORK/good.yaml" --format sdf --out "$WORK/out"
expect_bad "export bad scene" "error: controller.kp" export "$WORK/type.yaml" --format mjcf --out "$WORK/out"

# a run prints where it wrote and one line per trial, outputs complete
"$KEYHOLE" run "$WORK/good.yaml" --out "$WORK/run1" >"$WORK/stdout" 2>"$WORK/stderr"
check "run exit 0" test $? -eq 0
check "run says where" grep -q "wrote $WORK/run1" "$WORK/stdout"
check "run trial lines" test "$(grep -cE '^  (wrist|tip) ' "$WORK/stdout")" -eq 2
check "summary written" test -s "$WORK/run1/summary.json"
check "csv written" test -s "$WORK/run1/trials/wrist.csv" -a -s "$WORK/run1/trials/tip.csv"
check "csv header" grep -q '^t,W_x,W_y,W_z,Wd_x,Wd_y,Wd_z,T_x,T_y,T_z,Td_x,Td_y,Td_z,e,Jh_00,Jh_01,Jh_02,Jh_10,Jh_11,Jh_12,Jh_20,Jh_21,Jh_22,tau_1,tau_2,tau_3,F_x,F_y,F_z,q_1,q_2,q_3,q_4,q_5,q_6,e_axial,e_lateral$' "$WORK/run1/trials/tip.csv"
check "no staging left" test -z "$(ls -A "$WORK" | grep tmp-)"

# determinism: byte-identical outputs, whatever the thread count (run.json aside: it
# records the thread count, the date and the host)
"$KEYHOLE" run "$WORK/good.yaml" --out "$WORK/run2" --threads 1 >/dev/null 2>&1
check "identical outputs" diff -r -x run.json "$WORK/run1" "$WORK/run2"

# a diverged trial is a result: exit 0, status diverged, no NaN
"$KEYHOLE" run "$SRC/scenes/paper/fig09.yaml" --out "$WORK/f9" >/dev/null 2>&1
check "diverged exit 0" test $? -eq 0
check "diverged status" grep -q '"status": "diverged"' "$WORK/f9/summary.json"
check "no nan" test -z "$(grep -il 'nan\|inf' "$WORK/f9/summary.json" "$WORK/f9/trials/tip.csv")"

# a short campaign: one console line per convergence threshold, from the summary's
# statistics; a bad probe key is a located error
"$KEYHOLE" run "$SRC/scenes/paper/experiment.yaml" --out "$WORK/camp" --threads 2 \
  --set campaign.trials_per_controller=2 --set time.duration=3 >"$WORK/stdout" 2>&1
check "campaign exit 0" test $? -eq 0
for mm in 0.5 1 2; do
  check "campaign line $mm mm" grep -Eq "^  campaign at $mm mm: tip .* \(./2\), adaptive .* \(./2\), tip/adaptive " "$WORK/stdout"
done
check "campaign thresholds in summary" test "$(grep -c '"threshold_mm"' "$WORK/camp/summary.json")" -eq 3
check "campaign ratio paired" grep -q "(95% paired bootstrap)" "$WORK/stdout"
check "campaign no infinite end" test -z "$(grep '^  campaign at' "$WORK/stdout" | grep -E 'inf|unbounded')"
# the tip censored in most resamples at 2 mm (1 of 3 converged in 15 s), the adaptive
# law converged: the interval is a lower bound only, in the console and the summary;
# a run of some trials only (different starts per controller) says it is unpaired
"$KEYHOLE" run "$SRC/scenes/paper/experiment.yaml" --out "$WORK/camp_lb" --threads 2 \
  --set campaign.trials_per_controller=3 --set time.duration=15 >"$WORK/stdout" 2>&1
check "lower bound exit 0" test $? -eq 0
check "lower bound line" grep -Eq "^  campaign at 2 mm: tip > 15 s \(censored\) \(1/3\), adaptive .* \(3/3\), tip/adaptive > [0-9.]+ \[>= [0-9.]+\] \(95% paired bootstrap\)$" "$WORK/stdout"
check "lower bound kind" grep -q '"median_ratio_ci_kind": "lower_bound_only"' "$WORK/camp_lb/summary.json"
"$KEYHOLE" run "$SRC/scenes/paper/experiment.yaml" --out "$WORK/camp_some" --threads 2 \
  --set campaign.trials_per_controller=2 --set time.duration=3 --trial tip_00 --trial tip_01 --trial adaptive_01 \
  >"$WORK/stdout" 2>&1
check "unpaired exit 0" test $? -eq 0
check "unpaired said" test "$(grep -c "bootstrap, unpaired: the controllers' starts differ)$" "$WORK/stdout")" -eq 3
check "unpaired in summary" grep -q '"paired": false' "$WORK/camp_some/summary.json"
expect_bad "probe_dt" "^--set output.probe_dt=-1:1:[0-9]+: error: output.probe_dt: must be > 0" \
  run "$SRC/scenes/paper/experiment.yaml" --out "$WORK/out" --set output.probe_dt=-1

# an empty --out is refused, not read as the default (nothing lands in ./out)
cd "$WORK"
expect_bad "empty --out" "error: --out: empty path" run "$WORK/good.yaml" --out ""
cd - >/dev/null

# default output folder: out/<scene name>, relative to the working directory
(cd "$WORK" && "$KEYHOLE" run "$WORK/good.yaml" >/dev/null 2>&1)
check "default out dir" test -s "$WORK/out/fig07/summary.json"

exit $fail
