// The machine's ceiling for the page's worker pool (www/README.md): the same WebAssembly
// prediction loop in 1 and in N threads (Node worker_threads, each its own Predictor, as each
// page worker has), no browser, no page thread, no messages but the start and the count.
// Prints predictions a second per thread count and the ratio to one thread, per round
// (rounds alternate 1 and N threads, so a drift of the machine's load shows in both). With
// ANSWERS 1 each prediction is also posted to the main thread, as a page worker posts it
// (a structured clone each way), so the answers' cost shows against 0.
// Usage: node threads.cjs PACKAGE_DIR SCENE_JSON [SECONDS] [THREADS] [ROUNDS] [ANSWERS]
const path = require("node:path");
const fs = require("node:fs");
const os = require("node:os");
const { Worker, isMainThread, parentPort, workerData } = require("node:worker_threads");

const CONFIGURATIONS = (agents) => [
  ["L1-MFRBP 60 m", { configuration: "mfrbp", ego: Math.floor(agents / 2), rangeM: 60 }],
  ["L1-RBP", { configuration: "rbp" }],
];

if (!isMainThread) {
  // One pool member: load, warm up, say ready; on "go", predict for the given time, report.
  const { pkgDir, scene, options, answers } = workerData;
  const { Predictor } = require(pkgDir);
  const predictor = new Predictor();
  predictor.predict(scene, options);
  parentPort.on("message", (seconds) => {
    const end = process.hrtime.bigint() + BigInt(Math.round(seconds * 1e9));
    let count = 0;
    while (process.hrtime.bigint() < end) {
      const prediction = predictor.predict(scene, options);
      if (answers) parentPort.postMessage({ prediction });
      count++;
    }
    parentPort.postMessage(count);
  });
  parentPort.postMessage("ready");
  return;
}

const [pkgArg, scenePath, secondsArg, threadsArg, roundsArg, answersArg] = process.argv.slice(2);
if (!pkgArg || !scenePath) {
  console.error("usage: node threads.cjs PACKAGE_DIR SCENE_JSON [SECONDS] [THREADS] [ROUNDS] [ANSWERS]");
  process.exit(2);
}
const pkgDir = path.resolve(pkgArg);
const scene = JSON.parse(fs.readFileSync(scenePath, "utf8"));
const seconds = Number(secondsArg || 8);
const threads = Number(threadsArg || os.availableParallelism());
const rounds = Number(roundsArg || 3);
const answers = answersArg === "1";

// Predictions a second of `n` threads predicting together for `seconds`.
async function rate(n, options) {
  const workers = Array.from({ length: n }, () => new Worker(__filename, { workerData: { pkgDir, scene, options, answers } }));
  // The next message that is not an answer (answers are read, as a page reads them, and dropped).
  const next = (w) =>
    new Promise((resolve, reject) => {
      const on = (m) => {
        if (m && m.prediction) return;
        w.off("message", on);
        resolve(m);
      };
      w.on("message", on);
      w.once("error", reject);
    });
  await Promise.all(workers.map(next)); // every one loaded and warm
  const counts = await Promise.all(workers.map((w) => (w.postMessage(seconds), next(w))));
  await Promise.all(workers.map((w) => w.terminate()));
  return counts.reduce((a, b) => a + b, 0) / seconds;
}

(async () => {
  console.log(`Node ${process.version}, ${os.availableParallelism()} cores, ${seconds} s per measurement, 1 against ${threads} threads, ${rounds} rounds, answers ${answers ? "posted to the main thread" : "kept in the thread"}`);
  console.log(`${"configuration".padEnd(16)} ${"round".padStart(5)} ${"1 thread /s".padStart(12)} ${`${threads} threads /s`.padStart(13)} ${"x".padStart(6)} ${"load".padStart(6)}`);
  for (const [name, options] of CONFIGURATIONS(scene.agents.length)) {
    const ratios = [];
    for (let r = 1; r <= rounds; r++) {
      const one = await rate(1, options);
      const many = await rate(threads, options);
      ratios.push(many / one);
      const load = os.loadavg()[0].toFixed(2);
      console.log(`${name.padEnd(16)} ${String(r).padStart(5)} ${one.toFixed(1).padStart(12)} ${many.toFixed(1).padStart(13)} ${(many / one).toFixed(2).padStart(6)} ${load.padStart(6)}`);
    }
    ratios.sort((a, b) => a - b);
    console.log(`${name.padEnd(16)} median x ${ratios[Math.floor(ratios.length / 2)].toFixed(2)}`);
  }
})().catch((e) => {
  console.error(e);
  process.exit(1);
});
