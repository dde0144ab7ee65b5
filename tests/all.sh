#!/usr/bin/env bash
# Every test of the project: native unit and integration tests, then the wasm32 library build.
# Run from the repository root: bash tests/all.sh
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || true

echo "== native tests (cargo test --release)"
cargo test --release --all-targets

echo "== wasm32 library build (inference only, no CLI dependencies)"
cargo build --release --target wasm32-unknown-unknown --lib --no-default-features

echo "all tests passed"
