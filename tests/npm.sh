#!/usr/bin/env bash
# The npm package as a user gets it: build it for Node and for the web, install the Node
# build by its name into a temporary project, run node --test files that import it (one
# compares its predictions with the native library's; fuzz: 10,000 bad calls; soak: memory stays
# flat over repeated predictions), and type-check a usage file against
# its TypeScript definitions.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export PATH="$HOME/.cargo/bin:$PATH"
wasm-pack build --release --target nodejs --out-dir pkg/node --no-default-features
wasm-pack build --release --target web --out-dir pkg/web --no-default-features
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cargo build --release --bin mfrbp
export MFRBP_BIN="$root/target/release/mfrbp" MFRBP_ROOT="$root"
cp tests/npm/import.test.cjs tests/npm/native.test.cjs tests/npm/fuzz.test.cjs tests/npm/soak.test.cjs tests/npm/soak.cjs tests/npm/wasm-memory.cjs tests/npm/usage.ts "$tmp/"
cd "$tmp"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "$root/pkg/node" typescript@5
node --expose-gc --test import.test.cjs native.test.cjs fuzz.test.cjs soak.test.cjs
npx tsc --noEmit --strict --module commonjs --moduleResolution node --target es2022 --lib esnext,dom usage.ts
echo "npm package: import test and type check passed"
