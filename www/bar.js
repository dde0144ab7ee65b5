// The controls' view: the configuration, level, range, playback and time controls show the
// state (rendered on every change of it, app.js). No state is changed here.

import { el } from './dom.js';
import { state, ranged } from './state.js';
import { COLORS } from './paint.js';
import { colorOf, dashOf } from './levels.js';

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
  syncLevelToggles();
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


/** The keep-up indicator under the timeline: while playing (and after, the last play's
 * figures), the share of frames whose prediction was ready when the replay reached them,
 * the ones shown late, the lag of the shown prediction and the pool's size. */
export function renderKeepup() {
  const k = state.keepup;
  el.keepup.hidden = !k || !k.frames || k.sceneKey !== state.sceneKey;
  if (el.keepup.hidden) return;
  const pct = (v) => `${Math.floor(v * 100)} %`;
  const all = k.onTime >= 0.995;
  el.keepup.dataset.state = all ? 'ok' : 'skipping';
  // Unrounded: the text floors these, and a rounded copy could read one percent above it.
  el.keepup.dataset.onTime = String(k.onTime);
  el.keepup.dataset.predicted = String(k.predicted);
  el.keepup.dataset.lagS = k.lagS.toFixed(1);
  const late = k.predicted > k.onTime + 0.005 ? `, ${pct(k.predicted - k.onTime)} shown late` : '';
  const head = state.playing ? '' : 'Last play: ';
  el.keepup.textContent = all
    ? `${head}every frame predicted in time (the last ${k.frames}) · ${k.workers} workers`
    : `${head}skipping frames: ${pct(k.onTime)} predicted in time${late} · lag ${k.lagS.toFixed(1)} s · ${k.workers} workers`;
}

/** One toggle per level below the top (the levels the Levels option draws), in its colour and dash. */
function syncLevelToggles() {
  const k = state.maxLevel;
  const want = Array.from({ length: k }, (_, l) => l).join(',');
  el.levelToggles.hidden = state.opts.levels === 'off';
  if (el.levelToggles.dataset.levels !== want) {
    el.levelToggles.dataset.levels = want;
    el.levelToggles.innerHTML = Array.from({ length: k }, (_, l) => {
      const color = l === 0 ? COLORS.CSP : colorOf({ policy: 'FC-CSP', level: l });
      return `<label class="level-toggle" title="Draw level ${l}'s path and its 5 s point"><input type="checkbox" data-level="${l}" checked><svg viewBox="0 0 20 10" aria-hidden="true"><line x1="1" y1="5" x2="19" y2="5" stroke="${color}" stroke-width="2.6" stroke-dasharray="${dashOf(l).join(' ')}"/></svg>L${l}</label>`;
    }).join('') + `<span class="sub">L${k}: top</span>`;
  }
  for (const c of el.levelToggles.querySelectorAll('input[data-level]')) c.checked = !state.opts.hiddenLevels.includes(Number(c.dataset.level));
}
