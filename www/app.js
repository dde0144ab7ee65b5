// The MFRBP demo page: replays NGSIM scenes, sends each frame's scene to the inference worker
// (worker.js, the wasm library) and draws what comes back. Plain ES modules, no framework.

import { ReplayIndex, HISTORY_FRAMES, DEFAULT_LENGTH_M, DEFAULT_WIDTH_M, errorsOf, headingOf, speedOf } from './scene.js';
import { View, COLORS, GUTTER, drawRoadView, drawOverview, carCentre } from './draw.js';

const $ = (id) => document.getElementById(id);
const el = {
  engine: $('engine'), engineText: $('engine-text'), errors: $('errors'),
  scene: $('scene'), file: $('file'), fileEmpty: $('file-empty'), config: $('config'), maxLevel: $('max-level'),
  rangeControl: $('range-control'), configHelp: $('config-help'), rangeSlider: $('range-slider'), rangeNumber: $('range-number'), rangeHint: $('range-hint'),
  overview: $('overview'), wrap: $('canvas-wrap'), road: $('road'), tooltip: $('tooltip'), notice: $('notice'),
  empty: $('empty'), drop: $('drop'), legend: $('legend'),
  showTruth: $('show-truth'), showPaths: $('show-paths'), uncertainty: $('uncertainty'), showModes: $('show-modes'),
  latScale: $('lat-scale'), follow: $('follow'), resetView: $('reset-view'),
  stepBack: $('step-back'), play: $('play'), stepForward: $('step-forward'), speed: $('speed'), timeline: $('timeline'),
  time: $('time'), share: $('share'),
  focusTitle: $('focus-title'), focusBody: $('focus-body'), accuracy: $('accuracy'), perf: $('perf'),
  agentsBody: document.querySelector('#agents tbody'), agentsCount: $('agents-count'),
};

const CONFIGS = ['rbp', 'mfrbp', 'planning'];
const SPEEDS = [0.25, 0.5, 1, 2, 4];
const RANGE_MIN = 10, RANGE_MAX = 200;
const LAT_NAMES = ['keep lane', 'left', 'right'];
const LON_NAMES = ['normal', 'braking'];

const state = {
  scenes: [], // index.json entries
  files: [], // { key, label, replay } opened in the page
  index: null, // ReplayIndex of the current replay
  sceneKey: null, // 'scene:PATH' or 'file:N'
  frame: 0,
  playing: false,
  speed: 1,
  ego: null,
  rangeM: 60,
  configuration: 'mfrbp',
  maxLevel: 1,
  opts: { showTruth: true, showPaths: true, uncertainty: 'all', showModes: false },
  hover: null,
  workerReady: false,
  inFlight: null, // { id, key, frame, scene, options }
  requestedKey: null, // the key of the last request made (or settled without one)
  last: null, // { key, sceneKey, frame, scene, options, predictions, byId, ms, errors, notice }
  predictions: 0,
  lastError: null,
  times: { rbp: [], mfrbp: [], planning: [] },
  load: null, // { compileMs, modelMs }
  acc: null, // running errors since the last change: { key, sq[5], n[5], frames:Set }
  toast: null,
};

const view = new View();
let follow = true;
let reqSeq = 0;
let resolveReady;
window.mfrbpReady = new Promise((r) => { resolveReady = r; });

// ---------------------------------------------------------------- errors and status

function showError(title, message) {
  console.warn(`${title}: ${message}`);
  state.lastError = { title, message };
  for (const node of el.errors.children) {
    if (node.dataset.message === message) {
      const n = Number(node.dataset.count || 1) + 1;
      node.dataset.count = n;
      node.querySelector('.count').textContent = `×${n}`;
      return;
    }
  }
  const node = document.createElement('div');
  node.className = 'error';
  node.dataset.message = message;
  node.innerHTML = '<strong></strong><span class="msg"></span><span class="count"></span><button type="button" aria-label="Dismiss">×</button>';
  node.querySelector('strong').textContent = title;
  node.querySelector('.msg').textContent = message;
  node.querySelector('button').addEventListener('click', () => node.remove());
  el.errors.append(node);
  while (el.errors.children.length > 4) el.errors.firstElementChild.remove();
}

function setEngine(kind, text) {
  el.engine.dataset.state = kind;
  el.engineText.textContent = text;
}

function engineIdle() {
  if (!state.workerReady) return;
  const ms = state.load ? ` · loaded in ${Math.round(state.load.compileMs + state.load.modelMs)} ms` : '';
  setEngine('ready', `Model ready${ms}`);
}

function toast(text) {
  state.toast = text;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { state.toast = null; updateNotice(); }, 3500);
  updateNotice();
}

// ---------------------------------------------------------------- worker

const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
const parses = new Map();

worker.onmessage = (ev) => {
  const msg = ev.data;
  if (msg.type === 'ready') {
    state.workerReady = true;
    state.load = { compileMs: msg.compileMs, modelMs: msg.modelMs };
    engineIdle();
    requestPrediction();
    updatePerf();
  } else if (msg.type === 'fatal') {
    fatal(msg.message);
  } else if (msg.type === 'prediction' || (msg.type === 'error' && msg.op === 'predict')) {
    onPrediction(msg);
  } else if (msg.type === 'replays' || (msg.type === 'error' && msg.op === 'parse')) {
    const done = parses.get(msg.id);
    parses.delete(msg.id);
    if (done) done(msg);
  }
};
worker.onerror = (e) => {
  e.preventDefault();
  fatal(e.message || 'the inference worker could not start');
};

function fatal(message) {
  setEngine('error', 'Model not loaded');
  showError('The WebAssembly package could not be loaded',
    `${message}\nBuild it with: wasm-pack build --release --target web --out-dir www/pkg --no-default-features (or run: cargo run --release -- serve)`);
}

// ---------------------------------------------------------------- what to predict

function ranged() {
  return state.configuration === 'mfrbp' || state.configuration === 'planning';
}

/** What identifies a prediction: scene, frame and every setting it depends on. */
function currentKey() {
  if (!state.index) return null;
  let key = `${state.sceneKey}|${state.frame}|${state.configuration}|${state.maxLevel}|${state.opts.showModes}`;
  if (ranged()) key += `|${state.ego}|${state.rangeM}`;
  return key;
}

/** The request the current state calls for: { key, scene, options } or { key, notice }. */
function currentRequest() {
  const ix = state.index;
  if (!ix) return null;
  const f = state.frame;
  const key = currentKey();
  const scene = ix.sceneAt(f);
  if (!scene.agents.length) return { key, notice: 'No vehicle has 3 s of history at this frame: nothing to predict.' };
  const options = { configuration: state.configuration, maxLevel: state.maxLevel };
  if (ranged()) {
    if (state.ego === null) return { key, notice: 'Click a vehicle to make it the ego.' };
    if (!ix.isPredictable(state.ego, f)) {
      const tr = ix.track(state.ego, f);
      const why = tr ? `it has ${(tr.i * ix.frameS).toFixed(1)} s of history (3 s needed)` : 'it is not on the road';
      return { key, notice: `Ego ${state.ego} cannot be predicted at this frame: ${why}. Click another vehicle.` };
    }
    options.ego = state.ego;
    options.rangeM = state.rangeM;
    if (state.configuration === 'planning') {
      options.plan = ix.planOf(state.ego, f);
      if (!options.plan.length) {
        return { key, notice: `Ego ${state.ego} has no recorded future at this frame: planning-aware MFRBP needs its plan.` };
      }
    }
  }
  if (state.opts.showModes) options.allModes = true;
  return { key, scene, options };
}

