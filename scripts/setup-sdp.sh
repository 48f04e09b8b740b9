#!/usr/bin/env bash
# Makes the exact PSD-cone statics buildable (the `sdp` feature of
# trilimb-analysis, docs/model.md §6): Clarabel's PSD cone needs a system
# BLAS/LAPACK, Debian's libopenblas-dev and libgfortran-12-dev (apt-get,
# needs root). Idempotent: what is installed already is kept. Nothing else
# in trilimb needs them; the default build imposes stability by cutting
# planes instead.
#
#   bash scripts/setup-sdp.sh
#   cargo test --release -p trilimb-analysis --features sdp
set -euo pipefail
readonly PACKAGES="libopenblas-dev libgfortran-12-dev"

fail() {
    echo "setup-sdp: $*" >&2
    exit 1
}

# shellcheck disable=SC2086
if ! dpkg -s $PACKAGES >/dev/null 2>&1; then
    [ "$(id -u)" = 0 ] || fail "$PACKAGES are not installed and installing them needs root (apt-get install $PACKAGES)"
    command -v apt-get >/dev/null || fail "$PACKAGES are not installed and there is no apt-get to install them"
    apt-get update -qq >/dev/null || fail "apt-get update failed (is the package registry reachable?)"
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $PACKAGES >/dev/null \
        || fail "apt-get install $PACKAGES failed"
fi
echo "setup-sdp: $(dpkg-query -W -f '${Package} ${Version}  ' $PACKAGES)"
