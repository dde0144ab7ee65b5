// The inference worker (worker.js, the wasm library) and its protocol: what the current state
// asks of the library (the scene and options, or a notice why nothing can be predicted), one
// request at a time and always for the latest state (while playing, frames are skipped rather
// than queued), the answers, the running errors since the last change; and the parsing of
// NGSIM files opened in the page; and the worker's life: a worker that crashes (an uncaught
// exception, a wasm trap, no answer) is replaced, given the weights and the request in flight
// again, and the replay goes on where it was. `window.mfrbpReady` resolves after the first prediction.

import { errorsOf } from './scene.js';
import { state, ranged, currentKey, sceneSetting, scheduleHash } from './state.js';
import { libraryPlan } from './plan.js';
import { showError, setEngine, engineIdle, renderTable, updatePanels, updateNotice, updatePerf } from './panels.js';
import { render } from './road.js';
import { syncPlanEditor } from './plan-editor.js';

let reqSeq = 0;
let resolveReady;
window.mfrbpReady = new Promise((r) => { resolveReady = r; });

// Opened with ?test, the page's tests may crash the worker ({ type: 'crash' }, worker.js) and
// shorten the watchdog (?test&watchdog=MS).
const params = new URLSearchParams(location.search);
const TEST = params.has('test');
// A request unanswered this long means a worker that is alive but stuck (a trap may leave it
// so): generous, since a prediction takes well under a second and reading a file about 1 s per 10 MB.
const WATCHDOG_MS = TEST && Number(params.get('watchdog')) > 0 ? Number(params.get('watchdog')) : 20_000;
const CRASHES = 3, CRASH_WINDOW_MS = 30_000; // this many within the window: stop restarting
const TIMES_KEPT = 2000; // prediction times kept per configuration (the card's medians use the last 20)

let worker = null;
let watchdog = null;
const crashes = []; // times of the recent crashes
const parses = new Map(); // and weight loads: id -> { done, op, size?, bytes?, resume? }
let kept = null; // the weight set the worker runs, when not the embedded one: its bytes, to give a new worker
let onLost = () => {};

/** Starts a worker; a new one replaces a crashed one (restart). */
function startWorker() {
  const w = new Worker(new URL(`./worker.js${TEST ? '?test' : ''}`, import.meta.url), { type: 'module' });
  w.onmessage = (ev) => { if (w === worker) onMessage(ev.data); };
  w.onerror = (e) => {
    e.preventDefault();
    if (w !== worker) return;
    if (state.workerReady) crashed(`an uncaught exception: ${e.message || 'no message'}`);
    else if (state.workerRestarts) crashed(`it did not start: ${e.message || 'no message'}`);
    else fatal(e.message || 'the inference worker could not start');
  };
  w.onmessageerror = () => { if (w === worker) crashed('a message from it could not be read'); };
  worker = w;
}
startWorker();

function onMessage(msg) {
  clearTimeout(watchdog);
  watchdog = null;
  if (msg.wasmBytes) state.wasmBytes = msg.wasmBytes;
  if (msg.type === 'ready') {
    state.workerReady = true;
    state.load = { compileMs: msg.compileMs, modelMs: msg.modelMs };
    if (state.workerRestarts) resume();
    engineIdle();
    requestPrediction();
    updatePerf();
  } else if (msg.type === 'fatal') {
    fatal(msg.message);
  } else if (msg.type === 'broken') {
    crashed(`a WebAssembly trap (${msg.message})`);
  } else if (msg.type === 'prediction' || (msg.type === 'error' && msg.op === 'predict')) {
    onPrediction(msg);
  } else if (msg.type === 'replays' || msg.type === 'weights' || (msg.type === 'error' && (msg.op === 'parse' || msg.op === 'weights'))) {
    const p = parses.get(msg.id);
    parses.delete(msg.id);
    if (p && p.op === 'weights' && msg.type === 'weights') kept = p.bytes;
    if (p) p.done(msg);
  }
  if (!watchdog) arm();
}

/** Posts a request to the worker and (re)arms the watchdog. */
function post(msg, transfer = []) {
  worker.postMessage(msg, transfer);
  clearTimeout(watchdog);
  arm();
}

/** The watchdog of the requests in flight: no message from the worker for WATCHDOG_MS (more for a big file) is a crash. */
function arm() {
  if (!state.inFlight && !parses.size) return;
  const bytes = [...parses.values()].reduce((n, p) => n + (p.size || 0), 0);
  const ms = WATCHDOG_MS + bytes / 1e4; // + 1 s per 10 MB being read
  watchdog = setTimeout(() => crashed(`no answer for ${Math.round(ms / 1000)} s`), ms);
}

