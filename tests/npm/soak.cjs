// Soak: consecutive predictions through the npm package across every configuration (rbp,
// mfrbp, planning; max level 1 and 2; with and without all modes; 1 to 16 agents; 5 Hz and
// 10 Hz histories), scenes moving down the road as the page plays them. Samples wasm memory
// and the JS heap (after a GC when node runs with --expose-gc) SAMPLES times; `soak(n)`
// returns the curve, and `node --expose-gc soak.cjs [N]` (default 100000) prints it and
// checks it: after the first pass over every configuration, wasm memory must not grow at
// all, and the JS heap by at most HEAP_BOUND.
const { mfrbp, wasmBytes, MB } = require("./wasm-memory.cjs");

const HEAP_BOUND = 16 * MB;
const SAMPLES = 20;

const CONFIGS = [];
for (const configuration of ["rbp", "mfrbp", "planning"])
  for (const maxLevel of [1, 2])
    for (const allModes of [false, true])
      for (const agents of [1, 3, 8, 16])
        for (const hz of [5, 10]) CONFIGS.push({ configuration, maxLevel, allModes, agents, hz });

/** Scene `k` of a configuration: vehicles on 4 lanes moving at 12 to 30 m/s, `k` frames on. */
function scene(c, k) {
  const n = c.hz === 10 ? 31 : 16;
  const dt = 1 / c.hz;
  const agents = [];
  for (let i = 0; i < c.agents; i++) {
    const lane = (i % 4) + 1;
    const v = 12 + ((i * 7) % 19);
    const y = 12 * Math.floor(i / 4) + 3 * Math.sin(i) + 0.1 * k * v;
    const drift = 0.02 * Math.sin(i + k / 10);
    agents.push({ id: 10 + i, history: Array.from({ length: n }, (_, j) => [3.66 * lane - 1.83 + drift * (j - n + 1), y + v * dt * (j - n + 1)]), lane, length: 4.5, width: 1.8 });
  }
  return { agents };
}

function options(c, s) {
  const o = { configuration: c.configuration, maxLevel: c.maxLevel, allModes: c.allModes };
  if (c.configuration === "rbp") return o;
  const ego = s.agents[Math.floor(s.agents.length / 2)];
  const [x, y] = ego.history[ego.history.length - 1];
  return { ...o, ego: ego.id, rangeM: 60, ...(c.configuration === "planning" ? { plan: Array.from({ length: 10 }, (_, j) => [x, y + 4 * (j + 1)]) } : {}) };
}

function heap() {
  if (global.gc) global.gc();
  return process.memoryUsage().heapUsed;
}

/** `n` predictions, cycling through CONFIGS; the samples of wasm memory and JS heap
 * (each also handed to `onSample` as it is taken). */
function soak(n, onSample = () => {}) {
  const p = new mfrbp.Predictor();
  const every = Math.max(1, Math.floor(n / SAMPLES));
  const samples = [];
  const start = Date.now();
  let agentsOut = 0;
  for (let i = 0; i < n; i++) {
    const c = CONFIGS[i % CONFIGS.length];
    const s = scene(c, Math.floor(i / CONFIGS.length));
    const out = p.predict(s, options(c, s));
    if (out.length === 0 || out.some((a) => a.mean.length !== 25 || !a.mean.every(([x, y]) => Number.isFinite(x) && Number.isFinite(y))))
      throw new Error(`prediction ${i} (${JSON.stringify(c)}): a bad output`);
    agentsOut += out.length;
    // The first sample once every configuration has run once.
    if (i + 1 === CONFIGS.length || (i + 1) % every === 0 || i + 1 === n) {
      samples.push({ predictions: i + 1, seconds: (Date.now() - start) / 1000, wasm: wasmBytes(), heap: heap() });
      onSample(samples[samples.length - 1]);
    }
  }
  p.free();
  return { samples, agentsOut, configurations: CONFIGS.length };
}

/** The curve as text, and what is wrong with it (empty when nothing is). */
function report({ samples, agentsOut, configurations }) {
  const lines = [`predictions  seconds  wasm MB  JS heap MB   (${configurations} configurations, ${agentsOut} agents predicted)`];
  for (const s of samples) lines.push(`${String(s.predictions).padStart(11)}  ${s.seconds.toFixed(1).padStart(7)}  ${(s.wasm / MB).toFixed(1).padStart(7)}  ${(s.heap / MB).toFixed(1).padStart(10)}`);
  // From the sample taken once every configuration has run.
  const first = samples.find((s) => s.predictions === configurations);
  const later = samples.filter((s) => s.predictions >= configurations);
  const wasmGrowth = Math.max(...later.map((s) => s.wasm)) - first.wasm;
  const heapGrowth = Math.max(...later.map((s) => s.heap)) - first.heap;
  lines.push(`after the first pass (${first.predictions} predictions): wasm memory grew ${(wasmGrowth / MB).toFixed(2)} MB (bound 0), JS heap ${(heapGrowth / MB).toFixed(2)} MB (bound ${HEAP_BOUND / MB} MB${global.gc ? "" : ", no --expose-gc: heap figures include garbage"})`);
  const problems = [];
  if (wasmGrowth > 0) problems.push(`wasm memory grew by ${wasmGrowth} bytes`);
  if (global.gc && heapGrowth > HEAP_BOUND) problems.push(`the JS heap grew by ${(heapGrowth / MB).toFixed(1)} MB`);
  return { text: lines.join("\n"), problems };
}

module.exports = { soak, report, CONFIGS };

if (require.main === module) {
  const n = Number(process.argv[2] || 100000);
  const { text, problems } = report(soak(n, (s) => console.error(`... ${s.predictions} predictions, ${s.seconds.toFixed(0)} s, wasm ${(s.wasm / MB).toFixed(1)} MB, JS heap ${(s.heap / MB).toFixed(1)} MB`)));
  console.log(text);
  if (problems.length) {
    console.error(`soak failed: ${problems.join("; ")}`);
    process.exit(1);
  }
  console.log(`soak of ${n} predictions passed`);
}
