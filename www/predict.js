// The inference worker (worker.js, the wasm library) and its protocol: what the current state
// asks of the library (the scene and options, or a notice why nothing can be predicted), one
// request at a time and always for the latest state (while playing, frames are skipped rather
// than queued), the answers, the running errors since the last change; and the parsing of
// NGSIM files opened in the page. `window.mfrbpReady` resolves after the first prediction.

import { errorsOf } from './scene.js';
import { state, ranged, currentKey, sceneSetting, scheduleHash } from './state.js';
import { libraryPlan } from './plan.js';
import { showError, setEngine, engineIdle, renderTable, updatePanels, updateNotice, updatePerf } from './panels.js';
import { render } from './road.js';
import { syncPlanEditor } from './plan-editor.js';

let reqSeq = 0;
let resolveReady;
window.mfrbpReady = new Promise((r) => { resolveReady = r; });

const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
const parses = new Map(); // and weight loads: id -> done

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
  } else if (msg.type === 'replays' || msg.type === 'weights' || (msg.type === 'error' && (msg.op === 'parse' || msg.op === 'weights'))) {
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

/** Asks the worker to read an NGSIM file; `done` gets { type: 'replays', replays, ms } or { type: 'error', message }. */
export function parse(name, bytes, done) {
  const id = ++reqSeq;
  parses.set(id, done);
  worker.postMessage({ type: 'parse', id, name, bytes }, [bytes]);
}

/** Asks the worker to run other weights ({ embedded: true } or { config, csp, fccsp }); `done` gets { type: 'weights', ms } or { type: 'error', message }. */
export function sendWeights(set, done) {
  const id = ++reqSeq;
  parses.set(id, done);
  worker.postMessage({ type: 'weights', id, ...set }, set.embedded ? [] : [set.csp, set.fccsp]);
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
  state.inFlight = {
    id, key: want.key, frame: state.frame, sceneKey: state.sceneKey, scene: want.scene, options: want.options,
    setting: sceneSetting(), maxLevel: state.maxLevel, plan: state.configuration === 'planning' ? state.plan : null,
  };
  setEngine('busy', `Predicting frame ${state.frame} · ${want.scene.agents.length} agents…`);
  worker.postMessage({ type: 'predict', id, scene: want.scene, options: want.options, session: want.session });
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
    state.times[req.options.configuration].push({ ms: msg.ms, op: msg.op, agents: req.scene.agents.length, predicted: msg.predictions.length, frame: req.frame, playing: state.playing, scene: req.sceneKey });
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
