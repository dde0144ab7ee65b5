// The worker pool, a service the store's actions call: what the current state asks of the
// library (the scene and options, or a notice why nothing can be predicted), the answers
// shown in the order of the replay, the running errors since the last change; the parsing
// of NGSIM files opened in the page; and the workers' life.
//
// The pool: about navigator.hardwareConcurrency - 1 workers (at least 2, at most 6; `?workers=N`
// sets it), each its own Predictor and weights. The first (the primary) also holds the plan
// session (the low-latency path of plan edits), reads files and loads weights; the others
// get the weights it runs. Paused, the shown frame is asked of the primary; playing, the
// free workers predict the frames ahead (as far ahead as a prediction takes to come back at
// the replay's speed) and each frame's prediction is shown when the replay reaches it; one
// that comes late is shown if no later frame's has been. The replay never waits for the
// model: the frames no prediction came for in time are counted (state.keepup, the indicator
// under the timeline). No SharedArrayBuffer: any static host works.
//
// A primary that crashes (an uncaught exception, a wasm trap, no answer) is replaced, given
// the weights and the request in flight again, and the replay goes on where it was; a helper
// that does is replaced quietly (its frame is predicted again). `window.mfrbpReady`
// resolves after the first prediction. This module imports no view: it changes the state
// and emits (state.js).

import { errorsOf } from './scene.js';
import { state, ranged, currentKey, sceneSetting, scheduleHash, emit, clamp, shownPrediction } from './state.js';
import { libraryPlan, buttonPlan, planToken, MANEUVER_BUTTONS } from './plan.js';
import { showError, clearBanner, setEngine, engineIdle } from './messages.js';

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
const POOL_MAX = 6;
/** The pool's size: about one worker per core but one (the page's own thread), at least 2. */
export const POOL_SIZE = clamp(Math.round(Number(params.get('workers')) || (navigator.hardwareConcurrency || 2) - 1), 1, POOL_MAX) || 1;
const POOL = Number(params.get('workers')) > 0 ? POOL_SIZE : Math.max(2, POOL_SIZE);
const CACHE_KEPT = 400; // predictions of frames ahead (and just behind) kept
const KEEPUP_KEPT = 200; // frames the indicator's share is over

/** One worker of the pool: the primary is slots[0]. */
const slots = [];
const crashes = []; // times of the primary's recent crashes
const parses = new Map(); // and weight loads: id -> { done, op, size?, bytes?, resume? }
let kept = null; // the weight set the workers run, when not the embedded one: its bytes, to give a new worker
let onLost = () => {};
const cache = new Map(); // key -> { job, msg }: predictions made ahead, not yet shown
const pending = new Map(); // key -> job: predictions in flight
let played = []; // while playing, per frame the replay reached: { frame, key, ready, late }
let lastPlayFrame = null; // the frame the replay was at when last seen playing
const shownLog = []; // frames whose prediction was shown while playing (test hook), the last 500
state.pool = { size: POOL, helperRestarts: 0 };

/** Starts the worker of slot `k`; a new one replaces a crashed one (restart). */
function startWorker(k) {
  const w = new Worker(new URL(`./worker.js${TEST ? '?test' : ''}`, import.meta.url), { type: 'module' });
  const slot = slots[k] || (slots[k] = { k, w: null, job: null, watchdog: null, ready: false });
  slot.w = w;
  slot.job = null;
  slot.ready = false;
  w.onmessage = (ev) => {
    if (w !== slot.w) return;
    const b = burst, t0 = b ? performance.now() : 0;
    onMessage(slot, ev.data); // reading ev.data deserialises the answer
    if (b) b.pageMs += performance.now() - t0; // the page thread's share of a burst
  };
  w.onerror = (e) => {
    e.preventDefault();
    if (w !== slot.w) return;
    if (k > 0) { helperCrashed(slot); return; }
    if (state.workerReady) crashed(`an uncaught exception: ${e.message || 'no message'}`);
    else if (state.workerRestarts) crashed(`it did not start: ${e.message || 'no message'}`);
    else fatal(e.message || 'the inference worker could not start');
  };
  w.onmessageerror = () => { if (w !== slot.w) return; if (k > 0) helperCrashed(slot); else crashed('a message from it could not be read'); };
  if (k > 0 && kept) w.postMessage({ type: 'weights', id: 0, embedded: false, ...kept }); // copied: the page keeps them
}
const primary = () => slots[0];
startWorker(0);
// The helpers start once the primary is ready (the page's first prediction comes first).

