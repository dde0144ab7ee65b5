// The demo page (www/) in headless Chromium, driven with playwright-core; run by
// tests/browser.sh, which serves the page and sets:
//   MFRBP_URL          the page (mfrbp serve)
//   MFRBP_ROOT         the repository (its www/pkg is loaded here too, to check the page's
//                      levels and policies against the library's for the very same scene)
//   MFRBP_SCREENSHOTS  where the screenshots go
//   MFRBP_UPLOAD_FILE  a small NGSIM CSV (mfrbp synth) to open through the file input
//   MFRBP_BIG_FILE     a sparse 600 MB .csv (truncate -s): over the page's file size limit
//   CHROMIUM           the browser binary (default /usr/bin/chromium)
// The imported weight set the page loads is the repository's weights/imported-cslstm/rbp.
// The tests run in order on one page; each step's state is the next one's start.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

const URL_ = process.env.MFRBP_URL || 'http://127.0.0.1:8000/';
const ROOT = process.env.MFRBP_ROOT || path.resolve(import.meta.dirname, '../..');
const SHOTS = process.env.MFRBP_SCREENSHOTS || path.join(ROOT, 'target/browser-screenshots');
const UPLOAD = process.env.MFRBP_UPLOAD_FILE;
const BIG = process.env.MFRBP_BIG_FILE;
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const TIMEOUT = 60_000;

let browser, page, lib, predictor, index;
const problems = []; // console errors, page errors, failed requests, HTTP errors
const timings = {};

function watch(p) {
  p.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  p.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  p.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} (${r.failure()?.errorText})`));
  p.on('response', (r) => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });
  p.on('worker', (w) => w.on('console', (m) => { if (m.type() === 'error') problems.push(`worker console error: ${m.text()}`); }));
}

const state = (p = page) => p.evaluate(() => {
  const s = window.mfrbpState;
  return {
    replayName: s.replayName, sceneKey: s.sceneKey, frame: s.frame, ego: s.ego, rangeM: s.rangeM,
    configuration: s.configuration, maxLevel: s.maxLevel, predictions: s.predictions, lastFrame: s.lastFrame,
    lastNotice: s.lastNotice, lastPredictMs: s.lastPredictMs, playing: s.playing, speed: s.speed,
  };
});

/** Waits until the page's prediction answers its current settings (none in flight). */
async function settled(p = page) {
  await p.waitForFunction(() => window.mfrbpState && window.mfrbpState.settled, null, { timeout: TIMEOUT });
}

async function shot(name, p = page) {
  await p.waitForTimeout(120); // the canvas draws on the next animation frame
  await p.screenshot({ path: path.join(SHOTS, `${name}.png`), fullPage: true });
}

async function stageShot(name) {
  await page.waitForTimeout(120);
  await page.locator('.stage').screenshot({ path: path.join(SHOTS, `${name}.png`) });
}

/** The DOM table of predicted agents: id, level, policy, from its data attributes. */
const tableRows = (p = page) => p.$$eval('#agents tbody tr[data-id]', (rows) => rows.map((r) => ({
  id: Number(r.dataset.id), level: Number(r.dataset.level), policy: r.dataset.policy,
})));

const byId = (a, b) => a.id - b.id;

/** The library's answer (`using`: a Predictor, by default the embedded weights) for the page's last scene and options, checked against the DOM and the page. */
async function checkAgainstLibrary(using = predictor, page_ = page) {
  const page = page_;
  const { scene, options, preds } = await page.evaluate(() => ({
    scene: window.mfrbpState.lastScene, options: window.mfrbpState.lastOptions, preds: window.mfrbpState.lastPredictions,
  }));
  assert.ok(scene && scene.agents.length > 0, 'the page sent a scene');
  const want = using.predict(scene, options);
  const rows = (await tableRows(page)).sort(byId);
  const lib = want.map((p) => ({ id: p.id, level: p.level, policy: p.policy })).sort(byId);
  assert.deepEqual(rows, lib, 'the table shows the levels and policies the library assigns to this scene');
  const roles = await page.$$eval('#agents tbody tr[data-id]', (rs) => rs.map((r) => ({ id: Number(r.dataset.id), role: r.dataset.role })));
  assert.deepEqual(roles.sort(byId), want.map((p) => ({ id: p.id, role: p.role })).sort(byId), 'the table shows the roles the library gives');
  // And the page's predictions are the library's, numerically.
  const mine = new Map(preds.map((p) => [p.id, p]));
  let worst = 0;
  for (const p of want) {
    const q = mine.get(p.id);
    assert.ok(q, `the page has a prediction for agent ${p.id}`);
    p.mean.forEach(([x, y], k) => { worst = Math.max(worst, Math.abs(x - q.mean[k][0]), Math.abs(y - q.mean[k][1])); });
  }
  assert.ok(worst < 1e-3, `the page's means equal the library's (worst difference ${worst} m)`);
  return { scene, options, want };
}

async function setRangeNumber(v) {
  await page.fill('#range-number', String(v));
  await page.press('#range-number', 'Enter');
}

before(async () => {
  fs.mkdirSync(SHOTS, { recursive: true });
  const pkg = path.join(ROOT, 'www/pkg');
  lib = await import(pathToFileURL(path.join(pkg, 'mfrbp.js')).href);
  lib.initSync({ module: fs.readFileSync(path.join(pkg, 'mfrbp_bg.wasm')) });
  predictor = new lib.Predictor();
  const res = await fetch(new URL('scenes/index.json', URL_));
  assert.equal(res.status, 200, 'the server lists exported scenes');
  index = await res.json();
  assert.ok(index.length > 0, 'at least one scene was exported');
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking'],
  });
  page = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  watch(page);
});

after(async () => {
  if (Object.keys(timings).length) {
    fs.writeFileSync(path.join(SHOTS, 'timings.json'), JSON.stringify(timings, null, 2));
  }
  await browser?.close();
});

test('opens on the first exported scene and predicts it', async () => {
  await page.goto(URL_);
  await page.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await page.evaluate(() => window.mfrbpReady);
  await settled();
  const s = await state();
  assert.equal(s.replayName, index[0].name, 'the first scene of index.json is open');
  assert.equal(await page.inputValue('#scene'), `scene:${index[0].path}`);
  assert.ok(s.predictions >= 1);
  assert.ok(s.lastPredictMs > 0, 'the time of the prediction is known');
  assert.notEqual(s.ego, null, 'an ego is chosen');
  // The ego the page picks: of the vehicles that can be the ego (3 s of history, a recorded
  // future), those within 60 m of the middle of the traffic, the one whose track lasts longest.
  const replay = await (await fetch(new URL(`scenes/${index[0].path}`, URL_))).json();
  const cands = replay.vehicles.map((v) => ({ v, i: s.frame - v.start }))
    .filter(({ v, i }) => i >= 30 && i < v.x.length - 1)
    .map(({ v, i }) => ({ id: v.id, x: v.x[i], y: v.y[i], left: v.x.length - 1 - i }));
  const median = (xs) => [...xs].sort((a, b) => a - b)[xs.length >> 1];
  const mid = { x: median(cands.map((c) => c.x)), y: median(cands.map((c) => c.y)) };
  const near = cands.filter((c) => Math.hypot(c.x - mid.x, c.y - mid.y) <= 60);
  const ego = cands.find((c) => c.id === s.ego);
  assert.ok(near.length > 1 && ego && near.includes(ego), `the default ego ${s.ego} is one of the ${near.length} vehicles that can lead within 60 m of the traffic's middle`);
  const longer = near.filter((c) => c.left > ego.left);
  assert.deepEqual(longer.map((c) => c.id), [], `no vehicle near the middle lasts longer than the default ego (${ego.left} frames left)`);
  const rows = await tableRows();
  assert.ok(rows.length > 0, 'the table lists the predicted agents');
  assert.equal(rows.length, (await page.evaluate(() => window.mfrbpState.lastPredictions.length)));
  const options = await page.$$eval('#scene option', (os) => os.map((o) => o.textContent));
  for (const [k, e] of index.entries()) {
    assert.equal(options[k].includes('simulated'), !!e.simulated, `scene ${e.name}: labelled simulated exactly when it is`);
  }
  // The time, the RMSE per horizon and the prediction time are shown.
  assert.match(await page.textContent('#time'), /t = \d+\.\d s/);
  assert.match(await page.textContent('#perf'), /\d+ ms in the worker/);
  assert.match(await page.textContent('#accuracy'), /1 s/);
  await shot('01-open');
});

test('clicking a vehicle makes it the ego', async () => {
  const before_ = await state();
  const target = await page.evaluate(() => {
    const s = window.mfrbpState;
    const ids = new Set(s.lastScene.agents.map((a) => a.id));
    const road = document.getElementById('road').getBoundingClientRect();
    const cands = s.visibleIds().filter((id) => ids.has(id) && id !== s.ego).map((id) => ({ id, at: s.screenOf(id) }))
      .filter(({ at }) => at && at.x > road.left + 60 && at.x < road.right - 60);
    const ego = s.screenOf(s.ego);
    cands.sort((a, b) => Math.hypot(b.at.x - ego.x, b.at.y - ego.y) - Math.hypot(a.at.x - ego.x, a.at.y - ego.y));
    return cands[Math.floor(cands.length / 2)] || null;
  });
  assert.ok(target, 'a predictable vehicle other than the ego is on the canvas');
  await page.mouse.move(target.at.x, target.at.y);
  await page.waitForSelector('#tooltip:not([hidden])');
  assert.match(await page.textContent('#tooltip'), new RegExp(`Vehicle ${target.id}(?!\\d)`));
  await page.mouse.click(target.at.x, target.at.y);
  await page.waitForFunction((id) => window.mfrbpState.ego === id, target.id, { timeout: TIMEOUT });
  await page.mouse.move(5, 5); // the view now follows the new ego: another vehicle may lie under the pointer
  await settled();
  const s = await state();
  assert.notEqual(s.ego, before_.ego);
  assert.equal(s.ego, target.id);
  assert.equal((await page.evaluate(() => window.mfrbpState.lastOptions)).ego, target.id, 'the prediction is for the new ego');
  assert.match(await page.textContent('#focus-body'), new RegExp(`Vehicle ${target.id}(?!\\d)`));
  await shot('02-ego-clicked');
});

test('L1-RBP predicts every agent with FC-CSP at level 1, as the library does', async () => {
  await page.click('#config button[data-config="rbp"]');
  await page.waitForFunction(() => window.mfrbpState.configuration === 'rbp');
  await settled();
  const { scene, want } = await checkAgainstLibrary();
  assert.equal(want.length, scene.agents.length, 'RBP predicts every agent with 3 s of history');
  const rows = await tableRows();
  assert.ok(rows.every((r) => r.level === 1 && r.policy === 'FC-CSP'), 'all level 1, FC-CSP');
  assert.match(await page.textContent('#config button[aria-checked="true"]'), /L1-RBP/);
  await shot('03-rbp');
});

/** The worst difference (m) between two sets of predictions' means, over the agents of `a`. */
function worstMeanDiff(a, b) {
  const byAgent = new Map(b.map((p) => [p.id, p]));
  let worst = 0;
  for (const p of a) p.mean.forEach(([x, y], k) => { const q = byAgent.get(p.id).mean[k]; worst = Math.max(worst, Math.abs(x - q[0]), Math.abs(y - q[1])); });
  return worst;
}

