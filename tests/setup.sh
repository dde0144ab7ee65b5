#!/usr/bin/env bash
# What the tests need that a fresh machine lacks: the wasm32 target, rustfmt and clippy, wasm-pack, the
# wasm-bindgen CLI of the version in Cargo.lock (wasm-pack would try to download it), and
# Eclipse SUMO from PyPI for `mfrbp simulate` (its tests skip, saying so, without it).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || rustup target add wasm32-unknown-unknown
for tool in fmt clippy; do
  cargo $tool --version >/dev/null 2>&1 || rustup component add "$([ $tool = fmt ] && echo rustfmt || echo clippy)"
done
command -v wasm-pack >/dev/null || cargo install wasm-pack
# wasm-pack asks crates.io's web API for a newer wasm-pack at most once a day, noting the time
# in a stamp file beside its binary; where that API cannot be reached (no network, or only a
# registry mirror) its first run on a machine prints "[WARN]: failed to get wasm-pack version",
# which means nothing for the build. Record a check now, with the installed version as the latest, so
# it does not ask (a stamp it cannot write changes nothing).
stamp="$(command -v wasm-pack).stamp"
(printf 'created %s\nversion %s\n' "$(date -u +%Y-%m-%dT%H:%M:%S+00:00)" "$(wasm-pack --version | awk '{print $2}')" >"$stamp") 2>/dev/null || true
want=$(awk '/^name = "wasm-bindgen"$/ {getline; gsub(/[^0-9.]/, ""); print; exit}' Cargo.lock)
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ -n "$want" ] && [ "$have" != "$want" ]; then
  # Without --locked: one of its locked dependencies is not on the registry mirror.
  cargo install wasm-bindgen-cli --version "=$want" --force
fi
if ! command -v sumo >/dev/null && ! python3 -c 'import sumo' 2>/dev/null; then
  python3 -m pip install --quiet eclipse-sumo 2>/dev/null \
    || python3 -m pip install --quiet --break-system-packages eclipse-sumo \
    || echo "note: could not install eclipse-sumo (pip); the SUMO tests will be skipped"
fi