function onMessage(slot, msg) {
  if (slot.k > 0) return onHelperMessage(slot, msg);
  clearTimeout(slot.watchdog);
  slot.watchdog = null;
  if (msg.wasmBytes) state.wasmBytes = msg.wasmBytes;
  if (msg.type === 'ready') {
    slot.ready = true;
    state.workerReady = true;
    state.load = { compileMs: msg.compileMs, modelMs: msg.modelMs };
    if (state.workerRestarts) resume();
    for (let k = 1; k < POOL; k++) if (!slots[k]) startWorker(k);
    engineIdle();
    requestPrediction();
    emit('perf');
  } else if (msg.type === 'fatal') {
    fatal(msg.message);
  } else if (msg.type === 'broken') {
    crashed(`a WebAssembly trap (${msg.message})`);
  } else if (msg.type === 'prediction' || (msg.type === 'error' && msg.op === 'predict')) {
    onPrediction(slot, msg);
  } else if (msg.type === 'risks' || (msg.type === 'error' && msg.op === 'risk')) {
    onRisk(slot, msg);
  } else if (msg.type === 'replays' || msg.type === 'weights' || (msg.type === 'error' && (msg.op === 'parse' || msg.op === 'weights'))) {
    const p = parses.get(msg.id);
    parses.delete(msg.id);
    if (p && p.op === 'weights' && msg.type === 'weights') {
      kept = p.bytes;
      // The helpers run what the primary runs, before any frame is asked of them again.
      for (const s of slots.slice(1)) if (s && s.w) s.w.postMessage(kept ? { type: 'weights', id: 0, embedded: false, ...kept } : { type: 'weights', id: 0, embedded: true });
    }
    if (p) p.done(msg);
  }
  if (!slot.watchdog) arm(slot);
}

function onHelperMessage(slot, msg) {
  clearTimeout(slot.watchdog);
  slot.watchdog = null;
  if (msg.type === 'ready') {
    slot.ready = true;
    if (burst) burstNext(slot);
    requestPrediction();
  } else if (msg.type === 'broken' || msg.type === 'fatal') {
    helperCrashed(slot);
    return;
  } else if (msg.type === 'prediction' || (msg.type === 'error' && msg.op === 'predict')) {
    onPrediction(slot, msg);
  }
  if (!slot.watchdog) arm(slot);
}

/** Posts a request to a slot's worker and (re)arms its watchdog. */
function post(slot, msg, transfer = []) {
  slot.w.postMessage(msg, transfer);
  clearTimeout(slot.watchdog);
  arm(slot);
}

/** The watchdog of a slot's requests in flight: no message from its worker for WATCHDOG_MS (more for a big file) is a crash. */
function arm(slot) {
  const mine = slot.k === 0 ? parses.size : 0;
  if (!slot.job && !mine) return;
  const bytes = slot.k === 0 ? [...parses.values()].reduce((n, p) => n + (p.size || 0), 0) : 0;
  const ms = WATCHDOG_MS + bytes / 1e4; // + 1 s per 10 MB being read
  slot.watchdog = setTimeout(() => (slot.k === 0 ? crashed(`no answer for ${Math.round(ms / 1000)} s`) : helperCrashed(slot)), ms);
}

function fatal(message) {
  setEngine('error', 'Model not loaded');
  showError('The WebAssembly package could not be loaded',
    `${message}\nBuild it with: wasm-pack build --release --target web --out-dir www/pkg --no-default-features (or run: cargo run --release -- serve)`, null, 'worker');
}

/** A helper died or is stuck: a new one, with the weights; its frame is asked again. */
function helperCrashed(slot) {
  clearTimeout(slot.watchdog);
  slot.watchdog = null;
  slot.w.terminate();
  if (slot.job) pending.delete(slot.job.key);
  state.pool.helperRestarts += 1;
  if (state.workerDead) { slot.w = null; slot.job = null; return; }
  startWorker(slot.k);
  requestPrediction();
}