function requestPrediction() {
  if (!state.workerReady || state.inFlight) return;
  const want = currentRequest();
  if (!want || want.key === state.requestedKey) return;
  state.requestedKey = want.key;
  if (want.notice) {
    state.last = { key: want.key, sceneKey: state.sceneKey, frame: state.frame, predictions: [], byId: new Map(), notice: want.notice, scene: null, options: null };
    onNewPrediction();
    return;
  }
  const id = ++reqSeq;
  state.inFlight = { id, key: want.key, frame: state.frame, sceneKey: state.sceneKey, scene: want.scene, options: want.options };
  setEngine('busy', `Predicting frame ${state.frame} (${want.scene.agents.length} agents with 3 s of history)…`);
  worker.postMessage({ type: 'predict', id, scene: want.scene, options: want.options });
}

function onPrediction(msg) {
  const req = state.inFlight;
  state.inFlight = null;
  if (!req || req.id !== msg.id) return;
  engineIdle();
  if (msg.type === 'error') {
    showError('Prediction failed', msg.message);
    state.last = { key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: [], byId: new Map(), notice: 'The prediction failed (see the message above).' };
  } else {
    const byId = new Map(msg.predictions.map((p) => [p.id, p]));
    state.predictions += 1;
    state.times[req.options.configuration].push({ ms: msg.ms, agents: req.scene.agents.length, predicted: msg.predictions.length, frame: req.frame, playing: state.playing, scene: req.sceneKey });
    state.last = { key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: msg.predictions, byId, ms: msg.ms, notice: null };
    if (req.sceneKey === state.sceneKey && state.index) {
      state.last.errors = errorsOf(state.index, req.frame, msg.predictions);
      accumulate(state.last);
    }
    if (state.predictions === 1) {
      document.documentElement.dataset.ready = 'true';
      resolveReady();
    }
  }
  onNewPrediction();
  requestPrediction(); // the latest frame, if the state moved on meanwhile
}

function onNewPrediction() {
  renderTable();
  updatePanels();
  updateNotice();
  render();
}

/** Running errors over the frames predicted since the scene, configuration, ego or range changed. */
function accumulate(last) {
  const key = last.key.split('|').filter((_, k) => k !== 1).join('|');
  if (!state.acc || state.acc.key !== key) state.acc = { key, sq: [0, 0, 0, 0, 0], n: [0, 0, 0, 0, 0], frames: new Set() };
  if (state.acc.frames.has(last.frame)) return;
  state.acc.frames.add(last.frame);
  last.errors.sq.forEach((s, h) => { state.acc.sq[h] += s; state.acc.n[h] += last.errors.counts[h]; });
}

// ---------------------------------------------------------------- scenes

function optionLabel(e) {
  const sim = e.simulated ? ' [simulated]' : '';
  return `${e.name}${sim} · ${e.location} · ${e.meanVehicles} veh/frame`;
}

function fillSceneMenu() {
  const sel = el.scene;
  sel.innerHTML = '';
  if (state.scenes.length) {
    const g = document.createElement('optgroup');
    g.label = 'Exported scenes';
    for (const e of state.scenes) g.append(new Option(optionLabel(e), `scene:${e.path}`));
    sel.append(g);
  }
  if (state.files.length) {
    const g = document.createElement('optgroup');
    g.label = 'Opened files';
    for (const f of state.files) g.append(new Option(f.label, f.key));
    sel.append(g);
  }
  if (!sel.options.length) sel.append(new Option('No scenes: open an NGSIM file', ''));
  sel.disabled = !(state.scenes.length || state.files.length);
  if (state.sceneKey) sel.value = state.sceneKey;
}

async function fetchIndex() {
  let res;
  try {
    res = await fetch('scenes/index.json', { cache: 'no-cache' });
  } catch (e) {
    showError('Could not fetch scenes/index.json', e.message);
    return [];
  }
  if (res.status === 404) return [];
  if (!res.ok) {
    showError('Could not fetch scenes/index.json', `HTTP ${res.status} ${res.statusText}`);
    return [];
  }
  try {
    const list = await res.json();
    if (!Array.isArray(list)) throw new Error('expected an array of scenes');
    return list;
  } catch (e) {
    showError('scenes/index.json is not valid', e.message);
    return [];
  }
}

/** Loads scene `key`; `restore` (from the URL) sets frame, ego etc., else the scene's defaults. */
async function loadScene(key, restore = null) {
  pause();
  let replay, source;
  if (key.startsWith('scene:')) {
    const path = key.slice(6);
    const entry = state.scenes.find((e) => e.path === path);
    setEngine('busy', `Loading ${entry ? entry.name : path}…`);
    try {
      const res = await fetch(`scenes/${path}`);
      if (!res.ok) throw new Error(`HTTP ${res.status} ${res.statusText}`);
      replay = await res.json();
      source = { kind: 'scene', key, label: entry ? optionLabel(entry) : path, simulated: !!replay.simulated };
    } catch (e) {
      showError(`Could not load scenes/${path}`, e.message);
      engineIdle();
      return false;
    }
  } else {
    const f = state.files.find((x) => x.key === key);
    if (!f) return false;
    replay = f.replay;
    source = { kind: 'file', key, label: f.label, simulated: !!replay.simulated };
  }
  let index;
  try {
    index = new ReplayIndex(replay, source);
  } catch (e) {
    showError('Could not use the replay', e.message);
    engineIdle();
    return false;
  }
  state.index = index;
  state.sceneKey = key;
  el.empty.hidden = true;
  delete document.documentElement.dataset.state;
  state.acc = null;
  state.last = null;
  state.requestedKey = null;
  el.scene.value = key;
  el.timeline.max = String(index.frames - 1);
  const f = restore && Number.isInteger(restore.frame) ? clamp(restore.frame, 0, index.frames - 1) : index.defaultFrame();
  state.frame = f;
  state.ego = restore && restore.ego !== undefined ? restore.ego : index.defaultEgo(f);
  follow = true;
  resetView();
  engineIdle();
  onStateChanged();
  return true;
}

