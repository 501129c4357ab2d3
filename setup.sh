#!/usr/bin/env bash
# One-command set-up: Debian packages for offscreen rendering, a venv in .venv, clipnav + dev tools.
#   ./setup.sh            (VENV=path to use another venv; TORCH_SPEC to pin another torch;
#                          WITH_RAY=0 to leave out the [ray] extra, whose tests then skip)
set -euo pipefail
cd "$(dirname "$0")"
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}
# torch/torchvision that match each other; pyproject keeps its own range open.
TORCH_SPEC=${TORCH_SPEC:-"torch==2.14.1 torchvision==0.29.1"}
DEB_PACKAGES="libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6"

missing=""
for p in $DEB_PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "==> installing Debian packages for offscreen rendering:$missing"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing
fi

echo "==> creating $VENV"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
echo "==> installing $TORCH_SPEC"
# shellcheck disable=SC2086
"$VENV/bin/python" -m pip install -q $TORCH_SPEC
# the Gymnasium extra, and the [ray] extra by default so that the Ray backend's tests run
# (WITH_RAY=0: without it)
EXTRAS="dev,gym,ray"
if [ "${WITH_RAY:-1}" = "0" ]; then EXTRAS="dev,gym"; fi
echo "==> installing clipnav with [$EXTRAS]"
"$VENV/bin/python" -m pip install -q -e ".[$EXTRAS]"
"$VENV/bin/clipnav" --version
echo "==> done. Activate with: source $VENV/bin/activate"