/**
 * The primary died or is unusable: a new one is started, given the weights the old one ran
 * and the prediction it was asked for (resume). A file being read or weights being loaded
 * are reported as failed (they may be what crashed it). Past CRASHES within
 * CRASH_WINDOW_MS, no new worker (and the helpers stop): the page says so and how to start again.
 */
function crashed(reason) {
  const slot = primary();
  clearTimeout(slot.watchdog);
  slot.watchdog = null;
  slot.w.terminate();
  slot.ready = false;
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
    slot.w = null;
    if (slot.job) pending.delete(slot.job.key);
    slot.job = null;
    state.inFlight = null;
    for (const s of slots.slice(1)) if (s && s.w) { clearTimeout(s.watchdog); s.w.terminate(); s.w = null; if (s.job) pending.delete(s.job.key); s.job = null; }
    setEngine('error', 'Inference stopped: reload the page');
    showError('The inference worker keeps crashing',
      `It crashed ${crashes.length} times in ${CRASH_WINDOW_MS / 1000} s (the last: ${reason}), so it is not restarted again and nothing more is predicted. `
      + `Reload the page to start again${kept ? ' (then choose the weights again)' : ''}; if it happens again, the replay's address (Copy link) and the browser's console tell us where.`,
      { label: 'Reload the page', run: () => location.reload() }, 'worker');
    return;
  }
  state.workerRestarts += 1;
  setEngine('busy', 'Restarting the inference worker…');
  showError('The inference worker crashed', `${reason}; restarting it (restart ${state.workerRestarts}). The replay goes on from frame ${state.frame} with the same settings${kept ? ' and weights' : ''}.`, null, 'worker');
  const job = slot.job;
  startWorker(0);
  slot.job = job; // given again once the new worker is ready (resume)
}

/** A new primary is ready: the weights the old one ran, then the prediction in flight (same id: its answer is awaited). */
function resume() {
  const slot = primary();
  if (kept) {
    const set = kept;
    const id = ++reqSeq;
    parses.set(id, {
      op: 'weights', bytes: set, resume: true, done: (msg) => {
        if (msg.type !== 'error') return;
        kept = null;
        for (const s of slots.slice(1)) if (s && s.w) s.w.postMessage({ type: 'weights', id: 0, embedded: true });
        onLost(msg.message);
      },
    });
    post(slot, { type: 'weights', id, embedded: false, ...set }); // copied, kept here
  }
  const req = slot.job;
  if (req && req.kind === 'risk') { slot.job = null; requestPrediction(); } // asked again (the session is gone with the old worker)
  else if (req) post(slot, { type: 'predict', id: req.id, scene: req.scene, options: req.options, session: req.session });
}

/** `fn(message)` is called when the weights could not be given to a new worker (it runs the embedded ones). */
export function onWeightsLost(fn) {
  onLost = fn;
}

/** Test only (?test): crashes the primary worker ('throw', 'trap' or 'hang', worker.js). */
export function crashWorker(how) {
  if (TEST && primary().w) primary().w.postMessage({ type: 'crash', how });
}

/** Asks the primary worker to read an NGSIM file; `done` gets { type: 'replays', replays, ms } or { type: 'error', message }. */
export function parse(name, bytes, done) {
  if (!primary().w || state.workerDead) return done({ type: 'error', message: 'the inference worker stopped: reload the page' });
  const id = ++reqSeq;
  parses.set(id, { done, op: 'parse', size: bytes.byteLength });
  post(primary(), { type: 'parse', id, name, bytes }, [bytes]);
}

/** Asks the workers to run other weights ({ embedded: true } or { config, csp, fccsp }); `done` gets { type: 'weights', ms } or { type: 'error', message }. */
export function sendWeights(set, done) {
  if (!primary().w || state.workerDead) return done({ type: 'error', message: 'the inference worker stopped: reload the page' });
  const id = ++reqSeq;
  // The worker gets a copy and the page keeps the bytes: a new worker gets them again after a crash.
  const bytes = set.embedded ? null : { config: set.config, csp: set.csp, fccsp: set.fccsp };
  parses.set(id, { done, op: 'weights', bytes });
  post(primary(), set.embedded ? { type: 'weights', id, embedded: true } : { type: 'weights', id, embedded: false, ...bytes }); // not transferred: copied
}

