#!/usr/bin/env bash
# keyhole interactive: one JSON line per command, errors keep the session
# alive, a commanded tip move converges, a hand push moves the free arm.
set -u
KEYHOLE="$1"
SRC="$2"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail=0
check() {
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
line() { sed -n "$1p" "$WORK/out"; }

printf '%s\n' 'state' 'fly away' 'move 0.01 0 x' 'mode sideways' 'move 0.01 0 0' 'step 7500' \
  'mode free' 'push 0 0 -1' 'step 250' 'push 0 0 0' 'mode locked' 'state' 'quit' 'state' |
  KEYHOLE_RENDER=null "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" >"$WORK/out" 2>"$WORK/err"
rc=$?
check "exit 0 on quit" test "$rc" -eq 0
# the greeting plus one line per command up to quit; nothing after quit
check "one line per command" test "$(wc -l <"$WORK/out")" -eq 14
check "greeting" grep -q '"ready":"fig07"' <(line 1)
check "state" grep -q '"command":"state".*"mode":"locked"' <(line 2)
check "unknown command is an error" grep -q '"ok":false,"command":"fly"' <(line 3)
check "bad number is an error" grep -q '"ok":false,"command":"move","error":"not a finite number' <(line 4)
check "bad mode is an error" grep -q '"ok":false,"command":"mode"' <(line 5)
check "move accepted" grep -q '"ok":true,"command":"move".*"mode":"adjust"' <(line 6)
# 15 s after a 10 mm move with the paper's gains: on target to well under 0.05 mm
e=$(line 7 | grep -o '"e_mm":[^,]*' | cut -d: -f2)
check "move converges (e = $e mm)" awk -v e="$e" 'BEGIN { exit !(e < 0.05) }'
check "push accepted" grep -q '"ok":true,"command":"push"' <(line 9)
wz_before=$(line 12 | grep -o '"W":\[[^]]*\]' | cut -d, -f3 | tr -d ']')
wz_locked=$(line 13 | grep -o '"W":\[[^]]*\]' | cut -d, -f3 | tr -d ']')
wz_start=$(line 8 | grep -o '"W":\[[^]]*\]' | cut -d, -f3 | tr -d ']')
check "the hand moved the free arm ($wz_start -> $wz_before)" awk -v a="$wz_start" -v b="$wz_before" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d > 1e-3) }'
check "quit answered" grep -q '"command":"quit"' <(line 14)

# end of input ends the session cleanly too
printf 'state\n' | "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" >"$WORK/out2" 2>&1
check "exit 0 at end of input" test $? -eq 0
# a snapshot without a renderer is an error line, not a crash
printf 'snapshot %s\nstate\n' "$WORK/x.png" | KEYHOLE_RENDER=null "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" >"$WORK/out3" 2>&1
check "snapshot error line" grep -q '"ok":false,"command":"snapshot","error":"rendering unavailable' "$WORK/out3"
check "session goes on" test "$(wc -l <"$WORK/out3")" -eq 3
# bad scene: exit 2, as everywhere
printf 'quit\n' | "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" --set controller.kp=x >/dev/null 2>"$WORK/err4"
check "bad scene exit 2" test $? -eq 2
# an external controller's commands come from a program: the console refuses it
printf 'quit\n' | "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" --set controller.type=external >/dev/null 2>"$WORK/err4b"
check "external controller exit 2" test $? -eq 2
check "external controller says why" grep -q "has an external controller" "$WORK/err4b"

# hostile lines: each gets one error line and the session goes on (invalid UTF-8
# anywhere, counts out of range or not whole, endless lines)
printf 'state\n\xff\nmove \xff 0 0\nmode fr\xffee\nsnapshot \xff.png\nstep 1e19\nstep 1e300\nrun 1e300\nstep -5\nstep 1.5\nstep 3000000\nstep inf\nrun nan\nrun 601\nstep 2\nstate\nquit\n' |
  KEYHOLE_RENDER=null "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" >"$WORK/out5" 2>"$WORK/err5"
