// What a change of the ego's plan or of the maximum level did: the prediction shown before
// it (the base) against the one shown now, for the same scene, frame, configuration, ego
// and range. The agents whose predicted mean moved get a ghost of their previous path and an
// arrow from its 5 s point to the new one; the table and the line under the road say by how
// much. A drag on the road keeps the base of its start until the pointer is released.

import { state, shownPrediction, sceneSetting } from './state.js';
import { drawPath } from './paint.js';
import { el, esc, fmt } from './dom.js';
import { levelShift } from './levels.js';
import { planText, planToken } from './plan.js';
import { answerChains } from './reactions.js';

/** A mean moved when some point of it moved more than this (metres). */
export const MOVED_M = 0.05;

/** Makes the shown prediction the base of the change about to be made (unless a gesture holds one). */
export function captureBase() {
  if (state.base && state.base.held) return;
  const last = shownPrediction();
  if (!last || last.notice || !last.predictions.length || last.setting !== sceneSetting()) {
    state.base = null;
    return;
  }
  state.base = { setting: last.setting, key: last.key, plan: last.plan, maxLevel: last.maxLevel, byId: new Map(last.predictions.map((p) => [p.id, p.mean])), held: false };
}

/** Holds the base through a gesture (a drag, a slider's slide) or lets it go. */
export function holdBase(on) {
  if (on) captureBase();
  if (state.base) state.base.held = on;
}

let cache = { key: null, base: null, value: null };

/**
 * The shown prediction against the base: { base, moved: Map id -> { prev, d5, dMax } } for
 * the agents whose mean moved (MOVED_M), or null when there is no base of the same scene and
 * settings, or nothing changed since it.
 */
export function currentChanges() {
  const last = shownPrediction();
  const base = state.base;
  if (!last || last.notice || !base || base.setting !== last.setting || base.key === last.key) return null;
  if (cache.key === last.key && cache.base === base) return cache.value;
  const moved = new Map();
  for (const p of last.predictions) {
    const prev = base.byId.get(p.id);
    if (!prev) continue;
    let dMax = 0;
    p.mean.forEach(([x, y], k) => { if (prev[k]) dMax = Math.max(dMax, Math.hypot(x - prev[k][0], y - prev[k][1])); });
    if (dMax <= MOVED_M) continue;
    const a = p.mean[p.mean.length - 1], b = prev[prev.length - 1];
    moved.set(p.id, { prev, d5: Math.hypot(a[0] - b[0], a[1] - b[1]), dMax });
  }
  cache = { key: last.key, base, value: { base, moved } };
  return cache.value;
}

/** The ghosts (previous mean paths, dashed) of the moved agents and an arrow from each old 5 s point to the new. */
export function drawChanges(ctx, view, cars, ch) {
  const drawn = [];
  for (const car of cars) {
    const m = ch.moved.get(car.id);
    if (!m || !car.pred) continue;
    const start = car.predStart || [car.x, car.y];
    drawPath(ctx, view, start, m.prev, 'rgba(15, 18, 22, 0.45)', 3.4);
    drawPath(ctx, view, start, m.prev, 'rgba(255, 255, 255, 0.8)', 1.5, [3, 3]);
    const a = m.prev[m.prev.length - 1], b = car.pred.mean[car.pred.mean.length - 1];
    const from = [view.sx(a[1]), view.sy(a[0])], to = [view.sx(b[1]), view.sy(b[0])];
    if (Math.hypot(to[0] - from[0], to[1] - from[1]) >= 6) arrow(ctx, from, to);
    drawn.push({ id: car.id, from, to });
  }
  return drawn;
}

/**
 * Over the vehicles: a ring around each moved agent but the ego (whose plan is what changed),
 * and the labels of the largest moves (at most `n`) for drawEndLabels, at their new 5 s points.
 */
