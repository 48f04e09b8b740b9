#!/usr/bin/env bash
# Makes what the optional `opensim` backend needs, inside the repository: a
# Python virtualenv under .opensim/venv holding OpenSim 4.6 from its PyPI
# wheel (opensim==4.6) and numpy. The wheel has no C++ headers, so trilimb
# drives OpenSim through a Python worker process. Idempotent: a second run
# checks and changes nothing. .opensim/ is git-ignored; .opensim/ready marks
# it done.
#
#   bash scripts/setup-opensim.sh
set -euo pipefail
cd "$(dirname "$0")/.."
readonly VERSION=4.6
readonly VENV=.opensim/venv

fail() {
    echo "setup-opensim: $*" >&2
    exit 1
}

command -v python3 >/dev/null || fail "python3 is not installed: OpenSim comes from its PyPI wheel"
python3 -c 'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' \
    || fail "python3 is $(python3 -V 2>&1); the opensim $VERSION wheel is for CPython 3.11 to 3.13"
[ "$(uname -m)" = x86_64 ] || fail "the opensim $VERSION wheel is for x86_64 Linux only, not $(uname -m)"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV" || fail "python3 -m venv failed (on Debian: apt-get install python3-venv)"
fi
if ! "$VENV/bin/python" -c "import opensim, numpy, sys; sys.exit(not opensim.__version__.startswith('$VERSION'))" 2>/dev/null; then
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "opensim==$VERSION" numpy \
        || fail "pip could not install opensim==$VERSION and numpy (is the package registry reachable?)"
fi
"$VENV/bin/python" -c "import opensim; print('setup-opensim: OpenSim', opensim.__version__, 'in $VENV')" \
    || fail "opensim does not import from $VENV"
# The `opensim` backend is available once this mark exists (checking it
# is cheaper than importing OpenSim each time trilimb lists its engines).
echo "$VERSION" > .opensim/ready