// ---------------------------------------------------------------- what to predict

/** The request the current state calls for: { key, scene, options } or { key, notice }. */
export function currentRequest() {
  return requestAt(state.frame);
}

/** The request frame `f` calls for with the current settings and `ego` (the current one unless given). */
export function requestAt(f, ego = state.ego) {
  const ix = state.index;
  if (!ix) return null;
  const key = currentKey(f, ego);
  let scene = ix.sceneAt(f);
  if (!scene.agents.length) return { key, frame: f, notice: 'No vehicle has 3 s of history at this frame: nothing to predict.' };
  // Every level's prediction of each agent (the levels drawn, the shift against the level below).
  const options = { configuration: state.configuration, maxLevel: state.maxLevel, allLevels: true };
  let session = null;
  if (ranged()) {
    if (ego === null) return { key, frame: f, notice: 'Click a vehicle to make it the ego.' };
    if (!ix.isPredictable(ego, f)) {
      const tr = ix.track(ego, f);
      const why = tr ? `it has ${(tr.i * ix.frameS).toFixed(1)} s of history (3 s needed)` : 'it is not on the road';
      return { key, frame: f, notice: `Ego ${ego} cannot be predicted at this frame: ${why}. Click another vehicle.` };
    }
    options.ego = ego;
    options.rangeM = state.rangeM;
    if (state.configuration === 'planning') {
      if (state.plan.kind === 'recorded' && !ix.recordedPlan(ego, f).length) {
        return { key, frame: f, notice: `Ego ${ego} has no recorded future at this frame: choose a maneuver for its plan, or another ego.` };
      }
      const tr = ix.track(ego, f);
      scene = ix.planningSceneAt(f, ego);
      options.plan = libraryPlan(state.plan, [tr.v.x[tr.i], tr.v.y[tr.i]]);
      // The primary keeps the scene's prediction: a new plan for it re-runs only what the plan reaches.
      session = `${sceneSetting(f, ego)}|${state.maxLevel}`;
    }
  }
  if (state.opts.showModes) options.allModes = true;
  return { key, frame: f, scene, options, session, ego };
}

/** True while any worker of the pool has a prediction in flight. */
export function poolBusy() {
  return slots.some((s) => s && s.job);
}

/** Frames whose prediction was shown while playing, since play last began (the last 500). */
export function shownFrames() {
  return [...shownLog];
}

/** The frames the replay reached since play last began (the last 200): { frame, ready, late }. */
export function playedFrames() {
  return played.map(({ frame, ready, late }) => ({ frame, ready, late }));
}

const testLog = []; // ?test: every prediction shown, with its frame, key and worker (the last 400)

/** Test only (?test): the predictions shown, in order: { frame, key, playing, worker, ahead, predictions }. */
export function shownPredictions() {
  return TEST ? testLog.map((x) => ({ ...x })) : [];
}

let burst = null; // ?test: a saturating throughput run (predictBurst)

/**
 * Test only (?test): the pool predicts `frames` with the current settings as fast as its
 * workers answer, each worker given the next frame as it comes free (plainly, no plan
 * session), nothing shown. Resolves with { frames, ms, perS, byWorker, workerMsPerFrame,
 * pageMsPerFrame } when all are in: the pool's capacity, which playback at 1x-4x does not
 * demand, with the time a frame costs in a worker (predict) and on the page's thread
 * (reading the answer, asking the next).
 */
export function predictBurst(frames) {
  if (!TEST || burst) return Promise.reject(new Error(TEST ? 'a burst is already running' : 'a burst needs ?test'));
  const queue = frames.map((f) => requestAt(f)).filter((r) => r && !r.notice).map((r) => ({ ...r, key: `burst|${r.key}`, session: null }));
  return new Promise((resolve) => {
    burst = { queue, total: queue.length, done: 0, byWorker: {}, workerMs: 0, pageMs: 0, t0: performance.now(), resolve };
    for (const slot of slots) if (slot && slot.w && slot.ready && !slot.job) burstNext(slot);
  });
}

