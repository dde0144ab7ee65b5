// The MFRBP demo page: replays NGSIM scenes, sends each frame's scene to the inference worker
// (worker.js, the wasm library) and draws what comes back. Plain ES modules, no framework:
// The modules flow one way (tests/browser/imports.mjs fails on an import cycle):
//   the store    state.js: the state, its subscribers (emit), the settings' constants, the URL hash
//   services     predict.js: the worker pool (what to predict, requests, answers in order)
//   actions      actions.js: changes to the state and what follows them; playback;
//                messages.js: the banner, the toast, the engine status (as state);
//                replays.js: the scene menu, loading scenes and NGSIM files, applying a link;
//                weights.js: the weights the workers run
//   views        (render from the state, subscribed here; call actions on input)
//                bar.js: the controls and the keep-up indicator; panels.js: the cards,
//                the legend, the notice, the banner and engine status; road.js: the road
//                view and overview, hover, tooltip; plan-editor.js; table.js
//   input        controls.js: the event handlers, per group of controls
//   cars.js      the vehicles at the shown frame, with the library's prediction and role
//   plan.js      the ego's plan (maneuvers, dragged), its URL token; plan-editor.js: its
//                controls and its handles on the road; plan-draw.js: drawing them
//   levels.js    each level's style, every level's path, the shift against the level below
//   changes.js   what a change of plan or level moved: ghosts, arrows, the line under the road
//   table.js     the table of agents, sortable
//   timeline.js  the timeline's marks of the stretches with nothing to predict
//   exports.js   the prediction card's exports and their file names
//   dom.js       the page's elements; scene.js: replays indexed
//   draw.js      the canvas drawing (forecast.js: one agent's forecast; paint.js: primitives)
// This module starts the page and exposes window.mfrbpState, a read-only view for tests
// (and, opened with ?test, window.mfrbpTest: crashing the worker, the predictions shown).

import { el } from './dom.js';
import { state, view, parseHash, subscribe } from './state.js';
import { syncControls, renderKeepup } from './bar.js';
import { wireControls } from './controls.js';
import { fetchIndex, fetchCoverage, fillSceneMenu, applyHash } from './replays.js';
import { currentRequest, crashWorker, poolBusy, shownFrames, playedFrames, shownPredictions, predictBurst } from './predict.js';
import { shownCars } from './cars.js';
import { buildLegend, renderTable, updatePanels, updatePerf, updateNotice, renderBanner, renderEngine, renderHint } from './panels.js';
import { showError, showHint } from './messages.js';
import { syncPlanEditor } from './plan-editor.js';
import { sizeCanvases, render, pointer } from './road.js';
import { carCentre, corners } from './draw.js';
import { currentChanges } from './changes.js';

// ---------------------------------------------------------------- the views

