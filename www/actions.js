// Changes to the settings and what follows each: the controls show the new state, the
// prediction it calls for is requested, the panels, the road view and the address follow.
// Also playback (play, pause, the speed). The event handlers that call these are in controls.js.

import { el } from './dom.js';
import { state, CONFIGS, SPEEDS, RANGE_MIN, RANGE_MAX, LEVEL_MIN, LEVEL_MAX, clamp, ranged, scheduleHash } from './state.js';
import { requestPrediction } from './predict.js';
import { updatePanels, updateNotice, toast } from './panels.js';
import { render } from './road.js';
import { captureBase } from './changes.js';
import { syncPlanEditor } from './plan-editor.js';
import { planToken } from './plan.js';

/** After any change of scene, frame, ego or setting. */
export function onStateChanged() {
  keepEgo();
  syncControls();
  requestPrediction();
  updatePanels();
  updateNotice();
  render();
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
  onStateChanged();
}

/**
 * The ego stays a vehicle that can be predicted: when its recorded track ends (or, scrubbing
 * back, has not begun or is younger than 3 s), the page picks a vehicle near where it was
 * and says so. Nothing changes at a frame with no vehicle to pick.
 */
function keepEgo() {
  const ix = state.index;
  if (!ix) return;
  const lost = state.ego === null ? { why: null, at: null } : ix.egoLost(state.ego, state.frame);
  if (!lost) return;
  const next = ix.pickEgo(state.frame, lost.at, state.rangeM);
  if (next === null) return;
  const from = state.ego;
  state.ego = next;
  state.follow = true;
  if (from === null) return;
  const text = `${lost.why[0].toUpperCase()}${lost.why.slice(1)}; ego is now ${next}.`;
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
  if (r === state.rangeM) { syncControls(); return; }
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

/** The controls show the state: configuration, level, range, playback, time. */
export function syncControls() {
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
      : `As L${k}-MFRBP, and the ego's plan (below: its recorded future, a maneuver, or dragged on the road) is its level-0 prediction: the others are conditioned on it.`;
  syncPlanEditor();
  el.speed.value = String(state.speed);
  el.play.dataset.playing = String(state.playing);
  el.play.setAttribute('aria-label', state.playing ? 'Pause' : 'Play');
  el.follow.setAttribute('aria-pressed', String(state.follow));
  const ix = state.index;
  if (ix) {
    el.timeline.value = String(state.frame);
    const t = state.frame * ix.frameS, total = (ix.frames - 1) * ix.frameS;
    el.time.innerHTML = `t = <b>${t.toFixed(1)} s</b> / ${total.toFixed(1)} s <span class="sub">· frame ${state.frame} (NGSIM ${ix.replay.firstFrame + state.frame})</span>`;
  }
  for (const c of [el.play, el.stepBack, el.stepForward, el.timeline, el.speed]) c.disabled = !ix;
}

// ---------------------------------------------------------------- playback

let rafId = 0, lastTs = null, due = 0; // due: replay seconds not yet shown

export function play() {
  if (!state.index || state.playing) return;
  if (state.frame >= state.index.frames - 1) state.frame = 0;
  state.playing = true;
  lastTs = null;
  due = 0;
  rafId = requestAnimationFrame(tick);
  onStateChanged();
}

export function pause() {
  if (!state.playing) return;
  state.playing = false;
  cancelAnimationFrame(rafId);
  onStateChanged();
}

export function togglePlay() {
  if (state.playing) pause(); else play();
}

function tick(ts) {
  if (!state.playing || !state.index) return;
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
  syncControls();
}
