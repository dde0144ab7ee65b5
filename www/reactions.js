// The reactive step on screen, from what the library returned with each prediction: where two
// predicted mean footprints meet (`overlaps`: both footprints outlined in red where they meet,
// with "overlap at 2.4 s"), who answered whom (`reaction`, per level in `levels[k].reaction`:
// a thin arrow from each answering vehicle to the vehicle it answered, in its level's colour
// and dash), and the same in words for the cards and the line under the road. Nothing here
// predicts or checks: it draws and says what the library answered.

import { withAlpha } from './paint.js';
import { colorOf, dashOf } from './levels.js';
import { fmt } from './dom.js';

const STEP_S = 0.2;
const LANE_M = 3.66; // a 12 ft lane, for the arrows' height
/** A predicted overlap's colour: red, apart from the ego's vermillion by its dashed white casing. */
export const OVERLAP_COLOR = '#E3242B';

/** The predicted overlaps of `predictions`, each pair once: [{ a, b, tS }] (ids, a < b), earliest first. */
export function overlapPairs(predictions) {
  const pairs = [];
  for (const p of predictions) {
    for (const o of p.overlaps || []) if (p.id < o.with) pairs.push({ a: p.id, b: o.with, tS: o.tS });
  }
  return pairs.sort((x, y) => x.tS - y.tS || x.a - y.a || x.b - y.b);
}

/** The index (0..24) of a time after now in the 5 Hz mean (tS = 0.2 s is point 0). */
function stepOf(tS) {
  return Math.max(0, Math.round(tS / STEP_S) - 1);
}

/** A footprint as the library takes it: front centre (x, y), `len` back along the road, `wid` across. */
function footprint(ctx, view, [x, y], len, wid) {
  const x0 = view.sx(y - len), x1 = view.sx(y);
  const y0 = view.sy(x - wid / 2), y1 = view.sy(x + wid / 2);
  ctx.beginPath();
  ctx.rect(x0, y0, x1 - x0, y1 - y0);
  return { x0, y0, x1, y1 };
}

/**
 * Each predicted overlap of the shown prediction whose two vehicles are drawn: both mean
 * footprints at the time they meet, filled faint red, outlined red on a white dashed casing,
 * in a red ring.
 * Returns { marks: [{ a, b, tS, at: { x, y } }], labels } (labels for drawEndLabels: "overlap
 * at 2.4 s", above the pair).
 */
export function drawOverlaps(ctx, view, cars, predictions) {
  const byId = new Map(cars.filter((c) => c.pred).map((c) => [c.id, c]));
  const marks = [], labels = [];
  for (const { a, b, tS } of overlapPairs(predictions)) {
    const ca = byId.get(a), cb = byId.get(b);
    if (!ca || !cb) continue;
    const k = stepOf(tS);
    const boxes = [];
    for (const car of [ca, cb]) {
      const at = car.pred.mean[Math.min(k, car.pred.mean.length - 1)];
      boxes.push(footprint(ctx, view, at, car.len, car.wid));
      ctx.fillStyle = 'rgba(227, 36, 43, 0.28)';
      ctx.fill();
      ctx.setLineDash([4, 3]);
      ctx.lineWidth = 4;
      ctx.strokeStyle = '#ffffff';
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.lineWidth = 2.2;
      ctx.strokeStyle = OVERLAP_COLOR;
      ctx.stroke();
    }
    const left = Math.min(...boxes.map((q) => q.x0)), right = Math.max(...boxes.map((q) => q.x1));
    const top = Math.min(...boxes.map((q) => q.y0)), bottom = Math.max(...boxes.map((q) => q.y1));
    const at = { x: (left + right) / 2, y: (top + bottom) / 2 };
    // A ring around the pair, so that it reads as one mark at any zoom.
    const rx = Math.max(14, (right - left) / 2 + 8), ry = Math.max(11, (bottom - top) / 2 + 7);
    for (const [color, width] of [['rgba(255, 255, 255, 0.9)', 4.5], [OVERLAP_COLOR, 2.2]]) {
      ctx.beginPath();
      ctx.ellipse(at.x, at.y, rx, ry, 0, 0, 2 * Math.PI);
      ctx.lineWidth = width;
      ctx.strokeStyle = color;
      ctx.stroke();
    }
    marks.push({ a, b, tS, at });
    labels.push({ kind: 'overlap', a, b, tS, px: at.x - rx - 6, py: at.y - ry - 9, text: `${a} × ${b} overlap at ${fmt(tS, 1)} s`, bg: OVERLAP_COLOR, fg: '#ffffff' });
  }
  ctx.lineWidth = 1;
  return { marks, labels };
}

/**
 * The answers of each agent to drawn: [{ level, policy, r (the Reaction) }], per level where
 * `perLevel` (the levels view draws that agent's levels), else its top level's.
 */
function answersOf(p, perLevel) {
  if (perLevel && p.levels && p.levels.length) {
    return p.levels.filter((lv) => lv.reaction).map((lv) => ({ level: lv.level, policy: lv.policy, r: lv.reaction }));
  }
  return p.reaction ? [{ level: p.level, policy: p.policy, r: p.reaction }] : [];
}

/** An answer moves the 5 s point back at least this far (metres) to be drawn strong; the
 * small adjustments of car following in a queue are drawn faint, so that the chain a change
 * set off stands out. */
export const STRONG_ANSWER_M = 0.5;

