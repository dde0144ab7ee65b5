#!/usr/bin/env bash
# The machine's ceiling for the page's worker pool (issue: the page keeps up): the shipped
# WebAssembly build's prediction loop in 1 thread and in as many threads as the machine has
# cores (Node worker_threads; no browser), alternating, with the load average. Compare its
# ratio with the pool's in `bash tests/browser.sh --bench`. Run from the repository root:
# bash tests/bench/threads.sh   (SECONDS_PER_RUN=8 THREADS=<cores> ROUNDS=3 override; ANSWERS=1
# posts every prediction to the main thread, as a page worker does)
set -euo pipefail
cd "$(dirname "$0")/../.."
export PATH="$HOME/.cargo/bin:$PATH"
scene=target/bench-scene-40.json
cargo build --release --bin mfrbp
wasm-pack build --release --target nodejs --out-dir pkg/node --no-default-features
RAYON_NUM_THREADS=1 target/release/mfrbp bench predict --runs 3 --scene-out "$scene" > /dev/null
node tests/bench/threads.cjs pkg/node "$scene" "${SECONDS_PER_RUN:-8}" "${THREADS:-$(nproc)}" "${ROUNDS:-3}" "${ANSWERS:-0}"