export function markMoved(ctx, view, cars, ch, egoId, n = 5) {
  const onCanvas = (car) => { const x = view.sx(car.y - car.len / 2), y = view.sy(car.x); return x >= 0 && x <= view.w && y >= 0 && y <= view.h; };
  const moved = cars.filter((car) => car.pred && car.id !== egoId && ch.moved.has(car.id) && onCanvas(car));
  for (const car of moved) {
    const cx = view.sx(car.y - car.len / 2), cy = view.sy(car.x);
    const rx = (car.len * view.ppm) / 2 + 6, ry = (car.wid * view.ppm * view.lat) / 2 + 6;
    for (const [color, width] of [['rgba(15, 18, 22, 0.6)', 4.5], ['#ffffff', 2]]) {
      ctx.beginPath();
      ctx.ellipse(cx, cy, rx, ry, 0, 0, 2 * Math.PI);
      ctx.lineWidth = width;
      ctx.strokeStyle = color;
      ctx.stroke();
    }
  }
  return moved.sort((a, b) => ch.moved.get(b.id).d5 - ch.moved.get(a.id).d5).slice(0, n).map((car) => {
    const end = car.pred.mean[car.pred.mean.length - 1];
    return { kind: 'moved', px: view.sx(end[1]), py: view.sy(end[0]), text: `${car.id} moved ${ch.moved.get(car.id).d5.toFixed(2)} m`, bg: '#ffffff', fg: '#1d232b' };
  });
}

function arrow(ctx, [x0, y0], [x1, y1]) {
  const ang = Math.atan2(y1 - y0, x1 - x0), h = 7;
  for (const [color, width] of [['rgba(15, 18, 22, 0.6)', 4], ['#ffffff', 1.8]]) {
    ctx.beginPath();
    ctx.moveTo(x0, y0);
    ctx.lineTo(x1, y1);
    ctx.moveTo(x1 - h * Math.cos(ang - 0.45), y1 - h * Math.sin(ang - 0.45));
    ctx.lineTo(x1, y1);
    ctx.lineTo(x1 - h * Math.cos(ang + 0.45), y1 - h * Math.sin(ang + 0.45));
    ctx.lineWidth = width;
    ctx.strokeStyle = color;
    ctx.lineCap = 'round';
    ctx.stroke();
    ctx.lineCap = 'butt';
  }
}

/**
 * The line under the road: what the top level changed against the level below (shiftM), and
 * what the last change of plan or level did (which predictions moved, what was recomputed).
 */
export function renderChangeLine() {
  const last = shownPrediction();
  if (!last || last.notice || !last.options) { el.changeLine.textContent = ''; return; }
  const k = last.options.maxLevel;
  const sh = levelShift(last.predictions, k);
  const parts = [];
  if (sh && sh.n === 0) parts.push(`No agent is predicted at level ${k} here.`);
  else if (sh && sh.moved === 0) parts.push(`<b>Level ${k} changed nothing:</b> every level-${k} mean is within 1 cm of its level-${k - 1} mean at 5 s.`);
  else if (sh) parts.push(`<b>Level ${k} against level ${k - 1}</b> at 5 s: ${sh.moved} of ${sh.n} level-${k} agents moved, up to ${fmt(sh.max)} m (vehicle ${sh.id}).`);
  // Who answered whom (the reactive step), per level: the chain ending at the ego, else the longest.
  const chains = answerChains(last.predictions, k, state.ego);
  if (chains.length) {
    const name = (id) => (id === state.ego ? `ego ${id}` : `${id}`);
    const per = chains.map(({ level, chains: cs }) => `<span data-chain-level="${level}">L${level}: ${cs[0].map(name).join(' → ')}${cs.length > 1 ? ` (+${cs.length - 1} more)` : ''}</span>`);
    parts.push(`<b>Who answers whom</b> (→: brakes for): ${per.join(' · ')}.`);
  }
  const ch = currentChanges();
  if (ch) {
    const what = [];
    if (ch.base.maxLevel !== last.maxLevel) what.push(`max level ${ch.base.maxLevel} → ${last.maxLevel}`);
    if (ch.base.plan && last.plan && planToken(ch.base.plan) !== planToken(last.plan)) what.push(`plan ${esc(planText(ch.base.plan))} → ${esc(planText(last.plan))}`);
    const others = [...ch.moved.keys()].filter((id) => id !== state.ego);
    const top = others.reduce((b, id) => (b === null || ch.moved.get(id).d5 > ch.moved.get(b).d5 ? id : b), null);
    const moved = others.length
      ? `${others.length === 1 ? "1 other agent's prediction" : `${others.length} other agents' predictions`} moved (dashed: before; arrows: where the 5 s point went), up to ${fmt(ch.moved.get(top).d5)} m at 5 s (vehicle ${top})`
      : "no other agent's prediction moved";
    const recomputed = last.recomputed ? `; ${last.recomputed.reduce((n, ids) => n + ids.length, 0)} level predictions recomputed in ${fmt(last.ms, 1)} ms` : '';
    parts.push(`<b>Since the change</b> (${what.join(', ') || 'settings'}): ${moved}${recomputed}.`);
  }
  el.changeLine.innerHTML = parts.join(' ');
}