/**
 * A thin arrow from each answering vehicle (its front) to the vehicle it answered (its rear),
 * bowed a little upwards: one per level for the agents whose levels are drawn (`levels`: 'all',
 * or the focused one on 'focus'), stacked higher with each level, in that level's colour and
 * dash (faint where the answer moved the 5 s point back less than STRONG_ANSWER_M); the top
 * level's for the others. Returns [{ from, to, level, strong }] (ids) as drawn.
 */
export function drawAnswers(ctx, view, cars, levels, focusId) {
  const byId = new Map(cars.map((c) => [c.id, c]));
  const all = [];
  for (const car of cars) {
    if (!car.pred) continue;
    const perLevel = levels === 'all' || (levels === 'focus' && car.id === focusId);
    for (const { level, policy, r } of answersOf(car.pred, perLevel)) {
      const t = byId.get(r.to);
      if (t) all.push({ car, t, level, policy, strong: r.shiftM >= STRONG_ANSWER_M });
    }
  }
  all.sort((a, b) => a.strong - b.strong); // the strong ones over the faint
  for (const a of all) drawAnswer(ctx, view, a);
  ctx.lineWidth = 1;
  return all.map(({ car, t, level, strong }) => ({ from: car.id, to: t.id, level, strong }));
}

/** One answer's arrow: from `car`'s front to `t`'s rear (see drawAnswers). */
function drawAnswer(ctx, view, { car, t, level, policy, strong }) {
  const from = [view.sx(car.y), view.sy(car.x)];
  const to = [view.sx(t.y - t.len), view.sy(t.x)];
  // Bowed upwards within the lane (over the path between the two), higher for each level:
  // the apex a fifth of a lane above the path at level 1, about a third at level 3.
  const lanePx = LANE_M * view.ppm * view.lat;
  const apex = lanePx * (0.18 + 0.09 * Math.min(level - 1, 2));
  const ctrl = [(from[0] + to[0]) / 2, Math.min(from[1], to[1]) - 2 * apex];
  const strokes = strong
    ? [['rgba(15, 18, 22, 0.55)', 4.2, []], [withAlpha(colorOf({ policy, level }), 1, 0.3), 2.2, dashOf(level)]]
    : [['rgba(225, 230, 235, 0.35)', 1, dashOf(level)]];
  const ang = Math.atan2(to[1] - ctrl[1], to[0] - ctrl[0]), h = strong ? 7 : 4;
  for (const [stroke, width, dash] of strokes) {
    ctx.beginPath();
    ctx.moveTo(from[0], from[1]);
    ctx.quadraticCurveTo(ctrl[0], ctrl[1], to[0], to[1]);
    ctx.setLineDash(dash);
    ctx.lineWidth = width;
    ctx.strokeStyle = stroke;
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.beginPath();
    ctx.moveTo(to[0] - h * Math.cos(ang - 0.5), to[1] - h * Math.sin(ang - 0.5));
    ctx.lineTo(to[0], to[1]);
    ctx.lineTo(to[0] - h * Math.cos(ang + 0.5), to[1] - h * Math.sin(ang + 0.5));
    ctx.stroke();
  }
}

/** A reaction in words: "answers 1234 from 0.8 s, brakes 4.2 m/s², 12.3 m back". */
export function reactionText(r, egoId = null) {
  const who = r.to === egoId ? `ego ${r.to}` : `${r.to}`;
  return `answers ${who} from ${fmt(r.fromS, 1)} s, brakes ${fmt(r.maxDecelMps2, 1)} m/s², ${fmt(r.shiftM, 1)} m back`;
}

/** An agent's overlaps in words: "overlaps 1234 at 2.4 s, 88 at 4.0 s" (`verb`), or ''. */
export function overlapsText(p, egoId = null, verb = 'overlaps') {
  const os = [...(p.overlaps || [])].sort((a, b) => a.tS - b.tS);
  return os.length ? `${verb} ${os.map((o) => `${o.with === egoId ? `ego ${o.with}` : o.with} at ${fmt(o.tS, 1)} s`).join(', ')}` : '';
}

/**
 * Who answered whom at each level 1..k, as chains (each agent answers at most one vehicle):
 * [{ level, chains: [[id, id, ...], ...] }], each chain from the last to answer to the vehicle
 * first answered; those ending at `first` (the ego) first, then the longest; levels without
 * an answer left out.
 */
export function answerChains(predictions, k, first = null) {
  const out = [];
  for (let level = 1; level <= k; level++) {
    const to = new Map();
    for (const p of predictions) {
      const lv = p.levels ? p.levels.find((l) => l.level === level) : p.level === level ? p : null;
      if (lv && lv.reaction) to.set(p.id, lv.reaction.to);
    }
    if (!to.size) continue;
    const answered = new Set(to.values());
    const chains = [];
    for (const start of to.keys()) {
      if (answered.has(start)) continue; // not the end of a chain: someone answers it
      const chain = [start];
      let at = start;
      while (to.has(at) && chain.length <= to.size) { at = to.get(at); if (chain.includes(at)) break; chain.push(at); }
      chains.push(chain);
    }
    const toFirst = (c) => (c[c.length - 1] === first ? 1 : 0);
    chains.sort((a, b) => toFirst(b) - toFirst(a) || b.length - a.length || a[0] - b[0]);
    out.push({ level, chains });
  }
  return out;
}
