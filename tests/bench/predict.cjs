// Latency of one Predictor.predict in WebAssembly (Node, one thread): median and p90 over
// RUNS runs of the scene `mfrbp bench predict --scene-out` wrote, under L1-RBP and L1-MFRBP.
// Usage: node predict.cjs PACKAGE_DIR SCENE_JSON LABEL [RUNS] [RANGE_M]
const fs = require("node:fs");
const path = require("node:path");

const [pkgDir, scenePath, label, runsArg, rangeArg] = process.argv.slice(2);
if (!pkgDir || !scenePath || !label) {
  console.error("usage: node predict.cjs PACKAGE_DIR SCENE_JSON LABEL [RUNS] [RANGE_M]");
  process.exit(2);
}
const { Predictor } = require(path.resolve(pkgDir));
const scene = JSON.parse(fs.readFileSync(scenePath, "utf8"));
const runs = Number(runsArg || 50);
const rangeM = Number(rangeArg || 60);
const ego = Math.floor(scene.agents.length / 2);
const predictor = new Predictor();

function percentile(sorted, p) {
  return sorted[Math.round((sorted.length - 1) * p)];
}

for (const [name, options] of [
  ["L1-RBP", { configuration: "rbp" }],
  [`L1-MFRBP ${rangeM} m`, { configuration: "mfrbp", ego, rangeM }],
]) {
  let out = predictor.predict(scene, options); // warm-up
  const times = [];
  for (let i = 0; i < runs; i++) {
    const t = process.hrtime.bigint();
    out = predictor.predict(scene, options);
    times.push(Number(process.hrtime.bigint() - t) / 1e6);
  }
  times.sort((a, b) => a - b);
  const row = [`${label}: ${name}`.padEnd(40), percentile(times, 0.5).toFixed(1).padStart(10), percentile(times, 0.9).toFixed(1).padStart(10), String(out.length).padStart(8)];
  console.log(row.join(" "));
}
