// What the page says in words and numbers: the error banners and the engine status, the
// notice over the road, the focused vehicle's card and tooltip, the RMSE card, the
// prediction card (times, exports), the table of predicted agents and the legend. Each
// renders from the state; none changes it (the banner's buttons call messages.js).

import { el, esc, fmt } from './dom.js';
import { state, shownPrediction } from './state.js';
import { dismissBanner, dismissHint } from './messages.js';
import { shownCars, refreshCars } from './cars.js';
import { COLORS } from './paint.js';
import { speedOf, GRID_REACH_M, GRID_HALF_WIDTH_M } from './scene.js';
import { exportName } from './exports.js';
import { LAT_NAMES, policyBadge, highlightRows } from './table.js';
import { levelLegend, colorOf } from './levels.js';
import { planText } from './plan.js';
import { renderChangeLine } from './changes.js';
import { reactionText, overlapsText, overlapPairs, OVERLAP_COLOR } from './reactions.js';

export { renderTable, highlightRows } from './table.js';

const LON_NAMES = ['normal', 'braking'];

/** What the library's role of an agent means (AgentPrediction.role). */
const ROLE_TEXT = {
  full: 'full: the level-k assignment',
  periphery: "periphery: its neighbour grid reaches beyond the ego's sensor range, so CV (above level 0 answering the vehicles ahead, with the reactive step)",
  plan: "plan: the planning ego, whose plan is its prediction",
};

// ---------------------------------------------------------------- errors and status

/** The error banner (messages.js: one at a time), with its dismiss button and its action. */
export function renderBanner() {
  const b = state.banner;
  el.errors.replaceChildren();
  if (!b) return;
  const node = document.createElement('div');
  node.className = 'error';
  node.dataset.message = b.message;
  node.dataset.op = b.op;
  node.innerHTML = '<strong></strong><span class="msg"></span><span class="count"></span><button type="button" aria-label="Dismiss">×</button>';
  node.querySelector('strong').textContent = b.title;
  node.querySelector('.msg').textContent = b.message;
  if (b.count > 1) node.querySelector('.count').textContent = `×${b.count}`;
  node.querySelector('button').addEventListener('click', dismissBanner);
  if (b.action) {
    const btn = document.createElement('button');
    btn.type = 'button';
    btn.className = 'action';
    btn.textContent = b.action.label;
    btn.addEventListener('click', b.action.run);
    node.querySelector('.count').after(btn);
  }
  el.errors.append(node);
}

/** The first-visit line (messages.js), with its dismiss button. */
export function renderHint() {
  el.hint.hidden = !state.hint;
  if (!state.hint) return;
  el.hint.innerHTML = `<span>${esc(state.hint)}</span><button type="button" aria-label="Dismiss the hint">×</button>`;
  el.hint.querySelector('button').addEventListener('click', dismissHint);
}

export function renderEngine() {
  el.engine.dataset.state = state.engine.kind;
  el.engineText.textContent = state.engine.text;
  el.engine.title = state.engine.text; // the box keeps one width: a long text is cut short there
}

export function updateNotice() {
  const last = shownPrediction();
  const text = state.toast || (last && last.notice && last.frame === state.frame ? last.notice : null);
  el.notice.hidden = !text;
  if (text) el.notice.textContent = text;
}

// ---------------------------------------------------------------- the focused vehicle

/** Why a vehicle (cars.js) has no prediction, or ''. */
function statusText(car) {
  if (!car.predictable) return `No prediction: ${(car.i * state.index.frameS).toFixed(1)} s of history (3 s needed).`;
  if (car.status === 'out') return 'Out of the ego\'s sensor range: MFRBP does not predict it.';
  if (car.status === 'pending') return 'Awaiting a prediction for this frame.';
  return '';
}

