#!/bin/sh
# The web side's CI step, from anywhere: web/ci.sh [MSENV_BIN]
# Needs Node.js >= 20.15 with npm and Debian's chromium (apt-get install -y chromium).
set -eu
cd "$(dirname "$0")"
MSENV_BIN="${1:-${MSENV_BIN:-$(pwd)/../target/release/msenv}}"
export MSENV_BIN
npm ci --no-audit --no-fund
npm run check-dist
npm test
