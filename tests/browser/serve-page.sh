# Sourced by tests/browser.sh and tests/page-soak.sh, from the repository root: Chromium
# (apt-get as root when missing), the web package (wasm-pack) and the CLI built, scenes
# exported (the NGSIM data when there is some, else a synthetic fixture), www/ served by
# `mfrbp serve` on a free port, and playwright-core installed. Sets root, bin, tmp (removed
# on exit, with the server stopped), url and chromium.
root=$(pwd)
export PATH="$HOME/.cargo/bin:$PATH"

source tests/chromium.sh
chromium=$CHROMIUM
command -v node >/dev/null || { echo "$0 needs node (>= 18) and npm" >&2; exit 1; }

echo "== web package (wasm-pack) and the CLI"
wasm-pack build --release --target web --out-dir www/pkg --no-default-features
cargo build --release --bin mfrbp
bin="$root/target/release/mfrbp"

tmp=$(mktemp -d)
server=""
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

echo "== scenes"
data=""
if [ -n "${NGSIM_DIR:-}" ] && [ -d "${NGSIM_DIR}" ]; then
  data=$NGSIM_DIR
elif [ -d ../shared/ngsim ]; then
  data=../shared/ngsim
fi
if [ -n "$data" ]; then
  "$bin" export-scenes --data "$data" --out "$tmp/scenes"
else
  echo "no NGSIM data (NGSIM_DIR, ../shared/ngsim): exporting a synthetic fixture"
  mkdir -p "$tmp/fixture"
  "$bin" synth --out "$tmp/fixture/synthetic-us101.csv" --rows 60000 --seed 3
  "$bin" export-scenes --data "$tmp/fixture" --out "$tmp/scenes"
fi

port=$(node -e 'const s=require("net").createServer().listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')
"$bin" serve --no-build --no-export --scenes "$tmp/scenes" --addr 127.0.0.1 --port "$port" >"$tmp/serve.log" 2>&1 &
server=$!
url="http://127.0.0.1:$port/"
for _ in $(seq 1 100); do
  if node -e 'fetch(process.argv[1]).then(r=>process.exit(r.ok?0:1),()=>process.exit(1))' "${url}scenes/index.json"; then break; fi
  if ! kill -0 "$server" 2>/dev/null; then cat "$tmp/serve.log" >&2; echo "mfrbp serve exited" >&2; exit 1; fi
  sleep 0.1
done

echo "== playwright-core (npm, into $tmp/node)"
mkdir -p "$tmp/node"
cp tests/browser/package.json tests/browser/*.mjs "$tmp/node/"
(cd "$tmp/node" && npm install --no-audit --no-fund --silent)

