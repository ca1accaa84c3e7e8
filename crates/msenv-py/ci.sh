#!/usr/bin/env bash
# The Python package, as a user gets it and as CI checks it:
#   1. a fresh virtual environment and the README's one install command,
#      `pip install ./crates/msenv-py` (maturin builds the abi3 wheel);
#   2. pytest (tests/ beside this script), with the msenv CLI for the tests
#      that compare the package with it (they fail, never skip, without it);
#   3. the figures example (the paper's Figures 1-3, a few seconds).
# Usage: crates/msenv-py/ci.sh PATH/TO/msenv   (cargo build --release -p msenv-cli)
# Env: MSENV_PY_VENV (default target/py-venv), PYTHON (default python3, ≥ 3.9),
# MSENV_SHARED_DATA (default ../shared/data beside the repository).
set -euo pipefail
bin=$(realpath "${1:?usage: crates/msenv-py/ci.sh PATH/TO/msenv}")
cd "$(dirname "$0")/../.."
venv=${MSENV_PY_VENV:-target/py-venv}
"${PYTHON:-python3}" -m venv --clear "$venv"
"$venv/bin/python" -m pip install -q ./crates/msenv-py pytest matplotlib
MSENV_BIN="$bin" MSENV_NO_PROGRESS=1 "$venv/bin/python" -m pytest -q crates/msenv-py/tests
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$venv/bin/python" examples/python/figures.py "$out"
for f in figure1_maps figure2_render figure3_heatmap; do test -s "$out/$f.png"; done
