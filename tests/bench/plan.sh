#!/usr/bin/env bash
# The plan-update benchmark (issue 13): the 40-agent scene of tests/bench/predict.sh under
# planning-aware L1-MFRBP at 60 m and 200 m, natively on one thread (`mfrbp bench plan`) and
# in WebAssembly under Node (the shipped simd128 build, one thread): median and p90 ms of a
# full prediction and of a plan update, and the agents each update recomputed per level.
# Run from the repository root: bash tests/bench/plan.sh (RUNS, MAX_LEVEL to change them).
set -euo pipefail
cd "$(dirname "$0")/../.."
export PATH="$HOME/.cargo/bin:$PATH"
runs=${RUNS:-50}
level=${MAX_LEVEL:-1}
scene=target/bench-scene-40.json
cargo build --release --bin mfrbp
wasm-pack build --release --target nodejs --out-dir pkg/node --no-default-features
target/release/mfrbp bench predict --runs 1 --scene-out "$scene" >/dev/null
echo
RAYON_NUM_THREADS=1 target/release/mfrbp bench plan --runs "$runs" --max-level "$level"
echo
echo "WebAssembly in Node $(node --version), one thread, $runs runs, planning-aware L$level-MFRBP"
printf '%-34s %6s %14s %11s %16s %13s %22s\n' "build: range" "agents" "full median ms" "full p90 ms" "update median ms" "update p90 ms" "recomputed per level"
node tests/bench/plan.cjs pkg/node "$scene" "wasm simd128 (shipped)" "$runs" "$level" 60,200
