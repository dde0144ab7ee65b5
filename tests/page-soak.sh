#!/usr/bin/env bash
# The page soak: the demo page in headless Chromium for SOAK_MINUTES (default 30), playing at
# 4x with its settings changed every 20 s, memory (JS heap, the worker's wasm memory, the
# Chromium processes' RSS) sampled every 30 s into target/page-soak.csv, with a summary; it
# fails on any page or console error and on memory growing past its bounds
# (tests/browser/soak.mjs). Not part of tests/all.sh or CI: it takes its full duration.
#   bash tests/page-soak.sh                     # 30 minutes
#   SOAK_MINUTES=3 bash tests/page-soak.sh      # a short one
# In the background: nohup bash tests/page-soak.sh > target/page-soak.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
# Builds, exports, serves and installs playwright-core: sets root, bin, tmp, url, chromium.
source tests/browser/serve-page.sh

csv=${SOAK_CSV:-$root/target/page-soak.csv}
echo "== the page soak (${SOAK_MINUTES:-30} min, $url) -> $csv"
(cd "$tmp/node" && MFRBP_URL="$url" CHROMIUM="$chromium" SOAK_CSV="$csv" node soak.mjs)