test('a converted weight set runs in the page, a bad one is refused, and the embedded weights come back', async () => {
  const dir = path.join(ROOT, 'weights/imported-cslstm/rbp');
  const names = ['config.json', 'csp.safetensors', 'fccsp.safetensors', 'LICENSE'];
  for (const n of names) assert.ok(fs.existsSync(path.join(dir, n)), `${dir}/${n} exists (mfrbp import-torch --with-fccsp)`);
  const config = JSON.parse(fs.readFileSync(path.join(dir, 'config.json'), 'utf8'));
  const sha = config.imported_from.sha256.slice(0, 12);
  const imported = lib.Predictor.fromSafetensors(fs.readFileSync(path.join(dir, 'config.json'), 'utf8'),
    fs.readFileSync(path.join(dir, 'csp.safetensors')), fs.readFileSync(path.join(dir, 'fccsp.safetensors')));
  await settled();
  assert.equal((await page.evaluate(() => window.mfrbpState.weights)).kind, 'embedded', 'the page starts on the embedded weights');
  assert.match(await page.textContent('#weights-name'), /embedded/);
  const { scene, options } = await checkAgainstLibrary();
  const n0 = (await state()).predictions;

  await page.setInputFiles('#weights-files', names.map((n) => path.join(dir, n)));
  await page.waitForFunction(() => window.mfrbpState.weights.kind === 'imported', null, { timeout: TIMEOUT });
  await settled();
  const header = await page.textContent('#weights-name');
  assert.ok(header.includes(config.imported_from.file) && header.includes(sha), `the header names the imported file and its hash: ${header}`);
  const title = await page.getAttribute('#weights-name', 'title');
  assert.ok(title.includes(config.note) && /licence MIT/.test(title), `the header's hover text has the note and the licence: ${title}`);
  const card = await page.textContent('#perf');
  assert.ok(card.includes(config.imported_from.sha256) && card.includes(config.input_convention), 'the prediction card holds the full hash and the input convention');
  assert.ok((await state()).predictions > n0, 'the scene was predicted again');
  const same = await page.evaluate(() => window.mfrbpState.lastScene);
  assert.deepEqual(same, scene, 'the same scene as before');
  await checkAgainstLibrary(imported);
  const preds = await page.evaluate(() => window.mfrbpState.lastPredictions);
  const moved = worstMeanDiff(preds, predictor.predict(scene, options));
  console.log(`imported weights (${config.imported_from.file}): largest mean difference from the embedded ones ${moved.toFixed(3)} m over ${preds.length} agents (${options.configuration}, frame ${await page.evaluate(() => window.mfrbpState.lastFrame)})`);
  assert.ok(moved > 0.05, `the imported weights predict otherwise than the embedded ones (largest difference ${moved.toFixed(3)} m)`);
  await shot('03b-imported-weights');
  await page.locator('.controls').screenshot({ path: path.join(SHOTS, '03c-weights-control.png') });
  await page.click('#perf details.provenance summary');
  await page.locator('#perf').screenshot({ path: path.join(SHOTS, '03d-provenance.png') });

  // Bad sets: each is reported, and the imported weights keep running.
  const bad = async (files, pattern, what) => {
    await page.setInputFiles('#weights-files', files);
    await page.waitForSelector('.error', { timeout: TIMEOUT });
    const text = await page.textContent('.error');
    assert.match(text, pattern, `${what}: ${text}`);
    assert.match(text, /Still running: imported/, `${what}: the message says the imported weights still run`);
    await page.click('.error button');
    assert.equal((await page.evaluate(() => window.mfrbpState.weights)).kind, 'imported', `${what}: the weights did not change`);
  };
  const file = (n) => ({ name: n, mimeType: 'application/octet-stream', buffer: fs.readFileSync(path.join(dir, n)) }); // playwright takes paths or buffers, not both
  await bad([file('config.json'), file('csp.safetensors'), file('LICENSE')], /CSP-only set.*import-torch.*--with-fccsp/s, 'without fccsp.safetensors');
  await bad([{ name: 'config.json', mimeType: 'application/json', buffer: Buffer.from('{"experiment": "rbp", ') }, file('csp.safetensors'), file('fccsp.safetensors')],
    /config\.json is not JSON/, 'a broken config.json');
  const wrong = { ...config, model: { ...config.model, encoder: 32 } };
  await bad([{ name: 'config.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(wrong)) }, file('csp.safetensors'), file('fccsp.safetensors')],
    /shape|size|dimension/i, 'a config whose sizes do not match the tensors');
  await bad([file('csp.safetensors'), file('fccsp.safetensors')], /no config\.json/, 'without config.json');
  const cspDir = path.join(ROOT, 'weights/imported-cslstm/csp');
  await bad(['config.json', 'csp.safetensors', 'LICENSE'].map((n) => ({ name: n, mimeType: 'application/octet-stream', buffer: fs.readFileSync(path.join(cspDir, n)) })),
    /CSP-only set.*rbp\/ directory.*--with-fccsp/s, 'the imported CSP-only set (weights/imported-cslstm/csp)');
  await settled();
  await checkAgainstLibrary(imported);

  // The same set chosen as a directory (the folder picker, webkitdirectory): predicted afresh, the same predictions.
  const n1 = (await state()).predictions;
  await page.setInputFiles('#weights-dir', dir);
  await page.waitForFunction((n) => window.mfrbpState.predictions > n && window.mfrbpState.weights.kind === 'imported', n1, { timeout: TIMEOUT });
  await settled();
  assert.match((await page.evaluate(() => window.mfrbpState.weights)).provenance[0][1], /rbp$/, 'the directory chosen is named');
  await checkAgainstLibrary(imported);

  // Back to the embedded weights.
  await page.click('#weights-embedded');
  await page.waitForFunction(() => window.mfrbpState.weights.kind === 'embedded', null, { timeout: TIMEOUT });
  await settled();
  assert.ok(await page.locator('#weights-embedded').isHidden(), 'the way back is hidden on the embedded weights');
  await checkAgainstLibrary();
  assert.ok(worstMeanDiff(await page.evaluate(() => window.mfrbpState.lastPredictions), predictor.predict(scene, options)) < 1e-3, 'the embedded predictions are back');
  imported.free();
});

test('L1-MFRBP with a changed sensor range shows the library\'s levels and policies', async () => {
  await page.click('#config button[data-config="mfrbp"]');
  await setRangeNumber(45);
  await page.waitForFunction(() => window.mfrbpState.configuration === 'mfrbp' && window.mfrbpState.rangeM === 45);
  await settled();
  let { scene, options, want } = await checkAgainstLibrary();
  assert.equal(options.configuration, 'mfrbp');
  assert.equal(options.rangeM, 45);
  const ego = scene.agents.find((a) => a.id === options.ego);
  const at = (a) => a.history[a.history.length - 1];
  for (const p of want) {
    const a = scene.agents.find((x) => x.id === p.id);
    assert.ok(Math.hypot(at(a)[0] - at(ego)[0], at(a)[1] - at(ego)[1]) <= 45 + 1e-3, `agent ${p.id} is within range`);
  }
  const egoRow = (await tableRows()).find((r) => r.id === options.ego);
  assert.deepEqual(egoRow, { id: options.ego, level: 1, policy: 'FC-CSP' }, 'the ego gets the full level');
  assert.equal(await page.inputValue('#range-slider'), '45', 'slider and number agree');
  // The slider drives the same setting.
  await page.fill('#range-slider', '90');
  await page.waitForFunction(() => window.mfrbpState.rangeM === 90);
  await settled();
  ({ options } = await checkAgainstLibrary());
  assert.equal(options.rangeM, 90);
  assert.equal(await page.inputValue('#range-number'), '90');
  const policies = new Set((await tableRows()).map((r) => r.policy));
  assert.ok(policies.has('FC-CSP'));
  await shot('04-mfrbp-range');
  await stageShot('04b-mfrbp-road');
});

/** Makes the predicted agent that stays longest on the road the ego (through its table row). */
async function egoWithFuture() {
  const id = await page.evaluate(() => {
    const s = window.mfrbpState;
    const ids = [...document.querySelectorAll('#agents tbody tr[data-id]')].map((r) => Number(r.dataset.id));
    ids.sort((a, b) => s.remainingFrames(b) - s.remainingFrames(a));
    return ids.length ? ids[0] : null;
  });
  assert.notEqual(id, null, 'the table lists agents');
  await page.click(`#agents tbody tr[data-id="${id}"]`);
  await page.waitForFunction((i) => window.mfrbpState.ego === i, id);
  await settled();
  return id;
}

test('planning-aware L1-MFRBP: the ego follows its plan, the others as the library says', async () => {
  await egoWithFuture();
  await page.click('#config button[data-config="planning"]');
  await page.waitForFunction(() => window.mfrbpState.configuration === 'planning');
  await settled();
  assert.equal((await state()).lastNotice, null);
  const { options } = await checkAgainstLibrary();
  assert.equal(options.configuration, 'planning');
  assert.deepEqual(options.plan, { kind: 'recorded' }, 'the plan: the ego\'s recorded future');
  const ego = (await page.evaluate(() => window.mfrbpState.lastScene)).agents.find((a) => a.id === options.ego);
  assert.ok(ego.future.length >= 1 && ego.future.length <= 25, 'the scene holds it: 1 to 25 points');
  const egoRow = (await tableRows()).find((r) => r.id === options.ego);
  assert.deepEqual(egoRow, { id: options.ego, level: 0, policy: 'plan' });
  assert.match(await page.textContent('#config button[aria-checked="true"]'), /Planning-aware L1-MFRBP/);
  await shot('05-planning');
});

test('a higher maximum level reaches the table', async () => {
  await page.selectOption('#max-level', '3');
  await page.waitForFunction(() => window.mfrbpState.maxLevel === 3);
  await settled();
  if (!(await state()).lastNotice) {
    const { options } = await checkAgainstLibrary();
    assert.equal(options.maxLevel, 3);
    assert.ok((await tableRows()).some((r) => r.level === 3), 'some agent reasons at level 3');
  }
  assert.match(await page.textContent('#config button[data-config="mfrbp"]'), /L3-MFRBP/);
  await page.selectOption('#max-level', '1');
  await page.click('#config button[data-config="mfrbp"]');
  await page.waitForFunction(() => window.mfrbpState.maxLevel === 1 && window.mfrbpState.configuration === 'mfrbp');
  await settled();
});

/** The shown prediction's drawing record (window.mfrbpState.drawn()): level tags and paths, ghosts, handles, extension. */
const drawn = (p = page) => p.evaluate(() => window.mfrbpState.drawn());

/** The agents (ids) whose mean moved more than 5 cm between two of the library's answers. */
function movedBetween(before, after) {
  const prev = new Map(before.map((p) => [p.id, p.mean]));
  return after.filter((p) => prev.has(p.id) && p.mean.some(([x, y], k) => Math.hypot(x - prev.get(p.id)[k][0], y - prev.get(p.id)[k][1]) > 0.05))
    .map((p) => p.id).sort((a, b) => a - b);
}

test('every level of the focused vehicle is drawn, and a maximum level of 2 looks different from 1', async () => {
  await page.click('#config button[data-config="mfrbp"]');
  await page.selectOption('#max-level', '1');
  await page.selectOption('#levels', 'focus');
  await settled();
  await page.mouse.move(5, 5); // no hover: the ego is the focused vehicle
  await page.waitForTimeout(150);
  const { options, want } = await checkAgainstLibrary();
  const ego = want.find((p) => p.id === options.ego);
  assert.ok(ego && ego.levels && ego.levels.length === 2, 'the library gives the ego\'s level 0 and level 1 (allLevels)');
  let d = await drawn();
  assert.deepEqual(d.levelPaths.filter((l) => l.id === options.ego).map((l) => l.level), [0], 'the ego\'s level-0 path is drawn under its level-1 path');
  assert.deepEqual(d.levelTags.map((t) => t.text).sort(), [`L0 ${ego.levels[0].policy}`, `L1 ${ego.levels[1].policy}`].sort(), 'both levels are tagged at their 5 s points');
  await stageShot('16-levels-L1');
  const l1Badge = await page.$eval('#agents tbody tr[data-level="1"][data-role="full"] .badge', (b) => getComputedStyle(b).backgroundColor);
  // The table shows the library's shift of each agent's level-1 mean from its level 0 at 5 s.
  const shifts = await page.$$eval('#agents tbody tr[data-id]', (rs) => rs.map((r) => ({ id: Number(r.dataset.id), shift: r.dataset.shift === undefined ? null : Number(r.dataset.shift) })));
  for (const { id, shift } of shifts) {
    const lib = want.find((p) => p.id === id).shiftM;
    assert.ok(lib === null ? shift === null : Math.abs(shift - lib) < 1e-6, `agent ${id}: the table's shift (${shift}) is the library's (${lib})`);
  }
  // Sorting by it: largest first.
  await page.click('#agents th[data-sort="shift"]');
  const sorted = await page.$$eval('#agents tbody tr[data-id]', (rs) => rs.map((r) => (r.dataset.shift === undefined ? null : Number(r.dataset.shift))));
  const known = sorted.filter((v) => v !== null);
  assert.deepEqual(known, [...known].sort((a, b) => b - a), 'sorted by the shift, largest first');
  assert.ok(sorted.indexOf(null) === -1 || sorted.slice(sorted.indexOf(null)).every((v) => v === null), 'agents without a shift (level 0) last');
  await page.click('#agents th[data-sort="id"]');
  // Level 2: its own colour, its own tag, and the page says what it moved.
  await page.selectOption('#max-level', '2');
  await settled();
  await page.waitForTimeout(150);
  const r2 = await checkAgainstLibrary();
  const top = r2.want.filter((p) => p.level === 2);
  assert.ok(top.length > 0, 'some agent reasons at level 2');
  const l2Badge = await page.$eval('#agents tbody tr[data-level="2"][data-role="full"] .badge', (b) => getComputedStyle(b).backgroundColor);
  assert.notEqual(l2Badge, l1Badge, `a level-2 FC-CSP prediction has another colour than level 1 (${l2Badge} vs ${l1Badge})`);
  d = await drawn();
  if (r2.want.find((p) => p.id === r2.options.ego).level === 2) {
    assert.ok(d.levelTags.some((t) => t.text.startsWith('L2 ')), 'the focused vehicle\'s level-2 path is tagged L2');
    assert.deepEqual(d.levelPaths.filter((l) => l.id === r2.options.ego).map((l) => l.level), [0, 1], 'levels 0 and 1 drawn under level 2');
  }
  const line = await page.textContent('#change-line');
  const movedL2 = top.filter((p) => p.shiftM > 0.01);
  if (movedL2.length) {
    assert.match(line, new RegExp(`Level 2 against level 1 at 5 s: ${movedL2.length} of ${top.length} level-2 agents moved`), line);
  } else {
    assert.match(line, /Level 2 changed nothing/, line);
  }
  assert.match(line, /Since the change \(max level 1 → 2\)/, 'the line names the change');
  await stageShot('17-levels-L2');
  // All agents on the toggle.
  await page.selectOption('#levels', 'all');
  await page.waitForTimeout(150);
  d = await drawn();
  assert.ok(new Set(d.levelPaths.map((l) => l.id)).size > 1, 'the lower levels of other agents are drawn too');
  await page.selectOption('#levels', 'focus');
  await page.selectOption('#max-level', '1');
  await settled();
});

test('planning: each maneuver re-predicts the neighbours as the library does; a lane that does not exist is refused', async () => {
  await egoWithFuture();
  await page.click('#config button[data-config="planning"]');
  await page.waitForFunction(() => window.mfrbpState.configuration === 'planning');
  await settled();
  assert.ok(await page.locator('#plan-editor').isVisible(), 'the plan editor is shown in planning');
  assert.equal(await page.getAttribute('#plan-kinds [data-plan="recorded"]', 'aria-checked'), 'true');
  let { scene, options, want } = await checkAgainstLibrary();
  assert.deepEqual(options.plan, { kind: 'recorded' });
  await page.mouse.move(5, 5);
  await shot('18-plan-before');
  let before = want, neighbours = 0, firstMoved = null;
  const updates = []; // the worker's time of each plan update (wasm, one thread) and what it recomputed
  const lane = scene.agents.find((a) => a.id === options.ego).lane;
  const lanes = scene.lanes.map((l) => l.id);
  const chips = [['keepLane'], ['laneChange', 'right'], ['laneChange', 'left'], ['brake'], ['speedUp']];
  for (const [kind, dir] of chips) {
    const refused = kind === 'laneChange' && !lanes.includes(lane + (dir === 'left' ? -1 : 1));
    if (refused) continue; // below
    await page.click(`#plan-kinds [data-plan="${kind}"]${dir ? `[data-direction="${dir}"]` : ''}`);
    await page.waitForFunction((k) => window.mfrbpState.plan.kind === k, kind);
    await settled();
    ({ options, want } = await checkAgainstLibrary());
    assert.equal(options.plan.kind, kind);
    assert.equal(await page.evaluate(() => window.mfrbpState.lastOp), 'update', `${kind}: answered by the plan session's update`);
    const rec = await page.evaluate(() => window.mfrbpState.lastRecomputed);
    assert.deepEqual(rec[0], [options.ego], 'level 0: only the ego is recomputed');
    updates.push({ ms: (await state()).lastPredictMs, recomputed: rec.flat().length, agents: want.length });
    const moved = Object.keys(await page.evaluate(() => window.mfrbpState.movedIds())).map(Number).sort((a, b) => a - b);
    assert.deepEqual(moved, movedBetween(before, want), `${kind}: the agents marked as moved are those whose library prediction moved`);
    const others = moved.filter((id) => id !== options.ego);
    assert.ok(others.every((id) => rec.flat().includes(id)), 'every moved neighbour was recomputed');
    const ghosts = (await drawn()).ghosts.map((g) => g.id).sort((a, b) => a - b);
    const onScreen = new Set(await page.evaluate(() => window.mfrbpState.visibleIds()));
    assert.deepEqual(ghosts.filter((id) => onScreen.has(id)), moved.filter((id) => onScreen.has(id)), 'a ghost for each moved agent on screen');
    const shown = others.filter((id) => onScreen.has(id));
    if (shown.length) {
      const movedM = await page.evaluate(() => window.mfrbpState.movedIds());
      const most = shown.reduce((a, b) => (movedM[b] > movedM[a] ? b : a));
      const tags = (await drawn()).movedTags.map((t) => t.text);
      assert.ok(tags.includes(`${most} moved ${movedM[most].toFixed(2)} m`), `the largest move on screen is labelled (${tags})`);
    }
    neighbours += others.length;
    if (others.length && !firstMoved) {
      firstMoved = kind;
      assert.match(await page.textContent('#change-line'), /other agents?'s? predictions? moved/);
      await shot('19-plan-after');
      await stageShot('19b-plan-after-road');
    }
    before = want;
  }
  assert.ok(neighbours > 0, 'some maneuver moved a neighbour\'s prediction');
  const med = (xs) => { const v = [...xs].sort((a, b) => a - b); return v[v.length >> 1]; };
  timings.planUpdate = {
    scene: index[0].name, ego: options.ego, rangeM: options.rangeM, maxLevel: options.maxLevel, updates: updates.length,
    medianMs: Math.round(med(updates.map((u) => u.ms)) * 10) / 10, medianRecomputed: med(updates.map((u) => u.recomputed)), predictedAgents: med(updates.map((u) => u.agents)),
  };
  console.log(`# timing plan update: ${JSON.stringify(timings.planUpdate)}`);
  // The maneuver's parameter: the slider re-predicts at once, within the library's bounds.
  await page.click('#plan-kinds [data-plan="brake"]');
  await settled();
  assert.equal(await page.textContent('#plan-param-label'), 'Deceleration');
  await page.fill('#plan-value', '6');
  await page.waitForFunction(() => window.mfrbpState.plan.accelMps2 === 6);
  await settled();
  ({ options } = await checkAgainstLibrary());
  assert.deepEqual(options.plan, { kind: 'brake', accelMps2: 6 });
  assert.match(await page.textContent('#plan-value-out'), /^6 m\/s²$/);
  // A lane change into a lane that does not exist: the ego in the leftmost lane, changing left.
  const left = await page.evaluate(() => {
    const s = window.mfrbpState;
    const first = Math.min(...s.lastScene.lanes.map((l) => l.id));
    return [...document.querySelectorAll('#agents tbody tr[data-id]')].map((r) => Number(r.dataset.id))
      .find((id) => s.lastScene.agents.find((a) => a.id === id)?.lane === first && s.remainingFrames(id) > 0) ?? null;
  });
  assert.notEqual(left, null, 'an agent in the leftmost lane');
  await page.click(`#agents tbody tr[data-id="${left}"]`);
  await page.waitForFunction((i) => window.mfrbpState.ego === i, left);
  await settled();
  const planBefore = await page.evaluate(() => window.mfrbpState.plan);
  await page.click('#plan-kinds [data-plan="laneChange"][data-direction="left"]');
  await page.waitForFunction(() => window.mfrbpState.refusal !== null, null, { timeout: TIMEOUT });
  await settled();
  const refusal = await page.evaluate(() => window.mfrbpState.refusal);
  assert.match(refusal.message, /no lane to the left/, refusal.message);
  assert.match(await page.textContent('#plan-msg'), /Refused \(lane change left over 4 s\): .*no lane to the left/);
  assert.deepEqual(await page.evaluate(() => window.mfrbpState.plan), planBefore, 'the plan goes back to the one shown');
  assert.equal(await page.locator('.error').count(), 0, 'a refusal is not an error banner');
  assert.equal((await state()).lastNotice, null, 'the last plan\'s prediction stays on screen');
  await shot('20-plan-refused');
});

test('dragging the plan\'s end re-predicts as the library does, and the plan survives the URL round trip', async () => {
  await egoWithFuture();
  await page.click('#plan-kinds [data-plan="keepLane"]');
  await settled();
  await page.mouse.move(5, 5);
  await page.waitForTimeout(150);
  const { want: before } = await checkAgainstLibrary();
  await stageShot('21-drag-before');
  const h = (await drawn()).handles;
  assert.ok(h && h.end && h.mid, 'the plan\'s handles are drawn');
  // One lane across (down or up, whichever exists) and a little back.
  const { ego, lanes } = await page.evaluate(() => ({ ego: window.mfrbpState.lastScene.agents.find((a) => a.id === window.mfrbpState.ego), lanes: window.mfrbpState.lastScene.lanes.map((l) => l.id) }));
  // A lane's width in pixels, from the ego's drawn width (the box of a car heading along the road).
  const laneH = await page.evaluate(() => {
    const s = window.mfrbpState, a = s.boxOf(s.ego), agent = s.lastScene.agents.find((x) => x.id === s.ego);
    const lane = s.lastScene.lanes.find((l) => l.id === agent.lane);
    return ((a.bottom - a.top) / (agent.width || 1.8)) * (lane.right - lane.left);
  });
  const dy = (lanes.includes(ego.lane + 1) ? 1 : -1) * laneH;
  await page.mouse.move(h.end.x, h.end.y);
  await page.mouse.down();
  for (let k = 1; k <= 8; k++) await page.mouse.move(h.end.x - 4 * k, h.end.y + (dy * k) / 8, { steps: 2 });
  await page.mouse.up();
  await settled();
  assert.equal((await page.evaluate(() => window.mfrbpState.plan)).kind, 'drag');
  const { options, want } = await checkAgainstLibrary();
  assert.equal(options.plan.kind, 'drag');
  const moved = Object.keys(await page.evaluate(() => window.mfrbpState.movedIds())).map(Number).sort((a, b) => a - b);
  assert.deepEqual(moved, movedBetween(before, want), 'the agents marked as moved are those whose library prediction moved since the drag began');
  assert.ok(moved.includes(options.ego), 'the ego\'s plan moved');
  assert.ok(moved.some((id) => id !== options.ego), `a neighbour's prediction moved (${moved})`);
  const endNow = want.find((p) => p.id === options.ego).mean[24];
  assert.ok(Math.hypot(endNow[0] - options.plan.end[0], endNow[1] - options.plan.end[1]) < 0.05, 'the plan ends where it was dragged');
  await stageShot('22-drag-after');
  // The midpoint (t + 2.6 s) too: the plan keeps its end and passes where the midpoint was dropped.
  const hm = (await drawn()).handles.mid;
  await page.mouse.move(hm.x, hm.y);
  await page.mouse.down();
  for (let k = 1; k <= 4; k++) await page.mouse.move(hm.x + 3 * k, hm.y - (dy * k) / 8, { steps: 2 });
  await page.mouse.up();
  await settled();
  const withMid = await checkAgainstLibrary();
  assert.ok(withMid.options.plan.mid, 'the plan has a midpoint');
  assert.deepEqual(withMid.options.plan.end, options.plan.end, 'and the same end');
  const midNow = withMid.want.find((p) => p.id === options.ego).mean[12];
  assert.ok(Math.hypot(midNow[0] - withMid.options.plan.mid[0], midNow[1] - withMid.options.plan.mid[1]) < 0.05, 'the plan passes through the midpoint at 2.6 s');
  const plan = await page.evaluate(() => window.mfrbpState.plan);
  const { options: optionsNow, want: wantNow } = withMid;
  // The link holds the plan: a second page opened on it asks the library the same question.
  await page.waitForFunction(() => /plan=drag(_[-\d.]+){4}(&|$)/.test(location.hash) && location.hash.includes(`ego=${window.mfrbpState.ego}`));
  const url = await page.evaluate(() => location.href);
  const second = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  watch(second);
  await second.goto(url);
  await second.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(second);
  const got = await second.evaluate(() => ({ plan: window.mfrbpState.plan, options: window.mfrbpState.lastOptions, preds: window.mfrbpState.lastPredictions }));
  assert.deepEqual(got.plan, plan, `the plan restored from ${url}`);
  assert.deepEqual(got.options, optionsNow, 'the same options reach the library');
  const mine = new Map(wantNow.map((p) => [p.id, p.mean]));
  assert.ok(got.preds.every((p) => p.mean.every(([x, y], k) => Math.abs(x - mine.get(p.id)[k][0]) < 1e-6 && Math.abs(y - mine.get(p.id)[k][1]) < 1e-6)), 'and the same predictions come back');
  await second.close();
});

test('planning: the extension of a short recorded plan is drawn dashed and labelled', async () => {
  await page.click('#plan-kinds [data-plan="recorded"]');
  await settled();
  const id = await page.evaluate(() => {
    const s = window.mfrbpState;
    const ids = s.lastPredictions.map((p) => p.id).filter((i) => s.remainingFrames(i) >= 4 && s.remainingFrames(i) <= 44);
    return ids.length ? ids[0] : null;
  });
  assert.notEqual(id, null, 'an agent whose record ends within 5 s');
  const frames = await page.evaluate((i) => window.mfrbpState.remainingFrames(i), id);
  await page.click(`#agents tbody tr[data-id="${id}"]`);
  await page.waitForFunction((i) => window.mfrbpState.ego === i, id);
  await settled();
  await page.mouse.move(5, 5);
  await page.waitForTimeout(150);
  const { options, want } = await checkAgainstLibrary();
  assert.deepEqual(options.plan, { kind: 'recorded' });
  const ego = want.find((p) => p.id === id);
  const planned = Math.floor(frames / 2); // 5 Hz points of the 10 Hz record
  assert.deepEqual(ego.extrapolated, Array.from({ length: 25 }, (_, k) => k >= planned), 'the library flags the points past the record');
  const ext = (await drawn()).extension;
  assert.ok(ext, 'the extension is drawn');
  assert.equal(ext.from, planned);
  assert.match(ext.box.text, new RegExp(`record ends at ${(planned * 0.2).toFixed(1)} s`));
  await stageShot('23-plan-extension');
  await page.click('#config button[data-config="mfrbp"]');
  await settled();
  await egoWithFuture();
});

// ---------------------------------------------------------------- the reactive step on the page
// The library answers a plan with a reactive step (IDM car following against the level below):
// each agent's `reaction` (whom it answered) and `overlaps` (predicted footprints meeting), and
// the ego's `planNote`. The page draws and says what it returned, no more.

/**
 * The ego (a table row, with a recorded future) whose braking at `accel` its nearest follower
 * in the lane (within 40 m) answers, per the library at level 3; of those, the one whose answer
 * travels furthest back (a chain of answers ending at the ego), then the longest track.
 * Made the ego; returns { id, follower, chain }.
 */
async function egoWithFollowers(accel) {
  const { scene, options, rows } = await page.evaluate(() => ({
    scene: window.mfrbpState.lastScene, options: window.mfrbpState.lastOptions,
    rows: [...document.querySelectorAll('#agents tbody tr[data-id]')].map((r) => ({ id: Number(r.dataset.id), left: window.mfrbpState.remainingFrames(Number(r.dataset.id)) })),
  }));
  const now = (a) => a.history[a.history.length - 1];
  let best = null, tried = 0;
  for (const { id, left } of rows.filter((r) => r.left >= 50)) {
    const me = scene.agents.find((a) => a.id === id);
    const behind = scene.agents.filter((a) => a.id !== id && a.lane === me.lane && now(a)[1] < now(me)[1]).sort((a, b) => now(b)[1] - now(a)[1])[0];
    if (!behind || now(me)[1] - now(behind)[1] > 40 || tried >= 30) continue;
    tried += 1;
    const want = predictor.predict(scene, { configuration: 'planning', ego: id, rangeM: options.rangeM, maxLevel: 3, allLevels: true, plan: { kind: 'brake', accelMps2: accel } });
    const f = want.find((p) => p.id === behind.id);
    if (!f || !f.reaction || f.reaction.to !== id) continue;
    const to = new Map(want.filter((p) => p.reaction).map((p) => [p.id, p.reaction.to]));
    const depth = (a, n = 0) => (a === id ? n : to.has(a) && n < 8 ? depth(to.get(a), n + 1) : -1);
    const chain = Math.max(...want.map((p) => depth(p.id)));
    if (!best || chain > best.chain || (chain === best.chain && left > best.left)) best = { id, follower: behind.id, chain, left };
  }
  assert.ok(best, `some agent of the scene, braking at ${accel} m/s², is answered by its nearest follower (${tried} tried)`);
  console.log(`# brake ${accel} m/s² (range ${options.rangeM} m): ego ${best.id}, its follower ${best.follower} answers it; the answer travels ${best.chain} vehicle(s) back at level 3 (${tried} egos tried)`);
  await page.click(`#agents tbody tr[data-id="${best.id}"]`);
  await page.waitForFunction((i) => window.mfrbpState.ego === i, best.id);
  await settled();
  return best;
}

let range0 = null; // the sensor range before the reaction tests (restored after them)
/** The page draws an answer strong from this shift of the 5 s point (www/reactions.js). */
const STRONG_ANSWER_M = 0.5;

/** A close-up of the road around vehicle `at` (an id) or viewport point `at` ({ x, y }), 1:1. */
async function closeShot(name, at) {
  await page.waitForTimeout(120);
  const c = typeof at === 'number' ? await page.evaluate((i) => window.mfrbpState.screenOf(i), at) : at;
  const r = await page.locator('#road').boundingBox();
  const w = 720, h = Math.min(260, r.height);
  const x = Math.max(r.x, Math.min(c.x - w / 2, r.x + r.width - w)), y = Math.max(r.y, Math.min(c.y - h / 2, r.y + r.height - h));
  await page.screenshot({ path: path.join(SHOTS, `${name}.png`), clip: { x, y, width: w, height: h } });
}
const reactionLine = (r, ego) => `answers ${r.to === ego ? `ego ${r.to}` : r.to} from ${r.fromS.toFixed(1)} s, brakes ${r.maxDecelMps2.toFixed(1)} m/s², ${r.shiftM.toFixed(1)} m back`;

test('planning: a hard-braking ego is answered (its followers slow, no overlap with them, the plan note); at level 3 the chain of answers is drawn', async () => {
  await page.click('#config button[data-config="planning"]');
  await page.waitForFunction(() => window.mfrbpState.configuration === 'planning');
  await page.click('#plan-kinds [data-plan="recorded"]');
  range0 = (await state()).rangeM;
  await setRangeNumber(100); // as in issue 23: the followers 27-60 m back are in the full region
  await page.waitForFunction(() => window.mfrbpState.rangeM === 100);
  await settled();
  const accel = 8; // the strongest braking the page offers (plan.js: 0.5 to 8 m/s²; checked below)
  const { id: ego, follower } = await egoWithFollowers(accel);
  await page.selectOption('#max-level', '3');
  await page.waitForFunction(() => window.mfrbpState.maxLevel === 3);
  await settled();
  await page.mouse.move(5, 5);
  // Under the recorded plan.
  const recorded = (await checkAgainstLibrary()).want;
  assert.deepEqual((await page.evaluate(() => window.mfrbpState.lastOptions)).plan, { kind: 'recorded' });
  const recNote = recorded.find((p) => p.id === ego).planNote;
  assert.equal(await page.locator('#plan-note').isVisible(), recNote !== null, `the plan note is shown exactly when the library gives one (recorded: ${recNote})`);
  await stageShot('29a-brake-before-road');

  // Braking at 8 m/s² (the slider's maximum).
  await page.click('#plan-kinds [data-plan="brake"]');
  await settled();
  assert.equal(await page.getAttribute('#plan-value', 'max'), String(accel), `the page offers braking up to ${accel} m/s²`);
  await page.fill('#plan-value', String(accel));
  await page.waitForFunction((a) => window.mfrbpState.plan.accelMps2 === a, accel);
  await settled();
  await page.mouse.move(5, 5);
  await page.waitForTimeout(150);
  const { options, want } = await checkAgainstLibrary();
  assert.deepEqual(options.plan, { kind: 'brake', accelMps2: accel });
  const egoP = want.find((p) => p.id === ego);
  const followers = want.filter((p) => p.reaction && p.reaction.to === ego);
  assert.ok(followers.some((f) => f.id === follower), `the ego's follower ${follower} answers the braking ego`);
  const rec = new Map(recorded.map((p) => [p.id, p]));
  for (const f of followers) {
    const back = rec.get(f.id).mean[24][1] - f.mean[24][1];
    assert.ok(back > 1, `follower ${f.id} slows: its 5 s point is ${back.toFixed(1)} m further back than under the recorded plan`);
    assert.ok(f.reaction.maxDecelMps2 > 0 && f.reaction.shiftM > 0, `follower ${f.id} brakes (${f.reaction.maxDecelMps2} m/s²)`);
  }
  // The drawing: an arrow from each follower to the ego, the same overlaps as the library, none between the ego and a follower.
  let d = await drawn();
  for (const f of followers) assert.ok(d.answers.some((a) => a.from === f.id && a.to === ego && a.strong === (f.reaction.shiftM >= STRONG_ANSWER_M)), `an arrow from follower ${f.id} to the ego`);
  assert.ok(d.answers.some((a) => a.from === follower && a.to === ego && a.strong), `a strong arrow from the follower ${follower} to the ego`);
  const libPairs = want.flatMap((p) => p.overlaps.filter((o) => p.id < o.with).map((o) => `${p.id}×${o.with}@${o.tS.toFixed(1)}`)).sort();
  assert.deepEqual(d.overlaps.map((o) => `${o.a}×${o.b}@${o.tS.toFixed(1)}`).sort(), libPairs, 'the overlaps drawn are the library\'s');
  const fIds = new Set(followers.map((f) => f.id));
  const egoFollowerMarks = d.overlaps.filter((o) => (o.a === ego && fIds.has(o.b)) || (o.b === ego && fIds.has(o.a)));
  assert.deepEqual(egoFollowerMarks, [], 'no overlap marker between the braking ego and a follower');
  assert.deepEqual(egoP.overlaps.filter((o) => fIds.has(o.with)), [], 'and the library predicts none');
  // The plan note, near the plan editor.
  assert.ok(egoP.planNote, 'the library notes a plan braking harder than the training data');
  assert.ok(await page.locator('#plan-note').isVisible(), 'the plan note is shown');
  assert.equal(await page.textContent('#plan-note'), egoP.planNote.replace(/m\/s\^2/g, 'm/s²'));
  assert.ok(await page.locator('#plan-editor #plan-note').isVisible(), 'in the plan editor');
  // The card lists the answers and the overlaps.
  const perf = await page.textContent('#perf');
  assert.match(perf, new RegExp(`Answers${want.filter((p) => p.reaction).length} agents? answer a vehicle ahead`), perf);
  assert.match(perf, libPairs.length ? new RegExp(`Overlaps${libPairs.length} predicted`) : /Overlapsnone predicted/, perf);
  // The tooltip of a follower on screen says whom it answered, how hard, how far back.
  const onScreen = new Set(await page.evaluate(() => window.mfrbpState.visibleIds()));
  const f0 = followers.find((f) => onScreen.has(f.id));
  assert.ok(f0, 'a follower is on screen');
  const at = await page.evaluate((i) => window.mfrbpState.screenOf(i), f0.id);
  await page.mouse.move(at.x, at.y);
  await page.waitForSelector('#tooltip:not([hidden])');
  assert.ok((await page.textContent('#tooltip')).includes(reactionLine(f0.reaction, ego)), `the tooltip: ${await page.textContent('#tooltip')}`);
  // Its card gives the answer per level.
  const card = await page.textContent('#focus-body');
  for (const lv of f0.levels.filter((l) => l.reaction)) assert.ok(card.includes(`L${lv.level} ${reactionLine(lv.reaction, ego)}`), `the card gives level ${lv.level}'s answer: ${card}`);
  await stageShot('29b-brake-hover-follower');
  await page.mouse.move(5, 5);
  await closeShot('29b2-brake-close', ego);
  await page.mouse.move(5, 5);

  // Every level's answers on the levels view's "all": one arrow per level per answering agent, as the library says.
  await page.selectOption('#levels', 'all');
  await page.waitForTimeout(150);
  d = await drawn();
  const libAnswers = want.flatMap((p) => (p.levels || []).filter((l) => l.reaction).map((l) => `${p.id}→${l.reaction.to}@L${l.level}${l.reaction.shiftM >= STRONG_ANSWER_M ? ' strong' : ''}`)).sort();
  assert.deepEqual(d.answers.map((a) => `${a.from}→${a.to}@L${a.level}${a.strong ? ' strong' : ''}`).sort(), libAnswers, 'an arrow per level for each answer the library gives (strong where it moved the 5 s point 0.5 m or more)');
  // The line under the road: who answers whom per level, each link one of the library's answers at that level.
  const chains = await page.$$eval('#change-line [data-chain-level]', (ss) => ss.map((s) => ({ level: Number(s.dataset.chainLevel), text: s.textContent })));
  const levelsWithAnswers = [...new Set(want.flatMap((p) => (p.levels || []).filter((l) => l.reaction).map((l) => l.level)))].sort();
  assert.deepEqual(chains.map((c) => c.level), levelsWithAnswers, `the line names the answers of each level: ${await page.textContent('#change-line')}`);
  for (const { level, text } of chains) {
    const ids = text.replace(/^L\d+: /, '').replace(/ \(\+\d+ more\)$/, '').split(' → ').map((s) => Number(s.replace('ego ', '')));
    assert.ok(ids.length >= 2, text);
    for (let k = 0; k + 1 < ids.length; k++) {
      const lv = want.find((p) => p.id === ids[k]).levels.find((l) => l.level === level);
      assert.equal(lv.reaction.to, ids[k + 1], `at level ${level}, ${ids[k]} answers ${ids[k + 1]} (${text})`);
    }
  }
  console.log(`# who answers whom: ${chains.map((c) => c.text).join(' · ')}`);
  await stageShot('29c-brake-levels-all');
  await closeShot('29c2-brake-levels-all-close', ego);
  await shot('29d-brake-page');
  await page.locator('#plan-editor').screenshot({ path: path.join(SHOTS, '29e-plan-note.png') });
  await page.selectOption('#levels', 'focus');
});

test('planning: a plan dragged into the vehicle ahead shows the predicted overlap, on the road and in the cards', async () => {
  range0 ??= (await state()).rangeM;
  await page.click('#config button[data-config="planning"]');
  await page.waitForFunction(() => window.mfrbpState.configuration === 'planning');
  await page.selectOption('#max-level', '1');
  await page.waitForFunction(() => window.mfrbpState.maxLevel === 1);
  await page.click('#plan-kinds [data-plan="keepLane"]');
  await settled();
  await page.mouse.move(5, 5);
  await page.waitForTimeout(150);
  const { scene, options, want } = await checkAgainstLibrary();
  const ego = options.ego;
  const me = scene.agents.find((a) => a.id === ego);
  const now = (a) => a.history[a.history.length - 1];
  // The vehicle ahead: the nearest predicted agent in the ego's lane in front of it.
  const ahead = scene.agents.filter((a) => a.id !== ego && a.lane === me.lane && now(a)[1] > now(me)[1] && want.some((p) => p.id === a.id))
    .sort((a, b) => now(a)[1] - now(b)[1])[0];
  assert.ok(ahead, `a predicted vehicle ahead of ego ${ego} in its lane`);
  const leader = want.find((p) => p.id === ahead.id);
  // The plan's end dragged into the middle of the leader's predicted footprint at 5 s.
  const [lx, ly] = leader.mean[24];
  const road = await page.locator('#road').boundingBox();
  const onRoad = (p) => p.x > road.x && p.x < road.x + road.width && p.y > road.y && p.y < road.y + road.height;
  let target = await page.evaluate(([x, y]) => window.mfrbpState.toScreen(x, y), [lx, ly - (ahead.length || 4.5) / 2]);
  // Where the leader's 5 s point lies past the canvas's edge, zoom out as a user would (the
  // wheel; the view keeps following the ego) until it is on the road.
  for (let k = 0; k < 4 && !onRoad(target); k++) {
    await page.mouse.move(road.x + road.width / 2, road.y + road.height / 2);
    await page.mouse.wheel(0, 200);
    await page.waitForTimeout(150);
    await page.mouse.move(5, 5);
    target = await page.evaluate(([x, y]) => window.mfrbpState.toScreen(x, y), [lx, ly - (ahead.length || 4.5) / 2]);
  }
  assert.ok(onRoad(target), `the leader's 5 s point is on the canvas (vehicle ${ahead.id}, ${leader.role} at level ${leader.level}, 5 s point ${lx.toFixed(1)}, ${ly.toFixed(1)} m; on screen ${target.x.toFixed(0)}, ${target.y.toFixed(0)}; the road ${JSON.stringify(road)})`);
  const h = (await drawn()).handles;
  await page.mouse.move(h.end.x, h.end.y);
  await page.mouse.down();
  for (let k = 1; k <= 10; k++) await page.mouse.move(h.end.x + ((target.x - h.end.x) * k) / 10, h.end.y + ((target.y - h.end.y) * k) / 10, { steps: 2 });
  await page.mouse.up();
  await settled();
  await page.mouse.move(5, 5);
  await page.waitForTimeout(150);
  assert.equal((await page.evaluate(() => window.mfrbpState.plan)).kind, 'drag');
  const after = await checkAgainstLibrary();
  const egoP = after.want.find((p) => p.id === ego);
  const withLeader = egoP.overlaps.find((o) => o.with === ahead.id);
  assert.ok(withLeader, `the library predicts the ego's plan to meet vehicle ${ahead.id} (ego's overlaps: ${JSON.stringify(egoP.overlaps)})`);
  const d = await drawn();
  const [a, b] = [ego, ahead.id].sort((x, y) => x - y);
  const mark = d.overlaps.find((o) => o.a === a && o.b === b);
  assert.ok(mark, `an overlap marker between the ego and ${ahead.id}`);
  assert.ok(Math.abs(mark.tS - withLeader.tS) < 1e-6);
  const tag = d.overlapTags.find((t) => t.text === `${a} × ${b} overlap at ${withLeader.tS.toFixed(1)} s`);
  assert.ok(tag, `labelled with the time (${d.overlapTags.map((t) => t.text)})`);
  assert.ok(tag.x > road.x && tag.x < road.x + road.width, 'the label is on the canvas');
  const egoName = (i) => (i === ego ? `ego ${i}` : `${i}`);
  assert.ok((await page.textContent('#perf')).includes(`${egoName(a)} × ${egoName(b)} at ${withLeader.tS.toFixed(1)} s`), 'the prediction card lists it');
  assert.ok((await page.textContent('#focus-body')).includes(`${ahead.id} at ${withLeader.tS.toFixed(1)} s`), 'the ego\'s card names it');
  await stageShot('30-overlap-road');
  await closeShot('30a-overlap-close', mark.at);
  await shot('30b-overlap-page');
  // Back to the recorded plan: the overlap goes with the plan that made it.
  await page.click('#plan-kinds [data-plan="recorded"]');
  await settled();
  const back = await checkAgainstLibrary();
  const still = back.want.find((p) => p.id === ego).overlaps.some((o) => o.with === ahead.id);
  assert.equal((await drawn()).overlaps.some((o) => o.a === a && o.b === b), still, 'the marker follows the library\'s answer for the new plan');
  await page.click('#reset-view'); // the default zoom again, if this test zoomed out
  await page.click('#config button[data-config="mfrbp"]');
  await setRangeNumber(range0);
  await page.waitForFunction((r) => window.mfrbpState.rangeM === r, range0);
  await settled();
  await egoWithFuture();
});

test('the timeline, the step keys and play/pause move the replay', async () => {
  const s0 = await state();
  const frames = await page.evaluate(() => window.mfrbpState.frames);
  const target = Math.min(frames - 1, s0.frame + 37);
  await page.fill('#timeline', String(target));
  await page.waitForFunction((f) => window.mfrbpState.frame === f, target);
  await settled();
  let s = await state();
  assert.equal(s.lastFrame, target, 'the shown prediction is of the new frame');
  assert.ok(s.predictions > s0.predictions || s.lastNotice, 'a new prediction arrived (or the page says why not)');
  assert.match(await page.textContent('#time'), new RegExp(`frame ${target}\\b`));
  await page.locator('#road').focus().catch(() => {});
  await page.click('.footer'); // focus out of the inputs
  await page.keyboard.press('ArrowRight');
  await page.waitForFunction((f) => window.mfrbpState.frame === f, target + 1);
  await page.keyboard.press('ArrowLeft');
  await page.waitForFunction((f) => window.mfrbpState.frame === f, target);
  await page.keyboard.press('Shift+ArrowRight');
  await page.waitForFunction((f) => window.mfrbpState.frame === f, target + 10);
  await page.keyboard.press('+');
  assert.equal((await state()).speed, 2);
  await page.keyboard.press('-');
  await page.keyboard.press('-');
  assert.equal((await state()).speed, 0.5);
  await page.keyboard.press('+');
  await page.keyboard.press(' ');
  await page.waitForFunction(() => window.mfrbpState.playing);
  const f0 = (await state()).frame;
  await page.waitForFunction((f) => window.mfrbpState.frame >= f + 5, f0, { timeout: TIMEOUT });
  await page.keyboard.press(' ');
  await page.waitForFunction(() => !window.mfrbpState.playing);
  await settled();
  s = await state();
  assert.equal(s.lastFrame, s.frame, 'after pausing, the shown prediction is of the shown frame');
  // Space with the focus on the play button toggles once (not also the button's own click).
  await page.click('#play');
  await page.waitForFunction(() => window.mfrbpState.playing);
  await page.keyboard.press(' ');
  await page.waitForTimeout(150);
  assert.equal((await state()).playing, false, 'space on the focused play button pauses');
  await settled();
  await shot('06-scrubbed');
});

test('prediction times while playing, per configuration (first scene)', async () => {
  // Start where the replay has traffic for a while (the busiest 20 s window).
  const counts = await page.evaluate(() => window.mfrbpState.predictableCounts);
  const win = Math.min(200, counts.length);
  let best = 0, bestSum = -1, sum = 0;
  for (let f = 0; f < counts.length; f++) {
    sum += counts[f] - (f >= win ? counts[f - win] : 0);
    if (f >= win - 1 && sum > bestSum) { bestSum = sum; best = f - win + 1; }
  }
  while (best < counts.length - 1 && counts[best] === 0) best++;
  // The defaults: range 60 m, level 1, 1x.
  await page.click('#config button[data-config="rbp"]');
  await setRangeNumber(60);
  await page.selectOption('#max-level', '1');
  await page.fill('#timeline', String(best));
  await page.selectOption('#speed', '1');
  await settled();
  await egoWithFuture(); // so that the ego-centric configurations keep their ego while playing
  for (const config of ['rbp', 'mfrbp', 'planning']) {
    await page.click(`#config button[data-config="${config}"]`);
    await page.fill('#timeline', String(best));
    await settled();
    const n0 = await page.evaluate((c) => window.mfrbpState.predictTimes[c].length, config);
    await page.click('#play');
    await page.waitForFunction(({ c, n }) => {
      const s = window.mfrbpState;
      return s.predictTimes[c].length >= n + 20 || !s.playing || /^Ego/.test(s.lastNotice || '');
    }, { c: config, n: n0 }, { timeout: 90_000 });
    await page.click('#play');
    await page.waitForFunction(() => !window.mfrbpState.playing);
    await settled();
    const all = (await page.evaluate((c) => window.mfrbpState.predictTimes[c], config)).slice(n0).filter((t) => t.playing);
    assert.ok(all.length >= 5, `${config}: predictions arrived while playing (${all.length})`);
    const med = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[s.length >> 1]; };
    timings[config] = {
      scene: index[0].name, rangeM: 60, maxLevel: 1, startFrame: best, predictions: all.length,
      medianMs: Math.round(med(all.map((t) => t.ms)) * 10) / 10,
      medianAgentsInScene: med(all.map((t) => t.agents)), medianPredictedAgents: med(all.map((t) => t.predicted)),
      framesCovered: all[all.length - 1].frame - all[0].frame,
    };
    console.log(`# timing ${config}: ${JSON.stringify(timings[config])}`);
  }
  // Playing skips frames rather than queueing them: at 4x (a frame every 25 ms) L1-RBP
  // answers fewer frames than are shown (unless the pool keeps up, and the indicator says
  // so); the predictions shown are each of a later frame than the last, though the pool's
  // workers answer out of order.
  await page.click('#config button[data-config="rbp"]');
  await page.fill('#timeline', String(best));
  await settled();
  await page.selectOption('#speed', '4');
  const n0 = await page.evaluate(() => window.mfrbpState.predictTimes.rbp.length);
  const f0 = (await state()).frame;
  await page.click('#play');
  await page.waitForTimeout(2500);
  await page.click('#play');
  await settled();
  const f1 = (await state()).frame;
  const frames = await page.evaluate(() => window.mfrbpState.shownFrames());
  const keepup = await page.evaluate(() => window.mfrbpState.keepup);
  assert.ok(f1 - f0 >= 30, `4x advanced the replay (${f1 - f0} frames)`);
  assert.ok(frames.length > 3, `predictions were shown (${frames.length})`);
  if (keepup.onTime < 1) assert.ok(frames.length < f1 - f0, `frames were skipped: ${frames.length} predictions shown for ${f1 - f0} frames`);
  assert.ok(frames.every((f, k) => k === 0 || f > frames[k - 1]), `each prediction shown is of a later frame: ${frames}`);
  await page.selectOption('#speed', '1');
  await page.click('#config button[data-config="mfrbp"]');
  await settled();
});

test('an NGSIM file opened through the file input is read and predicted', async () => {
  assert.ok(UPLOAD && fs.existsSync(UPLOAD), 'MFRBP_UPLOAD_FILE names a generated NGSIM file');
  const n0 = (await state()).predictions;
  await page.setInputFiles('#file', UPLOAD);
  await page.waitForFunction((name) => (window.mfrbpState.replayName || '').includes(name), path.basename(UPLOAD), { timeout: TIMEOUT });
  await settled();
  const s = await state();
  assert.ok(s.sceneKey.startsWith('file:'));
  assert.match(await page.inputValue('#scene'), /^file:/);
  if (!s.lastNotice) {
    assert.ok(s.predictions > n0, 'the opened file was predicted');
    await checkAgainstLibrary();
  }
  assert.equal(await page.locator('.error').count(), 0, 'no error shown');
  await shot('07-file-opened');
  // The same file dropped on the page: a second entry under "Opened files".
  const options0 = await page.locator('#scene option[value^="file:"]').count();
  await page.evaluate(async (text) => {
    const dt = new DataTransfer();
    dt.items.add(new File([text], 'dropped-us101.csv', { type: 'text/csv' }));
    for (const type of ['dragenter', 'dragover', 'drop']) {
      document.body.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
    }
  }, fs.readFileSync(UPLOAD, 'utf8'));
  await page.waitForFunction(() => (window.mfrbpState.replayName || '').includes('dropped-us101.csv'), null, { timeout: TIMEOUT });
  await settled();
  assert.equal(await page.locator('#scene option[value^="file:"]').count(), options0 + 1);
  assert.ok(await page.locator('#drop').isHidden(), 'the drop overlay is gone');
});

test('a malformed file is reported in the page', async () => {
  await page.setInputFiles('#file', { name: 'broken.csv', mimeType: 'text/csv', buffer: Buffer.from('Vehicle_ID,Frame_ID\n1,2,3\n') });
  await page.waitForSelector('.error', { timeout: TIMEOUT });
  const text = await page.textContent('.error');
  assert.match(text, /broken\.csv/, `the message names the file: ${text}`);
  await shot('08-parse-error');
  await page.click('.error button');
  assert.equal(await page.locator('.error').count(), 0);
});

test('a file over the size limit is refused before it is read, naming its size, the limit and what to do', async () => {
  assert.ok(BIG && fs.existsSync(BIG), 'MFRBP_BIG_FILE names a sparse file over 512 MB');
  const size = fs.statSync(BIG).size;
  assert.ok(size > 512 * 2 ** 20, `the file is over the limit (${size} bytes)`);
  const s0 = await state();
  const heap0 = await page.evaluate(() => performance.memory ? performance.memory.usedJSHeapSize : null);
  await page.setInputFiles('#file', BIG); // by path: Playwright hands Chromium the file, it is not read here
  await page.waitForSelector('.error', { timeout: TIMEOUT });
  const text = await page.textContent('.error');
  const name = path.basename(BIG);
  assert.match(text, new RegExp(`${name.replace('.', '\\.')} is too large`), `the message names the file: ${text}`);
  assert.match(text, new RegExp(`${(size / 2 ** 20).toFixed(1)} MB`), `the message names the size: ${text}`);
  assert.match(text, /at most 512 MB/, `and the limit: ${text}`);
  assert.match(text, /Cut it into smaller files.*mfrbp export-scenes --data DIR/s, `and what to do: ${text}`);
  const s = await state();
  assert.equal(s.sceneKey, s0.sceneKey, 'the open scene stays');
  assert.equal(await page.evaluate(() => window.mfrbpState.busy), false, 'nothing was sent to the worker');
  assert.doesNotMatch(await page.textContent('#engine-text'), /Reading/, 'the file was not read');
  const heap1 = await page.evaluate(() => performance.memory ? performance.memory.usedJSHeapSize : null);
  if (heap0 !== null) assert.ok(heap1 - heap0 < 64 * 2 ** 20, `the page's heap did not take the file (${((heap1 - heap0) / 2 ** 20).toFixed(1)} MB more)`);
  await page.click('.error button');
  await settled();
});

test('the URL restores scene, frame, ego, range, configuration and level', async () => {
  await page.selectOption('#scene', `scene:${index[0].path}`);
  await page.waitForFunction((name) => window.mfrbpState.replayName === name, index[0].name);
  await settled();
  await page.click('#config button[data-config="mfrbp"]');
  await page.selectOption('#max-level', '2');
  await setRangeNumber(70);
  await page.fill('#timeline', String((await state()).frame + 12));
  await settled();
  // A different ego, from the table (its rows make an agent the ego).
  const other = await page.evaluate(() => {
    const s = window.mfrbpState;
    const row = [...document.querySelectorAll('#agents tbody tr[data-id]')].find((r) => Number(r.dataset.id) !== s.ego);
    return row ? Number(row.dataset.id) : null;
  });
  if (other !== null) {
    await page.click(`#agents tbody tr[data-id="${other}"]`);
    await page.waitForFunction((id) => window.mfrbpState.ego === id, other);
  }
  await settled();
  const want = await state();
  await page.waitForFunction(() => /range=70/.test(location.hash) && /level=2/.test(location.hash) && new RegExp(`ego=${window.mfrbpState.ego}\\b`).test(location.hash));
  const url = page.url();
  const second = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  watch(second);
  await second.goto(url);
  await second.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(second);
  const got = await state(second);
  for (const k of ['replayName', 'frame', 'ego', 'rangeM', 'configuration', 'maxLevel']) {
    assert.deepEqual(got[k], want[k], `${k} restored from ${url}`);
  }
  assert.equal(await second.inputValue('#range-number'), '70');
  await shot('09-restored-from-url', second);
  await second.close();
});

/** Samples `fn` (run in the page) on every animation frame until `until` is true there, or `ms` pass. */
async function sample(fn, until, ms = 15_000) {
  return page.evaluate(({ fn, until, ms }) => new Promise((resolve) => {
    const f = new Function(`return (${fn})()`), u = new Function(`return (${until})()`);
    const out = [], t0 = performance.now();
    const loop = () => {
      out.push(f());
      if (u() || performance.now() - t0 > ms) resolve(out); else requestAnimationFrame(loop);
    };
    loop();
  }), { fn: fn.toString(), until: until.toString(), ms });
}

test('when the ego\'s recorded track ends, the page picks a vehicle near it and says so', async () => {
  await page.click('#config button[data-config="mfrbp"]');
  await page.selectOption('#max-level', '1');
  await page.selectOption('#speed', '2');
  await settled();
  // The predicted agent whose track ends soonest (but not at once) becomes the ego.
  const pick = await page.evaluate(() => {
    const s = window.mfrbpState;
    const ids = s.lastPredictions.map((p) => p.id).filter((id) => s.remainingFrames(id) >= 3);
    ids.sort((a, b) => s.remainingFrames(a) - s.remainingFrames(b));
    return ids.length ? { id: ids[0], end: s.frame + s.remainingFrames(ids[0]) } : null;
  });
  assert.ok(pick, 'a predicted agent stays on the road a few frames');
  await page.click(`#agents tbody tr[data-id="${pick.id}"]`);
  await page.waitForFunction((id) => window.mfrbpState.ego === id, pick.id);
  await settled();
  await page.click('#play');
  await page.waitForFunction((id) => window.mfrbpState.ego !== id || !window.mfrbpState.playing, pick.id, { timeout: TIMEOUT });
  await page.click('#play');
  const sw = await page.evaluate(() => window.mfrbpState.lastEgoSwitch);
  assert.ok(sw, 'the page changed the ego itself');
  assert.equal(sw.from, pick.id);
  assert.ok(sw.frame >= pick.end, `at the end of its recorded track or after (frame ${sw.frame})`);
  assert.equal(sw.text, `Ego ${pick.id}'s recorded track ends at frame ${pick.end}; ego is now ${sw.to}.`);
  assert.ok(await page.locator('#notice').isVisible(), 'the notice is shown');
  assert.equal(await page.textContent('#notice'), sw.text);
  await settled();
  const s = await state();
  assert.equal(s.ego, sw.to);
  assert.equal(s.lastNotice, null, 'the page goes on predicting');
  const { options, agents } = await page.evaluate(() => ({ options: window.mfrbpState.lastOptions, agents: window.mfrbpState.lastScene.agents.map((a) => a.id) }));
  assert.equal(options.ego, sw.to, 'the prediction is for the new ego');
  assert.ok(agents.includes(sw.to), 'the new ego has 3 s of history');
  assert.ok(await page.evaluate((id) => window.mfrbpState.remainingFrames(id) > 0, sw.to), 'the new ego has a recorded future');
  await shot('10-ego-track-ended');
  await page.selectOption('#speed', '1');
});

test('stretches with nothing to predict are marked on the timeline and skipped while playing', async () => {
  const { runs, counts, frames } = await page.evaluate(() => ({
    runs: window.mfrbpState.emptyRuns, counts: window.mfrbpState.predictableCounts, frames: window.mfrbpState.frames,
  }));
  // The runs are exactly the frames with no vehicle with 3 s of history.
  const empty = counts.map((n) => n === 0);
  assert.deepEqual(runs.flatMap(({ from, to }) => Array.from({ length: to - from + 1 }, (_, k) => from + k)), empty.flatMap((e, f) => (e ? [f] : [])));
  const marks = await page.$$eval('#timeline-gaps span', (ss) => ss.map((x) => ({ from: Number(x.dataset.from), to: Number(x.dataset.to), w: x.getBoundingClientRect().width })));
  assert.deepEqual(marks.map(({ from, to }) => ({ from, to })), runs, 'each empty stretch is marked on the timeline');
  assert.ok(marks.every((m) => m.w >= 1), 'the marks are drawn');
  const run = runs.find((r) => r.to < frames - 2);
  assert.ok(run, 'the replay has an empty stretch before its end (the first 3 s at least)');
  // Playing from just before it jumps over it.
  await page.fill('#timeline', String(Math.max(0, run.from - 3)));
  await settled();
  const start = (await state()).frame;
  await page.evaluate((to) => { window.__skipTo = to + 2; }, run.to);
  await page.click('#play');
  const frames2 = await sample(() => window.mfrbpState.frame, () => window.mfrbpState.frame > window.__skipTo || !window.mfrbpState.playing, 20_000);
  await page.click('#play');
  const landed = frames2.filter((f) => f >= run.from && f <= run.to && f !== start);
  assert.deepEqual(landed, [], `playing from frame ${start} skips frames ${run.from}-${run.to} (shown: ${[...new Set(frames2)].join(',')})`);
  assert.ok(frames2[frames2.length - 1] > run.to, 'and plays on after it');
  // Stepping lands on it.
  const into = run.from > 0 ? run.from - 1 : 1;
  await page.fill('#timeline', String(into));
  await settled();
  await page.click('.footer');
  await page.keyboard.press(run.from > 0 ? 'ArrowRight' : 'ArrowLeft');
  await page.waitForFunction((f) => window.mfrbpState.frame === f, run.from);
  await settled();
  assert.match((await state()).lastNotice || '', /No vehicle has 3 s of history/);
  await shot('11-empty-stretch');
});

test('while playing, the header status keeps its width and the prediction card describes one frame', async () => {
  await page.click('#config button[data-config="rbp"]');
  const counts = await page.evaluate(() => window.mfrbpState.predictableCounts);
  const busy = counts.findIndex((n, f) => n > 0 && counts.slice(f, f + 60).every((m) => m > 0));
  assert.ok(busy >= 0, 'the replay has 6 s with traffic');
  await page.fill('#timeline', String(busy));
  await settled();
  const measure = () => {
    const dd = (k) => [...document.querySelectorAll('#perf dt')].find((d) => d.textContent === k)?.nextElementSibling?.textContent || '';
    return {
      engine: document.getElementById('engine').getBoundingClientRect().width,
      scene: document.getElementById('scene').getBoundingClientRect().width,
      status: document.getElementById('engine-text').textContent,
      frame: dd('Frame'), road: dd('On the road'), predicted: dd('Predicted'),
    };
  };
  const idle = await page.evaluate(`(${measure})()`);
  await page.click('#play');
  await page.evaluate(() => { window.__n0 = window.mfrbpState.predictTimes.rbp.length; });
  const rows = await sample(measure, () => window.mfrbpState.predictTimes.rbp.length >= window.__n0 + 15 || !window.mfrbpState.playing, 20_000);
  await page.click('#play');
  await settled();
  assert.ok(rows.some((r) => /^Predicting frame/.test(r.status)), 'the status said it was predicting');
  assert.match(idle.status, /^Model ready/);
  rows.push(idle);
  assert.equal(new Set(rows.map((r) => r.engine.toFixed(1))).size, 1, `the status keeps one width: ${[...new Set(rows.map((r) => r.engine))]}`);
  assert.equal(new Set(rows.map((r) => r.scene.toFixed(1))).size, 1, `the scene menu keeps one width: ${[...new Set(rows.map((r) => r.scene))]}`);
  // L1-RBP predicts every vehicle with 3 s of history: the card's two counts agree when they are of one frame.
  const both = rows.filter((r) => /^\d+ agents/.test(r.predicted));
  assert.ok(both.length > 10, 'the card showed predictions while playing');
  for (const r of both) {
    assert.equal(Number(r.predicted.match(/^(\d+) agents/)[1]), Number(r.road.match(/(\d+) with 3 s of history/)[1]), `one frame's figures: ${r.frame} · ${r.road} · ${r.predicted}`);
  }
  await page.click('#config button[data-config="mfrbp"]');
  await settled();
});

test('the CLI hint names the file the scene download saves', async () => {
  await page.click('#perf .repro summary');
  const hint = await page.textContent('#perf .repro code');
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#perf [data-download="scene"]')]);
  const name = download.suggestedFilename();
  const s = await state();
  assert.match(name, new RegExp(`-f${s.lastFrame}-scene\\.json$`));
  assert.ok(hint.startsWith(`mfrbp predict --scene ${name} --options '`), `the hint (${hint}) names ${name}`);
  const saved = JSON.parse(fs.readFileSync(await download.path(), 'utf8'));
  assert.deepEqual(saved, await page.evaluate(() => window.mfrbpState.lastScene), 'the file holds the scene predicted');
});

test('the focused vehicle\'s mode labels do not collide', async () => {
  await page.check('#show-modes');
  await settled();
  await page.mouse.move(5, 5); // no hover: the ego is the focused vehicle
  await page.waitForTimeout(150);
  const labels = await page.evaluate(() => window.mfrbpState.modeLabels());
  const road = await page.locator('#road').boundingBox();
  const policy = await page.evaluate(() => window.mfrbpState.lastPredictions.find((p) => p.id === window.mfrbpState.ego)?.policy);
  if (policy === 'CSP' || policy === 'FC-CSP') assert.ok(labels.length >= 1, 'the ego\'s modes are labelled');
  for (const [k, a] of labels.entries()) {
    assert.ok(a.x >= road.x && a.y >= road.y && a.x + a.w <= road.x + road.width && a.y + a.h <= road.y + road.height, `label ${a.text} inside the road view`);
    for (const b of labels.slice(k + 1)) {
      const apart = a.x + a.w <= b.x || b.x + b.w <= a.x || a.y + a.h <= b.y || b.y + b.h <= a.y;
      assert.ok(apart, `labels ${a.text} and ${b.text} do not overlap: ${JSON.stringify([a, b])}`);
    }
  }
  await stageShot('12-modes');
  await page.uncheck('#show-modes');
  await settled();
});

test('a vehicle under the lane-number strip at the left is shown and can be hovered', async () => {
  const road = await page.locator('#road').boundingBox();
  const target = await page.evaluate(({ left, right }) => {
    const s = window.mfrbpState;
    const c = s.visibleIds().map((id) => ({ id, at: s.screenOf(id) })).filter(({ at }) => at && at.x > left + 200 && at.x < right - 100);
    return c[0] || null;
  }, { left: road.x, right: road.x + road.width });
  assert.ok(target, 'a vehicle is on the road view');
  // Drag the road so that the vehicle's centre lies in the strip (26 px from the left edge).
  const dx = road.x + 26 - target.at.x;
  const y = target.at.y;
  await page.mouse.move(target.at.x + 40, y);
  await page.mouse.down();
  await page.mouse.move(target.at.x + 40 + dx / 2, y, { steps: 4 });
  await page.mouse.move(target.at.x + 40 + dx, y, { steps: 4 });
  await page.mouse.up();
  await page.waitForTimeout(150);
  const at = await page.evaluate((id) => window.mfrbpState.screenOf(id), target.id);
  assert.ok(at && Math.abs(at.x - (road.x + 26)) < 3, `the vehicle's centre is under the strip (${JSON.stringify(at)})`);
  assert.ok((await page.evaluate(() => window.mfrbpState.visibleIds())).includes(target.id), 'it counts as shown');
  await page.mouse.move(at.x, at.y);
  await page.waitForSelector('#tooltip:not([hidden])');
  assert.match(await page.textContent('#tooltip'), new RegExp(`Vehicle ${target.id}(?!\\d)`));
  await stageShot('13-under-lane-strip');
  await page.mouse.move(5, 5);
  await page.click('#reset-view');
});

test('on a phone (390 and 360 px wide) nothing scrolls sideways, the controls fit and a tap picks a vehicle', async () => {
  const ctx = await browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true, deviceScaleFactor: 2 });
  const phone = await ctx.newPage();
  watch(phone);
  await phone.goto(URL_);
  await phone.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(phone);
  // With the imported weights' longer label (weights/imported-cslstm/rbp).
  const weightsDir = path.join(ROOT, 'weights/imported-cslstm/rbp');
  await phone.setInputFiles('#weights-files', ['config.json', 'csp.safetensors', 'fccsp.safetensors', 'LICENSE'].map((n) => path.join(weightsDir, n)));
  await phone.waitForFunction(() => window.mfrbpState.weights.kind === 'imported', null, { timeout: TIMEOUT });
  await settled(phone);
  for (const width of [390, 360]) {
    await phone.setViewportSize({ width, height: 844 });
    await phone.waitForTimeout(150);
    const layout = await phone.evaluate((vw) => {
      const box = (e) => { const r = e.getBoundingClientRect(); return { left: r.left, right: r.right }; };
      const clipped = (e) => e.scrollWidth > e.clientWidth + 1;
      const time = document.getElementById('time');
      return {
        scrollWidth: document.documentElement.scrollWidth,
        outside: [...document.querySelectorAll('header *, .controls *, .transport *, .view-bar *, .panels .card')]
          .filter((e) => e.getClientRects().length && !e.closest('.visually-hidden, option, .table-wrap'))
          .filter((e) => { const r = box(e); return r.left < -0.5 || r.right > vw + 0.5; }).map((e) => e.id || e.className || e.tagName),
        clipped: [...document.querySelectorAll('.control > label, .control > .label, #config button, .button, #share')].filter(clipped).map((e) => e.textContent.trim()),
        timeLines: time.getBoundingClientRect().height / parseFloat(getComputedStyle(time).lineHeight),
      };
    }, width);
    assert.ok(layout.scrollWidth <= width, `the page is ${layout.scrollWidth} px wide in a ${width} px viewport`);
    assert.deepEqual(layout.outside, [], `at ${width} px every control lies within the viewport`);
    assert.deepEqual(layout.clipped, [], `at ${width} px no label or button is clipped`);
    assert.ok(layout.timeLines < 1.6, `at ${width} px the time readout is one line (${layout.timeLines.toFixed(2)} lines)`);
  }
  await phone.setViewportSize({ width: 390, height: 844 });
  await phone.waitForTimeout(150);
  await shot('14-phone-390', phone);
  await phone.locator('.weights-control').screenshot({ path: path.join(SHOTS, '14b-phone-weights.png') });
  // A tap a few pixels in front of a car (a finger is larger than a car) makes it the ego;
  // a car is chosen that no other car's margin reaches there. (The weights' screenshot
  // scrolled to the settings, which on a phone follow the road: back to the top.)
  await phone.evaluate(() => window.scrollTo(0, 0));
  const target = await phone.evaluate(() => {
    const s = window.mfrbpState;
    const ids = new Set(s.lastScene.agents.map((a) => a.id));
    const road = document.getElementById('road').getBoundingClientRect();
    const boxes = s.visibleIds().map((id) => ({ id, b: s.boxOf(id) }));
    const tapOf = (b) => ({ x: b.right + 5, y: (b.top + b.bottom) / 2 });
    const near = (o, p) => p.x > o.left - 14 && p.x < o.right + 14 && p.y > o.top - 14 && p.y < o.bottom + 14;
    const free = boxes.filter(({ id, b }) => ids.has(id) && id !== s.ego && b.left > road.left + 60 && b.right < road.right - 20
      && boxes.every((o) => o.id === id || !near(o.b, tapOf(b))));
    return free.length ? { id: free[0].id, ...tapOf(free[0].b), w: free[0].b.right - free[0].b.left } : null;
  });
  assert.ok(target, 'a predictable vehicle with room in front of it is on the phone\'s road view');
  assert.ok(target.w >= 20, `a car is drawn ${target.w.toFixed(0)} px long on the phone`);
  await phone.touchscreen.tap(target.x, target.y);
  await phone.waitForFunction((id) => window.mfrbpState.ego === id, target.id, { timeout: TIMEOUT });
  await settled(phone);
  await shot('15-phone-tapped', phone);

  // Two fingers pinching from 120 to 60 px apart zoom out by 2 (real touch events, by CDP):
  // more road and more vehicles on screen, the ego unchanged (a pinch is not a tap).
  const before = await phone.evaluate(() => ({ zoom: window.mfrbpState.zoom, shown: window.mfrbpState.visibleIds().length, ego: window.mfrbpState.ego }));
  const road = await phone.locator('#road').boundingBox();
  const [cx, cy] = [road.x + road.width / 2, road.y + road.height / 2];
  const cdp = await ctx.newCDPSession(phone);
  const fingers = (half) => [{ x: cx - half, y: cy, id: 1 }, { x: cx + half, y: cy, id: 2 }];
  await cdp.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: fingers(60) });
  for (let half = 55; half >= 30; half -= 5) await cdp.send('Input.dispatchTouchEvent', { type: 'touchMove', touchPoints: fingers(half) });
  await cdp.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
  await phone.waitForTimeout(150);
  const after = await phone.evaluate(() => ({ zoom: window.mfrbpState.zoom, shown: window.mfrbpState.visibleIds().length, ego: window.mfrbpState.ego }));
  assert.ok(Math.abs(after.zoom / before.zoom - 0.5) < 0.03, `a pinch from 120 to 60 px halves the zoom: ${before.zoom.toFixed(2)} -> ${after.zoom.toFixed(2)} px/m`);
  assert.ok(after.shown > before.shown, `more vehicles on screen after zooming out: ${before.shown} -> ${after.shown}`);
  assert.equal(after.ego, before.ego, 'the pinch did not pick another ego');
  await shot('15b-phone-pinched', phone);
  await ctx.close();
});

