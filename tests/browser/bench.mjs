// The page's keep-up benchmark (issue 22): in headless Chromium, on the first exported scene,
// for one worker (?workers=1) and the page's pool, plays L1-MFRBP, L1-RBP and L3-RBP at 1x,
// 2x and 4x from the busiest stretch and prints, per run, the predictions made per second,
// the share of frames whose prediction was ready when the replay reached them (and the share
// shown at all), the lag, and the machine's load average before and after. Also the pool's
// throughput against one worker's: saturated at 4x, and as capacity, a burst of frames given
// to the pool as fast as it answers (predictBurst, ?test). Writes bench.json next to the
// screenshots. Run by `bash tests/browser.sh --bench` (BENCH_SECONDS per run, default 8).

import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const URL_ = process.env.MFRBP_URL || 'http://127.0.0.1:8000/';
const SHOTS = process.env.MFRBP_SCREENSHOTS || 'target/browser-screenshots';
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SECONDS = Number(process.env.BENCH_SECONDS || 8);
const load = () => os.loadavg().map((v) => v.toFixed(2)).join(' ');

const browser = await chromium.launch({ executablePath: CHROMIUM, args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking'] });
const runs = [];
console.log(`# ${os.cpus().length} CPUs (${os.cpus()[0]?.model}), load average ${load()} at the start`);

async function openPage(query) {
  const page = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  await page.goto(new URL(`index.html${query}`, URL_).href);
  await page.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: 120_000 });
  await page.waitForFunction(() => window.mfrbpState.settled, null, { timeout: 120_000 });
  return page;
}

const bursts = [];
for (const query of ['?test&workers=1', '?test']) {
  const page = await openPage(query);
  const settled = () => page.waitForFunction(() => window.mfrbpState.settled, null, { timeout: 120_000 });
  const workers = await page.evaluate(() => window.mfrbpState.poolSize);
  // The busiest stretch long enough for the longest run (4x: 40 frames a second).
  const counts = await page.evaluate(() => window.mfrbpState.predictableCounts);
  const span = Math.min(counts.length - 1, Math.ceil(SECONDS * 40) + 20);
  let best = 0, bestSum = -1;
  for (let f = 0; f + span < counts.length; f += 10) {
    const s = counts.slice(f, f + span).reduce((a, b) => a + b, 0);
    if (s > bestSum) { bestSum = s; best = f; }
  }
  // An ego whose track lasts the stretch, for L1-MFRBP.
  await page.click('#config button[data-config="mfrbp"]');
  await page.fill('#timeline', String(best));
  await settled();
  const ego = await page.evaluate((n) => {
    const s = window.mfrbpState;
    const ids = (s.lastPredictions || []).map((p) => p.id).filter((id) => s.remainingFrames(id) >= n);
    return ids.length ? ids[0] : s.ego;
  }, span);
  if (ego !== (await page.evaluate(() => window.mfrbpState.ego))) { await page.click(`#agents tbody tr[data-id="${ego}"]`); await settled(); }
  for (const [config, level, name] of [['mfrbp', 1, 'L1-MFRBP'], ['rbp', 1, 'L1-RBP'], ['rbp', 3, 'L3-RBP']]) {
    await page.click(`#config button[data-config="${config}"]`);
    await page.selectOption('#max-level', String(level));
    for (const speed of [1, 2, 4]) {
      await page.selectOption('#speed', String(speed));
      await page.fill('#timeline', String(best));
      await settled();
      const before = load();
      const n0 = await page.evaluate((c) => window.mfrbpState.predictTimes[c].length, config);
      const t0 = Date.now();
      await page.click('#play');
      await page.waitForTimeout(SECONDS * 1000);
      const k = await page.evaluate(() => window.mfrbpState.keepup);
      const n1 = await page.evaluate((c) => window.mfrbpState.predictTimes[c].length, config);
      const dt = (Date.now() - t0) / 1000;
      await page.click('#play');
      await settled();
      const times = (await page.evaluate((c) => window.mfrbpState.predictTimes[c], config)).slice(n0, n1).map((t) => t.ms).sort((a, b) => a - b);
      const run = {
        workers, config: name, speed, seconds: Math.round(dt * 10) / 10, frames: k ? k.frames : 0,
        predictionsPerS: Math.round(((n1 - n0) / dt) * 10) / 10, medianWorkerMs: times.length ? Math.round(times[times.length >> 1]) : null,
        onTime: k ? Math.round(k.onTime * 1000) / 10 : null, shown: k ? Math.round(k.predicted * 1000) / 10 : null, lagS: k ? Math.round(k.lagS * 100) / 100 : null,
        loadBefore: before, loadAfter: load(),
      };
      runs.push(run);
      console.log(`${String(workers).padStart(2)} worker${workers > 1 ? 's' : ' '} ${name.padEnd(9)} ${speed}x: ${String(run.predictionsPerS).padStart(5)} predictions/s (median ${run.medianWorkerMs} ms in a worker), `
        + `${run.onTime} % of ${run.frames} frames predicted in time, ${run.shown} % shown, lag ${run.lagS} s; load ${before} -> ${run.loadAfter}`);
    }
  }
  // Capacity: a burst of frames given to the pool as fast as its workers answer (no replay
  // to pace it), the same frames for one worker and the pool.
  for (const [config, level, name, n] of [['mfrbp', 1, 'L1-MFRBP', 120], ['rbp', 1, 'L1-RBP', 48], ['rbp', 3, 'L3-RBP', 24]]) {
    await page.click(`#config button[data-config="${config}"]`);
    await page.selectOption('#max-level', String(level));
    await page.fill('#timeline', String(best));
    await settled();
    const frames = Array.from({ length: n }, (_, i) => best + i);
    const before = load();
    const b = await page.evaluate((fr) => window.mfrbpTest.predictBurst(fr), frames);
    const run = { workers, config: name, ...b, loadBefore: before, loadAfter: load() };
    bursts.push(run);
    console.log(`${String(workers).padStart(2)} worker${workers > 1 ? 's' : ' '} ${name.padEnd(9)} burst: ${b.frames} frames in ${(b.ms / 1000).toFixed(1)} s, ${b.perS} predictions/s (per worker ${JSON.stringify(b.byWorker)}); a frame costs ${b.workerMsPerFrame} ms in a worker, ${b.pageMsPerFrame} ms on the page's thread; load ${before} -> ${run.loadAfter}`);
  }
  await page.close();
}

