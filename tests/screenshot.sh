#!/usr/bin/env bash
# The README's screenshot: builds the page's wasm package and the CLI, exports the committed
# simulated scene (www/default-scene, SUMO traffic: no NGSIM rows), serves www/ and has
# headless Chromium photograph the page (tests/screenshot/shot.mjs) into docs/screenshot.png.
# Not part of tests/all.sh; rerun it when the page changes. Run from anywhere: bash tests/screenshot.sh
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export PATH="$HOME/.cargo/bin:$PATH"
chromium=${CHROMIUM:-/usr/bin/chromium}
[ -x "$chromium" ] || { echo "$0 needs Chromium at $chromium (or CHROMIUM=/path)" >&2; exit 1; }
wasm-pack --quiet build --release --target web --out-dir www/pkg --no-default-features
cargo build --release --bin mfrbp
bin="${CARGO_TARGET_DIR:-$root/target}/release/mfrbp"
tmp=$(mktemp -d)
server=""
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
"$bin" export-scenes --data www/default-scene --out "$tmp/scenes"
port=$(node -e 'const s=require("net").createServer().listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')
"$bin" serve --no-build --no-export --scenes "$tmp/scenes" --addr 127.0.0.1 --port "$port" >"$tmp/serve.log" 2>&1 &
server=$!
for _ in $(seq 1 100); do
  if node -e 'fetch(process.argv[1]).then(r=>process.exit(r.ok?0:1),()=>process.exit(1))' "http://127.0.0.1:$port/scenes/index.json"; then break; fi
  sleep 0.1
done
mkdir -p "$tmp/node"
cp tests/screenshot/package.json tests/screenshot/shot.mjs "$tmp/node/"
(cd "$tmp/node" && npm install --no-audit --no-fund --silent)
CHROMIUM="$chromium" node "$tmp/node/shot.mjs" "http://127.0.0.1:$port/" "$tmp/scenes" "$root/docs/screenshot.png"
