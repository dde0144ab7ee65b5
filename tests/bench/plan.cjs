// Latency of a full planning-aware prediction and of a plan update (PlanSession.updatePlan) in
// WebAssembly (Node, one thread): median and p90 over RUNS runs of the scene `mfrbp bench
// predict --scene-out` wrote, at the given ranges; updates alternate the plans of `mfrbp bench plan`.
// Usage: node plan.cjs PACKAGE_DIR SCENE_JSON LABEL [RUNS] [MAX_LEVEL] [RANGES_M, comma-separated]
const fs = require("node:fs");
const path = require("node:path");

const [pkgDir, scenePath, label, runsArg, levelArg, rangesArg] = process.argv.slice(2);
if (!pkgDir || !scenePath || !label) {
  console.error("usage: node plan.cjs PACKAGE_DIR SCENE_JSON LABEL [RUNS] [MAX_LEVEL] [RANGES_M]");
  process.exit(2);
}
const { Predictor } = require(path.resolve(pkgDir));
const scene = JSON.parse(fs.readFileSync(scenePath, "utf8"));
const runs = Number(runsArg || 50);
const maxLevel = Number(levelArg || 1);
const ranges = (rangesArg || "60,200").split(",").map(Number);
const ego = Math.floor(scene.agents.length / 2);
// The same plans as `mfrbp bench plan` (BENCH_PLANS in src/bin/mfrbp/bench.rs).
// The k-th update's plan: none repeats, so no cache of an earlier plan serves it.
const plan = (k) => {
  const step = (k % 400) / 100;
  return k % 2 === 0 ? { kind: "laneChange", direction: "left", durationS: 3 + step } : { kind: "brake", accelMps2: 2 + step };
};
const predictor = new Predictor();

function percentile(sorted, p) {
  return sorted[Math.round((sorted.length - 1) * p)];
}

function timed(f) {
  f(); // warm-up
  const times = [];
  for (let i = 0; i < runs; i++) {
    const t = process.hrtime.bigint();
    f();
    times.push(Number(process.hrtime.bigint() - t) / 1e6);
  }
  times.sort((a, b) => a - b);
  return [percentile(times, 0.5), percentile(times, 0.9)];
}

for (const rangeM of ranges) {
  const options = { configuration: "planning", ego, rangeM, maxLevel, plan: { kind: "laneChange", direction: "left", durationS: 4 } };
  let n = 0;
  const [full, fullP90] = timed(() => { n = predictor.predict(scene, options).length; });
  const session = predictor.prepare(scene, options);
  let recomputed = [];
  let k = 0;
  const [update, updateP90] = timed(() => { k += 1; recomputed = session.updatePlan(plan(k)).recomputed; });
  const row = [
    `${label}: ${rangeM} m`.padEnd(34),
    String(n).padStart(6),
    full.toFixed(2).padStart(14),
    fullP90.toFixed(2).padStart(11),
    update.toFixed(2).padStart(16),
    updateP90.toFixed(2).padStart(13),
    recomputed.map((l) => l.length).join(" + ").padStart(22),
  ];
  console.log(row.join(" "));
}
