// What the page tells the user outside the cards, as state changes (store actions): the one
// error banner (a new one replaces the last, the same message again counts up; it can be
// dismissed, and a success of the operation it reported clears it), the short notice over
// the road (the toast) and the header's engine status. The views render them (panels.js).

import { state, emit } from './state.js';

/**
 * Shows an error banner in place of the last one. `op` names the operation that failed
 * ('load': a scene, 'file', 'link', 'predict', 'weights', 'worker', 'page'), so that its
 * success clears it (clearBanner); `action` ({ label, run }) adds a button doing what the
 * message asks.
 */
export function showError(title, message, action = null, op = 'page') {
  console.warn(`${title}: ${message}`);
  state.lastError = { title, message };
  const b = state.banner;
  state.banner = b && b.message === message && b.title === title ? { ...b, count: b.count + 1 } : { title, message, action, op, count: 1 };
  emit('banner');
}

/** Clears the banner when it reported one of `ops` (their operation just succeeded). */
export function clearBanner(...ops) {
  if (!state.banner || (ops.length && !ops.includes(state.banner.op))) return;
  state.banner = null;
  emit('banner');
}

/** The banner's × button. */
export function dismissBanner() {
  clearBanner();
}

let toastTimer = 0;

/** A short message over the road for a few seconds. */
export function toast(text) {
  state.toast = text;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { state.toast = null; emit('notice'); }, 3500);
  emit('notice');
}

/** Clears the notice over the road (a new scene: what it said was about the last one). */
export function clearToast() {
  if (!state.toast) return;
  clearTimeout(toastTimer);
  state.toast = null;
  emit('notice');
}

/** The header's engine status ('busy', 'ready', 'error'). */
export function setEngine(kind, text) {
  state.engine = { kind, text };
  emit('engine');
}

export function engineIdle() {
  if (!state.workerReady) return;
  const ms = state.load ? ` · loaded in ${Math.round(state.load.compileMs + state.load.modelMs)} ms` : '';
  setEngine('ready', `Model ready${ms}`);
}

const HINT_KEY = 'mfrbp.hint.dismissed';

/** The first-visit line over the road, until dismissed (or a vehicle is clicked): remembered in the browser. */
export function showHint() {
  let seen = false;
  try { seen = localStorage.getItem(HINT_KEY) === '1'; } catch { /* storage off: shown every visit */ }
  state.hint = seen ? null : 'Click a vehicle to make it the ego; edit its plan under Planning-aware.';
  emit('hint');
}

export function dismissHint() {
  if (!state.hint) return;
  state.hint = null;
  try { localStorage.setItem(HINT_KEY, '1'); } catch { /* not remembered */ }
  emit('hint');
}
