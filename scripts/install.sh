#!/usr/bin/env bash
# Set up memforecast on a fresh machine: a virtual environment in .venv with
# memforecast (editable), its grid-building and test extras, and pyseobnr.
#
# Usage:  bash scripts/install.sh        (PYTHON=python3.11 to choose the interpreter)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[build,test]"
PYTHON=.venv/bin/python bash scripts/install_pyseobnr.sh
echo "memforecast installed in $(pwd)/.venv"