check "hostile lines: exit 0" test $? -eq 0
check "hostile lines: one reply each" test "$(wc -l <"$WORK/out5")" -eq 18
check "hostile lines: 13 errors" test "$(grep -c '"ok":false' "$WORK/out5")" -eq 13
check "hostile lines: replies are UTF-8" iconv -f UTF-8 -t UTF-8 "$WORK/out5" -o /dev/null
check "invalid UTF-8 named" grep -q '"error":"not valid UTF-8: \\\\xFF"' <(sed -n 3p "$WORK/out5")
check "step 1e19 refused" grep -q '"command":"step","error":"at most 1000000 steps at a time' <(sed -n 7p "$WORK/out5")
check "run 1e300 refused" grep -q '"command":"run","error":"at most 600 s at a time' <(sed -n 9p "$WORK/out5")
check "step -5 refused" grep -q '"error":"expected a non-negative number of steps' <(sed -n 10p "$WORK/out5")
check "step 1.5 refused" grep -q '"error":"expected a whole number of steps' <(sed -n 11p "$WORK/out5")
t0=$(sed -n 2p "$WORK/out5" | grep -o '"t":[^,]*' | cut -d: -f2)
t1=$(sed -n 17p "$WORK/out5" | grep -o '"t":[^,]*' | cut -d: -f2)
check "the session went on, only step 2 stepped ($t0 -> $t1 s)" awk -v a="$t0" -v b="$t1" 'BEGIN { exit !(b - a > 0 && b - a < 0.05) }'
# a 64 MB line without a newline is refused without being held
# (no address-space limit under AddressSanitizer, which reserves terabytes)
lim='ulimit -v 1000000'
if ldd "$KEYHOLE" 2>/dev/null | grep -q libasan; then lim=':'; fi
head -c 64000000 /dev/zero | tr '\0' 'x' | ($lim; "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml") >"$WORK/out6" 2>&1
check "endless line refused" grep -q '"error":"line longer than 4096 bytes"' "$WORK/out6"
# free mode has no target and no divergence stop: a hand pushes the free arm 100 mm
# away (the old console stopped here, against a target fixed at `mode free`)
printf 'mode free\npush 0 0 2\nstep 500\nstep 500\n' | "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" >"$WORK/free" 2>&1
check "free mode: no target" grep -q '"T_d":null' <(sed -n 2p "$WORK/free")
check "free mode: pushed on, not stopped" grep -q '^{"ok":true,"command":"step","steps":500,"state":{"t":2.0,"mode":"free"' <(sed -n 5p "$WORK/free")
check "free mode: no stop reason" test "$(grep -c stopped "$WORK/free")" -eq 0

# after a stop run and step answer why and that reset restarts; reset does
printf 'target 0.01 0 0\nrun 30\nrun 1\nstep\nreset\nstep 5\n' | "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" \
  --trial tip --set metrics.divergence=0.02 --set 'controller.J_hat0=[[1,0,0],[0,1,0],[0,0,1]]' >"$WORK/stop" 2>&1
check "diverging run: an error" grep -q '"ok":false,"command":"run","error":"the trial stopped at t = [0-9.]* s: tip error passed the divergence threshold' <(sed -n 3p "$WORK/stop")
for n in 4 5; do
  check "after the stop, line $n: why and reset" grep -q '"ok":false,.*divergence threshold; '"'"'reset'"'"' restarts it"' <(sed -n ${n}p "$WORK/stop")
done
check "reset restarts at t = 0" grep -q '"ok":true,"command":"reset".*"state":{"t":0.0,' <(sed -n 6p "$WORK/stop")
check "the reset trial steps" grep -q '"ok":true,"command":"step","steps":5,"state":{"t":0.01,' <(sed -n 7p "$WORK/stop")

# a pipe keeps its order: the lines after run wait for it, but a stop read while it
# runs ends it; run ... every N streams state lines
start=$(date +%s%N)
(printf 'run 600\n'; sleep 0.5; printf 'stop\nstate\nrun 0.2 every 20\nquit\n') |
  "$KEYHOLE" interactive "$SRC/scenes/paper/fig07.yaml" >"$WORK/pipe" 2>&1
ms=$(( ($(date +%s%N) - start) / 1000000 ))
check "stop ends a 600 s run ($ms ms)" test "$ms" -lt 10000
check "the run says interrupted" grep -q '"ok":true,"command":"run","interrupted":true' <(sed -n 2p "$WORK/pipe")
check "then stop, then state" test "$(sed -n '3p;4p' "$WORK/pipe" | grep -o '"command":"[a-z]*"' | tr '\n' ' ')" = '"command":"stop" "command":"state" '
check "run every 20 steps: 5 state lines" test "$(grep -c '^{"event":"state","command":"run"' "$WORK/pipe")" -eq 5
check "then its reply" grep -q '"ok":true,"command":"run","steps":100' <(sed -n 10p "$WORK/pipe")

# a terminal (a pty through script): a prompt, text with units, help; a command
# that changes the trial interrupts a run, a query does not
if command -v script >/dev/null; then
  (sleep 0.5; printf 'help\nrun 30\n'; sleep 1; printf 'state\n'; sleep 0.3; printf 'mode adjust\n'; sleep 0.3; printf 'quit\n'; sleep 0.3) |
    timeout 20 script -qec "$KEYHOLE interactive $SRC/scenes/paper/fig07.yaml" /dev/null | tr -d '\r' >"$WORK/tty"
  check "terminal: a prompt" grep -q '^keyhole> ' "$WORK/tty"
  check "terminal: help lists the commands" grep -q '^  run SECONDS \[every STEPS\]$' "$WORK/tty"
  check "terminal: units, not JSON" grep -q '^t 0.000 s  locked  e 0.000 mm  T 250.00 300.00 -300.00 mm' "$WORK/tty"
  check "terminal: no JSON" test "$(grep -c '^{' "$WORK/tty")" -eq 0
  check "terminal: mode interrupts the run" grep -q '^run interrupted after [0-9]* steps$' "$WORK/tty"
  # state answered while the run went on (t > 0; how far it got depends on the
  # machine's start-up time), before the interruption
  first_moving=$(grep -nE '^t [0-9]+\.[0-9]+ s' "$WORK/tty" | grep -vE '^[0-9]+:t 0\.000 s' | head -1 | cut -d: -f1)
  check "terminal: state does not" test "${first_moving:-999999}" -lt "$(grep -n '^run interrupted' "$WORK/tty" | cut -d: -f1)"
else
  echo "FAIL script (util-linux) not found: the terminal checks need it"; fail=1
fi
exit $fail
