#!/usr/bin/env bash
# Makes the Python package usable from this checkout: a virtualenv in .venv
# (git-ignored) with maturin, numpy and pytest from the package registry
# (and matplotlib, nbclient, nbformat and ipykernel for the notebooks in
# examples/notebooks, which scripts/run-notebooks.py executes),
# and trilimb built from ./python into it (`pip install ./python`: maturin
# compiles the Rust extension; the first build takes a few minutes, later
# ones reuse target/). Rerun it after changing the Rust code. The default
# `cargo build` and `cargo test` never need any of this.
#
#   bash scripts/setup-python.sh
#   .venv/bin/python examples/quickstart.py
#   .venv/bin/python -m pytest python/tests      # needs target/release/trilimb
#   .venv/bin/python scripts/run-notebooks.py
set -euo pipefail
cd "$(dirname "$0")/.."
readonly VENV=.venv

fail() {
    echo "setup-python: $*" >&2
    exit 1
}

command -v python3 >/dev/null || fail "python3 is not installed (the package needs Python >= 3.9)"
python3 -c 'import sys; sys.exit(sys.version_info < (3, 9))' \
    || fail "python3 is $(python3 -V 2>&1); the package needs Python >= 3.9"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV" || fail "python3 -m venv failed (on Debian: apt-get install python3-venv)"
fi
pip=("$VENV/bin/python" -m pip --quiet --disable-pip-version-check)
if ! "$VENV/bin/python" -c 'import maturin, numpy, pytest' 2>/dev/null; then
    "${pip[@]}" install 'maturin>=1.9.4,<2' numpy pytest \
        || fail "pip could not install maturin, numpy and pytest (is the package registry reachable?)"
fi
if ! "$VENV/bin/python" -c 'import matplotlib, nbclient, nbformat, ipykernel' 2>/dev/null; then
    "${pip[@]}" install matplotlib nbclient nbformat ipykernel \
        || fail "pip could not install matplotlib, nbclient, nbformat and ipykernel (is the package registry reachable?)"
fi
# Build against the venv's interpreter, whatever python3 is first on PATH.
PYO3_PYTHON="$(realpath "$VENV/bin/python")" "${pip[@]}" install ./python \
    || fail "pip install ./python failed (see the build output above)"
"$VENV/bin/python" -c 'import trilimb; print("setup-python: trilimb", trilimb.__version__, "in .venv, backends:", ", ".join(trilimb.backends()))'
