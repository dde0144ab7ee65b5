#!/usr/bin/env bash
# The prediction latency benchmark (issue: WebAssembly library): a 40-agent scene under
# L1-RBP and L1-MFRBP (60 m), native on one thread and in WebAssembly under Node: the
# shipped build (simd128, .cargo/config.toml) and one without simd128. Prints median and p90 ms over 50 runs, and the
# package's .wasm size raw and gzipped. Run from the repository root: bash tests/bench/predict.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
export PATH="$HOME/.cargo/bin:$PATH"
runs=${RUNS:-50}
scene=target/bench-scene-40.json
cargo build --release --bin mfrbp
wasm-pack build --release --target nodejs --out-dir pkg/node --no-default-features
# Without simd128 in its own target directory (other RUSTFLAGS would rebuild the shipped
# one); RUSTFLAGS replaces .cargo/config.toml's flags, so the getrandom one is repeated.
RUSTFLAGS='--cfg getrandom_backend="wasm_js"' CARGO_TARGET_DIR=target/no-simd \
  wasm-pack build --release --target nodejs --out-dir pkg/node-no-simd --no-default-features
echo
RAYON_NUM_THREADS=1 target/release/mfrbp bench predict --runs "$runs" --scene-out "$scene"
echo
echo "WebAssembly in Node $(node --version), one thread, $runs runs"
printf '%-40s %10s %10s %8s\n' "build: configuration" "median ms" "p90 ms" "agents"
node tests/bench/predict.cjs pkg/node "$scene" "wasm simd128 (shipped)" "$runs"
node tests/bench/predict.cjs pkg/node-no-simd "$scene" "wasm without simd" "$runs"
echo
for d in pkg/node pkg/node-no-simd; do
  w="$d/mfrbp_bg.wasm"
  printf '%-28s raw %6.2f MB, gzip -9 %6.2f MB\n' "$w" "$(($(stat -c %s "$w")))e-6" "$(($(gzip -9 -c "$w" | wc -c)))e-6"
done