function openFile(file) {
  if (!file) return;
  if (!/\.(csv|txt|gz)$/i.test(file.name)) {
    showError('Not an NGSIM file', `${file.name}: expected the NGSIM CSV export (.csv) or a trajectories .txt file, plain or gzip (.gz)`);
    return;
  }
  if (!state.workerReady) {
    showError('Not ready', 'the model is still loading; open the file again in a moment');
    return;
  }
  setEngine('busy', `Reading ${file.name} (${(file.size / 1e6).toFixed(1)} MB)…`);
  file.arrayBuffer().then((bytes) => {
    const id = ++reqSeq;
    parses.set(id, (msg) => onParsed(file.name, msg));
    worker.postMessage({ type: 'parse', id, name: file.name, bytes }, [bytes]);
  }, (e) => {
    showError(`Could not read ${file.name}`, e.message);
    engineIdle();
  });
}

function onParsed(name, msg) {
  engineIdle();
  if (msg.type === 'error') {
    showError(`Could not read ${name}`, msg.message);
    return;
  }
  if (!msg.replays.length) {
    showError(`Could not read ${name}`, 'no recordings in the file');
    return;
  }
  const keys = msg.replays.map((replay) => {
    const key = `file:${state.files.length}`;
    const mean = replay.vehicles.reduce((n, v) => n + v.x.length, 0) / Math.max(1, replay.frames);
    const sim = replay.simulated ? ' [simulated]' : '';
    state.files.push({ key, label: `${replay.name}${sim} · ${replay.location} · ${mean.toFixed(1)} veh/frame`, replay });
    return key;
  });
  fillSceneMenu();
  toast(`${name}: ${msg.replays.length} recording${msg.replays.length > 1 ? 's' : ''} read in ${Math.round(msg.ms)} ms`);
  loadScene(keys[0]);
}

// ---------------------------------------------------------------- state changes

function clamp(v, a, b) {
  return Math.max(a, Math.min(b, v));
}

function onStateChanged() {
  syncControls();
  requestPrediction();
  updatePanels();
  updateNotice();
  render();
  scheduleHash();
}

function setFrame(f) {
  if (!state.index) return;
  f = clamp(Math.round(f), 0, state.index.frames - 1);
  if (f === state.frame) return;
  state.frame = f;
  onStateChanged();
}

function setEgo(id) {
  if (state.ego === id) return;
  state.ego = id;
  follow = true;
  onStateChanged();
}

function setConfiguration(c) {
  if (!CONFIGS.includes(c) || c === state.configuration) return;
  state.configuration = c;
  onStateChanged();
}

function setRange(r) {
  r = Number(r);
  if (!Number.isFinite(r)) return;
  r = clamp(Math.round(r), RANGE_MIN, RANGE_MAX);
  if (r === state.rangeM) { syncControls(); return; }
  state.rangeM = r;
  onStateChanged();
}

function setMaxLevel(k) {
  k = clamp(Math.round(Number(k)), 1, 8);
  if (!Number.isFinite(k) || k === state.maxLevel) return;
  state.maxLevel = k;
  onStateChanged();
}

function syncControls() {
  for (const b of el.config.querySelectorAll('button')) {
    b.setAttribute('aria-checked', String(b.dataset.config === state.configuration));
    const k = state.maxLevel;
    b.textContent = b.dataset.config === 'rbp' ? `L${k}-RBP` : b.dataset.config === 'mfrbp' ? `L${k}-MFRBP` : `Planning-aware L${k}-MFRBP`;
  }
  el.maxLevel.value = String(state.maxLevel);
  if (document.activeElement !== el.rangeNumber) el.rangeNumber.value = String(state.rangeM);
  el.rangeSlider.value = String(state.rangeM);
  el.rangeControl.dataset.unused = String(!ranged());
  el.rangeHint.textContent = ranged() ? '' : 'used by MFRBP';
  const k = state.maxLevel;
  el.configHelp.textContent = state.configuration === 'rbp'
    ? `Every vehicle with 3 s of history gets level ${k}: CSP at level 0, then FC-CSP conditioned on the others' level-${k - 1} predictions.`
    : state.configuration === 'mfrbp'
      ? `Ego-centric: only vehicles within the ego's sensor range are predicted. Those whose neighbour grid reaches beyond it (outside the dashed region) get level 0 and CV; the rest level ${k}.`
      : `As L${k}-MFRBP, and the ego's plan (here its recorded future) is its level-0 prediction: the others are conditioned on it.`;
  el.speed.value = String(state.speed);
  el.play.dataset.playing = String(state.playing);
  el.play.setAttribute('aria-label', state.playing ? 'Pause' : 'Play');
  el.follow.setAttribute('aria-pressed', String(follow));
  const ix = state.index;
  if (ix) {
    el.timeline.value = String(state.frame);
    const t = state.frame * ix.frameS, total = (ix.frames - 1) * ix.frameS;
    el.time.innerHTML = `t = <b>${t.toFixed(1)} s</b> / ${total.toFixed(1)} s <span class="sub">· frame ${state.frame} (NGSIM ${ix.replay.firstFrame + state.frame})</span>`;
  }
  for (const c of [el.play, el.stepBack, el.stepForward, el.timeline, el.speed]) c.disabled = !ix;
}

// ---------------------------------------------------------------- playback

let rafId = 0, lastTs = null, acc = 0;

function play() {
  if (!state.index || state.playing) return;
  if (state.frame >= state.index.frames - 1) state.frame = 0;
  state.playing = true;
  lastTs = null;
  acc = 0;
  rafId = requestAnimationFrame(tick);
  onStateChanged();
}

function pause() {
  if (!state.playing) return;
  state.playing = false;
  cancelAnimationFrame(rafId);
  onStateChanged();
}

function tick(ts) {
  if (!state.playing || !state.index) return;
  if (lastTs !== null) acc += ((ts - lastTs) / 1000) * state.speed;
  lastTs = ts;
  const n = Math.floor(acc / state.index.frameS);
  if (n > 0) {
    acc -= n * state.index.frameS;
    const f = Math.min(state.frame + n, state.index.frames - 1);
    setFrame(f);
    if (f >= state.index.frames - 1) { pause(); return; }
  }
  rafId = requestAnimationFrame(tick);
}

function changeSpeed(dir) {
  const k = clamp(SPEEDS.indexOf(state.speed) + dir, 0, SPEEDS.length - 1);
  state.speed = SPEEDS[k];
  syncControls();
}

// ---------------------------------------------------------------- the road view

let dpr = 1;

function sizeCanvases() {
  dpr = window.devicePixelRatio || 1;
  for (const c of [el.road, el.overview]) {
    const r = c.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  }
  const r = el.road.getBoundingClientRect();
  view.w = r.width;
  view.h = r.height;
}

function defaultPpm() {
  const ix = state.index;
  const roadW = ix ? ix.roadRight - ix.roadLeft : 22;
  let ppm = view.w / 150;
  ppm = Math.min(ppm, (view.h - 80) / (roadW * view.lat));
  return clamp(ppm, 1.5, 60);
}

