#!/usr/bin/env bash
# Builds the npm package `mfrbp` (one package for Node's import and require, bundlers and
# browsers; npm/assemble.mjs says what goes in it) and packs it with `npm pack`. Prints the
# tarball's size against the web package wasm-pack makes alone, and, as its last line, the
# tarball's absolute path. Run from anywhere: bash tests/npm/pack.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
export PATH="$HOME/.cargo/bin:$PATH"
target=${CARGO_TARGET_DIR:-$root/target}
dir="$target/npm"
rm -rf "$dir/web" "$dir/nodejs" "$dir/package"
mkdir -p "$dir"
# The web target through wasm-pack (what `mfrbp serve` builds into www/pkg), then the nodejs
# glue for the same .wasm from the wasm-bindgen CLI wasm-pack used (tests/setup.sh pins it).
wasm-pack --quiet build --release --target web --out-dir "$dir/web" --no-default-features >&2
wasm-bindgen "$target/wasm32-unknown-unknown/release/mfrbp.wasm" --out-dir "$dir/nodejs" --out-name mfrbp --target nodejs >&2
node npm/assemble.mjs "$dir/web" "$dir/nodejs" "$dir/package" >&2
rm -f "$dir"/mfrbp-*.tgz
(cd "$dir" && npm pack --silent "$dir/web" >/dev/null && for f in mfrbp-*.tgz; do mv "$f" "web-only-$f"; done)
tarball=$(cd "$dir" && npm pack --silent "$dir/package" | tail -n 1)
size=$(stat -c %s "$dir/$tarball")
web=$(stat -c %s "$dir"/web-only-*.tgz)
awk -v s="$size" -v w="$web" 'BEGIN { printf "npm package: %d bytes packed (%.2f MB); the web package alone (wasm-pack --target web): %d bytes; %+.1f %% (goal: at most +10 %%)\n", s, s / 1e6, w, 100 * (s - w) / w }' >&2
[ "$size" -le $((web * 110 / 100)) ] || { echo "the package is more than 10 % larger than the web package alone" >&2; exit 1; }
echo "$dir/$tarball"