function burstNext(slot) {
  if (burst.queue.length) {
    dispatch(slot, burst.queue.shift(), false);
    slot.job.burst = true;
  } else if (burst.done === burst.total) {
    const ms = performance.now() - burst.t0;
    const { total, byWorker, workerMs, pageMs, resolve } = burst;
    burst = null;
    const per = (x) => Math.round((x / Math.max(1, total)) * 10) / 10;
    resolve({ frames: total, ms: Math.round(ms), perS: Math.round((total / ms) * 10000) / 10, byWorker, workerMsPerFrame: per(workerMs), pageMsPerFrame: per(pageMs) });
    requestPrediction();
  }
}

/** Sends `want` (requestAt) to a slot: the primary keeps the plan session, a helper predicts it plainly. */
function dispatch(slot, want, ahead) {
  const id = ++reqSeq;
  const session = slot.k === 0 ? want.session : null;
  const job = {
    id, key: want.key, frame: want.frame, sceneKey: state.sceneKey, scene: want.scene, options: want.options, ahead,
    setting: sceneSetting(want.frame, want.ego), maxLevel: state.maxLevel, plan: state.configuration === 'planning' ? state.plan : null, session, slot: slot.k, t0: performance.now(), from: state.frame,
  };
  slot.job = job;
  pending.set(job.key, job);
  if (slot.k === 0) state.inFlight = job;
  setEngine('busy', `Predicting frame ${want.frame} · ${want.scene.agents.length} agents…`);
  post(slot, { type: 'predict', id, scene: want.scene, options: want.options, session });
}

const trips = []; // the recent round trips (ms, from the request to its answer on the page's thread)

/** How long a prediction now takes to come back: near the longest of the recent round trips
 * (predicting a frame a little early costs nothing; a little late, the frame), or a guess. */
function recentMs() {
  if (!trips.length) return 150;
  const t = [...trips].sort((a, b) => a - b);
  return t[Math.min(t.length - 1, Math.ceil(t.length * 0.8))]; // the longest but one of nine: one stall does not count
}

/**
 * What the state calls for now: the shown frame's prediction (from what was predicted ahead,
 * else asked of a free worker: paused, of the primary) or its notice; playing, the frames
 * ahead for the free workers.
 */
export function requestPrediction() {
  if (!state.workerReady || !primary().w || state.workerDead) return;
  trackPlayback();
  const want = currentRequest();
  if (!want) return;
  // Paused in planning, the shown plan's session must be the primary's (plan edits, the
  // risk): a prediction a helper made ahead is asked of the primary again (the same answer).
  const planningPaused = !state.playing && !!want.session;
  const last = state.last;
  if (planningPaused && want.key === state.requestedKey && last && last.key === want.key && !last.notice && last.worker !== 0 && !pending.has(want.key)) state.requestedKey = null;
  if (want.key !== state.requestedKey) {
    if (want.notice) {
      state.requestedKey = want.key;
      state.last = { key: want.key, sceneKey: state.sceneKey, frame: state.frame, predictions: [], byId: new Map(), notice: want.notice, scene: null, options: null };
      emit('prediction');
    } else if (cache.has(want.key) && !planningPaused) {
      const { job, msg } = cache.get(want.key);
      cache.delete(want.key);
      show(job, msg);
    } else if (state.playing && showPassed()) {
      // The replay jumped over a frame predicted ahead (at 4x it moves two frames in some
      // animation frames): that one is shown, the latest such, in the replay's order.
    } else if (!state.playing && !pending.has(want.key)) {
      // Paused: the shown frame, of the primary. (Playing, the frame the replay is at would
      // come back late: the workers predict the frames ahead instead, predictAhead.)
      if (!primary().job) dispatch(primary(), want, false);
    }
  }
  if (state.playing) predictAhead();
  else requestRisk();
}

/**
 * Paused, in planning: the risk panel's figures for the shown plan and each maneuver
 * button (the library's planRisk, asked of the primary, which holds the plan session).
 */
const RISK_QUIET_MS = 250;
let riskTimer = 0, lastShownAt = 0;

