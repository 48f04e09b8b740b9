#!/usr/bin/env bash
# Makes what the `mujoco` feature needs, inside the repository: a Python
# virtualenv under .mujoco/venv holding the PyPI wheel mujoco==3.17.0 (the
# MuJoCo library mujoco-rs 7.0.0 binds), and .mujoco/lib with the two names
# the build and the loader look for, `libmujoco.so` and
# `libmujoco.so.3.17.0`, linked to the wheel's library. .cargo/config.toml
# points MUJOCO_DYNAMIC_LINK_DIR there. Idempotent: a second run checks and
# changes nothing. .mujoco/ is git-ignored.
#
#   bash scripts/setup-mujoco.sh
#   cargo run --release --features mujoco -- report
set -euo pipefail
cd "$(dirname "$0")/.."
readonly VERSION=3.17.0
readonly ROOT=.mujoco
readonly VENV=$ROOT/venv
readonly LIB=$ROOT/lib

fail() {
    echo "setup-mujoco: $*" >&2
    exit 1
}

command -v python3 >/dev/null || fail "python3 is not installed: MuJoCo's library comes from its PyPI wheel"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV" || fail "python3 -m venv failed (on Debian: apt-get install python3-venv)"
fi
if ! "$VENV/bin/python" -c "import mujoco, sys; sys.exit(mujoco.__version__ != '$VERSION')" 2>/dev/null; then
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "mujoco==$VERSION" \
        || fail "pip could not install mujoco==$VERSION (is the package registry reachable?)"
fi
wheel_lib=$("$VENV/bin/python" -c "import mujoco, os; print(os.path.join(os.path.dirname(mujoco.__file__), 'libmujoco.so.$VERSION'))")
[ -f "$wheel_lib" ] || fail "the wheel has no $wheel_lib"
mkdir -p "$LIB"
for name in libmujoco.so "libmujoco.so.$VERSION"; do
    ln -sfn "$(realpath "$wheel_lib")" "$LIB/$name"
done
echo "setup-mujoco: MuJoCo $VERSION in $LIB (from $wheel_lib)"