function resetView() {
  sizeCanvases();
  const ix = state.index;
  view.ppm = defaultPpm();
  if (ix) {
    view.cx = (ix.roadLeft + ix.roadRight) / 2;
    const cars = ix.present(state.frame);
    const ys = cars.map(({ v, i }) => v.y[i]).sort((a, b) => a - b);
    view.cy = ys.length ? ys[Math.floor(ys.length / 2)] : (ix.yMin + ix.yMax) / 2;
  }
  follow = true;
}

/** Every vehicle on the road at the displayed frame, with what is known of it. */
function carsNow() {
  const ix = state.index;
  if (!ix) return [];
  const f = state.frame;
  const last = state.last && state.last.sceneKey === state.sceneKey ? state.last : null;
  const stale = !!last && last.frame !== f;
  const egoTr = state.ego !== null ? ix.track(state.ego, f) : null;
  const cars = [];
  for (const { t, v, i } of ix.present(f)) {
    const car = {
      id: v.id, t, v, i, x: v.x[i], y: v.y[i], heading: headingOf(v, i),
      len: v.length > 0 ? v.length : DEFAULT_LENGTH_M, wid: v.width > 0 ? v.width : DEFAULT_WIDTH_M,
      lane: v.lane ? v.lane[i] : null, predictable: i >= HISTORY_FRAMES, pred: null, status: 'none', stale,
      future: state.opts.showTruth ? ix.futureOf(v, i) : [], predStart: null,
    };
    if (car.predictable) {
      const p = last ? last.byId.get(v.id) : null;
      if (p) {
        car.pred = p;
        car.status = 'pred';
        if (stale) {
          const k = last.frame - v.start;
          if (k >= 0 && k < v.x.length) car.predStart = [v.x[k], v.y[k]];
        }
      } else if (ranged() && egoTr && Math.hypot(car.x - egoTr.v.x[egoTr.i], car.y - egoTr.v.y[egoTr.i]) > state.rangeM) {
        car.status = 'out';
      } else if (ranged() && last && !stale && !last.notice && egoTr) {
        car.status = 'out';
      } else {
        car.status = 'pending';
      }
    }
    cars.push(car);
  }
  return cars;
}

let renderQueued = false;
function render() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => { renderQueued = false; renderNow(); });
}

let lastCars = [];
function renderNow() {
  sizeCanvases();
  const cars = carsNow();
  lastCars = cars;
  const egoCar = cars.find((c) => c.id === state.ego) || null;
  if (follow && egoCar) view.cy = egoCar.y - egoCar.len / 2 + 0.17 * view.spanM;
  const focusId = state.hover ?? state.ego;
  const m = {
    index: state.index, cars, egoCar, egoId: state.ego, rangeM: state.rangeM, ranged: ranged(),
    // Faded while the shown prediction answers other settings (not while playing, when it
    // lags the replay by a frame or a few).
    focusId, opts: state.opts, stale: !state.playing && !!state.last && state.last.key !== currentKey(),
  };
  const ctx = el.road.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  drawRoadView(ctx, view, m);
  const octx = el.overview.getContext('2d');
  octx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const r = el.overview.getBoundingClientRect();
  overviewMap = drawOverview(octx, r.width, r.height, m, view);
  el.follow.setAttribute('aria-pressed', String(follow));
  if (mouse && !el.road.classList.contains('panning')) hoverAt(mouse.x, mouse.y);
}
let mouse = null; // the pointer over the road canvas (CSS pixels), null when elsewhere
let overviewMap = null;

/** The car under a canvas point (CSS pixels), the nearest when several. */
function carAt(px, py) {
  if (px < GUTTER) return null;
  let best = null, bestD = Infinity;
  const padM = 4 / view.ppm;
  const wx = view.worldX(py), wy = view.worldY(px);
  for (const car of lastCars) {
    // In the car's frame: along (from the front, negative backwards) and across.
    const dx = wx - car.x, dy = wy - car.y;
    const along = dx * Math.sin(car.heading) + dy * Math.cos(car.heading);
    const across = dx * Math.cos(car.heading) - dy * Math.sin(car.heading);
    const padLat = padM / view.lat;
    if (along <= padM && along >= -car.len - padM && Math.abs(across) <= car.wid / 2 + padLat) {
      const d = Math.abs(along + car.len / 2) + Math.abs(across) * 3;
      if (d < bestD) { bestD = d; best = car; }
    }
  }
  return best;
}

// ---------------------------------------------------------------- panels

function fmt(v, d = 2) {
  return v === null || v === undefined || !Number.isFinite(v) ? '–' : v.toFixed(d);
}

function policyBadge(p) {
  const c = COLORS[p.policy] || COLORS.pending;
  return `<span class="badge" style="background:${c}">L${p.level} ${esc(p.policy)}</span>`;
}

