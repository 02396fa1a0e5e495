#!/usr/bin/env bash
# Installs, idempotently, every Debian 12 package hifecap needs now and in its planned stages.
#   scripts/install-deps.sh           install what is missing (as root, or with sudo)
#   scripts/install-deps.sh --check   install nothing; list what is missing (exit 1 if any)
#   scripts/install-deps.sh --list    print the package table
# Nothing is downloaded from anywhere but Debian's archive.
set -euo pipefail

# package | why (one line each)
PACKAGES="
build-essential      | C11/C++17 compilers, make (the pipeline is driven by make)
cmake                | the build (3.25 in Debian 12)
pkg-config           | finding libraries at configure time
git                  | cloning; the tests read the checkout's version
colmap               | structure-from-motion and model_converter (calibration, compatibility tests)
libopencv-dev        | image processing: distance transforms, morphology, YAML FileStorage, calibration
libopencv-contrib-dev| ChArUco boards (aruco): the synthetic studio's board texture, calibration
libopenimageio-dev   | reading and writing PNG, JPEG, TIFF and EXR
libpng-dev           | silent, whole-file-checked PNG decoding (OpenImageIO's reader prints to stderr)
openimageio-tools    | oiiotool: the benchmark baseline and CLI test inspection
libceres-dev         | bundle adjustment of the calibration (hfc-calib extrinsics)
libpcl-dev           | point-cloud filtering (hfc-chamfer) and Poisson surface reconstruction (hfc-template)
libflann-dev         | kd-trees through FLANN's C API (Chamfer and Hausdorff distances)
libeigen3-dev        | linear algebra inside the C++ shims
libopenblas-dev      | CBLAS sgemm for the networks (found with pkg-config openblas)
libdnnl-dev          | oneDNN fast convolutions for the networks (optional; else im2col + BLAS)
libsuitesparse-dev   | CHOLMOD sparse Cholesky for the bone-heat skinning weights (hfc-rig)
libassimp-dev        | FBX loading of rigged assets (planned; glTF is read by our own code)
libcjson-dev         | JSON: OpenPose keypoints, safetensors headers, glTF, MakeHuman rigs
libcmocka-dev        | unit-test framework
clang                | libFuzzer builds of the parsers
libfuzzer-14-dev     | libFuzzer runtime
libclang-rt-14-dev   | sanitizer runtimes for clang
jq                   | JSON checks in the CLI tests
python3              | the safetensors layout test (standard library only; skipped without)
locales              | localedef, for the test that text formats ignore a comma-decimal locale
libopenmpi-dev       | data-parallel training over MPI (optional; else a stub)
openmpi-bin          | mpirun for the MPI test (skipped without it)
slurm-wlm            | the Slurm launcher test on a one-node cluster (LAUNCHER=slurm)
munge                | authentication that Slurm needs
"

names() { echo "$PACKAGES" | awk -F'|' 'NF>1 { gsub(/ /, "", $1); print $1 }'; }

missing() {
  local p
  for p in $(names); do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"
  done
}

case "${1:-}" in
  --list)
    echo "$PACKAGES" | sed '/^$/d'
    exit 0
    ;;
  --check)
    m=$(missing)
    if [ -z "$m" ]; then
      echo "install-deps: all $(names | wc -l) packages are installed"
      exit 0
    fi
    echo "install-deps: missing packages:"
    for p in $m; do echo "$PACKAGES" | grep -E "^$p +\|" | sed 's/^/  /'; done
    exit 1
    ;;
  "") ;;
  -h|--help)
    sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'
    exit 0
    ;;
  *)
    echo "install-deps: unknown option $1 (use --check, --list or --help)" >&2
    exit 2
    ;;
esac

m=$(missing)
if [ -z "$m" ]; then
  echo "install-deps: all $(names | wc -l) packages are already installed"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
echo "install-deps: installing:" $m
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $m >/dev/null
echo "install-deps: done"
