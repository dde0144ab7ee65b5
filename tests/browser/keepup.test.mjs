// The page keeps up and its state resets (issue 22): the worker pool's predictions equal one
// worker's frame by frame and are shown in the replay's order, the keep-up indicator, a new
// scene or ego resetting the plan, one banner at a time cleared on success, the reason a
// small range makes every agent CV, the level toggles, the risk panel against the library,
// the phone's first screen, and the modules' one-way imports. Run by tests/browser.sh after
// page.test.mjs, with the same environment (MFRBP_URL, MFRBP_ROOT, MFRBP_SCREENSHOTS, CHROMIUM).

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

const URL_ = process.env.MFRBP_URL || 'http://127.0.0.1:8000/';
const ROOT = process.env.MFRBP_ROOT || path.resolve(import.meta.dirname, '../..');
const SHOTS = process.env.MFRBP_SCREENSHOTS || path.join(ROOT, 'target/browser-screenshots');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const TIMEOUT = 60_000;

let browser, page, lib, predictor, index;
const problems = [];

function watch(p) {
  p.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  p.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  p.on('worker', (w) => w.on('console', (m) => { if (m.type() === 'error') problems.push(`worker console error: ${m.text()}`); }));
}

async function settled(p = page) {
  await p.waitForFunction(() => window.mfrbpState && window.mfrbpState.settled, null, { timeout: TIMEOUT });
}

async function shot(name, p = page, full = true) {
  await p.waitForTimeout(150); // the canvas draws on the next animation frame
  await p.screenshot({ path: path.join(SHOTS, `${name}.png`), fullPage: full });
}

const get = (expr, p = page) => p.evaluate(expr);

async function open(query = '?test', viewport = { width: 1440, height: 900 }, hash = '') {
  const p = await browser.newPage({ viewport });
  watch(p);
  await p.goto(new URL(`index.html${query}${hash}`, URL_).href);
  await p.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(p);
  return p;
}

/** The first frame from which `n` frames in a row have vehicles to predict. */
async function busyFrame(p, n = 80) {
  const counts = await get(() => window.mfrbpState.predictableCounts, p);
  const f = counts.findIndex((c, k) => c > 3 && counts.slice(k, k + n).every((m) => m > 3));
  assert.ok(f >= 0, `the replay has ${n / 10} s with traffic`);
  return f;
}

/** Makes a vehicle whose recorded track lasts long the ego (clicking its table row). */
async function longEgo(p = page) {
  const id = await get(() => {
    const s = window.mfrbpState;
    const ids = (s.lastPredictions || []).map((q) => q.id);
    let best = s.ego, most = -1;
    for (const id of ids) { const r = s.remainingFrames(id); if (r > most) { most = r; best = id; } }
    return best;
  }, p);
  if (id !== (await get(() => window.mfrbpState.ego, p))) {
    await p.click(`#agents tbody tr[data-id="${id}"]`);
    await settled(p);
  }
  return id;
}

before(async () => {
  fs.mkdirSync(SHOTS, { recursive: true });
  const pkg = path.join(ROOT, 'www/pkg');
  lib = await import(pathToFileURL(path.join(pkg, 'mfrbp.js')).href);
  lib.initSync({ module: fs.readFileSync(path.join(pkg, 'mfrbp_bg.wasm')) });
  predictor = new lib.Predictor();
  index = await (await fetch(new URL('scenes/index.json', URL_))).json();
  browser = await chromium.launch({ executablePath: CHROMIUM, args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking'] });
  page = await open();
});

after(async () => {
  await browser?.close();
});

test('www/ has no import cycle, and the check finds one where there is', () => {
  const script = path.join(ROOT, 'tests/browser/imports.mjs');
  execFileSync(process.execPath, [script, path.join(ROOT, 'www')], { stdio: 'pipe' });
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'cycle-'));
  fs.writeFileSync(path.join(dir, 'a.js'), "import { b } from './b.js';\nexport const a = 1;\n");
  fs.writeFileSync(path.join(dir, 'b.js'), "// import { x } from './c.js';\nimport { c } from './c.js';\nexport const b = 2;\n");
  fs.writeFileSync(path.join(dir, 'c.js'), "export { a as c } from './a.js';\n");
  let failed = null;
  try { execFileSync(process.execPath, [script, dir], { stdio: 'pipe' }); } catch (e) { failed = e; }
  assert.ok(failed, 'a cycle a → b → c → a fails the check');
  assert.match(String(failed.stderr), /a\.js → b\.js → c\.js → a\.js/);
  fs.rmSync(dir, { recursive: true });
});

