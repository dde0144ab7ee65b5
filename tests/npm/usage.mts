// Type-checked by tsc --noEmit against the package's own definitions, as an ES module under
// Node's resolution (a .mts file under --module nodenext: the "import" entry, mfrbp.node.d.mts).
import init, { initSync, Predictor, readNgsim, type AgentPrediction, type PredictOptions, type SceneInput } from "mfrbp";

await init(); // resolves at once in Node: the wasm is loaded with the package
initSync();
const scene: SceneInput = { agents: [{ id: 1, history: Array.from({ length: 16 }, (_, k) => [1.8, 4 * (k - 15)] as [number, number]) }] };
const options: PredictOptions = { configuration: "mfrbp", ego: 1, rangeM: 60 };
const out: AgentPrediction[] = new Predictor().predict(scene, options);
const y5s: number = out[0].mean[24][1];
console.log(y5s, readNgsim(new Uint8Array(0), "empty.csv").length);
// @ts-expect-error: rangeM is a number (metres)
new Predictor().predict(scene, { configuration: "mfrbp", ego: 1, rangeM: "60" });