function requestRisk() {
  const last = shownPrediction();
  const slot = primary();
  if (state.configuration !== 'planning' || !last || last.notice || !last.session || last.worker !== 0 || slot.job || !slot.ready) return;
  if (last.key !== state.requestedKey || last.key !== currentKey() || (state.risk && state.risk.key === last.key) || state.planDrag) return;
  // Not while the plan is being edited: the edits keep the primary's low-latency path.
  const quiet = performance.now() - lastShownAt;
  if (quiet < RISK_QUIET_MS) {
    clearTimeout(riskTimer);
    riskTimer = setTimeout(requestPrediction, RISK_QUIET_MS - quiet + 5);
    return;
  }
  const ix = state.index;
  const tr = ix.track(state.ego, last.frame);
  if (!tr) return;
  const at = [tr.v.x[tr.i], tr.v.y[tr.i]];
  const alternatives = [];
  for (const b of MANEUVER_BUTTONS) {
    if (b.kind === 'recorded' && !ix.recordedPlan(state.ego, last.frame).length) continue;
    const p = buttonPlan(b.kind, b.direction, state.plan);
    alternatives.push({ token: planToken(p), plan: libraryPlan(p, at) });
  }
  const id = ++reqSeq;
  slot.job = { id, kind: 'risk', key: last.key, frame: last.frame, t0: performance.now() };
  state.risk = state.risk && state.risk.setting === last.setting ? { ...state.risk, key: last.key, pending: true } : { key: last.key, setting: last.setting, pending: true, current: null, buttons: {} };
  post(slot, { type: 'risk', id, session: last.session, scene: last.scene, ego: state.ego, plan: last.options.plan, alternatives });
}

function onRisk(slot, msg) {
  const job = slot.job;
  if (!job || job.id !== msg.id) return;
  slot.job = null;
  if (state.risk && state.risk.key === job.key) {
    const setting = state.risk.setting;
    if (msg.type === 'error') state.risk = { key: job.key, setting, pending: false, error: msg.message, current: null, buttons: {} };
    else state.risk = { key: job.key, setting, pending: false, current: msg.current, buttons: Object.fromEntries(msg.alternatives.map((a) => [a.token, a])), ms: msg.ms };
    emit('plan');
  }
  if (!poolBusy()) engineIdle();
  requestPrediction();
}

/** Playing: shows the latest prediction made ahead for a frame the replay has passed since the shown one; false when there is none. */
function showPassed() {
  const shown = shownPrediction();
  const after = shown && !shown.notice ? shown.frame : -1;
  let best = null;
  for (const [key, e] of cache) {
    const f = e.job.frame;
    if (f > after && f < state.frame && e.job.sceneKey === state.sceneKey && (!best || f > best.job.frame) && key === currentKey(f)) best = e;
  }
  if (!best) return false;
  cache.delete(best.job.key);
  show(best.job, best.msg);
  return true;
}

/** Frames the replay moves while one is predicted; at most 2 s of replay ahead (a stalled
 * moment must not leave the shown prediction far behind while the replay catches up). */
function leadFrames(ix) {
  const perFrameMs = (ix.frameS * 1000) / state.speed;
  return Math.min(Math.ceil((recentMs() * 1.25) / perFrameMs), Math.ceil(2 / ix.frameS));
}

/**
 * Playing, at the start (state.buffering): whether the frames the replay reaches within one
 * round trip have their predictions ready (frames with nothing to predict, or only a notice,
 * count as ready). The replay waits for them (actions.js), so its first frames are not skipped.
 */
export function playbackBuffered() {
  const ix = state.index;
  if (!ix) return true;
  const last = Math.min(state.frame + leadFrames(ix), ix.frames - 1);
  for (let g = state.frame + 1; g <= last; g++) {
    if (!ix.predictable[g]) continue;
    const { ego, key } = keyAhead(g);
    if (cache.has(key)) continue;
    if (pending.has(key) || !requestAt(g, ego).notice) return false;
  }
  return true;
}