export function renderFocus() {
  const ix = state.index;
  const id = state.hover ?? state.ego;
  const car = shownCars().find((c) => c.id === id);
  el.focusTitle.textContent = state.hover !== null && state.hover !== state.ego ? 'Hovered vehicle' : 'Ego vehicle';
  if (!ix || id === null || !car) {
    el.focusBody.innerHTML = `<p class="muted">${id !== null && ix ? `Vehicle ${id} is not on the road at this frame.` : 'Hover a vehicle to inspect it; click one to make it the ego.'}</p>`;
    return;
  }
  const speed = speedOf(car.v, car.i, ix.frameS);
  const head = [`<span class="id">Vehicle ${car.id}</span>`];
  if (car.id === state.ego) head.push('<span class="badge ego">ego</span>');
  if (car.pred) head.push(policyBadge(car.pred));
  const size = `${fmt(car.v.length || 0, 1)} × ${fmt(car.v.width || 0, 1)} m${car.v.length > 0 ? '' : ' (unknown; drawn 4.5 × 1.8)'}`;
  const role = car.role ? `<dt>Role</dt><dd data-role="${esc(car.role)}">${esc(ROLE_TEXT[car.role] || car.role)}</dd>` : '';
  // How far each level's 5 s point moved from the level below (the library's shiftM).
  const lv = car.pred && car.pred.levels && car.pred.levels.length > 1 ? car.pred.levels.filter((l) => l.level > 0) : null;
  const shifts = lv ? `<dt title="How far each level's 5 s point moved from the level below">Level shift</dt><dd data-shifts>${lv.map((l) => `L${l.level} ${fmt(l.shiftM, 2)} m`).join(' · ')}${shiftChart(lv)}</dd>` : '';
  // The reactive step: whom it answered (per level where the library gives each level) and the predicted overlaps.
  const answered = car.pred ? (lv || [car.pred]).filter((l) => l.reaction) : [];
  const answers = answered.length ? `<dt title="The reactive step: the vehicle ahead this prediction answered (car following), from when, how hard it brakes, how far back its 5 s point is from the learned one">Answers</dt><dd data-answers>${answered.map((l) => `${lv ? `L${l.level} ` : ''}${esc(reactionText(l.reaction, state.ego))}`).join('<br>')}</dd>` : '';
  const ov = car.pred ? overlapsText(car.pred, state.ego, 'with') : '';
  const overlaps = ov ? `<dt title="Predicted mean footprints (length × width) that meet this one's, and when first">Overlap</dt><dd class="overlap" data-overlaps>${esc(ov)}</dd>` : '';
  let html = `<div class="focus-head">${head.join('')}</div>
    <dl class="facts"><dt>Lane</dt><dd>${car.lane ?? '–'}</dd>
    <dt>Speed</dt><dd>${fmt(speed, 1)} m/s (${fmt(speed * 3.6, 0)} km/h)</dd>
    <dt>Size</dt><dd>${size}</dd>
    <dt>Position</dt><dd>x ${fmt(car.x, 1)} m, y ${fmt(car.y, 1)} m</dd>${role}${shifts}${answers}${overlaps}</dl>`;
  const p = car.pred;
  if (!p) {
    html += `<p class="note">${esc(statusText(car))}</p>`;
  } else if (p.latProbs && p.lonProbs) {
    const bar = (name, v) => `<span>${name}</span><div class="bar"><span style="width:${(v * 100).toFixed(1)}%"></span></div><span class="v">${(v * 100).toFixed(0)}%</span>`;
    html += `<div class="bars" aria-label="Maneuver probabilities"><span class="group">Lateral maneuver</span>${p.latProbs.map((v, k) => bar(LAT_NAMES[k], v)).join('')}
      <span class="group">Longitudinal maneuver</span>${p.lonProbs.map((v, k) => bar(LON_NAMES[k], v)).join('')}</div>`;
    if (p.modes) {
      const cell = (lat, lon) => {
        const md = p.modes.find((x) => x.lat === lat && x.lon === lon);
        return `<td>${md ? (md.probability * 100).toFixed(1) + '%' : '–'}</td>`;
      };
      html += `<table class="modes"><tr><th>mode</th><th>normal</th><th>braking</th></tr>${[0, 1, 2].map((lat) => `<tr><td>${LAT_NAMES[lat]}</td>${cell(lat, 0)}${cell(lat, 1)}</tr>`).join('')}</table>`;
    }
  } else {
    html += `<p class="note">${p.policy === 'plan' ? `The ego's plan (${esc(planText(state.plan))}) is its prediction: no maneuver model.` : 'Constant velocity has no maneuver model: the last second\'s speed along the road, held in the lane it is in, with one Gaussian.' + (p.level > 0 ? ` Above level 0 (here to ${p.level}) the reactive step makes it answer the vehicles ahead.` : '')}</p>`;
  }

  const errs = state.last && state.last.errors ? state.last.errors.perAgent.get(car.id) : null;
  if (errs && p && p.policy !== 'plan') {
    html += `<p class="note">Displacement error at 1–5 s: ${errs.map((e) => fmt(e, 2)).join(' · ')} m</p>`;
  }
  el.focusBody.innerHTML = html;
}

/**
 * Each level's shift at 5 s (the library's shiftM) as bars, magnified to the largest (at
 * least 10 cm full scale), so that a shift of 0.1 m, a hair on the road, reads here.
 */
function shiftChart(levels) {
  const max = Math.max(0.1, ...levels.map((l) => l.shiftM || 0));
  const rowH = 14, w = 150;
  const rows = levels.map((l, k) => {
    const v = l.shiftM || 0;
    const bw = Math.max(v > 0 ? 1.5 : 0, (v / max) * w);
    const c = colorOf(l);
    const text = v < 1 ? `${fmt(v * 100, 0)} cm` : `${fmt(v, 2)} m`;
    return `<text x="0" y="${k * rowH + 10}">L${l.level}</text><rect x="22" y="${k * rowH + 2}" width="${bw.toFixed(1)}" height="9" fill="${c}" stroke="rgba(15,18,22,.7)" stroke-width=".8"/><text x="${(26 + bw).toFixed(1)}" y="${k * rowH + 10}">${text}</text>`;
  }).join('');
  return `<svg class="shift-chart" data-max="${max}" viewBox="0 0 ${w + 80} ${levels.length * rowH + 4}" width="${w + 80}" height="${levels.length * rowH + 4}" role="img" aria-label="Shift of each level's 5 s point from the level below, full scale ${fmt(max, 2)} m">${rows}</svg>`;
}

/** The tooltip's HTML for a vehicle (cars.js) under the pointer. */
export function tooltipHtml(car) {
  const speed = speedOf(car.v, car.i, state.index.frameS);
  let line2;
  if (car.pred) {
    const p = car.pred;
    line2 = `L${p.level} ${p.policy}`;
    if (car.role) line2 += ` · ${car.role}`;
    if (p.latProbs) {
      const k = p.latProbs.indexOf(Math.max(...p.latProbs));
      line2 += ` · ${LAT_NAMES[k]} ${(p.latProbs[k] * 100).toFixed(0)}% · braking ${(p.lonProbs[1] * 100).toFixed(0)}%`;
    }
  } else {
    line2 = statusText(car);
  }
  const more = [];
  if (car.pred && car.pred.reaction) more.push(`<br><span class="answer">${esc(reactionText(car.pred.reaction, state.ego))}</span>`);
  if (car.pred && car.pred.overlaps && car.pred.overlaps.length) more.push(`<br><span class="overlap">${esc(overlapsText(car.pred, state.ego))}</span>`);
  return `<b>Vehicle ${car.id}</b>${car.id === state.ego ? ' (ego)' : ''} <span class="sub">· lane ${car.lane ?? '–'} · ${speed.toFixed(1)} m/s</span><br>${esc(line2)}${more.join('')}${car.predictable && car.id !== state.ego ? '<br><span class="sub">click: make it the ego</span>' : ''}`;
}

// ---------------------------------------------------------------- accuracy and performance

function renderAccuracy() {
  const last = shownPrediction();
  const e = last && last.errors;
  const a = state.acc;
  if (!e) {
    el.accuracy.innerHTML = `<p class="muted">${last && last.notice ? esc(last.notice) : state.index ? 'Waiting for a prediction.' : 'No scene open.'}</p>`;
    return;
  }
  const run = a ? a.sq.map((s, h) => (a.n[h] ? Math.sqrt(s / a.n[h]) : null)) : [null, null, null, null, null];
  const max = Math.max(1, ...e.rmse.filter((v) => v !== null), ...run.filter((v) => v !== null)) * 1.08;
  const rows = e.rmse.map((v, h) => {
    const w = v === null ? 0 : (v / max) * 100;
    const mark = run[h] === null ? '' : `<i style="left:calc(${((run[h] / max) * 100).toFixed(1)}% - 1px)" title="mean over frames: ${fmt(run[h])} m"></i>`;
    return `<span class="h">${h + 1} s</span><div class="bar"><span style="width:${w.toFixed(1)}%"></span>${mark}</div><span class="v">${v === null ? '–' : fmt(v) + ' m'}</span><span class="n">n=${e.counts[h]}</span>`;
  }).join('');
  const frames = a ? a.frames.size : 0;
  el.accuracy.innerHTML = `<div class="rmse-head"><span></span><span>RMSE at frame ${last.frame} (t = ${(last.frame * state.index.frameS).toFixed(1)} s)</span><span>RMSE</span><span>agents</span></div>
    <div class="rmse">${rows}</div>
    <p class="note">Root mean square of the predicted mean's displacement over the agents whose recorded future reaches that horizon${state.configuration === 'planning' ? " (the ego's plan left out)" : ''}.
    <span class="mark"></span> mean over ${frames} predicted frame${frames === 1 ? '' : 's'} since the last change: ${run.map((v) => fmt(v)).join(' · ')} m.</p>`;
}

function median(xs) {
  if (!xs.length) return null;
  const s = [...xs].sort((a, b) => a - b);
  const k = s.length >> 1;
  return s.length % 2 ? s[k] : (s[k - 1] + s[k]) / 2;
}

export function updatePerf() {
  const last = shownPrediction();
  const ix = state.index;
  const rows = [];
  if (ix) {
    const src = ix.source;
    rows.push(['Scene', `${esc(ix.name)}${ix.replay.simulated ? ' <span class="badge plain">simulated</span>' : ''}${src.kind === 'file' ? ' <span class="badge plain">opened file</span>' : ''}`]);
    // One frame's figures: the shown prediction's (while playing it lags the replay a little).
    const f = last ? last.frame : state.frame;
    rows.push(['Frame', `${f} (t = ${(f * ix.frameS).toFixed(1)} s)`]);
    rows.push(['On the road', `${ix.present(f).length} vehicles, ${ix.predictable[f]} with 3 s of history`]);
  }
  if (last && !last.notice) {
    const counts = {};
    for (const p of last.predictions) counts[`L${p.level} ${p.policy}`] = (counts[`L${p.level} ${p.policy}`] || 0) + 1;
    const summary = Object.entries(counts).sort().map(([k, n]) => `${n} ${k}`).join(', ');
    rows.push(['Predicted', `${last.predictions.length} agents${summary ? ` (${summary})` : ''}`]);
    // Plan updates and whole predictions apart: an update recomputes only what the plan reaches.
    const times = state.times[last.options.configuration].filter((t) => t.scene === state.sceneKey && (t.op === 'update') === (last.op === 'update')).slice(-20).map((t) => t.ms);
    const ms = last.ms < 10 ? fmt(last.ms, 1) : fmt(last.ms, 0);
    rows.push(['Time', `<strong>${ms} ms</strong> in the worker${last.op === 'update' ? ' (a plan update)' : ''}`]);
    // The reactive step: how many answered a vehicle ahead, and every predicted overlap.
    const answering = last.predictions.filter((p) => p.reaction).length;
    rows.push(['Answers', answering ? `${answering} agent${answering === 1 ? '' : 's'} answer a vehicle ahead (car following; the arrows on the road)` : 'no agent answers a vehicle ahead (every learned prediction kept)']);
    const pairs = overlapPairs(last.predictions);
    const ego = (id) => (id === state.ego ? `ego ${id}` : `${id}`);
    rows.push(['Overlaps', pairs.length
      ? `<span class="overlap" data-overlaps="${pairs.length}">${pairs.length} predicted: ${pairs.slice(0, 6).map((o) => `${ego(o.a)} × ${ego(o.b)} at ${fmt(o.tS, 1)} s`).join(', ')}${pairs.length > 6 ? `, and ${pairs.length - 6} more` : ''}</span>`
      : '<span data-overlaps="0">none predicted</span>']);
    if (last.recomputed) rows.push(['Recomputed', last.recomputed.map((ids, k) => `L${k}: ${ids.length}`).join(' · ') + ` of ${last.predictions.length} agents`]);
    rows.push(['Median', `${fmt(median(times), times.length && median(times) < 10 ? 1 : 0)} ms over the last ${times.length} ${last.op === 'update' ? 'plan update' : 'prediction'}${times.length === 1 ? '' : 's'} of this configuration and scene`]);
  } else if (last && last.notice) {
    rows.push(['Predicted', esc(last.notice)]);
  }
  rows.push(['Weights', weightsRow()]);
  if (state.load) rows.push(['Model load', `${Math.round(state.load.compileMs)} ms wasm + ${Math.round(state.load.modelMs)} ms weights`]);
  if (last && last.scene) {
    // The plan is short (a maneuver, the dragged points, or "recorded": the ego's future is in the scene).
    const o = JSON.stringify(last.options);
    rows.push(['Export', `<button type="button" class="button small" data-download="scene">scene.json</button>
      <button type="button" class="button small" data-download="predictions">predictions.json</button>
      <details class="repro"><summary>Reproduce with the CLI</summary><code>mfrbp predict --scene ${esc(exportName(last, 'scene'))} --options '${esc(o)}'</code></details>`]);
  }
  el.perf.innerHTML = rows.map(([k, v]) => `<dt>${k}</dt><dd>${v}</dd>`).join('');
}

/**
 * Why every agent is CV, when the shown ego-centric prediction gave none the full level-k
 * assignment (the library's roles): the sensor range is too small for any agent's neighbour
 * grid, the ego's too, to lie within it.
 */
export function renderRangeWhy() {
  const last = shownPrediction();
  const preds = last && !last.notice && last.options && last.options.ego !== undefined ? last.predictions : null;
  const none = preds && preds.length > 0 && !preds.some((p) => p.role === 'full');
  el.rangeWhy.hidden = !none;
  if (!none) return;
  const r = last.options.rangeM;
  const corner = Math.hypot(GRID_HALF_WIDTH_M, GRID_REACH_M); // the grid's far corner from its agent
  const small = r <= corner;
  el.rangeWhy.dataset.small = String(small);
  const egoToo = preds.some((p) => p.id === last.options.ego && p.role === 'periphery') ? ', the ego too' : '';
  el.rangeWhy.innerHTML = `<strong>Range ${r} m: every agent is CV</strong> (the periphery)${egoToo}. MFRBP gives the full level-k assignment only to an agent whose whole neighbour grid (±${fmt(GRID_HALF_WIDTH_M, 1)} m across, ±${fmt(GRID_REACH_M, 1)} m along the road) lies within the ego's sensor range${small ? `; its far corner is ${fmt(corner, 1)} m from the agent, more than ${r} m, so no grid fits, not even the ego's. Widen the range to ${Math.ceil(corner + 0.01)} m or more.` : '; at this frame none does. Widen the range.'}`;
}

