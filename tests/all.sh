#!/usr/bin/env bash
# Every test of the project: formatting and lints, native unit and integration tests, the
# documentation (rustdoc, doctests, links) and cargo package, the wasm32 library build,
# the wasm tests in Node, the npm package as a user imports it, and the web page in headless
# Chromium. Installs what it needs first (tests/setup.sh; tests/browser.sh adds Chromium).
# Run from the repository root: bash tests/all.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup.sh
export PATH="$HOME/.cargo/bin:$PATH"

echo "== formatting (cargo fmt --check, rustfmt.toml) and lints (cargo clippy, warnings are errors)"
cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
cargo clippy --release --target wasm32-unknown-unknown --lib --no-default-features -- -D warnings

echo "== native tests (cargo test --release)"
cargo test --release --all-targets

echo "== documentation, doctests, links, cargo package, fuzz/Cargo.lock (tests/docs.sh)"
bash tests/docs.sh

echo "== wasm32 library build (inference only, no CLI dependencies)"
cargo build --release --target wasm32-unknown-unknown --lib --no-default-features

echo "== wasm tests in Node (wasm-pack test --node)"
wasm-pack test --node --release --no-default-features

echo "== the npm package as a user installs it (require, import, tsc, Vite, webpack, esbuild, Chromium)"
bash tests/npm.sh

echo "== the web page in a real browser (headless Chromium, playwright-core)"
bash tests/browser.sh

echo "all tests passed"