/**
 * The ego the page will have at frame `g` ahead, playing on: the current one, or, where its
 * track ends first, the one the page will switch to at that frame (egoAt, as keepEgo does),
 * so the frames after a switch are predicted ahead too. Not in planning: a switch re-anchors
 * the plan there.
 */
function egoAhead(g) {
  const ix = state.index;
  if (!ranged() || state.ego === null || state.configuration === 'planning') return state.ego;
  for (let f = state.frame + 1; f <= g; f++) {
    if (!ix.predictable[f]) continue; // the replay skips these (nextBusy): no switch there
    const { id, lost } = ix.egoAt(state.ego, f, state.rangeM);
    if (lost) return id ?? state.ego;
  }
  return state.ego;
}

/** Frame `g`'s ego (egoAhead) and the key of its prediction. */
function keyAhead(g) {
  const ego = egoAhead(g);
  return { ego, key: currentKey(g, ego) };
}

/** Playing: each free worker predicts the nearest frame ahead that its answer can reach in time. */
function predictAhead() {
  const ix = state.index;
  if (!ix) return;
  const lead = leadFrames(ix);
  const span = lead + 3 * POOL + 4;
  let f = state.frame + 1;
  for (const slot of slots) {
    if (!slot || !slot.w || !slot.ready || slot.job) continue;
    // The nearest frame from `lead` on (while buffering, from the next) with nothing
    // predicted or in flight for it.
    let want = null;
    for (let g = Math.max(f, state.frame + (state.buffering ? 1 : lead)); g <= Math.min(state.frame + span, ix.frames - 1); g++) {
      if (!ix.predictable[g]) continue;
      const { ego, key } = keyAhead(g);
      if (cache.has(key) || pending.has(key)) continue;
      const r = requestAt(g, ego);
      if (r.notice) continue;
      want = r;
      f = g + 1;
      break;
    }
    if (!want) break;
    dispatch(slot, want, true);
  }
}

/** The keep-up figures: each frame the replay reaches while playing, whether its prediction was ready. */
function trackPlayback() {
  if (!state.playing || !state.index) {
    lastPlayFrame = null;
    return;
  }
  if (lastPlayFrame === null) {
    played = []; // each play is measured afresh
    shownLog.length = 0;
    lastPlayFrame = state.frame;
    return;
  }
  if (state.frame === lastPlayFrame) return;
  if (state.frame < lastPlayFrame) { lastPlayFrame = state.frame; return; }
  for (let g = lastPlayFrame + 1; g <= state.frame; g++) {
    if (!state.index.predictable[g]) continue;
    const key = currentKey(g);
    const ready = cache.has(key) || state.requestedKey === key;
    const shown = shownPrediction();
    played.push({ frame: g, key, ready, late: false, lag: ready || !shown || shown.notice ? 0 : g - shown.frame });
  }
  if (played.length > KEEPUP_KEPT) played.splice(0, played.length - KEEPUP_KEPT);
  lastPlayFrame = state.frame;
  updateKeepup();
}

function updateKeepup() {
  const n = played.length;
  const ready = played.filter((p) => p.ready).length, late = played.filter((p) => !p.ready && p.late).length;
  const recent = played.slice(-20);
  const lagFrames = recent.length ? recent.reduce((s, p) => s + p.lag, 0) / recent.length : 0; // the shown prediction behind the replay, on average
  state.keepup = { sceneKey: state.sceneKey, frames: n, onTime: n ? ready / n : 1, predicted: n ? (ready + late) / n : 1, lagFrames, lagS: state.index ? lagFrames * state.index.frameS : 0, workers: POOL, playing: state.playing };
  emit('keepup');
}

