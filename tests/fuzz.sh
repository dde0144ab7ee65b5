#!/usr/bin/env bash
# Runs every fuzz target (fuzz/fuzz_targets: reader, read_ngsim, predict) for FUZZ_SECONDS
# (default 30) each. With a nightly toolchain: coverage-guided, cargo-fuzz and libFuzzer
# (cargo-fuzz is installed from crates.io when missing); without one: the stable engine of
# tests/fuzz.rs (random mutations of the seeds), saying so. A finding is any panic, abort,
# input slower than FUZZ_TIMEOUT seconds (default 1) or single allocation over 512 MB; it is
# written to fuzz/artifacts/<target>/ and fails the run. Once fixed, copy it into
# tests/fuzz/<target>/, where `cargo test --test fuzz` replays it with the seeds.
# FUZZ_TARGETS="reader predict" runs some targets only. Run from anywhere: bash tests/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
seconds=${FUZZ_SECONDS:-30}
targets=${FUZZ_TARGETS:-reader read_ngsim predict}
if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "no nightly toolchain (cargo-fuzz needs one): the stable engine, random mutations of the seeds, not coverage-guided"
  for t in $targets; do
    FUZZ_SECONDS=$seconds FUZZ_TARGET=$t cargo test --release --test fuzz -- --ignored random_inputs --nocapture 2>&1 | grep -E "random inputs|panicked|finding"
  done
  exit 0
fi
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz
# No sanitizer: the crate has no unsafe code of its own, and ASan would halve the executions.
cargo +nightly fuzz build -s none
for t in $targets; do
  mkdir -p "fuzz/corpus/$t"
  echo "== $t: $seconds s of libFuzzer (new inputs in fuzz/corpus/$t, seeds and past findings in tests/fuzz/$t)"
  cargo +nightly fuzz run -s none "$t" "fuzz/corpus/$t" "tests/fuzz/$t" -- \
    -max_total_time="$seconds" -timeout="${FUZZ_TIMEOUT:-1}" -rss_limit_mb=2048 -malloc_limit_mb=512 -print_final_stats=1 \
    >"fuzz/$t.log" 2>&1 || { tail -40 "fuzz/$t.log"; echo "$t: a finding (fuzz/$t.log, fuzz/artifacts/$t/)"; exit 1; }
  grep -E "INITED|DONE|stat::(number_of_executed_units|average_exec_per_sec|slowest_unit_time_sec|peak_rss_mb)" "fuzz/$t.log"
done
