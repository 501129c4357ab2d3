#!/usr/bin/env bash
# mypy over the installed import names: a tree of links clipnav/{sim,navigator,tools,assets}
# -> the folders (as setup.py maps them), then `mypy -p clipnav` and the benchmark scripts.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
tree=$(mktemp -d)
trap 'rm -rf "$tree"' EXIT
mkdir "$tree/clipnav"
ln -s "$root/clipnav/__init__.py" "$root/clipnav/py.typed" "$tree/clipnav/"
for f in sim navigator tools assets; do ln -s "$root/$f" "$tree/clipnav/$f"; done
MYPYPATH="$tree" .venv/bin/python -m mypy -p clipnav
MYPYPATH="$tree" .venv/bin/python -m mypy benchmarks
