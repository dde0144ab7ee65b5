// The page soak (tests/page-soak.sh serves the page and runs this): the demo page in headless
// Chromium, playing at 4x for SOAK_MINUTES (default 30), its settings changed every
// SOAK_CHANGE_S (default 20 s) in a fixed round (configuration, ego, range, maximum level,
// scene), memory sampled every SOAK_SAMPLE_S (default 30 s):
//   js heap   performance.memory.usedJSHeapSize of the page, after a GC (--enable-precise-memory-info, --expose-gc)
//   wasm      the worker's wasm memory (worker.js reports it with each answer)
//   rss, pss  the summed VmRSS of the Chromium processes (/proc, every descendant of this
//             node; shared pages count once per process) and their summed Pss (smaps_rollup:
//             shared pages split between the processes sharing them, so the sum is the total)
// written to SOAK_CSV (default target/page-soak.csv: minute, js heap MB, wasm MB, rss MB,
// pss MB, predictions done, errors so far), then a summary (start, max, end, slope per 10 min after the
// warm-up). It fails on any page error, console error, failed request or error banner, on a
// page that stops predicting, and when memory grows past the bounds below from the first
// sample after the warm-up (SOAK_WARMUP_S, default 120 s or a third of a shorter run).
// Env: MFRBP_URL (the page), CHROMIUM, SOAK_* as above.

import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';

const URL_ = process.env.MFRBP_URL || 'http://127.0.0.1:8000/';
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const MINUTES = Number(process.env.SOAK_MINUTES || 30);
const SAMPLE_S = Number(process.env.SOAK_SAMPLE_S || 30);
const CHANGE_S = Number(process.env.SOAK_CHANGE_S || 20);
const WARMUP_S = Number(process.env.SOAK_WARMUP_S || Math.min(120, (MINUTES * 60) / 3));
const CSV = process.env.SOAK_CSV || 'target/page-soak.csv';
// Growth allowed from the first sample after the warm-up to any later one (MB). The heap is
// measured after a GC, so what it keeps is what the page holds (the shown replay, its
// predictions, the last 2000 prediction times per configuration); wasm memory never shrinks, and
// a leak in it shows as steps. RSS and PSS move with Chromium's own caches: loose bounds.
const BOUND_MB = { heap: 16, wasm: 16, rss: 256, pss: 256 };

const MB = 2 ** 20;
const problems = [];
const t0 = Date.now();
const elapsed = () => (Date.now() - t0) / 1000;
const log = (...a) => console.log(`[${(elapsed() / 60).toFixed(1)} min]`, ...a);

/** Summed VmRSS and Pss (bytes) of every process below this one (the Chromium browser and its children). */
function chromiumRss() {
  const kids = new Map();
  for (const d of fs.readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    try {
      const stat = fs.readFileSync(`/proc/${d}/stat`, 'utf8');
      const ppid = Number(stat.slice(stat.lastIndexOf(')') + 2).split(' ')[1]);
      if (!kids.has(ppid)) kids.set(ppid, []);
      kids.get(ppid).push(Number(d));
    } catch { /* gone meanwhile */ }
  }
  let rss = 0, pss = 0, n = 0;
  const kB = (re, text) => { const m = re.exec(text); return m ? Number(m[1]) * 1024 : 0; };
  const walk = (pid) => {
    for (const c of kids.get(pid) || []) {
      try {
        rss += kB(/VmRSS:\s+(\d+) kB/, fs.readFileSync(`/proc/${c}/status`, 'utf8'));
        pss += kB(/^Pss:\s+(\d+) kB/m, fs.readFileSync(`/proc/${c}/smaps_rollup`, 'utf8'));
        n += 1;
      } catch { /* gone meanwhile */ }
      walk(c);
    }
  };
  walk(process.pid);
  return { rss, pss, processes: n };
}

const browser = await chromium.launch({
  executablePath: CHROMIUM,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--enable-precise-memory-info', '--js-flags=--expose-gc'],
});
const page = await browser.newPage({ viewport: { width: 1440, height: 900 } });
page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} (${r.failure()?.errorText})`));
page.on('response', (r) => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });
page.on('worker', (w) => w.on('console', (m) => { if (m.type() === 'error') problems.push(`worker console error: ${m.text()}`); }));
page.on('crash', () => problems.push('the page crashed'));

await page.goto(URL_);
await page.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: 120_000 });
const scenes = await page.$$eval('#scene option', (os) => os.map((o) => o.value).filter((v) => v.startsWith('scene:')));
log(`page ready; ${scenes.length} scenes; playing at 4x for ${MINUTES} min, a change every ${CHANGE_S} s, a sample every ${SAMPLE_S} s`);
await page.selectOption('#speed', '4');

// The round of changes: each step one setting; the scene every 10th.
const CONFIGS = ['rbp', 'mfrbp', 'planning'];
let step = 0;
async function change() {
  step += 1;
  const what = step % 10 === 0 ? 'scene' : ['config', 'ego', 'range', 'level'][step % 4];
  if (what === 'scene') {
    const key = scenes[(step / 10) % scenes.length];
    await page.selectOption('#scene', key);
    await page.waitForFunction((k) => window.mfrbpState.sceneKey === k, key, { timeout: 60_000 });
  } else if (what === 'config') {
    await page.click(`#config button[data-config="${CONFIGS[Math.floor(step / 4) % 3]}"]`);
  } else if (what === 'ego') {
    // A row of the table (the predicted agents) makes that agent the ego.
    await page.evaluate((k) => {
      const rows = [...document.querySelectorAll('#agents tbody tr[data-id]')];
      if (rows.length) rows[k % rows.length].click();
    }, step);
  } else if (what === 'range') {
    await page.fill('#range-number', String(30 + ((step * 37) % 150)));
    await page.press('#range-number', 'Enter');
  } else {
    await page.selectOption('#max-level', String(1 + (Math.floor(step / 4) % 3)));
  }
  return what;
}

