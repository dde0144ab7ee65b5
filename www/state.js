// The page's store: the state (what is open and shown, the settings, the last prediction),
// its subscribers (the views, wired in app.js, told what changed by `emit`), the view's
// mapping, the settings' constants, what identifies a prediction, and the settings' round
// trip through the address's hash (#scene=…&frame=…&ego=…&range=…&config=…&level=…&plan=…).
// The modules flow one way: this one imports no page module but plan.js and view.js; the
// services (predict.js: the worker pool) and the actions (actions.js, messages.js,
// replays.js, weights.js) change the state and emit; the views (panels.js, road.js,
// bar.js, plan-editor.js, table.js) render from it and call actions on input; nothing the
// store or a service imports imports them back (tests/browser/imports.mjs checks it).

import { View } from './view.js';
import { RECORDED, planToken, parsePlanToken } from './plan.js';

export const CONFIGS = ['rbp', 'mfrbp', 'planning'];
export const SPEEDS = [0.25, 0.5, 1, 2, 4];
export const RANGE_MIN = 10, RANGE_MAX = 200;
export const LEVEL_MIN = 1, LEVEL_MAX = 8;

/** The weights the package embeds (8-bit copies of weights/rbp, mfrbp and planning). */
export const EMBEDDED = Object.freeze({
  key: 'embedded',
  kind: 'embedded',
  label: 'embedded (ours)',
  summary: 'embedded (ours, trained on the training split of our five NGSIM files, see weights/README.md; 8-bit copies, one set per configuration)',
  provenance: [['Source', 'weights/embedded/ in the repository: mfrbp train on ../shared/ngsim, stored with mfrbp store --as q8'], ['Licence', 'the project\'s']],
});

export const state = {
  scenes: [], // index.json entries
  files: [], // { key, label, replay } opened in the page
  index: null, // ReplayIndex of the current replay
  sceneKey: null, // 'scene:PATH' or 'file:N'
  frame: 0,
  playing: false,
  buffering: false, // playing, the replay waits (at most 1.5 s) for its first frames' predictions (actions.js)
  speed: 1,
  ego: null,
  rangeM: 60,
  configuration: 'mfrbp',
  maxLevel: 1,
  plan: RECORDED, // the planning ego's plan (plan.js)
  opts: { showTruth: true, showPaths: true, uncertainty: 'focus', showModes: false, levels: 'focus', hiddenLevels: [] }, // the focused vehicle's uncertainty by default: the others' on demand
  hover: null,
  follow: true, // the view follows the ego
  workerReady: false,
  workerRestarts: 0, // workers started after a crash (predict.js)
  workerDead: false, // it crashed too often: no more restarts
  lastCrash: null, // why the last worker was replaced
  wasmBytes: null, // the worker's wasm memory, from its last answer
  inFlight: null, // { id, key, frame, scene, options }
  requestedKey: null, // the key of the last request made (or settled without one)
  last: null, // { key, sceneKey, frame, scene, options, predictions, byId, ms, errors, notice }
  predictions: 0,
  lastError: null,
  times: { rbp: [], mfrbp: [], planning: [] },
  load: null, // { compileMs, modelMs }
  acc: null, // running errors since the last change: { key, sq[5], n[5], frames:Set }
  toast: null,
  egoSwitch: null, // the last ego the page changed itself: { from, to, frame, text }
  base: null, // the prediction before the last change of plan or level (changes.js)
  planDrag: null, // the plan's handle being dragged on the road: { which, at: [x, y] }
  refusal: null, // the library's refusal of the last plan asked for: { plan, message }
  sort: { key: 'id', dir: 1 }, // the table's order
  weights: EMBEDDED, // the weights the worker runs (weights.js): { key, kind, label, summary, provenance }
  banner: null, // the one error banner (messages.js): { title, message, op, count, action }
  engine: { kind: 'busy', text: 'Loading the model…' }, // the header's status
  pool: { size: 1 }, // the worker pool (predict.js): its size
  keepup: null, // while playing: { shown, predicted, onTime, lagFrames } over the recent frames (predict.js)
  hint: null, // the first-visit line (app.js), until dismissed
  risk: null, // the plan's risk (predict.js: the library's planRisk): { key, pending, current, buttons: { token: { risk | refused } } }
  coverage: null, // www/coverage.json: the ellipses' measured coverage (the legend)
};