// The views render from the state after each change the store's actions and services emit.
// While playing, the road view follows every frame, and the cards, the table and the
// indicator at most every PANELS_MS (they cost the page's thread more than the drawing).
const PANELS_MS = 250;
let panelsTimer = 0, panelsAt = 0, tableDue = false;
function panels(table) {
  tableDue ||= table;
  if (!state.playing) { clearTimeout(panelsTimer); panelsTimer = 0; return panelsNow(); }
  if (panelsTimer) return;
  panelsTimer = setTimeout(() => { panelsTimer = 0; panelsNow(); }, Math.max(0, PANELS_MS - (performance.now() - panelsAt)));
}
function panelsNow() {
  panelsAt = performance.now();
  if (tableDue) renderTable();
  tableDue = false;
  syncPlanEditor();
  updatePanels();
  renderKeepup();
}
subscribe((what) => {
  if (what === 'state') {
    buildLegend(); // what the ellipses hold depends on the configuration
    syncControls();
    updateNotice();
    render();
    panels(false);
  } else if (what === 'prediction') {
    updateNotice();
    render();
    panels(true); // the library's note on the plan comes with its prediction (syncPlanEditor)
  } else if (what === 'controls') {
    syncControls();
    syncPlanEditor();
  } else if (what === 'plan') {
    syncPlanEditor();
  } else if (what === 'perf') {
    buildLegend(); // the weights: the measured coverage is the embedded weights'
    updatePerf();
  } else if (what === 'notice') {
    updateNotice();
  } else if (what === 'engine') {
    renderEngine();
  } else if (what === 'banner') {
    renderBanner();
  } else if (what === 'keepup') {
    panels(false);
  } else if (what === 'hint') {
    renderHint();
  }
});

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
  /** The ego's plan as the page holds it (plan.js; a dragged plan in offsets from the ego). */
  get plan() { return copy(state.plan); },
  /** The library's refusal of the last plan asked for: { plan, message }, or null. */
  get refusal() { return copy(state.refusal); },
  /** How the shown prediction was made in the worker: 'predict', 'prepare' (a plan session) or 'update' (a plan change). */
  get lastOp() { return state.last ? state.last.op || null : null; },
  /** With op 'update': per level, the ids of the agents the library recomputed. */
  get lastRecomputed() { return copy(state.last ? state.last.recomputed : null); },
  /** The agents whose prediction moved with the last change of plan or level: { id: metres at 5 s }. */
  movedIds() {
    const ch = currentChanges();
    return ch ? Object.fromEntries([...ch.moved].map(([id, m]) => [id, m.d5])) : {};
  },
  /** What the road view's last draw placed (viewport px): level tags and paths, ghosts, the plan's handles and extension label, the answers' arrows ({ from, to, level }), the overlaps' marks ({ a, b, tS, at }) and labels. */
  drawn() {
    const r = el.road.getBoundingClientRect();
    const at = (b) => (b ? { ...b, x: b.x + r.left, y: b.y + r.top } : null);
    const d = pointer.drawn;
    return {
      levelTags: d.levelTags.map(at), movedTags: (d.movedTags || []).map(at), levelPaths: copy(d.levelPaths), ghosts: d.ghosts.map((g) => ({ id: g.id })),
      handles: d.handles ? { end: at(d.handles.end), mid: at(d.handles.mid) } : null,
      extension: d.extension ? { from: d.extension.from, box: at(d.extension.box) } : null,
      answers: copy(d.answers || []), overlaps: (d.overlaps || []).map((o) => ({ a: o.a, b: o.b, tS: o.tS, at: at(o.at) })), overlapTags: (d.overlapTags || []).map(at),
    };
  },
  /** Viewport (client) coordinates of a road point (metres: x lateral, y along the road) as drawn now. */
  toScreen(x, y) {
    const r = el.road.getBoundingClientRect();
    return { x: r.left + view.sx(y), y: r.top + view.sy(x) };
  },
  /** The weights the worker runs: { key, kind ('embedded' | 'imported' | 'chosen'), label, summary, provenance }. */
  get weights() { return copy(state.weights); },
  /** Workers started after a crash; whether restarting stopped (too many crashes); why the last one was replaced. */
  get workerRestarts() { return state.workerRestarts; },
  get workerDead() { return state.workerDead; },
  get lastCrash() { return state.lastCrash; },
  /** The worker's wasm memory in bytes, from its last answer. */
  get wasmBytes() { return state.wasmBytes; },
  /** The road view's zoom, pixels per metre. */
  get zoom() { return view.ppm; },
  get playing() { return state.playing; },
  get speed() { return state.speed; },
  get lastScene() { return copy(state.last ? state.last.scene : null); },
  get lastOptions() { return copy(state.last ? state.last.options : null); },
  get lastPredictions() { return copy(state.last ? state.last.predictions : null); },
  get lastFrame() { return state.last ? state.last.frame : null; },
  get lastNotice() { return state.last ? state.last.notice : null; },
  /** The last time the page changed the ego itself (its track ended): { from, to, frame, text }. */
  get lastEgoSwitch() { return copy(state.egoSwitch); },
  /** The stretches of frames with nothing to predict: [{ from, to }]. */
  get emptyRuns() { return state.index ? copy(state.index.emptyRuns) : []; },
  get predictions() { return state.predictions; },
  get lastPredictMs() { return state.last && state.last.ms !== undefined ? state.last.ms : null; },
  get predictTimes() { return copy(state.times); },
  get busy() { return poolBusy(); },
  /** The worker pool's size. */
  get poolSize() { return state.pool.size; },
  /** While playing (and after): { frames, onTime, predicted, lagFrames, lagS, workers }: the share of the recent frames whose prediction was ready when the replay reached them, and of those shown at all. */
  get keepup() { return copy(state.keepup); },
  /** Frames whose prediction was shown while playing, in the order shown (the last 500). */
  shownFrames() { return shownFrames(); },
  /** The frames the replay reached since play last began (the last 200): { frame, ready (its prediction was), late }. */
  playedFrames() { return playedFrames(); },
  /** Playing, at the start: the replay waits (at most 1.5 s) for its first frames' predictions. */
  get buffering() { return state.buffering; },
  /** The worker (0: the primary) that made the shown prediction, and whether it was predicted ahead. */
  get lastWorker() { return state.last ? state.last.worker ?? null : null; },
  /** The plan's risk as the panel shows it (the library's planRisk): { key, pending, current, buttons: { token: { risk | refused } } }, or null. */
  get risk() { return copy(state.risk); },
  /** The one error banner: { title, message, op, count }, or null. */
  get banner() { return state.banner ? { title: state.banner.title, message: state.banner.message, op: state.banner.op, count: state.banner.count } : null; },
  /** True when no prediction is in flight and the last one answers the current settings. */
  get settled() {
    if (poolBusy() || !state.workerReady) return false;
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
    const car = shownCars().find((c) => c.id === id);
    if (!car) return null;
    const c = carCentre(view, car);
    if (c.x < 0 || c.y < 0 || c.x > view.w || c.y > view.h) return null;
    const r = el.road.getBoundingClientRect();
    return { x: r.left + c.x, y: r.top + c.y };
  },
  /** Viewport (client) bounding box of a vehicle as drawn: { left, top, right, bottom }, or null. */
  boxOf(id) {
    const car = shownCars().find((c) => c.id === id);
    if (!car) return null;
    const pts = corners(car.x, car.y, car.heading, car.len, car.wid).map(([x, y]) => [view.sx(y), view.sy(x)]);
    const r = el.road.getBoundingClientRect();
    const xs = pts.map((p) => p[0] + r.left), ys = pts.map((p) => p[1] + r.top);
    return { left: Math.min(...xs), top: Math.min(...ys), right: Math.max(...xs), bottom: Math.max(...ys) };
  },
  /** The focused vehicle's mode probability labels as last drawn (viewport px): { x, y, w, h, text }. */
  modeLabels() {
    const r = el.road.getBoundingClientRect();
    return pointer.drawn.modeLabels.map((b) => ({ ...b, x: b.x + r.left, y: b.y + r.top }));
  },
  /** Ids of the vehicles drawn on the canvas at this frame. */
  visibleIds() {
    return shownCars().filter((car) => {
      const c = carCentre(view, car);
      return c.x >= 0 && c.y >= 0 && c.x <= view.w && c.y <= view.h;
    }).map((c) => c.id);
  },
});

// Opened with ?test only: the tests' way to crash the inference worker ('throw', 'trap', 'hang').
if (new URLSearchParams(location.search).has('test')) window.mfrbpTest = Object.freeze({ crashWorker, shownPredictions, predictBurst });

// ---------------------------------------------------------------- start

async function main() {
  showHint();
  renderHint();
  buildLegend();
  wireControls();
  syncControls();
  renderTable();
  updatePanels();
  sizeCanvases();
  render();
  const h = parseHash();
  fetchCoverage().then((c) => { state.coverage = c; buildLegend(); });
  state.scenes = await fetchIndex();
  fillSceneMenu();
  if (!state.scenes.length) {
    el.empty.hidden = false;
    document.documentElement.dataset.state = 'empty';
  }
  await applyHash(h, true);
}

main().catch((e) => showError('The page failed to start', e.stack || e.message));