function onPrediction(slot, msg) {
  const job = slot.job;
  if (!job || job.id !== msg.id || job.kind === 'risk') return;
  slot.job = null;
  if (slot.k === 0) state.inFlight = null;
  pending.delete(job.key);
  if (job.burst) {
    burst.done++;
    if (msg.type !== 'error') burst.workerMs += msg.ms;
    burst.byWorker[slot.k] = (burst.byWorker[slot.k] || 0) + 1;
    return burstNext(slot);
  }
  if (!poolBusy()) engineIdle();
  trips.push(performance.now() - job.t0);
  if (trips.length > 9) trips.shift();
  if (msg.type !== 'error') {
    const times = state.times[job.options.configuration];
    // ahead: frames ahead of the replay when asked; back: frames the replay had moved past it when answered (negative: in time).
    times.push({ ms: msg.ms, op: msg.op, agents: job.scene.agents.length, predicted: msg.predictions.length, frame: job.frame, playing: state.playing, scene: job.sceneKey, worker: slot.k, ahead: job.frame - job.from, back: state.frame - job.frame, tripMs: Math.round(performance.now() - job.t0) });
    if (times.length > TIMES_KEPT) times.splice(0, times.length - TIMES_KEPT); // a page left playing for hours must not grow
  }
  const want = currentRequest();
  if (want && job.key === want.key && want.key !== state.requestedKey) {
    show(job, msg);
  } else if (msg.type !== 'error' && job.sceneKey === state.sceneKey) {
    // Ahead of the replay: kept until the replay reaches it. Just behind it, while playing:
    // shown late when no later frame's prediction has been (the replay's order).
    const shown = shownPrediction();
    if (state.playing && job.frame < state.frame && job.key === currentKey(job.frame) && (!shown || shown.notice || shown.frame < job.frame)) {
      const p = played.find((x) => x.key === job.key);
      if (p) p.late = true;
      show(job, msg);
    } else if (job.frame >= state.frame) {
      cache.set(job.key, { job, msg });
      trimCache();
    }
  }
  requestPrediction(); // the latest frame, and the frames ahead for the free worker
}

function trimCache() {
  for (const [key, { job }] of cache) {
    if (cache.size <= CACHE_KEPT && job.sceneKey === state.sceneKey && job.frame >= state.frame - 20) continue;
    cache.delete(key);
  }
}

/** Shows a job's answer: the prediction, or the library's refusal of a plan, or its error. */
function show(job, msg) {
  const req = job;
  lastShownAt = performance.now();
  state.requestedKey = job.key;
  if (msg.type === 'error' && req.plan && req.plan.kind !== 'recorded') {
    onRefusal(req, msg.message);
  } else if (msg.type === 'error') {
    showError('Prediction failed', msg.message, null, 'predict');
    state.last = { key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: [], byId: new Map(), notice: 'The prediction failed (see the message above).' };
  } else {
    const byId = new Map(msg.predictions.map((p) => [p.id, p]));
    state.predictions += 1;
    if (req.plan) state.refusal = null;
    state.last = {
      key: req.key, sceneKey: req.sceneKey, frame: req.frame, scene: req.scene, options: req.options, predictions: msg.predictions, byId, ms: msg.ms, notice: null,
      setting: req.setting, maxLevel: req.maxLevel, plan: req.plan, op: msg.op, recomputed: msg.recomputed || null, worker: job.slot, ahead: job.ahead, session: req.session,
    };
    if (req.sceneKey === state.sceneKey && state.index) {
      state.last.errors = errorsOf(state.index, req.frame, msg.predictions);
      accumulate(state.last);
    }
    if (TEST) {
      testLog.push({ frame: req.frame, key: req.key, playing: state.playing, worker: job.slot, ahead: job.ahead, predictions: msg.predictions });
      if (testLog.length > 400) testLog.shift();
    }
    if (state.playing) {
      shownLog.push(req.frame);
      if (shownLog.length > 500) shownLog.shift();
    }
    clearBanner('predict');
    if (state.predictions === 1) {
      document.documentElement.dataset.ready = 'true';
      resolveReady();
    }
  }
  if (state.playing) updateKeepup();
  emit('prediction');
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
  emit('plan');
}

/** Running errors over the frames predicted since the scene, configuration, ego or range changed. */
function accumulate(last) {
  const key = last.key.split('|').filter((_, k) => k !== 1).join('|');
  if (!state.acc || state.acc.key !== key) state.acc = { key, sq: [0, 0, 0, 0, 0], n: [0, 0, 0, 0, 0], frames: new Set() };
  if (state.acc.frames.has(last.frame)) return;
  state.acc.frames.add(last.frame);
  last.errors.sq.forEach((s, h) => { state.acc.sq[h] += s; state.acc.n[h] += last.errors.counts[h]; });
}
