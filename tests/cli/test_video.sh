#!/usr/bin/env bash
# End-to-end checks of trial videos: `render.video` writes videos/<trial>.mp4 (or
# .gif) with the frame count, size and rate asked for (ffprobe), the same bytes for
# 1 and 2 threads; `keyhole render --from --to` writes a clip; bad video keys and
# arguments are located errors. The checks that need pixels are skipped where no
# EGL renderer starts or ffmpeg is missing.
set -u
KEYHOLE="$1"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
show_on_fail() { if [ "$fail" -ne 0 ]; then cat "$WORK/stderr"; fi; }
# ffprobe's view of the first video stream: frames, width, height, rate
probe() {
  ffprobe -v error -count_frames -select_streams v:0 \
    -show_entries stream=nb_read_frames,width,height,r_frame_rate -of csv=p=0 "$1"
}

cat >"$WORK/vid.yaml" <<'YAML'
name: vid
time: {duration: 1.0, dt: 0.002}
trials:
  - {name: a, delta_T: [0.010, 0, 0]}
  - {name: b, delta_T: [0, 0, 0.010]}
render:
  width: 160
  height: 120
  video: {fps: 10, speed: 0.5, width: 96, height: 64}
YAML

# bad keys: located, exit 2, nothing written
"$KEYHOLE" validate "$WORK/vid.yaml" --set render.video.width=95 >"$WORK/stdout" 2>"$WORK/stderr"
check "odd mp4 width: exit 2" test $? -eq 2
check "odd mp4 width: message" grep -q "error: render.video.width: must be even for mp4 (got 95)" "$WORK/stderr"
"$KEYHOLE" validate "$WORK/vid.yaml" --set render.video.format=avi >"$WORK/stdout" 2>"$WORK/stderr"
check "bad format: exit 2" test $? -eq 2
check "bad format: message" grep -q "error: render.video.format:" "$WORK/stderr"
"$KEYHOLE" validate "$WORK/vid.yaml" --set render.video.fps=1000 >"$WORK/stdout" 2>"$WORK/stderr"
check "fps out of range: message" grep -q "error: render.video.fps: must be <= 120" "$WORK/stderr"
"$KEYHOLE" validate "$WORK/vid.yaml" --set time.duration=1000 --set render.video.speed=0.01 >"$WORK/stdout" 2>"$WORK/stderr"
check "too many frames: message" grep -q "error: render.video: the video would have 1000001 frames" "$WORK/stderr"
"$KEYHOLE" render "$WORK/vid.yaml" --trial a --from 0.5 --to 0.2 --out "$WORK/c.mp4" >"$WORK/stdout" 2>"$WORK/stderr"
check "clip from > to: exit 2" test $? -eq 2
"$KEYHOLE" render "$WORK/vid.yaml" --trial a --from 0 --to 0.5 --out "$WORK/c.avi" >"$WORK/stdout" 2>"$WORK/stderr"
check "clip extension: exit 2" test $? -eq 2
check "clip extension: message" grep -q -- "--out: a clip is written as .mp4 or .gif" "$WORK/stderr"
"$KEYHOLE" render "$WORK/vid.yaml" --trial a --out "$WORK/c.png" >"$WORK/stdout" 2>"$WORK/stderr"
check "render without --time or --from: exit 2" test $? -eq 2
check "render without --time or --from: message" grep -q -- "give --time T (a PNG) or --from A --to B (a clip)" "$WORK/stderr"
"$KEYHOLE" render "$WORK/vid.yaml" --trial a --time 0.1 --from 0 --to 0.5 --out "$WORK/c.mp4" >"$WORK/stdout" 2>"$WORK/stderr"
check "render --time with --from: exit 2" test $? -eq 2
"$KEYHOLE" render "$WORK/vid.yaml" --trial a --from 0 --out "$WORK/c.mp4" >"$WORK/stdout" 2>"$WORK/stderr"
check "render --from without --to: exit 2" test $? -eq 2
check "clip errors: nothing written" test ! -e "$WORK/c.mp4" -a ! -e "$WORK/c.avi" -a ! -e "$WORK/c.png"
show_on_fail

if ! command -v ffprobe >/dev/null; then echo "skip video checks: no ffmpeg"; exit $fail; fi
"$KEYHOLE" run "$WORK/vid.yaml" --out "$WORK/one" --threads 1 >"$WORK/stdout" 2>"$WORK/stderr"
rc=$?
if [ "$rc" -eq 1 ] && grep -q "rendering unavailable" "$WORK/stderr"; then
  echo "skip rendered checks: $(cat "$WORK/stderr")"
  exit $fail
fi
check "run with video: exit 0" test "$rc" -eq 0
check "run says videos/" grep -q "videos/" "$WORK/stdout"
# 1 s of trial at half speed and 10 fps: frames at t = 0, 0.05, ..., 1.0
for t in a b; do
  check "video $t: 21 frames 96x64 at 10 fps" test "$(probe "$WORK/one/videos/$t.mp4")" = "96,64,10/1,21"
done
check "no snapshots asked, none written" test -z "$(ls -A "$WORK/one/snapshots" 2>/dev/null)"
check "no leftovers beside the videos" test "$(ls -A "$WORK/one/videos" | tr '\n' ' ')" = "a.mp4 b.mp4 "
"$KEYHOLE" run "$WORK/vid.yaml" --out "$WORK/two" --threads 2 >"$WORK/stdout" 2>"$WORK/stderr"
check "run with 2 threads: exit 0" test $? -eq 0
check "same mp4 bytes for 1 and 2 threads" cmp -s "$WORK/one/videos/a.mp4" "$WORK/two/videos/a.mp4"
check "same mp4 bytes for 1 and 2 threads (b)" cmp -s "$WORK/one/videos/b.mp4" "$WORK/two/videos/b.mp4"

# a GIF for slides
"$KEYHOLE" run "$WORK/vid.yaml" --out "$WORK/gif" --threads 2 --set render.video.format=gif \
  --set render.video.width=95 --trial a >"$WORK/stdout" 2>"$WORK/stderr"
check "gif: exit 0" test $? -eq 0
check "gif: 21 frames 95x64" test "$(probe "$WORK/gif/videos/a.gif" | cut -d, -f1,2,4)" = "95,64,21"
check "gif: a GIF" test "$(head -c 6 "$WORK/gif/videos/a.gif")" = "GIF89a"
check "gif: no palette left" test "$(ls -A "$WORK/gif/videos" | tr '\n' ' ')" = "a.gif "
"$KEYHOLE" run "$WORK/vid.yaml" --out "$WORK/gif1" --threads 1 --set render.video.format=gif \
  --set render.video.width=95 --trial a >"$WORK/stdout" 2>"$WORK/stderr"
check "same gif bytes for 1 and 2 threads" cmp -s "$WORK/gif/videos/a.gif" "$WORK/gif1/videos/a.gif"

# a clip: 0.2 to 0.6 s at half speed, 10 fps -> t = 0.2, 0.25, ..., 0.6
"$KEYHOLE" render "$WORK/vid.yaml" --trial b --from 0.2 --to 0.6 --out "$WORK/clip/b.mp4" >"$WORK/stdout" 2>"$WORK/stderr"
check "clip: exit 0" test $? -eq 0
check "clip: 9 frames" test "$(probe "$WORK/clip/b.mp4")" = "96,64,10/1,9"
check "clip: says so" grep -q "9 frames at 10 fps, 96x64" "$WORK/stdout"
check "clip leaves no temporary" test "$(ls -A "$WORK/clip")" = "b.mp4"
show_on_fail
exit $fail