// Throughput: each configuration saturated at 4x, the pool against one worker.
const summary = {};
for (const name of ['L1-MFRBP', 'L1-RBP', 'L3-RBP']) {
  const one = runs.find((r) => r.workers === 1 && r.config === name && r.speed === 4);
  const pool = runs.find((r) => r.workers > 1 && r.config === name && r.speed === 4);
  if (!one || !pool) continue;
  const perWorker = one.predictionsPerS;
  summary[name] = {
    oneWorkerPerS: perWorker, poolPerS: pool.predictionsPerS, poolWorkers: pool.workers, speedup: Math.round((pool.predictionsPerS / perWorker) * 100) / 100,
    // From the measured rate per worker, if it scales: a 4-core laptop runs 3 workers, an 8-core one 6 (the cap).
    expectPerS: { cores4: Math.round(perWorker * 3 * 10) / 10, cores8: Math.round(perWorker * 6 * 10) / 10 },
    expectShareAt: Object.fromEntries([1, 2, 4].map((s) => [`${s}x`, { cores4: Math.min(100, Math.round((perWorker * 3) / (10 * s) * 100)), cores8: Math.min(100, Math.round((perWorker * 6) / (10 * s) * 100)) }])),
  };
  console.log(`${name}: the pool (${pool.workers} workers) ${pool.predictionsPerS}/s against one worker's ${perWorker}/s: ×${summary[name].speedup}; `
    + `a 4-core laptop (3 workers) should reach about ${summary[name].expectPerS.cores4}/s, an 8-core one (6) ${summary[name].expectPerS.cores8}/s, if the rate per worker holds`);
}
// The pool's capacity against one worker's: the bursts.
for (const name of ['L1-MFRBP', 'L1-RBP', 'L3-RBP']) {
  const one = bursts.find((r) => r.workers === 1 && r.config === name);
  const pool = bursts.find((r) => r.workers > 1 && r.config === name);
  if (!one || !pool) continue;
  summary[name] = { ...summary[name], burst: { oneWorkerPerS: one.perS, poolPerS: pool.perS, poolWorkers: pool.workers, speedup: Math.round((pool.perS / one.perS) * 100) / 100 } };
  console.log(`${name} capacity (a burst of ${one.frames} frames): the pool (${pool.workers} workers) ${pool.perS}/s against one worker's ${one.perS}/s: ×${summary[name].burst.speedup}`);
}
console.log(`# load average ${load()} at the end (a shared machine: the figures are pessimistic)`);
fs.mkdirSync(SHOTS, { recursive: true });
fs.writeFileSync(path.join(SHOTS, 'bench.json'), JSON.stringify({ cpus: os.cpus().length, runs, bursts, summary }, null, 2));
await browser.close();
