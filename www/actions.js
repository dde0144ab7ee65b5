// The store's actions: changes to the settings and what follows each: the prediction it
// calls for is asked of the worker pool (predict.js), the views are told (emit: the
// controls, panels and road view render from the state) and the address follows. Also
// playback (play, pause, the speed). The event handlers that call these are in controls.js
// and the views; this module imports no view.

import { state, CONFIGS, SPEEDS, RANGE_MIN, RANGE_MAX, LEVEL_MIN, LEVEL_MAX, clamp, scheduleHash, emit } from './state.js';
import { requestPrediction, playbackBuffered } from './predict.js';
import { toast } from './messages.js';
import { captureBase } from './changes.js';
import { RECORDED, planText, planToken } from './plan.js';

/** After any change of scene, frame, ego or setting. */
export function onStateChanged() {
  keepEgo();
  requestPrediction();
  emit('state');
  scheduleHash();
}

export function setFrame(f) {
  if (!state.index) return;
  f = clamp(Math.round(f), 0, state.index.frames - 1);
  if (f === state.frame) return;
  state.frame = f;
  onStateChanged();
}

export function setEgo(id) {
  if (state.ego === id) return;
  state.ego = id;
  state.follow = true;
  replanFor(id, `Ego ${id}`);
  onStateChanged();
}

/**
 * A new ego: a dragged plan (offsets drawn for the old ego) goes back to the recorded
 * future; a maneuver is re-anchored on the new ego's state. Either way the page says so
 * where the plan is used. Returns the words, or ''.
 */
function replanFor(id, who) {
  const plan = state.plan;
  if (plan.kind === 'recorded') return '';
  state.refusal = null;
  let text;
  if (plan.kind === 'drag') {
    state.plan = RECORDED;
    text = `${who} follows its recorded future: the dragged plan was drawn for the previous ego.`;
  } else {
    text = `${who}'s plan: ${planText(plan)}, from its own position and speed.`;
  }
  if (state.configuration === 'planning') toast(text);
  return text;
}

/**
 * The ego stays a vehicle that can be predicted: when its recorded track ends (or, scrubbing
 * back, has not begun or is younger than 3 s), the page picks a vehicle near where it was
 * and says so. Nothing changes at a frame with no vehicle to pick.
 */
function keepEgo() {
  const ix = state.index;
  if (!ix) return;
  const { id: next, lost } = state.ego === null ? { id: ix.pickEgo(state.frame, null, state.rangeM), lost: {} } : ix.egoAt(state.ego, state.frame, state.rangeM);
  if (!lost || next === null) return;
  const from = state.ego;
  state.ego = next;
  state.follow = true;
  if (from === null) return;
  const replan = replanFor(next, `Ego ${next}`);
  const text = `${lost.why[0].toUpperCase()}${lost.why.slice(1)}; ego is now ${next}.${replan && state.configuration === 'planning' ? ` ${replan}` : ''}`;
  state.egoSwitch = { from, to: next, frame: state.frame, text };
  toast(text);
}

export function setConfiguration(c) {
  if (!CONFIGS.includes(c) || c === state.configuration) return;
  state.configuration = c;
  onStateChanged();
}

export function setRange(r) {
  r = Number(r);
  if (!Number.isFinite(r)) return;
  r = clamp(Math.round(r), RANGE_MIN, RANGE_MAX);
  if (r === state.rangeM) { emit('controls'); return; }
  state.rangeM = r;
  onStateChanged();
}

export function setMaxLevel(k) {
  k = clamp(Math.round(Number(k)), LEVEL_MIN, LEVEL_MAX);
  if (!Number.isFinite(k) || k === state.maxLevel) return;
  captureBase();
  state.maxLevel = k;
  onStateChanged();
}

/** A new plan for the planning ego (plan.js); the caller captures the base of the change. */
export function setPlan(plan) {
  if (planToken(plan) === planToken(state.plan)) return;
  state.plan = plan;
  state.refusal = null;
  onStateChanged();
}

// ---------------------------------------------------------------- playback

let rafId = 0, lastTs = null, due = 0; // due: replay seconds not yet shown
let bufferFrom = null; // when the replay began waiting for its first frames (rAF time)
const BUFFER_MS = 1500; // it waits at most this long

export function play() {
  if (!state.index || state.playing) return;
  if (state.frame >= state.index.frames - 1) state.frame = 0;
  state.playing = true;
  // The replay starts once the frames it reaches within a round trip are predicted.
  state.buffering = true;
  bufferFrom = null;
  lastTs = null;
  due = 0;
  rafId = requestAnimationFrame(tick);
  onStateChanged();
}

export function pause() {
  if (!state.playing) return;
  state.playing = false;
  state.buffering = false;
  cancelAnimationFrame(rafId);
  onStateChanged();
}

export function togglePlay() {
  if (state.playing) pause(); else play();
}

function tick(ts) {
  if (!state.playing || !state.index) return;
  if (state.buffering) {
    if (bufferFrom === null) bufferFrom = ts;
    if (!playbackBuffered() && ts - bufferFrom < BUFFER_MS) { rafId = requestAnimationFrame(tick); return; }
    state.buffering = false;
    lastTs = ts;
  }
  if (lastTs !== null) due += ((ts - lastTs) / 1000) * state.speed;
  lastTs = ts;
  const n = Math.floor(due / state.index.frameS);
  if (n > 0) {
    due -= n * state.index.frameS;
    // Stretches with nothing to predict are skipped (stepping still lands on them).
    const f = state.index.nextBusy(Math.min(state.frame + n, state.index.frames - 1));
    setFrame(f);
    if (f >= state.index.frames - 1) { pause(); return; }
  }
  rafId = requestAnimationFrame(tick);
}

/** One step faster (+1) or slower (-1) through SPEEDS. */
export function changeSpeed(dir) {
  const k = clamp(SPEEDS.indexOf(state.speed) + dir, 0, SPEEDS.length - 1);
  state.speed = SPEEDS[k];
  emit('controls');
}
