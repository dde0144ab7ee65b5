#!/usr/bin/env bash
# Every test of the project: native unit and integration tests, the wasm32 library build and
# the wasm tests in Node. Installs what it needs first (tests/setup.sh).
# Run from the repository root: bash tests/all.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup.sh
export PATH="$HOME/.cargo/bin:$PATH"

echo "== native tests (cargo test --release)"
cargo test --release --all-targets

echo "== wasm32 library build (inference only, no CLI dependencies)"
cargo build --release --target wasm32-unknown-unknown --lib --no-default-features

echo "== wasm tests in Node (wasm-pack test --node)"
wasm-pack test --node --release --no-default-features

echo "== the npm package as a user imports it (node --test, tsc --noEmit)"
bash tests/npm.sh

echo "all tests passed"