function esc(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

function statusText(car) {
  if (!car.predictable) return `No prediction: ${(car.i * state.index.frameS).toFixed(1)} s of history (3 s needed).`;
  if (car.status === 'out') return 'Out of the ego\'s sensor range: MFRBP does not predict it.';
  if (car.status === 'pending') return 'Awaiting a prediction for this frame.';
  return '';
}

function renderFocus() {
  const ix = state.index;
  const id = state.hover ?? state.ego;
  const car = lastCars.find((c) => c.id === id);
  el.focusTitle.textContent = state.hover !== null && state.hover !== state.ego ? 'Hovered vehicle' : 'Ego vehicle';
  if (!ix || id === null || !car) {
    el.focusBody.innerHTML = `<p class="muted">${id !== null && ix ? `Vehicle ${id} is not on the road at this frame.` : 'Hover a vehicle to inspect it; click one to make it the ego.'}</p>`;
    return;
  }
  const speed = speedOf(car.v, car.i, ix.frameS);
  const head = [`<span class="id">Vehicle ${car.id}</span>`];
  if (car.id === state.ego) head.push('<span class="badge ego">ego</span>');
  if (car.pred) head.push(policyBadge(car.pred));
  const size = `${fmt(car.v.length || 0, 1)} × ${fmt(car.v.width || 0, 1)} m${car.v.length > 0 ? '' : ' (unknown; drawn 4.5 × 1.8)'}`;
  let html = `<div class="focus-head">${head.join('')}</div>
    <dl class="facts"><dt>Lane</dt><dd>${car.lane ?? '–'}</dd>
    <dt>Speed</dt><dd>${fmt(speed, 1)} m/s (${fmt(speed * 3.6, 0)} km/h)</dd>
    <dt>Size</dt><dd>${size}</dd>
    <dt>Position</dt><dd>x ${fmt(car.x, 1)} m, y ${fmt(car.y, 1)} m</dd></dl>`;
  const p = car.pred;
  if (!p) {
    html += `<p class="note">${esc(statusText(car))}</p>`;
  } else if (p.latProbs && p.lonProbs) {
    const bar = (name, v) => `<span>${name}</span><div class="bar"><span style="width:${(v * 100).toFixed(1)}%"></span></div><span class="v">${(v * 100).toFixed(0)}%</span>`;
    html += `<div class="bars" aria-label="Maneuver probabilities"><span class="group">Lateral maneuver</span>${p.latProbs.map((v, k) => bar(LAT_NAMES[k], v)).join('')}
      <span class="group">Longitudinal maneuver</span>${p.lonProbs.map((v, k) => bar(LON_NAMES[k], v)).join('')}</div>`;
    if (p.modes) {
      const cell = (lat, lon) => {
        const md = p.modes.find((x) => x.lat === lat && x.lon === lon);
        return `<td>${md ? (md.probability * 100).toFixed(1) + '%' : '–'}</td>`;
      };
      html += `<table class="modes"><tr><th>mode</th><th>normal</th><th>braking</th></tr>${[0, 1, 2].map((lat) => `<tr><td>${LAT_NAMES[lat]}</td>${cell(lat, 0)}${cell(lat, 1)}</tr>`).join('')}</table>`;
    }
  } else {
    html += `<p class="note">${p.policy === 'plan' ? "The ego's plan (its recorded future) is its prediction: no maneuver model." : 'Constant velocity (level 0) has no maneuver model: one Gaussian around the last second\'s velocity.'}</p>`;
  }
  const errs = state.last && state.last.errors ? state.last.errors.perAgent.get(car.id) : null;
  if (errs && p && p.policy !== 'plan') {
    html += `<p class="note">Displacement error at 1–5 s: ${errs.map((e) => fmt(e, 2)).join(' · ')} m</p>`;
  }
  el.focusBody.innerHTML = html;
}

function renderAccuracy() {
  const last = state.last && state.last.sceneKey === state.sceneKey ? state.last : null;
  const e = last && last.errors;
  const a = state.acc;
  if (!e) {
    el.accuracy.innerHTML = `<p class="muted">${last && last.notice ? esc(last.notice) : state.index ? 'Waiting for a prediction.' : 'No scene open.'}</p>`;
    return;
  }
  const run = a ? a.sq.map((s, h) => (a.n[h] ? Math.sqrt(s / a.n[h]) : null)) : [null, null, null, null, null];
  const max = Math.max(1, ...e.rmse.filter((v) => v !== null), ...run.filter((v) => v !== null)) * 1.08;
  const rows = e.rmse.map((v, h) => {
    const w = v === null ? 0 : (v / max) * 100;
    const mark = run[h] === null ? '' : `<i style="left:calc(${((run[h] / max) * 100).toFixed(1)}% - 1px)" title="mean over frames: ${fmt(run[h])} m"></i>`;
    return `<span class="h">${h + 1} s</span><div class="bar"><span style="width:${w.toFixed(1)}%"></span>${mark}</div><span class="v">${v === null ? '–' : fmt(v) + ' m'}</span><span class="n">n=${e.counts[h]}</span>`;
  }).join('');
  const frames = a ? a.frames.size : 0;
  el.accuracy.innerHTML = `<div class="rmse-head"><span></span><span>RMSE at frame ${last.frame} (t = ${(last.frame * state.index.frameS).toFixed(1)} s)</span><span>RMSE</span><span>agents</span></div>
    <div class="rmse">${rows}</div>
    <p class="note">Root mean square of the predicted mean's displacement over the agents whose recorded future reaches that horizon${state.configuration === 'planning' ? " (the ego's plan left out)" : ''}.
    <span class="mark"></span> mean over ${frames} predicted frame${frames === 1 ? '' : 's'} since the last change: ${run.map((v) => fmt(v)).join(' · ')} m.</p>`;
}

function median(xs) {
  if (!xs.length) return null;
  const s = [...xs].sort((a, b) => a - b);
  const k = s.length >> 1;
  return s.length % 2 ? s[k] : (s[k - 1] + s[k]) / 2;
}

function updatePerf() {
  const last = state.last && state.last.sceneKey === state.sceneKey ? state.last : null;
  const ix = state.index;
  const rows = [];
  if (ix) {
    const src = ix.source;
    rows.push(['Scene', `${esc(ix.name)}${ix.replay.simulated ? ' <span class="badge plain">simulated</span>' : ''}${src.kind === 'file' ? ' <span class="badge plain">opened file</span>' : ''}`]);
    const present = ix.present(state.frame).length, pred = ix.predictable[state.frame];
    rows.push(['On the road', `${present} vehicles, ${pred} with 3 s of history`]);
  }
  if (last && !last.notice) {
    const counts = {};
    for (const p of last.predictions) counts[`L${p.level} ${p.policy}`] = (counts[`L${p.level} ${p.policy}`] || 0) + 1;
    const summary = Object.entries(counts).sort().map(([k, n]) => `${n} ${k}`).join(', ');
    rows.push(['Predicted', `${last.predictions.length} agents${summary ? ` (${summary})` : ''}`]);
    const times = state.times[last.options.configuration].filter((t) => t.scene === state.sceneKey).slice(-20).map((t) => t.ms);
    rows.push(['Time', `<strong>${fmt(last.ms, 0)} ms</strong> in the worker, frame ${last.frame}`]);
    rows.push(['Median', `${fmt(median(times), 0)} ms over the last ${times.length} prediction${times.length === 1 ? '' : 's'} of this configuration and scene`]);
  } else if (last && last.notice) {
    rows.push(['Predicted', esc(last.notice)]);
  }
  if (state.load) rows.push(['Model load', `${Math.round(state.load.compileMs)} ms wasm + ${Math.round(state.load.modelMs)} ms weights`]);
  if (last && last.scene) {
    const o = JSON.stringify(last.options.plan ? { ...last.options, plan: '…' } : last.options).replace('"…"', '[…]');
    rows.push(['Export', `<button type="button" class="button small" data-download="scene">scene.json</button>
      <button type="button" class="button small" data-download="predictions">predictions.json</button>
      <details class="repro"><summary>Reproduce with the CLI</summary><code>mfrbp predict --scene scene.json --options '${esc(o)}'</code>${last.options.plan ? '<span class="muted"> (the plan is in predictions.json: options.plan)</span>' : ''}</details>`]);
  }
  el.perf.innerHTML = rows.map(([k, v]) => `<dt>${k}</dt><dd>${v}</dd>`).join('');
}

function download(kind) {
  const last = state.last;
  if (!last || !last.scene) return;
  const base = `${(state.index ? state.index.name : 'scene').replace(/[^A-Za-z0-9_-]+/g, '-')}-f${last.frame}`;
  const body = kind === 'scene' ? last.scene
    : { replay: state.index ? state.index.name : null, frame: last.frame, timeS: last.frame * (state.index ? state.index.frameS : 0.1), options: last.options, predictMs: last.ms, predictions: last.predictions };
  const url = URL.createObjectURL(new Blob([JSON.stringify(body, null, 1)], { type: 'application/json' }));
  const a = document.createElement('a');
  a.href = url;
  a.download = `${base}-${kind}.json`;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 2000);
}

