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

test('a burst of frames (the benchmark\'s capacity run) is spread over every worker, each frame predicted once', async () => {
  const size = await get(() => window.mfrbpState.poolSize);
  await page.click('#config button[data-config="rbp"]'); // every agent: no ego whose track could end
  await page.selectOption('#max-level', '1');
  const f0 = await busyFrame(page, 20);
  await page.fill('#timeline', String(f0));
  await settled();
  const frames = Array.from({ length: 12 }, (_, i) => f0 + i);
  const b = await page.evaluate((fr) => window.mfrbpTest.predictBurst(fr), frames);
  assert.equal(b.frames, 12, JSON.stringify(b));
  const counts = Object.values(b.byWorker);
  assert.equal(counts.reduce((x, y) => x + y, 0), 12, `every frame answered once: ${JSON.stringify(b.byWorker)}`);
  assert.equal(counts.length, size, `every one of the ${size} workers took frames: ${JSON.stringify(b.byWorker)}`);
  assert.ok(b.perS > 0 && b.ms > 0);
  assert.ok(b.workerMsPerFrame > 0 && b.pageMsPerFrame > 0, `a frame's cost in a worker and on the page's thread: ${b.workerMsPerFrame}, ${b.pageMsPerFrame} ms`);
  // The page goes on as before: the shown frame's prediction.
  await page.fill('#timeline', String(f0 + 1));
  await settled();
  assert.equal(await get(() => window.mfrbpState.lastFrame), f0 + 1);
});

test('play waits for its first frames: the replay starts with their predictions ready', async () => {
  await page.click('#config button[data-config="mfrbp"]');
  await page.selectOption('#max-level', '1');
  const f0 = await busyFrame(page, 40);
  await page.fill('#timeline', String(f0 + 5));
  await settled();
  await longEgo();
  await page.selectOption('#speed', '1');
  await page.click('#play');
  await page.waitForFunction(() => window.mfrbpState.playedFrames().length >= 8 || !window.mfrbpState.playing, null, { timeout: 30_000 });
  await page.click('#play');
  await settled();
  const played = await get(() => window.mfrbpState.playedFrames());
  assert.ok(played.length >= 8, `the replay moved (${played.length} frames)`);
  const first = played.slice(0, 3);
  assert.ok(first.every((p) => p.ready), `the first frames played had their predictions: ${JSON.stringify(first)}`);
  assert.equal(await get(() => window.mfrbpState.buffering), false, 'paused: no longer waiting');
});

test('playing on past the ego\'s track end: the frames after the page switches the ego were predicted ahead', async () => {
  await page.click('#config button[data-config="mfrbp"]');
  await page.selectOption('#max-level', '1');
  const f0 = await busyFrame(page, 80);
  // An ego whose recorded track ends within 1-4 s, at one of the frames from f0 on.
  let id = null;
  for (let f = f0 + 5; id === null && f < f0 + 400; f += 25) {
    await page.fill('#timeline', String(f));
    await settled();
    id = await get(() => {
      const s = window.mfrbpState;
      const ids = ((s.lastScene || {}).agents || []).map((a) => a.id).filter((i) => s.remainingFrames(i) >= 10 && s.remainingFrames(i) <= 40 && document.querySelector(`#agents tbody tr[data-id="${i}"]`));
      return ids.length ? ids[0] : null;
    });
  }
  assert.ok(id !== null, 'a vehicle whose track ends within 4 s');
  await page.click(`#agents tbody tr[data-id="${id}"]`);
  await settled();
  const before = await get(() => window.mfrbpState.lastEgoSwitch);
  await page.selectOption('#speed', '1');
  await page.click('#play');
  await page.waitForFunction((b) => { const s = window.mfrbpState; const e = s.lastEgoSwitch; return (e && JSON.stringify(e) !== b && s.frame >= e.frame + 8) || !s.playing; }, JSON.stringify(before), { timeout: 30_000 });
  await page.click('#play');
  await settled();
  const sw = await get(() => window.mfrbpState.lastEgoSwitch);
  assert.equal(sw.from, id, `the page switched the ego from ${id}: ${JSON.stringify(sw)}`);
  const after = (await get(() => window.mfrbpState.playedFrames())).filter((p) => p.frame >= sw.frame && p.frame < sw.frame + 8);
  assert.ok(after.length >= 5, `frames played after the switch: ${JSON.stringify(after)}`);
  assert.ok(after.every((p) => p.ready), `each had its prediction (for ego ${sw.to}) when the replay reached it: ${JSON.stringify(after)}`);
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
  const during = await get(() => { const e = document.getElementById('keepup'); return { k: { frames: window.mfrbpState.keepup.frames, onTime: Number(e.dataset.onTime) }, text: e.textContent, hidden: e.hidden, st: e.dataset.state }; }); // the figures the indicator shows (it is redrawn 4 times a second)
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
  assert.match(text, /Range 20 m: every agent is CV \(the periphery\), the ego too\./);
  assert.match(text, /Widen the range to 28 m or more/);
  await shot('k06-range-too-small', page, false);
  await page.fill('#range-number', '60');
  await page.press('#range-number', 'Enter');
  await settled();
  assert.equal(await page.isVisible('#range-why'), false, 'gone once some agent gets the full assignment');
});