/** The cards that follow the shown frame and settings (the table follows predictions only). */
export function updatePanels() {
  renderRangeWhy();
  refreshCars();
  renderFocus();
  renderAccuracy();
  updatePerf();
  highlightRows();
  renderChangeLine();
}

/** The prediction card's row: which weights ran, the provenance behind a disclosure. */
function weightsRow() {
  const w = state.weights;
  const facts = w.provenance.map(([k, v]) => `<dt>${esc(k)}</dt><dd>${esc(v)}</dd>`).join('');
  const open = el.perf.querySelector('details.provenance')?.open ? ' open' : ''; // kept open across frames
  return `<span id="weights-summary">${esc(w.summary)}</span><details class="provenance"${open}><summary>Provenance</summary><dl class="facts">${facts}</dl></details>`;
}

// ---------------------------------------------------------------- legend

/** The evaluation's column of a configuration (coverage.json, from the model card's evaluation). */
const COVERAGE_COLUMN = { rbp: 'L1-RBP', mfrbp: 'L1-MFRBP', planning: 'L1-MFRBP (planning)' };

/** What the ellipses hold, as measured: the 2σ and 1σ coverage at 5 s on the test split of the configuration shown, or ''. */
export function coverageText() {
  const c = state.coverage;
  const col = COVERAGE_COLUMN[state.configuration];
  const at5 = c && c.horizons ? c.horizons.find((h) => h.horizonS === 5) : null;
  const v = at5 ? at5.columns[col] : null;
  if (!v) return '';
  const pct = (x) => `${Math.round(x * 100)} %`;
  const which = state.weights.kind === 'embedded' ? '' : ', with the embedded weights';
  return `2σ: holds the truth ${pct(v['2σ'])} of the time at 5 s on the ${c.split} split (1σ: ${pct(v['1σ'])}; ${col}${which})`;
}

