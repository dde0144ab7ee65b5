#!/usr/bin/env bash
# What the tests need that a fresh machine lacks: the wasm32 target, wasm-pack, and the
# wasm-bindgen CLI of the version in Cargo.lock (wasm-pack would try to download it).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || rustup target add wasm32-unknown-unknown
command -v wasm-pack >/dev/null || cargo install wasm-pack
want=$(awk '/^name = "wasm-bindgen"$/ {getline; gsub(/[^0-9.]/, ""); print; exit}' Cargo.lock)
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ -n "$want" ] && [ "$have" != "$want" ]; then
  # Without --locked: one of its locked dependencies is not on the registry mirror.
  cargo install wasm-bindgen-cli --version "=$want" --force
fi