async function sample() {
  const s = await page.evaluate(() => {
    if (window.gc) window.gc();
    const st = window.mfrbpState;
    return { heap: performance.memory.usedJSHeapSize, wasm: st.wasmBytes, predictions: st.predictions, banners: document.querySelectorAll('.error').length, lastError: st.lastError, restarts: st.workerRestarts };
  });
  const rss = chromiumRss();
  return { minute: elapsed() / 60, ...s, rss: rss.rss, pss: rss.pss, processes: rss.processes, errors: problems.length };
}

const rows = [];
const end = t0 + MINUTES * 60_000;
let nextSample = Date.now(), nextChange = Date.now() + CHANGE_S * 1000;
const changes = {};
await page.click('#play');
while (Date.now() < end && !problems.length) {
  const now = Date.now();
  if (now >= nextSample) {
    const r = await sample();
    rows.push(r);
    nextSample += SAMPLE_S * 1000;
    log(`js heap ${(r.heap / MB).toFixed(1)} MB · wasm ${(r.wasm / MB).toFixed(1)} MB · rss ${(r.rss / MB).toFixed(0)} MB, pss ${(r.pss / MB).toFixed(0)} MB (${r.processes} processes) · ${r.predictions} predictions`);
    if (r.banners) problems.push(`an error banner: ${JSON.stringify(r.lastError)}`);
    if (r.restarts) problems.push(`the worker was restarted ${r.restarts} times: ${await page.evaluate(() => window.mfrbpState.lastCrash)}`);
    const prev = rows[rows.length - 2];
    if (prev && r.predictions === prev.predictions) problems.push(`no prediction between minute ${prev.minute.toFixed(1)} and ${r.minute.toFixed(1)}`);
  }
  if (now >= nextChange) {
    const what = await change();
    changes[what] = (changes[what] || 0) + 1;
    nextChange += CHANGE_S * 1000;
  }
  // The end of the replay pauses it: play again (from the start) within 2 s.
  if (!(await page.evaluate(() => window.mfrbpState.playing))) await page.click('#play');
  await page.waitForTimeout(Math.max(50, Math.min(nextSample, nextChange, Date.now() + 2000) - Date.now()));
}
if (!problems.length) rows.push(await sample()); // the end
const times = await page.evaluate(() => window.mfrbpState.predictTimes);
await browser.close();

fs.mkdirSync(path.dirname(CSV), { recursive: true });
fs.writeFileSync(CSV, 'minute,js_heap_mb,wasm_mb,rss_mb,pss_mb,predictions,errors\n' + rows.map((r) => [
  r.minute.toFixed(2), (r.heap / MB).toFixed(2), (r.wasm / MB).toFixed(2), (r.rss / MB).toFixed(1), (r.pss / MB).toFixed(1), r.predictions, r.errors,
].join(',')).join('\n') + '\n');

/** Least-squares slope of v against the minute, per 10 minutes. */
function slope(rs, v) {
  const n = rs.length;
  if (n < 2) return NaN;
  const mx = rs.reduce((s, r) => s + r.minute, 0) / n, my = rs.reduce((s, r) => s + v(r), 0) / n;
  let num = 0, den = 0;
  for (const r of rs) { num += (r.minute - mx) * (v(r) - my); den += (r.minute - mx) ** 2; }
  return (num / den) * 10;
}

const last = rows[rows.length - 1];
const warm = rows.filter((r) => r.minute * 60 >= WARMUP_S);
const base = warm[0];
console.log(`\npage soak: ${last.minute.toFixed(1)} min, ${last.predictions} predictions (${Object.entries(times).map(([c, t]) => `${c} ${t.length}`).join(', ')} kept), `
  + `${Object.entries(changes).map(([k, n]) => `${n} ${k}`).join(', ')} changes, ${rows.length} samples -> ${CSV}`);
const failures = [...problems];
for (const [key, label, bound] of [['heap', 'js heap', BOUND_MB.heap], ['wasm', 'wasm memory', BOUND_MB.wasm], ['rss', 'chromium rss', BOUND_MB.rss], ['pss', 'chromium pss', BOUND_MB.pss]]) {
  const mb = (r) => r[key] / MB;
  const max = Math.max(...rows.map(mb));
  const grow = base ? Math.max(...warm.map(mb)) - mb(base) : NaN;
  console.log(`${label.padEnd(13)} start ${mb(rows[0]).toFixed(1)} MB, after warm-up ${base ? mb(base).toFixed(1) : '-'} MB, max ${max.toFixed(1)} MB, end ${mb(last).toFixed(1)} MB, `
    + `slope ${slope(warm, mb).toFixed(2)} MB per 10 min after warm-up (bound: +${bound} MB after warm-up, grew ${grow.toFixed(1)} MB)`);
  if (grow > bound) failures.push(`${label} grew ${grow.toFixed(1)} MB after the warm-up (bound ${bound} MB)`);
}
if (!base) failures.push(`no sample after the ${WARMUP_S} s warm-up: run longer (SOAK_MINUTES)`);
if (failures.length) {
  console.log(`FAILED:\n  ${failures.join('\n  ')}`);
  process.exit(1);
}
console.log('page soak passed: no page or console errors, memory within its bounds');
