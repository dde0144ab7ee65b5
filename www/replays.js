// Which replay is open: the scene menu (the exported scenes of scenes/index.json, then the
// NGSIM files opened or dropped in the page, read by the worker), loading one, and applying
// the settings of a link (the address's hash, state.js).

import { ReplayIndex } from './scene.js';
import { el } from './dom.js';
import { state, CONFIGS, RANGE_MIN, RANGE_MAX, LEVEL_MIN, LEVEL_MAX, clamp, emit } from './state.js';
import { showError, clearBanner, clearToast, setEngine, engineIdle, toast } from './messages.js';
import { parse } from './predict.js';
import { resetView } from './road.js';
import { markTimeline } from './timeline.js';
import { onStateChanged, pause } from './actions.js';
import { RECORDED } from './plan.js';

/**
 * A scene's name as a person reads it: where ("US-101"), when (the recording's period,
 * "7:50–8:05", from NGSIM's file name), "simulated" where it is, and how many vehicles
 * are on the road on average; the file's own name stays in the option's title.
 */
export function sceneLabel(name, location, meanVehicles, simulated) {
  const where = String(location || '').toUpperCase() || 'NGSIM';
  const t = /(?:^|\D)(\d{2})(\d{2})-(\d{2})(\d{2})(?:\D|$)/.exec(name || '');
  const when = t ? `${Number(t[1])}:${t[2]}–${Number(t[3])}:${t[4]}` : null;
  const variant = /commonroad/i.test(name) ? 'CommonRoad' : /pairs/i.test(name) ? 'pairs' : null;
  const parts = [where, simulated ? 'simulated' : when, `${Math.round(meanVehicles)} vehicles`];
  if (variant && !simulated) parts.push(variant);
  return parts.filter(Boolean).join(' · ');
}

function optionLabel(e) {
  return sceneLabel(e.name, e.location, e.meanVehicles, e.simulated);
}