let legendKey = null;

/** The legend, grouped (vehicles, paths and levels, uncertainty and range, answers and changes), each group collapsible. */
export function buildLegend() {
  const key = `${state.configuration}|${state.weights.kind}|${!!state.coverage}`;
  if (key === legendKey) return;
  const open = new Map([...el.legend.querySelectorAll('details[data-group]')].map((d) => [d.dataset.group, d.open]));
  legendKey = key;
  const sw = (color, label, style = '') => `<span class="item"><span class="sw" style="background:${color};${style}"></span>${label}</span>`;
  const cover = coverageText();
  const groups = [
    ['vehicles', 'Vehicles', [
      sw(COLORS.CV, 'CV (periphery)'),
      sw(COLORS.CSP, 'CSP'),
      sw(COLORS['FC-CSP'], 'FC-CSP level 1'),
      sw(colorOf({ policy: 'FC-CSP', level: 2 }), 'level 2'),
      sw(colorOf({ policy: 'FC-CSP', level: 3 }), 'level ≥ 3'),
      sw(COLORS.plan, "ego's plan"),
      sw('transparent', 'ego', `border:2.5px solid ${COLORS.ego}`),
      sw(COLORS.none, 'no prediction (history < 3 s)'),
      sw(COLORS.pending, 'awaiting its prediction'),
      sw('#5b636c', 'out of sensor range', 'border:1.5px dashed #ccd3da'),
    ]],
    ['paths', 'Paths and levels', [
      `<span class="item"><svg viewBox="0 0 26 14"><line x1="1" y1="7" x2="25" y2="7" stroke="${COLORS.truth}" stroke-width="2" stroke-dasharray="4 3"/></svg>ground truth</span>`,
      ...levelLegend(),
      `<span class="item"><svg viewBox="0 0 26 14"><line x1="1" y1="7" x2="13" y2="7" stroke="${COLORS.plan}" stroke-width="2.4"/><line x1="13" y1="7" x2="25" y2="7" stroke="${COLORS.plan}" stroke-width="2" stroke-dasharray="4 3"/></svg>plan past its record (extended)</span>`,
    ]],
    ['uncertainty', 'Uncertainty and range', [
      `<span class="item" data-coverage="${cover ? 'measured' : 'none'}"><svg viewBox="0 0 26 14"><ellipse cx="13" cy="7" rx="11" ry="5.5" fill="none" stroke="#56B4E9" stroke-dasharray="2 2"/><ellipse cx="13" cy="7" rx="6" ry="3" fill="rgba(86,180,233,.35)" stroke="#56B4E9"/></svg>1σ / 2σ ellipses at 1…5 s${cover ? `<span class="coverage">${esc(cover)}</span>` : ''}</span>`,
      `<span class="item"><svg viewBox="0 0 26 14"><circle cx="13" cy="7" r="6" fill="none" stroke="#40474f" stroke-width="1.3"/><circle cx="13" cy="7" r="3" fill="none" stroke="#40474f" stroke-dasharray="2 1.5"/></svg>sensor range / full-fidelity region</span>`,
    ]],
    ['answers', 'Answers and changes', [
      `<span class="item"><svg viewBox="0 0 26 14"><path d="M2 11 Q13 1 23 10 M18.5 9.5 L23 10 L21.5 5.5" fill="none" stroke="#40474f" stroke-width="1.5"/></svg>answers (brakes for) the vehicle ahead</span>`,
      `<span class="item"><svg viewBox="0 0 26 14"><rect x="1.5" y="3" width="10" height="8" fill="rgba(227,36,43,.28)" stroke="${OVERLAP_COLOR}" stroke-width="1.6"/><rect x="9" y="4" width="15" height="8" fill="rgba(227,36,43,.28)" stroke="${OVERLAP_COLOR}" stroke-width="1.6"/></svg>predicted overlap (footprints where they meet)</span>`,
      `<span class="item"><svg viewBox="0 0 26 14"><line x1="1" y1="10" x2="25" y2="10" stroke="#777" stroke-width="1.5" stroke-dasharray="3 3"/><path d="M4 5 L22 5 M17 2 L22 5 L17 8" fill="none" stroke="#40474f" stroke-width="1.5"/></svg>before the last change, and where it moved</span>`,
    ]],
  ];
  // Open at first: the vehicles and the uncertainty (what the ellipses hold); on a phone, none.
  const phone = matchMedia('(max-width: 720px)').matches;
  el.legend.innerHTML = groups.map(([id, name, items]) => {
    const isOpen = open.has(id) ? open.get(id) : !phone && (id === 'vehicles' || id === 'uncertainty');
    return `<details class="legend-group" data-group="${id}"${isOpen ? ' open' : ''}><summary>${name} <span class="n">${items.length}</span></summary><div class="items">${items.join('')}</div></details>`;
  }).join('');
}