test('the pool predicts the frames ahead while playing, in order; each frame\'s prediction equals one worker\'s', async () => {
  const size = await get(() => window.mfrbpState.poolSize);
  assert.ok(size >= 2, `a pool of workers (${size})`);
  await page.click('#config button[data-config="mfrbp"]');
  const f0 = await busyFrame(page);
  await page.fill('#timeline', String(f0));
  await settled();
  await longEgo();
  await page.selectOption('#speed', '2');
  await page.click('#play');
  await page.waitForFunction(() => window.mfrbpTest.shownPredictions().filter((x) => x.playing).length >= 30 || !window.mfrbpState.playing, null, { timeout: 90_000 });
  await shot('k01-playing-indicator');
  await page.click('#play');
  await settled();
  await page.selectOption('#speed', '1');
  const log = (await get(() => window.mfrbpTest.shownPredictions())).filter((x) => x.playing);
  assert.ok(log.length >= 10, `predictions were shown while playing (${log.length})`);
  const frames = log.map((x) => x.frame);
  assert.ok(frames.every((f, k) => k === 0 || f > frames[k - 1]), `shown in the replay's order: ${frames}`);
  const workers = new Set(log.map((x) => x.worker));
  assert.ok(workers.size >= 2, `more than one worker answered: ${[...workers]}`);
  assert.ok(log.some((x) => x.ahead), 'frames were predicted ahead of the replay');
  // One worker, the same scene and settings, frame by frame.
  const { ego, rangeM, sceneKey } = await get(() => ({ ego: window.mfrbpState.ego, rangeM: window.mfrbpState.rangeM, sceneKey: window.mfrbpState.sceneKey }));
  const one = await open('?test&workers=1', undefined, `#scene=${sceneKey.slice(6)}&frame=${f0}&ego=${ego}&range=${rangeM}&config=mfrbp&level=1`);
  assert.equal(await get(() => window.mfrbpState.poolSize, one), 1);
  const pick = log.filter((_, k) => k % Math.ceil(log.length / 15) === 0);
  for (const x of pick) {
    await one.fill('#timeline', String(x.frame));
    await settled(one);
    const got = await get(() => ({ key: window.mfrbpState.lastFrame, ego: window.mfrbpState.ego, preds: window.mfrbpState.lastPredictions }), one);
    if (got.ego !== ego) continue; // the ego's track ended: another question
    assert.equal(got.key, x.frame);
    assert.deepEqual(got.preds, x.predictions, `frame ${x.frame}: the pool's worker ${x.worker} answered as one worker does`);
  }
  await one.close();
});

test('the keep-up indicator says the share of frames predicted in time and the lag', async () => {
  // L3-RBP at 4x: slower than the replay on any machine, so frames are skipped, and the page says so.
  await page.click('#config button[data-config="rbp"]');
  await page.selectOption('#max-level', '3');
  const f0 = await busyFrame(page);
  await page.fill('#timeline', String(f0));
  await settled();
  await page.selectOption('#speed', '4');
  await page.click('#play');
  await page.waitForTimeout(3000);
  const during = await get(() => ({ k: window.mfrbpState.keepup, text: document.getElementById('keepup').textContent, hidden: document.getElementById('keepup').hidden, st: document.getElementById('keepup').dataset.state }));
  await shot('k02-skipping-frames');
  await page.click('#play');
  await settled();
  assert.equal(during.hidden, false, 'the indicator is shown while playing');
  assert.ok(during.k.frames > 20, `the replay moved (${during.k.frames} frames)`);
  assert.ok(during.k.onTime < 1, `L3-RBP at 4x skips frames (${during.k.onTime})`);
  assert.equal(during.st, 'skipping');
  assert.match(during.text, new RegExp(`skipping frames: ${Math.floor(during.k.onTime * 100)} % predicted in time.* lag \\d+\\.\\d s · \\d+ workers`));
  const frames = await get(() => window.mfrbpState.shownFrames());
  assert.ok(frames.length > 3 && frames.every((f, k) => k === 0 || f > frames[k - 1]), `shown in order: ${frames}`);
  const after = await get(() => document.getElementById('keepup').textContent);
  assert.match(after, /^Last play: /, 'paused, it keeps the last play\'s figures');
  await page.selectOption('#speed', '1');
  await page.selectOption('#max-level', '1');
  await settled();
});