test('levels: a toggle per level, each level\'s 5 s point marked, tags clear of each other, of the vehicles and of the scale bar', async () => {
  await page.click('#config button[data-config="rbp"]');
  await page.selectOption('#max-level', '3');
  await settled();
  await page.mouse.move(5, 5);
  const toggles = await page.$$eval('#level-toggles input[data-level]', (xs) => xs.map((x) => Number(x.dataset.level)));
  assert.deepEqual(toggles, [0, 1, 2], 'one toggle per level below the top');
  await page.waitForTimeout(200);
  const drawn = await get(() => window.mfrbpState.drawn());
  const ego = await get(() => window.mfrbpState.ego);
  const levelsOf = (d) => [...new Set(d.levelPaths.filter((p) => p.id === ego).map((p) => p.level))].sort();
  assert.deepEqual(levelsOf(drawn), [0, 1, 2], 'levels 0 to 2 are drawn under the top one');
  await shot('k07-levels-all', page, false);
  // Tags: inside the road view, apart, clear of the scale bar and (where there is room) the vehicles.
  const road = await page.locator('#road').boundingBox();
  const tags = drawn.levelTags;
  assert.ok(tags.length >= 2, `level tags drawn (${tags.length})`);
  for (const [k, a] of tags.entries()) {
    assert.ok(a.x >= road.x && a.y >= road.y && a.x + a.w <= road.x + road.width && a.y + a.h <= road.y + road.height, `${a.text} inside the canvas`);
    for (const b of tags.slice(k + 1)) assert.ok(a.x + a.w <= b.x || b.x + b.w <= a.x || a.y + a.h <= b.y || b.y + b.h <= a.y, `${a.text} and ${b.text} apart`);
  }
  const scale = { x: road.x + road.width - 150, y: road.y + road.height - 40 };
  assert.ok(tags.every((a) => a.y + a.h <= scale.y || a.x + a.w <= scale.x), 'no tag under the scale bar');
  // Level 1 off: its path goes, the others stay.
  await page.uncheck('#level-toggles input[data-level="1"]');
  await page.waitForTimeout(200);
  assert.deepEqual(levelsOf(await get(() => window.mfrbpState.drawn())), [0, 2], 'level 1 hidden');
  await shot('k08-levels-1-off', page, false);
  await page.check('#level-toggles input[data-level="1"]');
  // The vehicle card charts each level's shift, magnified (at least 10 cm full scale).
  assert.equal(await page.locator('#focus-body svg.shift-chart').count(), 1, 'the shift chart');
  const rects = await page.$$eval('#focus-body svg.shift-chart rect', (rs) => rs.length);
  assert.equal(rects, 3, 'one bar per level 1 to 3');
  await page.selectOption('#max-level', '1');
  await settled();
});

test('modes: all six drawn with their names and probabilities', async () => {
  await page.click('#config button[data-config="rbp"]');
  await page.check('#show-modes');
  await settled();
  await page.mouse.move(5, 5);
  await page.waitForTimeout(200);
  const p = await get(() => window.mfrbpState.lastPredictions.find((q) => q.id === window.mfrbpState.ego));
  const labels = await get(() => window.mfrbpState.modeLabels());
  if (p.modes) {
    assert.equal(labels.length, 6, `six mode labels: ${labels.map((l) => l.text)}`);
    for (const md of p.modes) {
      const pct = md.probability < 0.005 ? '<1%' : `${(md.probability * 100).toFixed(0)}%`;
      const name = `${['keep', 'left', 'right'][md.lat]}${md.lon ? ' · brake' : ''} ${pct}`;
      assert.ok(labels.some((l) => l.text === name), `the label "${name}"`);
    }
  }
  await shot('k09-modes', page, false);
  await page.uncheck('#show-modes');
  await settled();
});

