#!/usr/bin/env bash
# The demo page in a real browser: builds the web package and the CLI, exports scenes (from the
# NGSIM data when there is some, else from a synthetic fixture), serves www/ with
# `mfrbp serve`, and drives the page with playwright-core in headless Chromium
# (tests/browser/page.test.mjs, under node --test). Screenshots go to
# target/browser-screenshots/. Run from anywhere: bash tests/browser.sh (with --bench: the
# keep-up benchmark instead, tests/browser/bench.mjs)
set -euo pipefail
cd "$(dirname "$0")/.."
# The page's modules flow one way (no import cycle), and its uncertainty legend's figures are
# the evaluation's: both checked before anything is built.
node tests/browser/imports.mjs www
node tests/browser/coverage.mjs --check
# Builds, exports, serves and installs playwright-core: sets root, bin, tmp, url, chromium.
source tests/browser/serve-page.sh

# The small file the test opens through the page's file input.
"$bin" synth --out "$tmp/upload-us101.csv" --rows 5000 --seed 7
# And one over the page's 512 MB limit: sparse, so it costs no disk (the page must not read it).
truncate -s 600M "$tmp/big-us101.csv"

shots="$root/target/browser-screenshots"
if [ "${1:-}" = "--bench" ]; then
  # The keep-up benchmark (tests/browser/bench.mjs): one worker against the pool, per
  # configuration and speed, with the machine's load average.
  mkdir -p "$shots"
  echo "== the keep-up benchmark in Chromium ($url)"
  (cd "$tmp/node" && MFRBP_URL="$url" MFRBP_SCREENSHOTS="$shots" CHROMIUM="$chromium" node bench.mjs)
  exit 0
fi
rm -rf "$shots"
mkdir -p "$shots"
echo "== the page in Chromium ($url)"
# One file after the other (each drives its own browser): the page, then keeping up and the
# issue-22 items (keepup.test.mjs).
(cd "$tmp/node" && MFRBP_URL="$url" MFRBP_ROOT="$root" MFRBP_SCREENSHOTS="$shots" \
  MFRBP_UPLOAD_FILE="$tmp/upload-us101.csv" MFRBP_BIG_FILE="$tmp/big-us101.csv" CHROMIUM="$chromium" \
  node --test --test-concurrency=1 --test-reporter=spec page.test.mjs keepup.test.mjs)
echo "browser test passed; screenshots in target/browser-screenshots/"