function fatal(message) {
  setEngine('error', 'Model not loaded');
  showError('The WebAssembly package could not be loaded',
    `${message}\nBuild it with: wasm-pack build --release --target web --out-dir www/pkg --no-default-features (or run: cargo run --release -- serve)`);
}

/**
 * The worker died or is unusable: a new one is started, given the weights the old one ran
 * and the prediction it was asked for (resume). A file being read or weights being loaded
 * are reported as failed (they may be what crashed it). Past CRASHES within
 * CRASH_WINDOW_MS, no new worker: the page says so and how to start again.
 */
function crashed(reason) {
  clearTimeout(watchdog);
  watchdog = null;
  worker.terminate();
  state.workerReady = false;
  state.lastCrash = reason;
  const now = performance.now();
  crashes.push(now);
  while (crashes.length && now - crashes[0] > CRASH_WINDOW_MS) crashes.shift();
  for (const [id, p] of parses) {
    parses.delete(id);
    if (p.resume) continue; // the weights kept: the next worker gets them
    const what = p.op === 'weights' ? `the weights were not loaded; the weights that ran before are restored` : `the file was not read; open it again`;
    p.done({ type: 'error', id, op: p.op, message: `The inference worker crashed (${reason}): ${what}.` });
  }
  if (crashes.length >= CRASHES) {
    state.workerDead = true;
    worker = null;
    setEngine('error', 'Inference stopped: reload the page');
    showError('The inference worker keeps crashing',
      `It crashed ${crashes.length} times in ${CRASH_WINDOW_MS / 1000} s (the last: ${reason}), so it is not restarted again and nothing more is predicted. `
      + `Reload the page to start again${kept ? ' (then choose the weights again)' : ''}; if it happens again, the replay's address (Copy link) and the browser's console tell us where.`,
      { label: 'Reload the page', run: () => location.reload() });
    return;
  }
  state.workerRestarts += 1;
  setEngine('busy', 'Restarting the inference worker…');
  showError('The inference worker crashed', `${reason}; restarting it (restart ${state.workerRestarts}). The replay goes on from frame ${state.frame} with the same settings${kept ? ' and weights' : ''}.`);
  startWorker();
}

/** A new worker is ready: the weights the old one ran, then the prediction in flight (same id: its answer is awaited). */
function resume() {
  if (kept) {
    const set = kept;
    const id = ++reqSeq;
    parses.set(id, {
      op: 'weights', bytes: set, resume: true, done: (msg) => {
        if (msg.type !== 'error') return;
        kept = null;
        onLost(msg.message);
      },
    });
    post({ type: 'weights', id, embedded: false, ...set }); // copied, kept here
  }
  const req = state.inFlight;
  if (req) post({ type: 'predict', id: req.id, scene: req.scene, options: req.options, session: req.session });
}

/** `fn(message)` is called when the weights could not be given to a new worker (it runs the embedded ones). */
export function onWeightsLost(fn) {
  onLost = fn;
}

/** Test only (?test): crashes the worker ('throw', 'trap' or 'hang', worker.js). */
export function crashWorker(how) {
  if (TEST && worker) worker.postMessage({ type: 'crash', how });
}

/** Asks the worker to read an NGSIM file; `done` gets { type: 'replays', replays, ms } or { type: 'error', message }. */
export function parse(name, bytes, done) {
  if (!worker) return done({ type: 'error', message: 'the inference worker stopped: reload the page' });
  const id = ++reqSeq;
  parses.set(id, { done, op: 'parse', size: bytes.byteLength });
  post({ type: 'parse', id, name, bytes }, [bytes]);
}

/** Asks the worker to run other weights ({ embedded: true } or { config, csp, fccsp }); `done` gets { type: 'weights', ms } or { type: 'error', message }. */
export function sendWeights(set, done) {
  if (!worker) return done({ type: 'error', message: 'the inference worker stopped: reload the page' });
  const id = ++reqSeq;
  // The worker gets a copy and the page keeps the bytes: a new worker gets them again after a crash.
  const bytes = set.embedded ? null : { config: set.config, csp: set.csp, fccsp: set.fccsp };
  parses.set(id, { done, op: 'weights', bytes });
  post(set.embedded ? { type: 'weights', id, embedded: true } : { type: 'weights', id, embedded: false, ...bytes }); // not transferred: copied
}

