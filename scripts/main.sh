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
# where everything is, and how to go on
root=$(pwd)
echo
echo "keyhole: the binary is $root/build/src/keyhole; put it on PATH with"
echo "  export PATH=\"$root/build/src:\$PATH\""
if [ -d build/python/keyhole ]; then
  echo "keyhole: the Python package is $root/build/python/keyhole, for Debian's interpreter:"
  echo "  PYTHONPATH=$root/build/python /usr/bin/python3 -c 'import keyhole'"
fi
echo "keyhole: the outputs are in $root/out/<scene>/ (summary.json, trials/*.csv, plots/, snapshots/)"
echo "keyhole: to install it instead: cmake --build build --target package && apt-get install ./build/keyhole_*_amd64.deb"