test('on a phone, the plan editor fits and a maneuver re-predicts (before and after)', async () => {
  const ctx = await browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true, deviceScaleFactor: 2 });
  const phone = await ctx.newPage();
  watch(phone);
  await phone.goto(`${URL_}#config=planning&plan=keepLane`);
  await phone.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(phone);
  assert.deepEqual(await phone.evaluate(() => window.mfrbpState.plan), { kind: 'keepLane' }, 'the link\'s plan');
  const overflow = () => phone.evaluate(() => ({
    scrollWidth: document.documentElement.scrollWidth,
    outside: [...document.querySelectorAll('.plan-editor *')].filter((e) => e.getClientRects().length)
      .filter((e) => { const r = e.getBoundingClientRect(); return r.left < -0.5 || r.right > window.innerWidth + 0.5; }).map((e) => e.id || e.textContent.trim()),
  }));
  assert.deepEqual(await overflow(), { scrollWidth: 390, outside: [] }, 'the plan editor fits a 390 px phone');
  // The viewport (390 x 844) from the plan editor down: the maneuvers, the road, what moved.
  const viewShot = async (name) => {
    await phone.evaluate(() => document.getElementById('plan-editor').scrollIntoView());
    await phone.waitForTimeout(150);
    await phone.screenshot({ path: path.join(SHOTS, `${name}.png`) });
  };
  await viewShot('24-phone-plan-before');
  await phone.tap('#plan-kinds [data-plan="brake"]');
  await phone.waitForFunction(() => window.mfrbpState.plan.kind === 'brake');
  await settled(phone);
  assert.equal(await phone.evaluate(() => window.mfrbpState.lastOp), 'update');
  assert.ok(await phone.locator('#plan-param').isVisible(), 'the deceleration control is shown');
  assert.deepEqual(await overflow(), { scrollWidth: 390, outside: [] }, 'and with the maneuver\'s control');
  await viewShot('25-phone-plan-after');
  await phone.setViewportSize({ width: 360, height: 780 });
  await phone.waitForTimeout(150);
  assert.deepEqual(await overflow(), { scrollWidth: 360, outside: [] }, 'and at 360 px');
  await ctx.close();
});