// ---------------------------------------------------------------- subscribers

const subscribers = [];

/** `fn(what)` is called after each change, with what changed: 'state' (scene, frame, ego, a
 * setting), 'prediction' (a new prediction or notice shown), 'controls', 'plan' (the plan
 * editor's message or note), 'perf' (the prediction card), 'notice', 'engine', 'banner',
 * 'keepup' (the playback indicator). */
export function subscribe(fn) {
  subscribers.push(fn);
}

/** Tells the subscribers what changed (synchronously, in the order they subscribed). */
export function emit(what) {
  for (const fn of subscribers) fn(what);
}

/** The road view's mapping between metres and canvas pixels (draw.js). */
export const view = new View();

export function clamp(v, a, b) {
  return Math.max(a, Math.min(b, v));
}

/** True for the ego-centric configurations (MFRBP, planning): they take an ego and a range. */
export function ranged(configuration = state.configuration) {
  return configuration === 'mfrbp' || configuration === 'planning';
}

/** What identifies a prediction but for the plan and the level: the predictions a plan or
 * level change compares (changes.js), and (with the level) the worker's plan session. */
export function sceneSetting(frame = state.frame, ego = state.ego) {
  if (!state.index) return null;
  let key = `${state.sceneKey}|${frame}|${state.configuration}|${state.opts.showModes}|${state.weights.key}`;
  if (ranged()) key += `|${ego}|${state.rangeM}`;
  return key;
}

/** What identifies a prediction: scene, frame (the shown one unless given), the ego (the
 * current one unless given) and every setting it depends on. */
export function currentKey(frame = state.frame, ego = state.ego) {
  if (!state.index) return null;
  let key = `${sceneSetting(frame, ego)}|${state.maxLevel}`;
  if (state.configuration === 'planning') key += `|${planToken(state.plan)}`;
  return key;
}

/** The last prediction (or notice) when it is of the open scene, else null. */
export function shownPrediction() {
  return state.last && state.last.sceneKey === state.sceneKey ? state.last : null;
}

// ---------------------------------------------------------------- URL state

let hashTimer = 0, lastHashWrite = 0;

/** The hash that restores the current view. */
export function hashOf() {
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
  if (state.plan.kind !== 'recorded') p.set('plan', planToken(state.plan));
  return `#${p}`;
}

/** Writes the hash soon (at most once a second while playing). */
export function scheduleHash() {
  clearTimeout(hashTimer);
  const wait = state.playing ? Math.max(0, 1000 - (performance.now() - lastHashWrite)) : 150;
  hashTimer = setTimeout(() => {
    lastHashWrite = performance.now();
    const h = hashOf();
    if (h !== location.hash) history.replaceState(null, '', h);
  }, wait);
}

/** The address's settings: { scene, frame, ego, range, config, level, plan }, undefined where
 * absent; `plan` is a plan (plan.js) or an Error naming what is wrong with the link's. */
export function parseHash() {
  const p = new URLSearchParams(location.hash.replace(/^#/, ''));
  const num = (k) => (p.has(k) && p.get(k) !== '' && Number.isFinite(Number(p.get(k))) ? Number(p.get(k)) : undefined);
  const out = { scene: p.get('scene') || undefined, frame: num('frame'), ego: num('ego'), range: num('range'), config: p.get('config') || undefined, level: num('level'), plan: p.get('plan') ? parsePlanToken(p.get('plan')) : undefined };
  if (out.frame !== undefined) out.frame = Math.round(out.frame);
  return out;
}