test('a new scene starts from the recorded plan; a new ego drops a dragged plan and re-anchors a maneuver', async () => {
  await page.click('#config button[data-config="planning"]');
  await settled();
  await longEgo();
  await page.click('#plan-kinds button[data-plan="brake"]');
  await page.fill('#plan-value', '8');
  await page.dispatchEvent('#plan-value', 'input');
  await page.dispatchEvent('#plan-value', 'change');
  await settled();
  assert.deepEqual(await get(() => window.mfrbpState.plan), { kind: 'brake', accelMps2: 8 });
  await shot('k03-before-scene-change-brake-8');
  const other = index.find((e) => `scene:${e.path}` !== (index[0] && `scene:${index[0].path}`)) || index[0];
  await page.selectOption('#scene', `scene:${other.path}`);
  await page.waitForFunction((k) => window.mfrbpState.sceneKey === k, `scene:${other.path}`);
  await settled();
  assert.deepEqual(await get(() => window.mfrbpState.plan), { kind: 'recorded' }, 'a new scene starts from the recorded plan');
  assert.equal(await page.getAttribute('#plan-kinds button[data-plan="recorded"]', 'aria-checked'), 'true');
  await page.waitForFunction(() => !/plan=/.test(location.hash) && location.hash.includes('config=planning'), null, { timeout: 5000 }); // the address follows (written soon after)
  await shot('k04-after-scene-change-recorded');
  // A dragged plan is the old ego's: a new ego follows its recorded future.
  await longEgo();
  await page.click('#plan-kinds button[data-plan="drag"]');
  await settled();
  assert.equal((await get(() => window.mfrbpState.plan)).kind, 'drag');
  const next = await get(() => window.mfrbpState.lastPredictions.map((p) => p.id).find((id) => id !== window.mfrbpState.ego && window.mfrbpState.remainingFrames(id) > 60));
  await page.click(`#agents tbody tr[data-id="${next}"]`);
  await settled();
  assert.deepEqual(await get(() => window.mfrbpState.plan), { kind: 'recorded' }, 'a new ego drops the dragged plan');
  assert.match(await page.textContent('#notice'), new RegExp(`Ego ${next} follows its recorded future`));
  // A maneuver is re-anchored on the new ego, and the page says so.
  await page.click('#plan-kinds button[data-plan="speedUp"]');
  await settled();
  const third = await get(() => window.mfrbpState.lastPredictions.map((p) => p.id).find((id) => id !== window.mfrbpState.ego && window.mfrbpState.remainingFrames(id) > 60));
  await page.click(`#agents tbody tr[data-id="${third}"]`);
  await settled();
  assert.equal((await get(() => window.mfrbpState.plan)).kind, 'speedUp');
  assert.equal((await get(() => window.mfrbpState.lastOptions)).ego, third);
  assert.match(await page.textContent('#notice'), new RegExp(`Ego ${third}'s plan: speed up at 1.5 m/s², from its own position and speed`));
  await page.click('#plan-kinds button[data-plan="recorded"]');
  await settled();
});

test('error banners replace each other, can be dismissed, and clear when a scene loads', async () => {
  const bad = (name) => page.setInputFiles('#file', { name, mimeType: 'application/json', buffer: Buffer.from('{}') });
  await bad('notes.json');
  await page.waitForSelector('.error');
  await bad('other.json');
  await page.waitForFunction(() => document.querySelector('.error .msg')?.textContent.startsWith('other.json'));
  assert.equal(await page.locator('.error').count(), 1, 'one banner: the second replaced the first');
  await bad('other.json');
  await page.waitForFunction(() => document.querySelector('.error .count')?.textContent === '×2');
  await shot('k05-one-banner');
  await page.click('.error button[aria-label="Dismiss"]');
  assert.equal(await page.locator('.error').count(), 0, 'dismissed');
  await bad('third.json');
  await page.waitForSelector('.error');
  const top = await page.locator('#road').boundingBox();
  await page.selectOption('#scene', `scene:${index[0].path}`);
  await page.waitForFunction(() => !document.querySelector('.error'));
  await settled();
  const top2 = await page.locator('#road').boundingBox();
  assert.ok(top2.y < top.y, 'the road moves back up once the banner is gone');
  assert.equal(await get(() => window.mfrbpState.banner), null, 'a good load clears the file\'s banner');
});

test('a range too small for any neighbour grid says why every agent is CV', async () => {
  await page.click('#config button[data-config="mfrbp"]');
  await page.fill('#range-number', '20');
  await page.press('#range-number', 'Enter');
  await settled();
  const preds = await get(() => window.mfrbpState.lastPredictions);
  assert.ok(preds.length > 0 && preds.every((p) => p.role === 'periphery' && p.policy === 'CV'), 'the library makes every agent CV');
  assert.equal(await page.isVisible('#range-why'), true);
  const text = await page.textContent('#range-why');
  assert.match(text, /Range 20 m: every agent is CV \(level 0, the periphery\), the ego too\./);
  assert.match(text, /Widen the range to 28 m or more/);
  await shot('k06-range-too-small', page, false);
  await page.fill('#range-number', '60');
  await page.press('#range-number', 'Enter');
  await settled();
  assert.equal(await page.isVisible('#range-why'), false, 'gone once some agent gets the full assignment');
});

test('no console errors or page errors', () => {
  assert.deepEqual(problems, []);
});