// ---------------------------------------------------------------- the inference worker's crashes
// Each on a page of its own, opened with ?test (window.mfrbpTest.crashWorker: an uncaught
// exception, a real wasm trap, a worker that never answers) and a 5 s watchdog.

async function testPage() {
  const p = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  watch(p);
  await p.goto(new URL('?test&watchdog=5000', URL_).href);
  await p.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  await settled(p);
  return p;
}

const crashInfo = (p) => p.evaluate(() => ({ restarts: window.mfrbpState.workerRestarts, dead: window.mfrbpState.workerDead, crash: window.mfrbpState.lastCrash }));

async function crashAndWait(p, how, restarts) {
  await p.evaluate((h) => window.mfrbpTest.crashWorker(h), how);
  await p.waitForFunction((n) => window.mfrbpState.workerRestarts === n, restarts, { timeout: TIMEOUT });
}

/** Moves the replay to frame `f` and waits for its prediction. */
async function toFrame(p, f) {
  const n = (await state(p)).predictions;
  await p.fill('#timeline', String(f));
  await p.waitForFunction(([fr, k]) => window.mfrbpState.lastFrame === fr && window.mfrbpState.predictions > k, [f, n], { timeout: TIMEOUT });
  await settled(p);
}

test('the inference worker crashes (an uncaught exception, then a stuck worker): the page says so, restarts it and goes on', async () => {
  const p = await testPage();
  const s0 = await state(p);
  assert.equal((await crashInfo(p)).restarts, 0);
  await crashAndWait(p, 'throw', 1);
  let text = await p.textContent('.error');
  assert.match(text, /The inference worker crashed.*uncaught exception.*test crash.*restarting it/s, `the page says so: ${text}`);
  await settled(p);
  assert.match(await p.textContent('#engine-text'), /Model ready/, 'the new worker is ready');
  let s = await state(p);
  for (const k of ['sceneKey', 'frame', 'ego', 'rangeM', 'configuration', 'maxLevel', 'lastFrame']) assert.equal(s[k], s0[k], `the same ${k} as before the crash`);
  // The new worker answers, as the library does.
  await toFrame(p, s0.frame + 1);
  await checkAgainstLibrary(predictor, p);
  await shot('27-worker-restarted', p);

  // A stuck worker (a busy loop: alive, never answering): the watchdog replaces it and the request in flight is sent again.
  await p.click('.error button');
  await p.evaluate(() => window.mfrbpTest.crashWorker('hang'));
  const range = s0.rangeM + 15;
  await p.fill('#range-number', String(range));
  await p.press('#range-number', 'Enter');
  await p.waitForFunction(() => window.mfrbpState.workerRestarts === 2, null, { timeout: TIMEOUT });
  text = await p.textContent('.error');
  assert.match(text, /The inference worker crashed.*no answer for 5 s.*restarting it \(restart 2\)/s, `the page says so: ${text}`);
  await settled(p);
  s = await state(p);
  assert.equal(s.rangeM, range);
  assert.equal((await p.evaluate(() => window.mfrbpState.lastOptions)).rangeM, range, 'the request in flight was answered by the new worker');
  await checkAgainstLibrary(predictor, p);
  assert.equal((await crashInfo(p)).dead, false);
  await p.close();
});