export function fillSceneMenu() {
  const sel = el.scene;
  sel.innerHTML = '';
  if (state.scenes.length) {
    const g = document.createElement('optgroup');
    g.label = 'Exported scenes';
    for (const e of state.scenes) {
      const o = new Option(optionLabel(e), `scene:${e.path}`);
      o.title = `${e.name}: ${e.frames} frames, ${e.vehicles} vehicles in all`;
      g.append(o);
    }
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

/** The exported scenes (scenes/index.json), [] when there are none. */
export async function fetchIndex() {
  let res;
  try {
    res = await fetch('scenes/index.json', { cache: 'no-cache' });
  } catch (e) {
    showError('Could not fetch scenes/index.json', e.message, null, 'load');
    return [];
  }
  if (res.status === 404) return [];
  if (!res.ok) {
    showError('Could not fetch scenes/index.json', `HTTP ${res.status} ${res.statusText}`, null, 'load');
    return [];
  }
  try {
    const list = await res.json();
    if (!Array.isArray(list)) throw new Error('expected an array of scenes');
    return list;
  } catch (e) {
    showError('scenes/index.json is not valid', e.message, null, 'load');
    return [];
  }
}

/** The ellipses' measured coverage (coverage.json, made from the model card's evaluation by tests/browser/coverage.mjs), or null. */
export async function fetchCoverage() {
  try {
    const res = await fetch('coverage.json');
    return res.ok ? await res.json() : null;
  } catch {
    return null;
  }
}

/** Loads scene `key`; `restore` (from the URL) sets frame, ego etc., else the scene's defaults. */
export async function loadScene(key, restore = null) {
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
      showError(`Could not load scenes/${path}`, e.message, null, 'load');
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
    showError('Could not use the replay', e.message, null, 'load');
    engineIdle();
    return false;
  }
  state.index = index;
  state.sceneKey = key;
  // A new scene or file starts from the recorded plan (a link brings its own, applyHash).
  if (!restore || !restore.keepPlan) {
    state.plan = RECORDED;
    state.refusal = null;
  }
  state.base = null;
  clearBanner('load', 'file', 'link', 'predict');
  clearToast();
  el.empty.hidden = true;
  delete document.documentElement.dataset.state;
  state.acc = null;
  state.last = null;
  state.requestedKey = null;
  el.scene.value = key;
  el.timeline.max = String(index.frames - 1);
  markTimeline(index);
  const f = restore && Number.isInteger(restore.frame) ? clamp(restore.frame, 0, index.frames - 1) : index.defaultFrame();
  state.frame = f;
  state.ego = restore && restore.ego !== undefined ? restore.ego : index.pickEgo(f);
  state.follow = true;
  resetView();
  engineIdle();
  onStateChanged();
  return true;
}

/** The largest file the library's readNgsim reads (MAX_NGSIM_BYTES, src/api/limits.rs); MB here are its 2^20 bytes. */
export const MAX_NGSIM_BYTES = 512 << 20;

/** Why a file is not read: its size, the limit, and what to do instead. */
export function tooLarge(file) {
  const mb = (n) => (n / (1 << 20)).toFixed(1);
  return `the file is ${mb(file.size)} MB; the page reads NGSIM files of at most ${MAX_NGSIM_BYTES >> 20} MB. `
    + 'Cut it into smaller files (e.g. by Frame_ID), or export its busiest stretches natively with '
    + '`mfrbp export-scenes --data DIR --out www/scenes` (DIR: the folder holding the file) and open them from the scene menu.';
}

/** Reads an NGSIM file (opened or dropped) in the worker and opens its first recording. */
export function openFile(file) {
  if (!file) return;
  if (!/\.(csv|txt|gz)$/i.test(file.name)) {
    showError('Not an NGSIM file', `${file.name}: expected the NGSIM CSV export (.csv) or a trajectories .txt file, plain or gzip (.gz)`, null, 'file');
    return;
  }
  // Before reading it: a file the library would refuse is never allocated (a 1 GB drop costs nothing).
  if (file.size > MAX_NGSIM_BYTES) {
    showError(`${file.name} is too large`, tooLarge(file), null, 'file');
    return;
  }
  if (!state.workerReady) {
    showError('Not ready', state.workerDead ? 'the inference worker stopped after crashing: reload the page' : 'the model is still loading; open the file again in a moment', null, 'file');
    return;
  }
  setEngine('busy', `Reading ${file.name} (${(file.size / 1e6).toFixed(1)} MB)…`);
  file.arrayBuffer().then((bytes) => {
    parse(file.name, bytes, (msg) => onParsed(file.name, msg));
  }, (e) => {
    showError(`Could not read ${file.name}`, e.message, null, 'file');
    engineIdle();
  });
}

function onParsed(name, msg) {
  engineIdle();
  if (msg.type === 'error') {
    showError(`Could not read ${name}`, msg.message, null, 'file');
    return;
  }
  if (!msg.replays.length) {
    showError(`Could not read ${name}`, 'no recordings in the file', null, 'file');
    return;
  }
  const keys = msg.replays.map((replay) => {
    const key = `file:${state.files.length}`;
    const mean = replay.vehicles.reduce((n, v) => n + v.x.length, 0) / Math.max(1, replay.frames);
    state.files.push({ key, label: `${sceneLabel(replay.name, replay.location, mean, replay.simulated)} · ${replay.name}`, replay });
    return key;
  });
  fillSceneMenu();
  loadScene(keys[0]); // a file's replay opens at once (no fetch): the notice below is about it
  toast(`${name}: ${msg.replays.length} recording${msg.replays.length > 1 ? 's' : ''} read in ${Math.round(msg.ms)} ms`);
}

/** Applies a link's settings (parseHash); loads its scene when it names another. */
export async function applyHash(h, initial = false) {
  if (h.config && CONFIGS.includes(h.config)) state.configuration = h.config;
  if (h.range !== undefined) state.rangeM = clamp(Math.round(h.range), RANGE_MIN, RANGE_MAX);
  if (h.level !== undefined) state.maxLevel = clamp(Math.round(h.level), LEVEL_MIN, LEVEL_MAX);
  if (h.plan instanceof Error) showError('The link\'s plan is not valid', `${h.plan.message}; the ego follows its recorded future`, null, 'link');
  state.plan = h.plan && !(h.plan instanceof Error) ? h.plan : RECORDED;
  state.refusal = null;
  let key = null, fileGone = null;
  if (h.scene && state.scenes.some((e) => e.path === h.scene)) key = `scene:${h.scene}`;
  else if (h.scene && h.scene.startsWith('file:')) {
    const f = state.files.find((x) => `file:${x.replay.name}` === h.scene);
    if (f) key = f.key;
    else if (initial) fileGone = `The link's scene was a file opened in the page (${h.scene.slice(5)}): open it again to replay it.`;
  } else if (h.scene && initial) {
    showError('Scene not found', `the link names scene "${h.scene}", which scenes/index.json does not list; showing the first scene`, null, 'link');
  }
  if (!key && initial && state.scenes.length) key = `scene:${state.scenes[0].path}`;
  const restore = { frame: h.frame, ego: h.ego, keepPlan: true };
  if (key && key !== state.sceneKey) {
    await loadScene(key, restore);
  } else if (state.index) {
    if (h.frame !== undefined) state.frame = clamp(h.frame, 0, state.index.frames - 1);
    if (h.ego !== undefined) state.ego = h.ego;
    onStateChanged();
  } else {
    emit('controls');
  }
  if (fileGone) toast(fileGone); // after the scene shown instead has loaded (a new scene clears the notice)
}