test('readable scene names, the first-visit line and a grouped legend with the measured coverage', async () => {
  const options = await page.$$eval('#scene option', (os) => os.map((o) => ({ text: o.textContent, title: o.title })));
  for (const [k, e] of index.entries()) {
    const o = options[k];
    assert.match(o.text, new RegExp(`^${e.location.toUpperCase()} · `), `${o.text}: the location first`);
    assert.match(o.text, new RegExp(`${Math.round(e.meanVehicles)} vehicles`));
    if (e.simulated) assert.match(o.text, /simulated/);
    else if (/\d{4}-\d{4}/.test(e.name)) assert.match(o.text, /\d{1,2}:\d{2}–\d{1,2}:\d{2}/, `${o.text}: the period`);
    assert.ok(o.title.startsWith(e.name), 'the file name on hover');
  }
  const fresh = await open();
  assert.match(await fresh.textContent('#hint'), /Click a vehicle to make it the ego; edit its plan under Planning-aware\./);
  await fresh.click('#hint button');
  assert.equal(await fresh.isVisible('#hint'), false);
  await fresh.reload();
  await fresh.waitForFunction(() => document.documentElement.dataset.ready === 'true');
  assert.equal(await fresh.isVisible('#hint'), false, 'dismissed for good');
  await fresh.close();
  const groups = await page.$$eval('#legend details[data-group]', (ds) => ds.map((d) => d.dataset.group));
  assert.deepEqual(groups, ['vehicles', 'paths', 'uncertainty', 'answers']);
  // What the ellipses hold, from the evaluation (weights/eval-uncertainty-embedded-test.json), for the configuration shown.
  const ev = JSON.parse(fs.readFileSync(path.join(ROOT, 'weights/eval-uncertainty-embedded-test.json'), 'utf8'));
  const at5 = ev.table.find((r) => r.horizon_s === 5);
  for (const [config, column] of [['mfrbp', 'L1-MFRBP'], ['rbp', 'L1-RBP'], ['planning', 'L1-MFRBP (planning)']]) {
    await page.click(`#config button[data-config="${config}"]`);
    await settled();
    const text = await page.textContent('#legend .coverage');
    const want = Math.round(at5.columns[column].coverage['2σ'].observed * 100);
    assert.ok(text.startsWith(`2σ: holds the truth ${want} % of the time at 5 s on the ${ev.split} split`), `${config}: ${text}`);
    assert.match(text, new RegExp(column.replace(/[()]/g, '\\$&')));
  }
  await page.click('#config button[data-config="mfrbp"]');
  await settled();
});