test('with imported weights, a wasm trap restarts the worker and the imported weights run again', async () => {
  const dir = path.join(ROOT, 'weights/imported-cslstm/rbp');
  const rd = (n) => fs.readFileSync(path.join(dir, n));
  const config = JSON.parse(rd('config.json').toString('utf8'));
  const imported = lib.Predictor.fromSafetensors(rd('config.json').toString('utf8'), rd('csp.safetensors'), rd('fccsp.safetensors'));
  const p = await testPage();
  await p.setInputFiles('#weights-files', ['config.json', 'csp.safetensors', 'fccsp.safetensors', 'LICENSE'].map((n) => path.join(dir, n)));
  await p.waitForFunction(() => window.mfrbpState.weights.kind === 'imported', null, { timeout: TIMEOUT });
  await settled(p);
  const before_ = await checkAgainstLibrary(imported, p);
  const preds0 = await p.evaluate(() => window.mfrbpState.lastPredictions);
  const s0 = await state(p);

  await crashAndWait(p, 'trap', 1);
  const text = await p.textContent('.error');
  assert.match(text, /The inference worker crashed.*WebAssembly trap.*unreachable.*same settings and weights/s, `the page names the trap: ${text}`);
  await settled(p);
  const w = await p.evaluate(() => window.mfrbpState.weights);
  assert.equal(w.kind, 'imported', 'the page still says the imported weights run');
  assert.ok((await p.textContent('#weights-name')).includes(config.imported_from.sha256.slice(0, 12)), 'the header still names them');
  // The new worker predicts with them: another frame as the imported predictor does, and otherwise than the embedded one...
  await toFrame(p, s0.frame + 1);
  const { scene, options } = await checkAgainstLibrary(imported, p);
  const moved = worstMeanDiff(await p.evaluate(() => window.mfrbpState.lastPredictions), predictor.predict(scene, options));
  assert.ok(moved > 0.05, `after the restart the predictions differ from the embedded weights' (largest difference ${moved.toFixed(3)} m)`);
  // ...and the frame of the crash again, with the very predictions of before it.
  await toFrame(p, s0.frame);
  assert.deepEqual(await p.evaluate(() => window.mfrbpState.lastScene), before_.scene);
  assert.ok(worstMeanDiff(await p.evaluate(() => window.mfrbpState.lastPredictions), preds0) < 1e-6, 'the same predictions as before the crash');
  assert.match(await p.textContent('#perf'), new RegExp(config.imported_from.sha256), 'the prediction card names the imported weights');
  imported.free();
  await p.close();
});

