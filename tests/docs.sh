#!/usr/bin/env bash
# The documentation and the crate as published: rustdoc with warnings as errors (every public
# item documented, #![warn(missing_docs)] in src/lib.rs; no broken intra-doc links), the
# doctests (the crate-level example; `cargo test --all-targets` skips them), every relative link
# of the README, docs/ and the other READMEs resolving to a file in the repository (and its
# #anchor to a heading there), and `cargo package`'s file list (weights in, test fixtures out)
# and size, offline. Run from the repository root: bash tests/docs.sh
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"

echo "== cargo doc (warnings are errors: every public item documented)"
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --lib --quiet
# The wasm32 build (src/wasm.rs documented too); its links to modules that build natively only are left to the pass above.
RUSTDOCFLAGS="-D warnings -A rustdoc::broken_intra_doc_links" cargo doc --release --no-deps --lib --quiet --target wasm32-unknown-unknown --no-default-features

echo "== doctests (cargo test --doc)"
cargo test --release --doc --quiet

echo "== links of the README, docs/ and the other READMEs"
python3 - <<'PY'
import re, subprocess, sys, os
tracked = set(subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], capture_output=True, text=True, check=True).stdout.split("\n"))
dirs = {os.path.dirname(p) for p in tracked}
while True:
    more = {os.path.dirname(d) for d in dirs} - dirs
    if not more:
        break
    dirs |= more
files = ["README.md", "npm/README.md", "weights/README.md", "www/README.md", "tests/fixtures/torch/README.md"] + sorted(p for p in tracked if p.startswith("docs/") and p.endswith(".md"))
REPO = "https://github.com/mfrbp/mfrbp/blob/main/"

def slug(heading):
    s = re.sub(r"[`*_]", "", heading.strip().lower())
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")

def anchors(path):
    text = re.sub(r"```.*?```", "", open(path, encoding="utf-8").read(), flags=re.S)
    return {slug(m) for m in re.findall(r"^#+ (.*)$", text, flags=re.M)}

bad, n = [], 0
for f in files:
    if not os.path.exists(f):
        bad.append(f"{f}: the file is not there")
        continue
    text = re.sub(r"```.*?```", "", open(f, encoding="utf-8").read(), flags=re.S)
    for target in re.findall(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", text):
        if target.startswith(REPO):
            path, _, anchor = target[len(REPO):].partition("#")
        elif re.match(r"^[a-z]+:", target):
            continue
        else:
            rel, _, anchor = target.partition("#")
            path = os.path.normpath(os.path.join(os.path.dirname(f), rel)) if rel else f
        n += 1
        path = path.rstrip("/")
        if path not in tracked and path not in dirs:
            bad.append(f"{f}: ({target}) names {path}, which is not in the repository")
        elif anchor and path.endswith(".md") and anchor not in anchors(path):
            bad.append(f"{f}: ({target}) names #{anchor}, which is no heading of {path}")
if bad:
    print("\n".join(bad), file=sys.stderr)
    sys.exit(1)
print(f"{n} links in {len(files)} files resolve")
PY

echo "== cargo package (offline): what the crate ships"
list=$(cargo package --no-verify --list --allow-dirty --offline --quiet)
for must in src/lib.rs src/bin/mfrbp/main.rs weights/cv.json weights/embedded/rbp/csp.safetensors weights/embedded/planning/fccsp.safetensors weights/rbp/config.json README.md LICENSE docs/wasm-api.md; do
  grep -qx "$must" <<<"$list" || { echo "cargo package leaves out $must" >&2; exit 1; }
done
if grep -E '^(tests|fuzz|www|npm|target|\.ci)/' <<<"$list"; then
  echo "cargo package ships the files above, which are the repository's only" >&2
  exit 1
fi
cargo package --no-verify --allow-dirty --offline --quiet 2>&1 | grep -v '^warning: ignoring test ' || true
crate=$(ls -t "${CARGO_TARGET_DIR:-target}"/package/mfrbp-*.crate | head -n 1)
size=$(stat -c %s "$crate")
echo "cargo package: $(wc -l <<<"$list") files, $crate $size bytes (crates.io takes at most 10 MiB)"
[ "$size" -le $((10 * 1024 * 1024)) ] || { echo "the crate is over crates.io's 10 MiB" >&2; exit 1; }

echo "== fuzz/Cargo.lock current (cargo metadata --locked)"
cargo metadata --locked --manifest-path fuzz/Cargo.toml --format-version 1 >/dev/null
echo "documentation, links and package checked"