// ---------------------------------------------------------------- what to predict

/** The request the current state calls for: { key, scene, options } or { key, notice }. */
export function currentRequest() {
  const ix = state.index;
  if (!ix) return null;
  const f = state.frame;
  const key = currentKey();
  let scene = ix.sceneAt(f);
  if (!scene.agents.length) return { key, notice: 'No vehicle has 3 s of history at this frame: nothing to predict.' };
  // Every level's prediction of each agent (the levels drawn, the shift against the level below).
  const options = { configuration: state.configuration, maxLevel: state.maxLevel, allLevels: true };
  let session = null;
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
      if (state.plan.kind === 'recorded' && !ix.recordedPlan(state.ego, f).length) {
        return { key, notice: `Ego ${state.ego} has no recorded future at this frame: choose a maneuver for its plan, or another ego.` };
      }
      const tr = ix.track(state.ego, f);
      scene = ix.planningSceneAt(f, state.ego);
      options.plan = libraryPlan(state.plan, [tr.v.x[tr.i], tr.v.y[tr.i]]);
      // The worker keeps the scene's prediction: a new plan for it re-runs only what the plan reaches.
      session = `${sceneSetting()}|${state.maxLevel}`;
    }
  }
  if (state.opts.showModes) options.allModes = true;
  return { key, scene, options, session };
}

/** Asks for the prediction the state calls for, unless one is in flight or it is already shown. */
export function requestPrediction() {
  if (!state.workerReady || state.inFlight || !worker) return;
  const want = currentRequest();
  if (!want || want.key === state.requestedKey) return;
  state.requestedKey = want.key;
  if (want.notice) {
    state.last = { key: want.key, sceneKey: state.sceneKey, frame: state.frame, predictions: [], byId: new Map(), notice: want.notice, scene: null, options: null };
    onNewPrediction();
    return;
  }
  const id = ++reqSeq;
  state.inFlight = {
    id, key: want.key, frame: state.frame, sceneKey: state.sceneKey, scene: want.scene, options: want.options,
    setting: sceneSetting(), maxLevel: state.maxLevel, plan: state.configuration === 'planning' ? state.plan : null, session: want.session,
  };
  setEngine('busy', `Predicting frame ${state.frame} · ${want.scene.agents.length} agents…`);
  post({ type: 'predict', id, scene: want.scene, options: want.options, session: want.session });
}

function onPrediction(msg) {
  const req = state.inFlight;
  state.inFlight = null;
  if (!req || req.id !== msg.id) return;
  engineIdle();
  if (msg.type === 'error' && req.plan && req.plan.kind !== 'recorded') {
    onRefusal(req, msg.message);
  } else if (msg.type === 'error') {
    showError('Prediction failed', msg.message);
    state.last = { key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: [], byId: new Map(), notice: 'The prediction failed (see the message above).' };
  } else {
    const byId = new Map(msg.predictions.map((p) => [p.id, p]));
    state.predictions += 1;
    if (req.plan) state.refusal = null;
    const times = state.times[req.options.configuration];
    times.push({ ms: msg.ms, op: msg.op, agents: req.scene.agents.length, predicted: msg.predictions.length, frame: req.frame, playing: state.playing, scene: req.sceneKey });
    if (times.length > TIMES_KEPT) times.splice(0, times.length - TIMES_KEPT); // a page left playing for hours must not grow
    state.last = {
      key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: msg.predictions, byId, ms: msg.ms, notice: null,
      setting: req.setting, maxLevel: req.maxLevel, plan: req.plan, op: msg.op, recomputed: msg.recomputed || null,
    };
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

/**
 * The library refused a plan (a lane that does not exist, a path off the road...): its
 * message is shown by the plan editor. Where the shown prediction is of the same scene and
 * settings, the plan goes back to the one it answers; else the road says why nothing is shown.
 */
function onRefusal(req, message) {
  state.refusal = { plan: req.plan, message };
  const last = state.last;
  if (last && !last.notice && last.plan && last.setting === req.setting && last.maxLevel === req.maxLevel && last.sceneKey === state.sceneKey) {
    if (state.plan === req.plan) {
      state.plan = last.plan;
      scheduleHash();
    }
    state.requestedKey = last.key;
  } else {
    state.last = { key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: [], byId: new Map(), notice: `The plan was refused: ${message}` };
  }
  syncPlanEditor();
}

function onNewPrediction() {
  syncPlanEditor(); // the library's note on the plan comes with its prediction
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
