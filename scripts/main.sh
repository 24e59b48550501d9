#!/bin/sh
# The main job: installs what keyhole needs, builds it, and runs the paper's
# simulations (Figs. 7, 8, 9, 11), its in-vitro experiment (Figs. 13-15) and the three
# physical orifices, writing out/<scene>/summary.json, trials/*.csv, plots/ and
# snapshots/.
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF >/dev/null
cmake --build build --target keyhole
# the Python package too (build/python), where pybind11 and Debian's python3 are
if cmake --build build --target help | grep -q '^keyhole_python:'; then
  cmake --build build --target keyhole_python
fi
for scene in scenes/paper/fig07.yaml scenes/paper/fig08.yaml scenes/paper/fig09.yaml \
             scenes/paper/fig11.yaml scenes/paper/experiment.yaml \
             scenes/orifices/fulcrum.yaml scenes/orifices/foam.yaml scenes/orifices/rectal.yaml; do
  ./build/src/keyhole run "$scene"
done