test('a worker that keeps crashing is not restarted forever: after 3 crashes in 30 s the page stops and offers a reload', async () => {
  const p = await testPage();
  const t0 = Date.now();
  await crashAndWait(p, 'throw', 1);
  await settled(p);
  await crashAndWait(p, 'trap', 2);
  await settled(p);
  await p.evaluate(() => window.mfrbpTest.crashWorker('throw'));
  await p.waitForFunction(() => window.mfrbpState.workerDead, null, { timeout: TIMEOUT });
  assert.ok(Date.now() - t0 < 30_000, `the three crashes came within 30 s (${Date.now() - t0} ms)`);
  const info = await crashInfo(p);
  assert.equal(info.restarts, 2, 'no third restart');
  const banner = p.locator('.error', { hasText: 'keeps crashing' });
  assert.match(await banner.textContent(), /crashed 3 times in 30 s.*not restarted again.*Reload the page/s);
  assert.match(await p.textContent('#engine-text'), /reload the page/i);
  // Nothing more is asked of a worker: a new frame is not predicted, and the page does not throw.
  const n = (await state(p)).predictions;
  await p.fill('#timeline', String((await state(p)).frame + 1));
  await p.waitForTimeout(1500);
  assert.equal((await state(p)).predictions, n, 'no prediction without a worker');
  assert.equal((await crashInfo(p)).restarts, 2, 'still no restart');
  await shot('28-worker-stopped', p);
  // The banner's action reloads the page, which starts afresh.
  await Promise.all([p.waitForNavigation(), banner.locator('button.action', { hasText: 'Reload the page' }).click()]);
  await p.waitForFunction(() => document.documentElement.dataset.ready === 'true', null, { timeout: TIMEOUT });
  assert.deepEqual(await crashInfo(p), { restarts: 0, dead: false, crash: null });
  await p.close();
});

test('no console errors, page errors or failed requests', () => {
  assert.deepEqual(problems, []);
});
