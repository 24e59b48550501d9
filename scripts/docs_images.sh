#!/usr/bin/env bash
# The pictures of the README and docs/, made again from the shipped scenes by this
# build's keyhole:
#
#   docs_images.sh KEYHOLE SOURCE_DIR            rewrite SOURCE_DIR/docs/images
#   docs_images.sh KEYHOLE SOURCE_DIR OUT_DIR    write them to OUT_DIR instead
#
# foam_snapshot.png           keyhole render scenes/orifices/foam.yaml --trial tip_x --time 5
# foam_video_strip.png        foam's adaptive_x at t = 0, 0.5, 1, 6 s, 320x240 each, side by side
#                             (4 px apart, ffmpeg's hstack)
# fig11_tip.png               scenes/paper/fig11.yaml's plots/tip.png
# estimators_rms.png          scenes/tracking/estimators.yaml's plots/sweep_tracking.png
# experiment_convergence.png  scenes/paper/experiment.yaml's plots/campaign_convergence.png
#
# The renders and plots are deterministic (tests/golden holds their hashes), so a
# picture that differs from docs/images is a picture that is out of date: the test
# docs.images (Release pass) runs this into a temporary folder and compares.
set -euo pipefail
keyhole=$(realpath "$1") src=$(realpath "$2") out=${3:-$2/docs/images}
mkdir -p "$out"
out=$(realpath "$out")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$keyhole" render "$src/scenes/orifices/foam.yaml" --trial tip_x --time 5 --out "$work/foam_snapshot.png" >/dev/null

frames=()
for t in 0 0.5 1 6; do
  "$keyhole" render "$src/scenes/orifices/foam.yaml" --trial adaptive_x --time "$t" \
    --set render.width=320 --set render.height=240 --out "$work/strip_$t.png" >/dev/null
  frames+=("$work/strip_$t.png")
done
# each frame but the last padded 4 px on its right with the renderer's background
ffmpeg -loglevel error -nostdin -y -i "${frames[0]}" -i "${frames[1]}" -i "${frames[2]}" -i "${frames[3]}" \
  -filter_complex "[0]pad=324:240:0:0:color=0x61656f[a];[1]pad=324:240:0:0:color=0x61656f[b];[2]pad=324:240:0:0:color=0x61656f[c];[a][b][c][3]hstack=inputs=4" \
  -frames:v 1 -fflags +bitexact -flags:v +bitexact "$work/foam_video_strip.png"

run() {  # scene, the plot to keep, its name in docs/images
  "$keyhole" run "$src/$1" --out "$work/run" >/dev/null
  cp "$work/run/plots/$2" "$work/$3"
  rm -rf "$work/run"
}
run scenes/paper/fig11.yaml tip.png fig11_tip.png
run scenes/tracking/estimators.yaml sweep_tracking.png estimators_rms.png
run scenes/paper/experiment.yaml campaign_convergence.png experiment_convergence.png

for f in foam_snapshot foam_video_strip fig11_tip estimators_rms experiment_convergence; do
  cp "$work/$f.png" "$out/$f.png"
done
echo "docs_images: wrote 5 pictures to $out"