test('the plan\'s risk panel: for the plan and each maneuver button, the library\'s smallest gap, time to collision and overlaps', async () => {
  await page.click('#config button[data-config="planning"]');
  await settled();
  await longEgo();
  await page.click('#plan-kinds button[data-plan="brake"]');
  await settled();
  await page.waitForFunction(() => { const r = window.mfrbpState.risk; return r && !r.pending && r.key && document.getElementById('plan-risk').dataset.state === 'ready'; }, null, { timeout: TIMEOUT });
  await settled();
  const { risk, scene, options, ego } = await get(() => ({ risk: window.mfrbpState.risk, scene: window.mfrbpState.lastScene, options: window.mfrbpState.lastOptions, ego: window.mfrbpState.ego }));
  const near = (a, b, what) => {
    if (a === null || b === null) return assert.equal(a, b, what);
    assert.ok(Math.abs(a - b) < 1e-3, `${what}: ${a} vs ${b}`);
  };
  const same = (got, want, what) => {
    for (const k of ['minGapM', 'minGapTS', 'ttcS', 'ttcTS']) near(got[k], want[k], `${what} ${k}`);
    assert.equal(got.minGapWith, want.minGapWith, `${what} with`);
    assert.equal(got.ttcWith, want.ttcWith, `${what} ttc with`);
    assert.deepEqual(got.overlaps.map((o) => o.with), want.overlaps.map((o) => o.with), `${what} overlaps`);
  };
  const libRisk = (plan) => lib.planRisk(scene, predictor.predict(scene, { ...options, plan }), ego);
  const shown = await get(() => ({ key: document.getElementById('plan-risk').dataset.key, preds: window.mfrbpState.lastPredictions }));
  assert.equal(shown.key, risk.key, 'the panel shows the risk of the shown prediction');
  // The library's planRisk of the shown predictions, and of the library's own prediction of the shown plan.
  assert.ok(risk.key.endsWith(`|${ego}|60|1|brake_3`) && risk.key.startsWith(await get(() => window.mfrbpState.sceneKey)), `the risk of this scene, ego and plan: ${risk.key}`);
  same(risk.current, lib.planRisk(scene, shown.preds, ego), 'the shown plan (the shown predictions)');
  same(risk.current, libRisk(options.plan), 'the shown plan');
  const rows = await page.$$eval('#plan-risk tbody tr[data-plan]', (rs) => rs.map((r) => r.dataset.plan));
  assert.ok(rows.length >= 5, `a row per maneuver button and the plan (${rows})`);
  // Each button: the plan it asks for, predicted by the library, and its risk.
  const tr = await get(() => { const s = window.mfrbpState; return s.lastScene.agents.find((a) => a.id === s.ego).history.at(-1); });
  let compared = 0;
  for (const [token, a] of Object.entries(risk.buttons)) {
    if (a.refused) continue;
    const plan = token === 'recorded' ? { kind: 'recorded' } : token === 'keepLane' ? { kind: 'keepLane' }
      : token.startsWith('laneChange_') ? { kind: 'laneChange', direction: token.split('_')[1], durationS: Number(token.split('_')[2]) }
        : { kind: token.split('_')[0], accelMps2: Number(token.split('_')[1]) };
    same(a.risk, libRisk(plan), token);
    compared += 1;
  }
  assert.ok(compared >= 4, `compared ${compared} buttons`);
  assert.ok(tr, 'the ego is in the scene');
  // The panel's words are those figures.
  const cur = await page.$eval('#plan-risk tr.current', (r) => ({ gap: r.querySelector('[data-gap]').dataset.gap, text: r.textContent }));
  if (risk.current.minGapM !== null) assert.equal(Number(cur.gap), risk.current.minGapM);
  await page.locator('#plan-editor').screenshot({ path: path.join(SHOTS, 'k10-risk-panel.png') });
  await page.click('#plan-kinds button[data-plan="recorded"]');
  await settled();
  await page.click('#config button[data-config="mfrbp"]');
  await settled();
});

test('on a phone (390 x 844): the road and Play in the first screen, the plan\'s handle in view, every touch target at least 44 px', async () => {
  const ctx = await browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true, deviceScaleFactor: 2 });
  const phone = await ctx.newPage();
  watch(phone);
  await phone.goto(new URL('index.html', URL_).href);
  await phone.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(phone);
  await shot('k11-phone-first-screen', phone, false);
  const road = await phone.locator('#road').boundingBox();
  const play = await phone.locator('#play').boundingBox();
  assert.ok(road.y + road.height <= 844, `the road (${road.y.toFixed(0)}–${(road.y + road.height).toFixed(0)} px) fits the first screen`);
  assert.ok(play.y + play.height <= 844, `Play (at ${play.y.toFixed(0)} px) is in the first screen`);
  const small = await phone.evaluate(() => {
    const sel = 'button, select, input:not([type="checkbox"]):not([type="file"]), label:has(> input[type="checkbox"]), summary, [role="radio"], .file-button';
    return [...document.querySelectorAll(sel)].filter((e) => e.getClientRects().length && getComputedStyle(e).visibility !== 'hidden' && !e.closest('[hidden], .visually-hidden'))
      .map((e) => { const r = e.getBoundingClientRect(); return { what: e.id || e.textContent.trim().slice(0, 30) || e.tagName, w: Math.round(r.width), h: Math.round(r.height) }; })
      .filter((b) => b.h < 44 || b.w < 44);
  });
  assert.deepEqual(small, [], 'every touch target is at least 44 × 44 px');
  // Planning: the plan's 5 s handle starts in the road view.
  await phone.evaluate(() => { location.hash = '#config=planning'; });
  await phone.waitForFunction(() => window.mfrbpState.configuration === 'planning');
  await settled(phone);
  await phone.waitForTimeout(300);
  const h = await get(() => window.mfrbpState.drawn().handles, phone);
  const road2 = await phone.locator('#road').boundingBox();
  assert.ok(h && h.end, 'the plan\'s handles are drawn');
  assert.ok(h.end.x > road2.x && h.end.x < road2.x + road2.width && h.end.y > road2.y && h.end.y < road2.y + road2.height, `the 5 s handle (${h.end.x.toFixed(0)}, ${h.end.y.toFixed(0)}) is in the road view`);
  await shot('k12-phone-planning-handle', phone, false);
  await ctx.close();
});

test('no console errors or page errors', () => {
  assert.deepEqual(problems, []);
});
