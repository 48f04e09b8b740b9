#!/usr/bin/env bash
# Makes what the URDF export's independent check needs, inside the
# repository: a Python virtualenv under .pinocchio/venv holding Pinocchio
# from its PyPI wheel (pin==4.1.0, with numpy). tests/export.rs loads the
# exported URDF there and sets Pinocchio's mass matrix and gravity torques
# beside the reference's (docs/backends.md, "Exporting the limb").
# Idempotent: a second run checks and changes nothing. .pinocchio/ is
# git-ignored.
#
#   bash scripts/setup-pinocchio.sh
#   cargo test --release --test export
set -euo pipefail
cd "$(dirname "$0")/.."
readonly VERSION=4.1.0
readonly VENV=.pinocchio/venv

fail() {
    echo "setup-pinocchio: $*" >&2
    exit 1
}

command -v python3 >/dev/null || fail "python3 is not installed: Pinocchio comes from its PyPI wheel"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV" || fail "python3 -m venv failed (on Debian: apt-get install python3-venv)"
fi
if ! "$VENV/bin/python" -c "import pinocchio, numpy, sys; sys.exit(pinocchio.__version__ != '$VERSION')" 2>/dev/null; then
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "pin==$VERSION" numpy \
        || fail "pip could not install pin==$VERSION and numpy (is the package registry reachable?)"
fi
"$VENV/bin/python" -c "import pinocchio; print('setup-pinocchio: Pinocchio', pinocchio.__version__, 'in $VENV')" \
    || fail "pinocchio does not import from $VENV"
