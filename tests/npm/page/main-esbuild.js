// esbuild's entry: esbuild leaves `new URL("mfrbp_bg.wasm", import.meta.url)` alone, so the
// page imports the wasm's URL (the file loader: --loader:.wasm=file) and gives it to init().
import wasmUrl from "mfrbp/mfrbp_bg.wasm";
import { run } from "./run.js";

run({ module_or_path: wasmUrl });