function renderTable() {
  const last = state.last && state.last.sceneKey === state.sceneKey ? state.last : null;
  const preds = last ? [...last.predictions].sort((a, b) => a.id - b.id) : [];
  el.agentsCount.textContent = last && !last.notice ? `· ${preds.length} at frame ${last.frame}` : '';
  if (!preds.length) {
    el.agentsBody.innerHTML = `<tr><td colspan="9" class="empty-row">${last && last.notice ? esc(last.notice) : 'No prediction yet.'}</td></tr>`;
    return;
  }
  const scene = new Map((last.scene ? last.scene.agents : []).map((a) => [a.id, a]));
  const frag = document.createDocumentFragment();
  for (const p of preds) {
    const tr = document.createElement('tr');
    tr.dataset.id = String(p.id);
    tr.dataset.level = String(p.level);
    tr.dataset.policy = p.policy;
    const errs = last.errors ? last.errors.perAgent.get(p.id) : null;
    let lat = '–', brake = '–';
    if (p.latProbs) {
      const k = p.latProbs.indexOf(Math.max(...p.latProbs));
      lat = `${LAT_NAMES[k]} ${(p.latProbs[k] * 100).toFixed(0)}%`;
    }
    if (p.lonProbs) brake = `${(p.lonProbs[1] * 100).toFixed(0)}%`;
    const e = (h) => (errs && errs[h] !== null && p.policy !== 'plan' ? fmt(errs[h]) : '–');
    const a = scene.get(p.id);
    tr.innerHTML = `<td>${p.id}</td><td>${a && a.lane ? a.lane : '–'}</td><td>${p.level}</td><td>${policyBadge(p)}</td><td>${lat}</td><td>${brake}</td><td>${e(0)}</td><td>${e(2)}</td><td>${e(4)}</td>`;
    frag.append(tr);
  }
  el.agentsBody.replaceChildren(frag);
  highlightRows();
}

function highlightRows() {
  const focus = state.hover ?? state.ego;
  for (const tr of el.agentsBody.children) {
    const id = Number(tr.dataset.id);
    tr.classList.toggle('focus', id === focus);
    tr.classList.toggle('ego', id === state.ego);
  }
}

function updatePanels() {
  lastCars = carsNow();
  renderFocus();
  renderAccuracy();
  updatePerf();
  highlightRows();
}

function updateNotice() {
  const last = state.last && state.last.sceneKey === state.sceneKey ? state.last : null;
  const text = state.toast || (last && last.notice && last.frame === state.frame ? last.notice : null);
  el.notice.hidden = !text;
  if (text) el.notice.textContent = text;
}

function buildLegend() {
  const sw = (color, label, style = '') => `<span class="item"><span class="sw" style="background:${color};${style}"></span>${label}</span>`;
  el.legend.innerHTML = [
    sw(COLORS.CV, 'CV (level 0)'),
    sw(COLORS.CSP, 'CSP'),
    sw(COLORS['FC-CSP'], 'FC-CSP (level ≥ 1)'),
    sw(COLORS.plan, "ego's plan"),
    sw('transparent', 'ego', `border:2.5px solid ${COLORS.ego}`),
    sw(COLORS.none, 'no prediction (history < 3 s)'),
    sw('#5b636c', 'out of sensor range', 'border:1.5px dashed #ccd3da'),
    `<span class="item"><svg viewBox="0 0 26 14"><line x1="1" y1="7" x2="25" y2="7" stroke="${COLORS.truth}" stroke-width="2" stroke-dasharray="4 3"/></svg>ground truth</span>`,
    `<span class="item"><svg viewBox="0 0 26 14"><ellipse cx="13" cy="7" rx="11" ry="5.5" fill="none" stroke="#56B4E9" stroke-dasharray="2 2"/><ellipse cx="13" cy="7" rx="6" ry="3" fill="rgba(86,180,233,.35)" stroke="#56B4E9"/></svg>1σ / 2σ at 1…5 s</span>`,
    `<span class="item"><svg viewBox="0 0 26 14"><circle cx="13" cy="7" r="6" fill="none" stroke="#40474f" stroke-width="1.3"/><circle cx="13" cy="7" r="3" fill="none" stroke="#40474f" stroke-dasharray="2 1.5"/></svg>sensor range / full-fidelity region</span>`,
  ].join('');
}

// ---------------------------------------------------------------- URL state

let hashTimer = 0, lastHashWrite = 0;
function hashOf() {
  const p = new URLSearchParams();
  if (state.sceneKey) {
    const f = state.sceneKey.startsWith('file:') ? state.files.find((x) => x.key === state.sceneKey) : null;
    p.set('scene', f ? `file:${f.replay.name}` : state.sceneKey.slice(6));
  }
  p.set('frame', String(state.frame));
  if (state.ego !== null) p.set('ego', String(state.ego));
  p.set('range', String(state.rangeM));
  p.set('config', state.configuration);
  p.set('level', String(state.maxLevel));
  return `#${p}`;
}

function scheduleHash() {
  clearTimeout(hashTimer);
  const wait = state.playing ? Math.max(0, 1000 - (performance.now() - lastHashWrite)) : 150;
  hashTimer = setTimeout(() => {
    lastHashWrite = performance.now();
    const h = hashOf();
    if (h !== location.hash) history.replaceState(null, '', h);
  }, wait);
}

