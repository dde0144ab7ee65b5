#!/usr/bin/env bash
# The full soak by hand: N (default 100000) consecutive predictions through the npm package in
# Node across every configuration, printing the wasm memory and JS heap curve (tests/npm/soak.cjs).
# Takes minutes to hours depending on the machine. Run from anywhere: bash tests/npm/soak.sh [N]
set -euo pipefail
cd "$(dirname "$0")/../.."
export PATH="$HOME/.cargo/bin:$PATH"
tarball=$(bash tests/npm/pack.sh | tail -n 1)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp tests/npm/soak.cjs tests/npm/wasm-memory.cjs "$tmp/"
cd "$tmp"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "$tarball"
node --expose-gc soak.cjs "${1:-100000}"
