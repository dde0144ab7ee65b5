#!/usr/bin/env bash
# The npm package as a user gets it: `bash tests/npm/pack.sh` builds the one package (Node's
# import and require, bundlers, browsers) and packs it; this installs that tarball by its
# name into a temporary project and
#  - runs node --test files that require() it (one compares its predictions with the native
#    library's; fuzz: 10,000 bad calls; soak: memory stays flat over repeated predictions) and
#    one that import()s it (the same instance as require's),
#  - type-checks usage files against its TypeScript definitions: CommonJS and ES module under
#    Node's resolution (nodenext), and a browser one under a bundler's,
#  - builds a page with Vite, webpack 5 and esbuild, serves those (and Vite's dev server) and two pages without a
#    bundler (init() and initSync() from bytes), and checks in headless Chromium that each
#    predicts what Node does (tests/npm/bundlers.test.mjs).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export PATH="$HOME/.cargo/bin:$PATH"
tarball=$(bash tests/npm/pack.sh | tail -n 1)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cargo build --release --bin mfrbp
export MFRBP_BIN="${CARGO_TARGET_DIR:-$root/target}/release/mfrbp" MFRBP_ROOT="$root"
# The bundler pages run in headless Chromium.
source tests/chromium.sh
cp tests/npm/*.test.cjs tests/npm/*.test.mjs tests/npm/soak.cjs tests/npm/wasm-memory.cjs tests/npm/usage.cts tests/npm/usage.mts tests/npm/browser.ts "$tmp/"
cp -r tests/npm/page "$tmp/page"
cd "$tmp"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "$tarball" typescript@5 vite@7 webpack@5 esbuild@0.28 playwright-core@1.66.0
node --expose-gc --test import.test.cjs native.test.cjs fuzz.test.cjs soak.test.cjs esm.test.mjs readme.test.mjs
tsc() { npx tsc --noEmit --strict --target es2022 --lib es2022,dom "$@"; }
tsc --module nodenext --moduleResolution nodenext usage.cts usage.mts
tsc --module esnext --moduleResolution bundler browser.ts
echo "npm package: type checks passed (require and import under nodenext, the browser entry under a bundler's resolution)"
node --test bundlers.test.mjs
echo "npm package: import, require, types, Vite, webpack, esbuild and plain pages passed"
