#!/usr/bin/env bash
# Install pyseobnr (SEOBNRv5HM) into the active Python environment.
#
# pyseobnr needs pygsl_lite, which PyPI ships only as an sdist whose metadata
# reads version 0.0.0 and whose setup.py uses an old distutils `spawn`
# signature.  It builds with setuptools<70 and no build isolation.  This
# script does exactly that and then warms pyseobnr's numba cache (~40 s once).
#
# Usage:  bash scripts/install_pyseobnr.sh   (run as root for apt-get, or have
#         libgsl-dev and swig installed already)
set -euo pipefail
PY=${PYTHON:-python}

if ! { dpkg -s libgsl-dev >/dev/null 2>&1 && command -v swig >/dev/null 2>&1; }; then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libgsl-dev swig >/dev/null
    else
        echo "install_pyseobnr: libgsl-dev and swig are needed; install them (sudo apt-get install libgsl-dev swig) and rerun" >&2
        exit 1
    fi
fi

if "$PY" -c "import pyseobnr" 2>/dev/null; then
    echo "install_pyseobnr: pyseobnr already installed"
else
    "$PY" -m pip install -q "setuptools<70" wheel numpy
    if ! "$PY" -c "import pygsl_lite" 2>/dev/null; then
        work=$(mktemp -d)
        trap 'rm -rf "$work"' EXIT
        # Same sdist pip would pick; fetched through pip so its index settings apply.
        "$PY" -m pip download -q --no-deps --no-binary :all: --no-build-isolation \
            -d "$work" "pygsl_lite==0.1.8" 2>/dev/null || true
        sdist=$(ls "$work"/pygsl_lite-0.1.8.tar.gz 2>/dev/null || true)
        if [ -z "$sdist" ]; then
            url=$("$PY" - <<'PYEOF'
import re, urllib.request
index = "https://pypi.org/simple/pygsl-lite/"
html = urllib.request.urlopen(index, timeout=60).read().decode()
m = re.search(r'href="([^"]*pygsl_lite-0\.1\.8\.tar\.gz[^"]*)"', html)
if not m:
    raise SystemExit("pygsl_lite-0.1.8.tar.gz not found on " + index)
print(urllib.request.urljoin(index, m.group(1)))
PYEOF
)
            "$PY" - "$url" "$work/pygsl_lite-0.1.8.tar.gz" <<'PYEOF'
import sys, urllib.request
urllib.request.urlretrieve(sys.argv[1], sys.argv[2])
PYEOF
            sdist="$work/pygsl_lite-0.1.8.tar.gz"
        fi
        tar -xzf "$sdist" -C "$work"
        "$PY" -m pip install -q --no-build-isolation "$work/pygsl_lite-0.1.8"
    fi
    "$PY" -m pip install -q pyseobnr
fi
# Compile pyseobnr's numba code once so later imports take seconds.
"$PY" -c "import pyseobnr.generate_waveform" && echo "install_pyseobnr: pyseobnr ready"
