// Type-checked by tsc --noEmit against the browser entry's definitions (mfrbp.d.ts) under a
// bundler's resolution (--moduleResolution bundler: no "node" condition).
import init, { initSync, Predictor, type InitInput, type SceneInput } from "mfrbp";

await init(); // fetches mfrbp_bg.wasm beside the module (bundlers rewrite that URL)
const where: InitInput = new URL("https://example.org/mfrbp_bg.wasm");
await init({ module_or_path: where });
await init({ module_or_path: fetch("/assets/mfrbp_bg.wasm") });
initSync({ module: new Uint8Array(0) }); // synchronous, from bytes (or a WebAssembly.Module)
const scene: SceneInput = { agents: [{ id: 1, history: Array.from({ length: 16 }, (_, k) => [1.8, 4 * (k - 15)] as [number, number]) }] };
const x5s: number = new Predictor().predict(scene, { configuration: "rbp" })[0].mean[24][0];
console.log(x5s);
// @ts-expect-error: the configuration is one of "rbp" | "mfrbp" | "planning"
new Predictor().predict(scene, { configuration: "fast" });
