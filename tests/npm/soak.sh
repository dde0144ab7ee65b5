#!/usr/bin/env bash
# The full soak by hand: N (default 100000) consecutive predictions through the npm package in
# Node across every configuration, printing the wasm memory and JS heap curve (tests/npm/soak.cjs).
# Takes minutes to hours depending on the machine. Run from anywhere: bash tests/npm/soak.sh [N]
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
export PATH="$HOME/.cargo/bin:$PATH"
wasm-pack build --release --target nodejs --out-dir pkg/node --no-default-features
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp tests/npm/soak.cjs tests/npm/wasm-memory.cjs "$tmp/"
cd "$tmp"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "$root/pkg/node"
node --expose-gc soak.cjs "${1:-100000}"
