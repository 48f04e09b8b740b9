#!/usr/bin/env bash
# Makes the explorer's browser test runnable (tests/browser/explorer.mjs):
# Debian's chromium and chromium-driver (apt-get, needs root), and
# playwright-core, which drives that Chromium over the DevTools protocol
# and downloads no browser of its own, from the npm registry into .browser/
# (git-ignored). Idempotent: what is there already is kept. Nothing else in
# trilimb needs any of it.
#
#   bash scripts/setup-browser.sh
#   node tests/browser/explorer.mjs target/release/trilimb target/browser
set -euo pipefail
cd "$(dirname "$0")/.."
readonly PLAYWRIGHT=1.66.0

fail() {
    echo "setup-browser: $*" >&2
    exit 1
}

if ! command -v chromium >/dev/null; then
    [ "$(id -u)" = 0 ] || fail "chromium is not installed and installing it needs root (apt-get install chromium chromium-driver)"
    command -v apt-get >/dev/null || fail "chromium is not installed and there is no apt-get to install it"
    apt-get update -qq >/dev/null || fail "apt-get update failed (is the package registry reachable?)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null \
        || fail "apt-get install chromium chromium-driver failed"
fi
command -v node >/dev/null || fail "node is not installed (the test is a Node.js script)"
command -v npm >/dev/null || fail "npm is not installed"
have=$(node -p "require('./.browser/node_modules/playwright-core/package.json').version" 2>/dev/null || true)
if [ "$have" != "$PLAYWRIGHT" ]; then
    mkdir -p .browser
    npm install --prefix .browser --no-save --no-audit --no-fund --silent "playwright-core@$PLAYWRIGHT" \
        || fail "npm install playwright-core@$PLAYWRIGHT failed (is the npm registry reachable?)"
fi
echo "setup-browser: $(chromium --version 2>/dev/null | head -1), playwright-core $PLAYWRIGHT in .browser/"