function parseHash() {
  const p = new URLSearchParams(location.hash.replace(/^#/, ''));
  const num = (k) => (p.has(k) && p.get(k) !== '' && Number.isFinite(Number(p.get(k))) ? Number(p.get(k)) : undefined);
  const out = { scene: p.get('scene') || undefined, frame: num('frame'), ego: num('ego'), range: num('range'), config: p.get('config') || undefined, level: num('level') };
  if (out.frame !== undefined) out.frame = Math.round(out.frame);
  return out;
}

/** Applies the URL's settings; loads its scene when it names another. */
async function applyHash(h, initial = false) {
  if (h.config && CONFIGS.includes(h.config)) state.configuration = h.config;
  if (h.range !== undefined) state.rangeM = clamp(Math.round(h.range), RANGE_MIN, RANGE_MAX);
  if (h.level !== undefined) state.maxLevel = clamp(Math.round(h.level), 1, 8);
  let key = null;
  if (h.scene && state.scenes.some((e) => e.path === h.scene)) key = `scene:${h.scene}`;
  else if (h.scene && h.scene.startsWith('file:')) {
    const f = state.files.find((x) => `file:${x.replay.name}` === h.scene);
    if (f) key = f.key;
    else if (initial) toast(`The link's scene was a file opened in the page (${h.scene.slice(5)}): open it again to replay it.`);
  } else if (h.scene && initial) {
    showError('Scene not found', `the link names scene "${h.scene}", which scenes/index.json does not list; showing the first scene`);
  }
  if (!key && initial && state.scenes.length) key = `scene:${state.scenes[0].path}`;
  const restore = { frame: h.frame, ego: h.ego };
  if (key && key !== state.sceneKey) {
    await loadScene(key, restore);
  } else if (state.index) {
    if (h.frame !== undefined) state.frame = clamp(h.frame, 0, state.index.frames - 1);
    if (h.ego !== undefined) state.ego = h.ego;
    onStateChanged();
  } else {
    syncControls();
  }
}

// ---------------------------------------------------------------- input

function isTyping(t) {
  return t instanceof HTMLElement && (t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' || (t.tagName === 'INPUT' && !['range', 'checkbox', 'radio', 'button', 'file'].includes(t.type)));
}

function wireControls() {
  el.scene.addEventListener('change', () => { if (el.scene.value) loadScene(el.scene.value); });
  for (const input of [el.file, el.fileEmpty]) {
    input.addEventListener('change', () => { openFile(input.files[0]); input.value = ''; });
  }
  el.config.addEventListener('click', (e) => {
    const b = e.target.closest('button[data-config]');
    if (b) setConfiguration(b.dataset.config);
  });
  el.config.addEventListener('keydown', (e) => {
    if (e.key !== 'ArrowLeft' && e.key !== 'ArrowRight') return;
    e.preventDefault();
    e.stopPropagation();
    const k = clamp(CONFIGS.indexOf(state.configuration) + (e.key === 'ArrowRight' ? 1 : -1), 0, 2);
    setConfiguration(CONFIGS[k]);
    el.config.querySelector(`[data-config="${CONFIGS[k]}"]`).focus();
  });
  el.maxLevel.addEventListener('change', () => setMaxLevel(el.maxLevel.value));
  el.rangeSlider.addEventListener('input', () => setRange(el.rangeSlider.value));
  el.rangeNumber.addEventListener('change', () => setRange(el.rangeNumber.value));
  el.rangeNumber.addEventListener('input', () => {
    const v = Number(el.rangeNumber.value);
    if (el.rangeNumber.value !== '' && v >= RANGE_MIN && v <= RANGE_MAX) setRange(v);
  });
  el.showTruth.addEventListener('change', () => { state.opts.showTruth = el.showTruth.checked; render(); });
  el.showPaths.addEventListener('change', () => { state.opts.showPaths = el.showPaths.checked; render(); });
  el.uncertainty.addEventListener('change', () => { state.opts.uncertainty = el.uncertainty.value; render(); });
  el.showModes.addEventListener('change', () => { state.opts.showModes = el.showModes.checked; onStateChanged(); });
  el.latScale.addEventListener('change', () => {
    view.lat = Number(el.latScale.value);
    view.ppm = defaultPpm();
    render();
  });
  el.follow.addEventListener('click', () => { follow = !follow; render(); syncControls(); });
  el.resetView.addEventListener('click', () => { resetView(); render(); syncControls(); });
  el.play.addEventListener('click', () => (state.playing ? pause() : play()));
  el.stepBack.addEventListener('click', () => { pause(); setFrame(state.frame - 1); });
  el.stepForward.addEventListener('click', () => { pause(); setFrame(state.frame + 1); });
  el.speed.addEventListener('change', () => { state.speed = Number(el.speed.value); syncControls(); });
  el.timeline.addEventListener('input', () => setFrame(Number(el.timeline.value)));
  el.share.addEventListener('click', async () => {
    history.replaceState(null, '', hashOf());
    try {
      await navigator.clipboard.writeText(location.href);
      toast('Link to this view copied.');
    } catch {
      toast('The address bar now holds the link to this view.');
    }
  });
  el.perf.addEventListener('click', (e) => {
    const b = e.target.closest('[data-download]');
    if (b) download(b.dataset.download);
  });
  el.agentsBody.addEventListener('click', (e) => {
    const tr = e.target.closest('tr[data-id]');
    if (tr) setEgo(Number(tr.dataset.id));
  });
  el.agentsBody.addEventListener('mouseover', (e) => {
    const tr = e.target.closest('tr[data-id]');
    const id = tr ? Number(tr.dataset.id) : null;
    if (id !== state.hover) { state.hover = id; renderFocus(); highlightRows(); render(); }
  });
  el.agentsBody.addEventListener('mouseleave', () => { state.hover = null; renderFocus(); highlightRows(); render(); });

  window.addEventListener('keydown', (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || isTyping(e.target)) return;
    const onRange = e.target instanceof HTMLInputElement && e.target.type === 'range';
    if (e.key === ' ' || e.code === 'Space') {
      e.preventDefault();
      state.playing ? pause() : play();
    } else if ((e.key === 'ArrowLeft' || e.key === 'ArrowRight') && !onRange) {
      e.preventDefault();
      pause();
      setFrame(state.frame + (e.key === 'ArrowRight' ? 1 : -1) * (e.shiftKey ? 10 : 1));
    } else if (e.key === '+' || e.key === '=') {
      changeSpeed(1);
    } else if (e.key === '-' || e.key === '_') {
      changeSpeed(-1);
    }
  });
  window.addEventListener('keyup', (e) => {
    if ((e.key === ' ' || e.code === 'Space') && !isTyping(e.target)) e.preventDefault();
  });
  window.addEventListener('hashchange', () => applyHash(parseHash()));

  // Road view: hover, click (ego), drag (pan), wheel (zoom).
  let drag = null;
  const canvas = el.road;
  const pos = (e) => { const r = canvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
  canvas.addEventListener('pointerdown', (e) => {
    if (e.button !== 0) return;
    const [x, y] = pos(e);
    drag = { x, y, cx: view.cx, cy: view.cy, moved: false, id: e.pointerId };
  });
  canvas.addEventListener('pointermove', (e) => {
    const [x, y] = pos(e);
    mouse = { x, y };
    if (drag) {
      if (!drag.moved && Math.hypot(x - drag.x, y - drag.y) > 4) {
        drag.moved = true;
        follow = false;
        canvas.setPointerCapture(drag.id);
        canvas.classList.add('panning');
        syncControls();
      }
      if (drag.moved) {
        view.cy = drag.cy - (x - drag.x) / view.ppm;
        view.cx = drag.cx - (y - drag.y) / (view.ppm * view.lat);
        hideTooltip();
        render();
        return;
      }
    }
    hoverAt(x, y);
  });
  canvas.addEventListener('pointerup', (e) => {
    const d = drag;
    drag = null;
    canvas.classList.remove('panning');
    if (!d || d.moved) return;
    const [x, y] = pos(e);
    const car = carAt(x, y);
    if (!car) return;
    if (!car.predictable) {
      toast(`Vehicle ${car.id} has ${(car.i * state.index.frameS).toFixed(1)} s of history: it can be the ego once it has 3 s.`);
      return;
    }
    setEgo(car.id);
  });
  canvas.addEventListener('pointerleave', () => {
    if (drag && drag.moved) return;
    mouse = null;
    if (state.hover !== null) { state.hover = null; renderFocus(); highlightRows(); render(); }
    hideTooltip();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const [x, y] = pos(e);
    const delta = e.deltaMode === 1 ? e.deltaY * 16 : e.deltaY;
    const f = Math.exp(-delta * 0.0015);
    const wy = view.worldY(x), wx = view.worldX(y);
    view.ppm = clamp(view.ppm * f, 1, 80);
    if (!follow) {
      view.cy = wy - (x - view.w / 2) / view.ppm;
      view.cx = wx - (y - view.h / 2) / (view.ppm * view.lat);
    }
    render();
  }, { passive: false });

  // Overview strip: click or drag to move the view there.
  let ovDrag = false;
  const ovMove = (e) => {
    if (!overviewMap) return;
    const r = el.overview.getBoundingClientRect();
    const px = e.clientX - r.left;
    const { pad, y0, y1 } = overviewMap;
    view.cy = y0 + ((px - pad) / (r.width - 2 * pad)) * (y1 - y0);
    follow = false;
    syncControls();
    render();
  };
  el.overview.addEventListener('pointerdown', (e) => { ovDrag = true; el.overview.setPointerCapture(e.pointerId); ovMove(e); });
  el.overview.addEventListener('pointermove', (e) => { if (ovDrag) ovMove(e); });
  el.overview.addEventListener('pointerup', () => { ovDrag = false; });

  // Drop a file anywhere on the page.
  let depth = 0;
  const hasFiles = (e) => e.dataTransfer && [...e.dataTransfer.types].includes('Files');
  document.addEventListener('dragenter', (e) => { if (hasFiles(e)) { depth++; el.drop.hidden = false; e.preventDefault(); } });
  document.addEventListener('dragover', (e) => { if (hasFiles(e)) e.preventDefault(); });
  document.addEventListener('dragleave', () => { depth = Math.max(0, depth - 1); if (!depth) el.drop.hidden = true; });
  document.addEventListener('drop', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    depth = 0;
    el.drop.hidden = true;
    openFile(e.dataTransfer.files[0]);
  });

  new ResizeObserver(() => render()).observe(el.wrap);
}

/** Hover state and tooltip for the pointer at canvas (x, y); also after every draw, since
 * the view (following the ego) or the frame may have moved the vehicles under it. */
function hoverAt(x, y) {
  const car = carAt(x, y);
  const id = car ? car.id : null;
  el.road.classList.toggle('hover', !!car);
  if (id !== state.hover) {
    state.hover = id;
    renderFocus();
    highlightRows();
    render();
  }
  if (!car) { hideTooltip(); return; }
  const ix = state.index;
  const speed = speedOf(car.v, car.i, ix.frameS);
  let line2;
  if (car.pred) {
    const p = car.pred;
    line2 = `L${p.level} ${p.policy}`;
    if (p.latProbs) {
      const k = p.latProbs.indexOf(Math.max(...p.latProbs));
      line2 += ` · ${LAT_NAMES[k]} ${(p.latProbs[k] * 100).toFixed(0)}% · braking ${(p.lonProbs[1] * 100).toFixed(0)}%`;
    }
  } else {
    line2 = statusText(car);
  }
  const tip = el.tooltip;
  tip.innerHTML = `<b>Vehicle ${car.id}</b>${car.id === state.ego ? ' (ego)' : ''} <span class="sub">· lane ${car.lane ?? '–'} · ${speed.toFixed(1)} m/s</span><br>${esc(line2)}${car.predictable && car.id !== state.ego ? '<br><span class="sub">click: make it the ego</span>' : ''}`;
  tip.hidden = false;
  const w = tip.offsetWidth, h = tip.offsetHeight;
  tip.style.left = `${clamp(x + 14, 4, view.w - w - 4)}px`;
  tip.style.top = `${y + 16 + h > view.h ? y - h - 10 : y + 16}px`;
}

function hideTooltip() {
  el.tooltip.hidden = true;
}

// ---------------------------------------------------------------- test hook

const copy = (v) => (v === null || v === undefined ? v : structuredClone(v));
window.mfrbpState = Object.freeze({
  get replayName() { return state.index ? state.index.name : null; },
  get sceneKey() { return state.sceneKey; },
  get frame() { return state.frame; },
  get frames() { return state.index ? state.index.frames : 0; },
  get ego() { return state.ego; },
  get rangeM() { return state.rangeM; },
  get configuration() { return state.configuration; },
  get maxLevel() { return state.maxLevel; },
  get playing() { return state.playing; },
  get speed() { return state.speed; },
  get lastScene() { return copy(state.last ? state.last.scene : null); },
  get lastOptions() { return copy(state.last ? state.last.options : null); },
  get lastPredictions() { return copy(state.last ? state.last.predictions : null); },
  get lastFrame() { return state.last ? state.last.frame : null; },
  get lastNotice() { return state.last ? state.last.notice : null; },
  get predictions() { return state.predictions; },
  get lastPredictMs() { return state.last && state.last.ms !== undefined ? state.last.ms : null; },
  get predictTimes() { return copy(state.times); },
  get busy() { return !!state.inFlight; },
  /** True when no prediction is in flight and the last one answers the current settings. */
  get settled() {
    if (state.inFlight || !state.workerReady) return false;
    const want = currentRequest();
    return !!want && want.key === state.requestedKey;
  },
  get lastError() { return copy(state.lastError); },
  get scenes() { return copy(state.scenes); },
  /** Frames vehicle `id` stays on the road after the shown frame (its recorded future), or null. */
  remainingFrames(id) {
    const tr = state.index ? state.index.track(id, state.frame) : null;
    return tr ? tr.v.x.length - 1 - tr.i : null;
  },
  /** Vehicles with a full 3 s history per frame of the current replay. */
  get predictableCounts() { return state.index ? [...state.index.predictable] : []; },
  /** Viewport (client) coordinates of a vehicle's centre as drawn, or null when off the canvas. */
  screenOf(id) {
    const car = lastCars.find((c) => c.id === id);
    if (!car) return null;
    const c = carCentre(view, car);
    if (c.x < GUTTER || c.y < 0 || c.x > view.w || c.y > view.h) return null;
    const r = el.road.getBoundingClientRect();
    return { x: r.left + c.x, y: r.top + c.y };
  },
  /** Ids of the vehicles drawn on the canvas at this frame. */
  visibleIds() {
    return lastCars.filter((car) => {
      const c = carCentre(view, car);
      return c.x >= GUTTER && c.y >= 0 && c.x <= view.w && c.y <= view.h;
    }).map((c) => c.id);
  },
});

// ---------------------------------------------------------------- start

async function main() {
  buildLegend();
  wireControls();
  syncControls();
  renderTable();
  updatePanels();
  sizeCanvases();
  render();
  const h = parseHash();
  state.scenes = await fetchIndex();
  fillSceneMenu();
  if (!state.scenes.length) {
    el.empty.hidden = false;
    document.documentElement.dataset.state = 'empty';
  }
  await applyHash(h, true);
}

main().catch((e) => showError('The page failed to start', e.stack || e.message));
