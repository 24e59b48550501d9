#!/bin/sh
# Installs every build and test dependency of keyhole from Debian 12 packages.
# Used by the README's commands and by .ci/run; safe to run again. The README's
# "Dependencies" table lists the same packages (a test compares them). clang and
# libclang-rt-14-dev (which holds libclang_rt.fuzzer) build the fuzzers; libssl-dev
# gives run.json its SHA-256; slurm-wlm and munge run the single-node Slurm test;
# libmujoco-dev and liburdfdom-dev / -tools cross-check `keyhole export`;
# python3-dev, pybind11-dev, numpy, pytest and matplotlib build and test the Python
# package (for Debian's /usr/bin/python3); chromium, chromium-driver and
# python3-selenium drive the page of `keyhole serve` in a real browser, python3-pil
# reads its screenshots; libboost-dev (Beast, Asio) serves it, libjs-three is its
# three.js, python3-websockets tests its protocol; libgmsh-dev meshes the continuum
# tissue (src/meshing/).
set -eu
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PKGS="build-essential cmake ninja-build pkg-config ccache \
  libbullet-dev libeigen3-dev libyaml-cpp-dev \
  libcli11-dev nlohmann-json3-dev libgtest-dev libbenchmark-dev gnuplot-nox ffmpeg \
  libassimp-dev libpng-dev libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri \
  libmujoco-dev libqhull-dev liburdfdom-dev liburdfdom-tools python3 \
  python3-dev pybind11-dev python3-numpy python3-pytest python3-matplotlib \
  clang libclang-rt-14-dev libssl-dev slurm-wlm munge \
  chromium chromium-driver python3-selenium python3-pil \
  libboost-dev libjs-three python3-websockets \
  python3-pip python3-venv python3-setuptools python3-wheel \
  jupyter-nbconvert python3-ipykernel libgmsh-dev"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
fi
