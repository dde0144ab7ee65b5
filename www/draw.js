// Canvas drawing of the road view and the overview strip. The road is drawn horizontally:
// the longitudinal y runs along the screen's x axis (direction of travel to the right) and
// the lateral x down the screen (lane 1, the leftmost, at the top), metres at the same scale
// on both axes unless the lateral exaggeration is set (the view says so).

import { GRID_HALF_WIDTH_M, GRID_REACH_M } from './scene.js';
import { COLORS, label, roundRect } from './paint.js';
import { drawTruth, drawPrediction, drawModes, modeLabelItems, drawEndLabels } from './forecast.js';
import { colorOf, inkOn, drawLevels } from './levels.js';
import { drawChanges, markMoved } from './changes.js';
import { drawPlanExtras } from './plan-draw.js';
import { drawOverlaps, drawAnswers } from './reactions.js';

export const POLICY_LABELS = {
  CV: 'CV · level 0',
  CSP: 'CSP',
  'FC-CSP': 'FC-CSP · level ≥ 1',
  plan: "Ego's plan",
};


/** A length in metres rounded to 1, 2 or 5 times a power of ten. */
function nice(m) {
  const p = 10 ** Math.floor(Math.log10(m));
  const f = m / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

/** The corners (world) of a vehicle: front centre (x, y), heading h, length, width. */
export function corners(x, y, h, len, wid) {
  const dx = Math.sin(h), dy = Math.cos(h); // along the vehicle
  const nx = Math.cos(h), ny = -Math.sin(h); // to its right
  const rx = x - len * dx, ry = y - len * dy;
  const hw = wid / 2;
  return [
    [x - hw * nx, y - hw * ny],
    [x + hw * nx, y + hw * ny],
    [rx + hw * nx, ry + hw * ny],
    [rx - hw * nx, ry - hw * ny],
  ];
}

function polygon(ctx, view, pts) {
  ctx.beginPath();
  pts.forEach(([x, y], k) => {
    const px = view.sx(y), py = view.sy(x);
    if (k === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
  });
  ctx.closePath();
}

/** Boundary (world offsets from the ego) of the region whose agents get the full level-k
 * assignment: their neighbour grid (+-18 ft, +-90 ft) lies within the sensor range. */
function fullFidelityOutline(R) {
  const a = GRID_HALF_WIDTH_M, b = GRID_REACH_M;
  const c = a * a + b * b - R * R;
  if (c >= 0) return null;
  const quarter = [];
  for (let k = 0; k <= 40; k++) {
    const t = (k / 40) * (Math.PI / 2);
    const u = Math.cos(t), w = Math.sin(t);
    const p = a * u + b * w;
    const r = -p + Math.sqrt(p * p - c);
    quarter.push([r * u, r * w]);
  }
  const pts = [];
  for (const [dx, dy] of quarter) pts.push([dx, dy]);
  for (const [dx, dy] of [...quarter].reverse()) pts.push([-dx, dy]);
  for (const [dx, dy] of quarter) pts.push([-dx, -dy]);
  for (const [dx, dy] of [...quarter].reverse()) pts.push([dx, -dy]);
  return pts;
}

function drawRoad(ctx, view, index) {
  const y0 = Math.max(index.yMin - 20, view.worldY(-10));
  const y1 = Math.min(index.yMax + 20, view.worldY(view.w + 10));
  if (y1 <= y0) return;
  const px0 = view.sx(y0), px1 = view.sx(y1);
  const top = view.sy(index.laneLeft), bottom = view.sy(index.laneRight);
  // Paved outside the mapped lanes (ramps, shoulder): a lighter grey.
  ctx.fillStyle = COLORS.shoulder;
  ctx.fillRect(px0, view.sy(index.roadLeft), px1 - px0, view.sy(index.roadRight) - view.sy(index.roadLeft));
  ctx.fillStyle = COLORS.road;
  ctx.fillRect(px0, top, px1 - px0, bottom - top);
  const lanes = index.lanes;
  // Dividers: 3 m dashes, 9 m gaps (US practice), in road metres so they move with traffic.
  const dash = 3, gap = 9;
  ctx.lineWidth = Math.max(1, Math.min(2, 0.15 * view.ppm));
  ctx.strokeStyle = COLORS.divider;
  for (let k = 1; k < lanes.length; k++) {
    const x = (lanes[k - 1].right + lanes[k].left) / 2;
    const py = Math.round(view.sy(x)) + 0.5;
    let y = Math.floor(y0 / (dash + gap)) * (dash + gap);
    ctx.beginPath();
    for (; y < y1; y += dash + gap) {
      const a = Math.max(y, y0), b = Math.min(y + dash, y1);
      if (b <= a) continue;
      ctx.moveTo(view.sx(a), py);
      ctx.lineTo(view.sx(b), py);
    }
    ctx.stroke();
  }
  ctx.strokeStyle = COLORS.roadEdge;
  ctx.lineWidth = 2;
  for (const py of [top, bottom]) {
    ctx.beginPath();
    ctx.moveTo(px0, Math.round(py));
    ctx.lineTo(px1, Math.round(py));
    ctx.stroke();
  }
}

function drawRange(ctx, view, ego, rangeM) {
  const cx = view.sx(ego.y), cy = view.sy(ego.x);
  const rx = rangeM * view.ppm, ry = rangeM * view.ppm * view.lat;
  ctx.save();
  ctx.beginPath();
  ctx.ellipse(cx, cy, rx, ry, 0, 0, 2 * Math.PI);
  ctx.fillStyle = COLORS.range;
  ctx.fill();
  ctx.lineWidth = 1.5;
  ctx.setLineDash([]);
  ctx.strokeStyle = COLORS.rangeLineOff;
  ctx.stroke();
  // Over the road the outline is light; off the road, dark: clip to the road band.
  ctx.restore();
  const inner = fullFidelityOutline(rangeM);
  if (inner) {
    ctx.save();
    traceOutline(ctx, view, ego, inner);
    ctx.setLineDash([6, 5]);
    ctx.lineWidth = 1.2;
    ctx.strokeStyle = COLORS.rangeLineOff;
    ctx.stroke();
    ctx.restore();
  }
}

/** The full-fidelity region's outline (offsets from the ego, metres) as the current path. */
function traceOutline(ctx, view, ego, outline) {
  ctx.beginPath();
  outline.forEach(([dx, dy], k) => {
    const px = view.sx(ego.y + dy), py = view.sy(ego.x + dx);
    if (k === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
  });
  ctx.closePath();
}

function drawRangeOnRoad(ctx, view, index, ego, rangeM) {
  // The same outlines in a light colour where they cross the (dark) road.
  const top = view.sy(index.roadLeft), bottom = view.sy(index.roadRight);
  ctx.save();
  ctx.beginPath();
  ctx.rect(0, top, view.w, bottom - top);
  ctx.clip();
  const cx = view.sx(ego.y), cy = view.sy(ego.x);
  ctx.beginPath();
  ctx.ellipse(cx, cy, rangeM * view.ppm, rangeM * view.ppm * view.lat, 0, 0, 2 * Math.PI);
  ctx.lineWidth = 1.5;
  ctx.strokeStyle = COLORS.rangeLine;
  ctx.stroke();
  const inner = fullFidelityOutline(rangeM);
  if (inner) {
    traceOutline(ctx, view, ego, inner);
    ctx.setLineDash([6, 5]);
    ctx.lineWidth = 1.2;
    ctx.strokeStyle = 'rgba(255, 255, 255, 0.55)';
    ctx.stroke();
  }
  ctx.restore();
}

/** Where a car is on the canvas: its box's centre (CSS pixels). */
export function carCentre(view, car) {
  const cxw = car.x - (car.len / 2) * Math.sin(car.heading);
  const cyw = car.y - (car.len / 2) * Math.cos(car.heading);
  return { x: view.sx(cyw), y: view.sy(cxw) };
}

function drawCar(ctx, view, car, isEgo, isFocus, withId = true) {
  const pts = corners(car.x, car.y, car.heading, car.len, car.wid);
  polygon(ctx, view, pts);
  const st = car.status;
  const fill = st === 'pred' ? colorOf(car.pred)
    : st === 'none' ? COLORS.none
    : st === 'out' ? 'rgba(205, 212, 219, 0.16)'
    : COLORS.pending;
  ctx.fillStyle = fill;
  ctx.fill();
  if (st === 'out') {
    ctx.setLineDash([3, 2]);
    ctx.lineWidth = 1.2;
    ctx.strokeStyle = 'rgba(225, 230, 235, 0.85)';
  } else {
    ctx.setLineDash([]);
    ctx.lineWidth = 1;
    ctx.strokeStyle = 'rgba(10, 12, 15, 0.75)';
  }
  ctx.stroke();
  ctx.setLineDash([]);
  if (isEgo) {
    ctx.lineWidth = 3;
    ctx.strokeStyle = COLORS.ego;
    ctx.stroke();
    ctx.lineWidth = 1;
    ctx.strokeStyle = '#fff';
    ctx.stroke();
  } else if (isFocus) {
    ctx.lineWidth = 2.5;
    ctx.strokeStyle = '#ffffff';
    ctx.stroke();
  }
  // The id inside the box where there is room.
  const lenPx = car.len * view.ppm, widPx = car.wid * view.ppm * view.lat;
  if (withId && lenPx >= 16 && widPx >= 10) {
    ctx.font = `600 ${widPx >= 15 ? 11 : 9.5}px system-ui, sans-serif`;
    const text = String(car.id);
    if (ctx.measureText(text).width + 4 <= lenPx) {
      const c = carCentre(view, car);
      ctx.textAlign = 'center';
      ctx.textBaseline = 'middle';
      ctx.fillStyle = st === 'out' ? 'rgba(235, 239, 243, 0.9)' : st === 'pred' ? inkOn(fill) : 'rgba(10, 12, 15, 0.85)';
      ctx.fillText(text, c.x, c.y + 0.5);
    }
  }
}

/** Width (CSS px) of the lane-number gutter at the left of the road view. */
const GUTTER = 52;

function drawAxes(ctx, view, index) {
  const bottom = view.sy(index.roadRight);
  const top = view.sy(index.roadLeft);
  const step = nice(90 / view.ppm);
  const first = Math.ceil(view.worldY(0) / step) * step;
  ctx.font = '11px system-ui, sans-serif';
  ctx.textBaseline = 'top';
  ctx.textAlign = 'center';
  const ty = Math.min(view.h - 16, bottom + 6);
  const overRoad = ty < bottom + 2; // the road fills the view: labels on light pills
  for (let y = first; y <= view.worldY(view.w); y += step) {
    if (y < index.yMin - 20 || y > index.yMax + 20) continue;
    const px = Math.round(view.sx(y)) + 0.5;
    // Clear of the gutter, and of the scale bar (bottom right: 34 px high) where level with it.
    const scaleLeft = view.w - nice(110 / view.ppm) * view.ppm - 24;
    if (px < GUTTER + 24 || px > view.w - 24 || (ty + 14 > view.h - 34 && px > scaleLeft - 28)) continue;
    const text = `${Math.round(y)} m`;
    if (overRoad) {
      const w = ctx.measureText(text).width + 8;
      ctx.fillStyle = 'rgba(238, 241, 244, 0.88)';
      roundRect(ctx, px - w / 2, ty - 2, w, 15, 3);
      ctx.fill();
    } else {
      ctx.strokeStyle = 'rgba(64, 71, 79, 0.5)';
      ctx.lineWidth = 1;
      ctx.beginPath();
      ctx.moveTo(px, bottom + 1);
      ctx.lineTo(px, bottom + 5);
      ctx.stroke();
    }
    ctx.fillStyle = '#4a5562';
    ctx.fillText(text, px, ty);
  }
  // Direction of travel, above the road.
  ctx.font = '12px system-ui, sans-serif';
  ctx.textAlign = 'left';
  ctx.textBaseline = 'bottom';
  ctx.fillStyle = '#56606b';
  if (top > 22) ctx.fillText('direction of travel  →', GUTTER + 10, top - 6);
}

/** The gutter at the left: lane numbers level with their lanes. The vehicles under it show
 * through (faded), so that one near the left edge is not hidden. */
function drawGutter(ctx, view, index, cars, egoId, focus) {
  ctx.fillStyle = 'rgba(238, 241, 244, 0.9)';
  ctx.fillRect(0, 0, GUTTER, view.h);
  ctx.save();
  ctx.beginPath();
  ctx.rect(0, 0, GUTTER, view.h);
  ctx.clip();
  ctx.globalAlpha = 0.5;
  for (const car of cars) if (view.sx(car.y - car.len) < GUTTER) drawCar(ctx, view, car, car.id === egoId, car === focus, false);
  ctx.restore();
  ctx.fillStyle = '#d3d9df';
  ctx.fillRect(GUTTER - 1, 0, 1, view.h);
  const lanes = index.lanes;
  const laneH = (lanes[0] ? lanes[0].right - lanes[0].left : 3.6) * view.ppm * view.lat;
  ctx.textAlign = 'right';
  ctx.textBaseline = 'middle';
  if (laneH >= 9) {
    ctx.font = `600 ${laneH >= 16 ? 11 : 9}px system-ui, sans-serif`;
    for (const lane of lanes) {
      const py = view.sy((lane.left + lane.right) / 2);
      if (py < 0 || py > view.h) continue;
      ctx.lineWidth = 3; // a halo: legible over a vehicle beneath
      ctx.strokeStyle = 'rgba(238, 241, 244, 0.95)';
      ctx.strokeText(`lane ${lane.id}`, GUTTER - 7, py + 0.5);
      ctx.fillStyle = '#4a5562';
      ctx.fillText(`lane ${lane.id}`, GUTTER - 7, py + 0.5);
    }
  }
}

/** The scale bar's box (drawScale), which labels keep clear of. */
export function scaleBox(view) {
  const px = nice(110 / view.ppm) * view.ppm;
  const x0 = view.w - px - 16, y0 = view.h - 12;
  return { x: x0 - 8, y: y0 - 22, w: px + 16, h: 28 };
}

function drawScale(ctx, view) {
  const m = nice(110 / view.ppm);
  const px = m * view.ppm;
  const x0 = view.w - px - 16, y0 = view.h - 12;
  ctx.fillStyle = 'rgba(238, 241, 244, 0.88)';
  roundRect(ctx, x0 - 8, y0 - 22, px + 16, 28, 4);
  ctx.fill();
  ctx.strokeStyle = '#2b3238';
  ctx.lineWidth = 2;
  ctx.beginPath();
  ctx.moveTo(x0, y0 - 5);
  ctx.lineTo(x0, y0);
  ctx.lineTo(x0 + px, y0);
  ctx.lineTo(x0 + px, y0 - 5);
  ctx.stroke();
  ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'bottom';
  ctx.fillStyle = '#2b3238';
  ctx.fillText(`${m} m`, x0 + px / 2, y0 - 3);
  if (view.lat !== 1) {
    label(ctx, view.w - 12, 16, `lateral scale exaggerated ×${view.lat}`, '#8a4b00', '#fff', 'right', '600 12px system-ui, sans-serif');
  }
}

/**
 * Draws the road view. `m` holds: index (ReplayIndex), cars (see cars.js: id, x, y, heading,
 * len, wid, status 'pred' | 'none' | 'out' | 'pending', pred, future, stale), egoCar,
 * rangeM, ranged (mfrbp or planning), planning, focusId, opts { showTruth, showPaths,
 * uncertainty, showModes, levels }, changes (changes.js), planDrag and predictions (the
 * shown prediction's agents, for their overlaps). Returns what it placed: { modeLabels,
 * levelTags, levelPaths, ghosts, handles, extension, answers, overlaps, overlapTags }.
 */
export function drawRoadView(ctx, view, m) {
  ctx.fillStyle = COLORS.offroad;
  ctx.fillRect(0, 0, view.w, view.h);
  if (!m.index) return;
  drawRoad(ctx, view, m.index);
  if (m.ranged && m.egoCar) drawRange(ctx, view, m.egoCar, m.rangeM);
  if (m.ranged && m.egoCar) drawRangeOnRoad(ctx, view, m.index, m.egoCar, m.rangeM);
  const focus = m.cars.find((c) => c.id === m.focusId) || null;
  if (m.opts.showTruth) {
    for (const car of m.cars) if (car !== focus && car.status === 'pred') drawTruth(ctx, view, car, false);
  }
  const levelPaths = []; // { id, level, policy } of each level path drawn below an agent's top level
  const noteLevels = (car) => { for (const lv of car.pred.levels || []) if (lv.level < car.pred.level && !m.opts.hiddenLevels.includes(lv.level)) levelPaths.push({ id: car.id, level: lv.level, policy: lv.policy }); };
  ctx.save();
  if (m.stale) ctx.globalAlpha = 0.55;
  for (const car of m.cars) {
    if (!car.pred || car === focus) continue;
    drawPrediction(ctx, view, car, car.pred, m.opts, false);
    // The lower levels over the top one: where they run close, both still show.
    if (m.opts.levels === 'all') { drawLevels(ctx, view, car, car.pred, false, m.opts); noteLevels(car); }
  }
  ctx.restore();
  const ghosts = m.changes && !m.stale ? drawChanges(ctx, view, m.cars, m.changes) : [];
  if (focus && m.opts.showTruth) drawTruth(ctx, view, focus, true);
  let modeEnds = [], levelTags = [];
  if (focus && focus.pred) {
    ctx.save();
    if (m.stale) ctx.globalAlpha = 0.55;
    if (m.opts.showModes) modeEnds = drawModes(ctx, view, focus, focus.pred);
    drawPrediction(ctx, view, focus, focus.pred, m.opts, true);
    if (m.opts.levels !== 'off') { levelTags = drawLevels(ctx, view, focus, focus.pred, true, m.opts); noteLevels(focus); }
    ctx.restore();
  }
  let plan = { handles: null, extension: null };
  const egoPlan = m.egoCar && m.egoCar.pred && m.egoCar.pred.policy === 'plan' ? m.egoCar.pred : null;
  if (m.planning && egoPlan && !m.stale) {
    if (m.egoCar !== focus) drawPrediction(ctx, view, m.egoCar, egoPlan, m.opts, true);
    plan = drawPlanExtras(ctx, view, egoPlan, m.planDrag, m.coarse);
  }
  drawAxes(ctx, view, m.index);
  for (const car of m.cars) drawCar(ctx, view, car, car.id === m.egoId, car === focus);
  // The reactive step's answers (who answered whom) and the predicted overlaps, over the cars.
  const answers = m.stale ? [] : drawAnswers(ctx, view, m.cars, m.opts.levels, m.focusId);
  const overlaps = m.stale || !m.predictions ? { marks: [], labels: [] } : drawOverlaps(ctx, view, m.cars, m.predictions);
  // Tags above the ego and the focused vehicle.
  for (const car of [m.egoCar, focus]) {
    if (!car) continue;
    const top = Math.min(...corners(car.x, car.y, car.heading, car.len, car.wid).map(([x]) => view.sy(x)));
    const c = carCentre(view, car);
    const isEgo = car.id === m.egoId;
    const text = isEgo ? `ego ${car.id}` : `${car.id}`;
    label(ctx, c.x, top - 11, text, isEgo ? COLORS.ego : 'rgba(20, 25, 31, 0.85)', '#fff');
    if (car === focus && isEgo) break;
  }
  const movedTags = m.changes && !m.stale ? markMoved(ctx, view, m.cars, m.changes, m.egoId) : [];
  // A single level (the ego's plan, a peripheral CV) needs no tag.
  const tags = levelTags.length > 1 ? levelTags : [];
  // Clear of the vehicles on screen and of the scale bar (bottom right).
  const avoid = m.cars.map((car) => {
    const pts = corners(car.x, car.y, car.heading, car.len, car.wid).map(([x, y]) => [view.sx(y), view.sy(x)]);
    const xs = pts.map((q) => q[0]), ys = pts.map((q) => q[1]);
    return { x: Math.min(...xs), y: Math.min(...ys), w: Math.max(...xs) - Math.min(...xs), h: Math.max(...ys) - Math.min(...ys) };
  }).filter((b) => b.x + b.w > 0 && b.x < view.w && b.y + b.h > 0 && b.y < view.h);
  avoid.push(scaleBox(view));
  const labels = drawEndLabels(ctx, view, [...overlaps.labels, ...modeLabelItems(modeEnds), ...tags, ...movedTags], GUTTER, avoid);
  drawGutter(ctx, view, m.index, m.cars, m.egoId, focus);
  drawScale(ctx, view);
  return {
    modeLabels: labels.filter((b) => b.kind === 'mode'), levelTags: labels.filter((b) => b.kind === 'level'), movedTags: labels.filter((b) => b.kind === 'moved'),
    levelPaths, ghosts, handles: plan.handles, extension: plan.extension,
    answers, overlaps: overlaps.marks, overlapTags: labels.filter((b) => b.kind === 'overlap'),
  };
}

/**
 * The overview strip: the whole recorded road squeezed into the canvas (lateral not to scale),
 * every vehicle as a tick, the main view's window and the sensor range.
 */
export function drawOverview(ctx, w, h, m, view) {
  ctx.fillStyle = '#f7f8fa';
  ctx.fillRect(0, 0, w, h);
  if (!m.index) return;
  const ix = m.index;
  const pad = 10;
  const y0 = ix.yMin - 10, y1 = ix.yMax + 10;
  const ox = (y) => pad + ((y - y0) / (y1 - y0)) * (w - 2 * pad);
  const top = 14, bottom = h - 8;
  const oy = (x) => top + ((x - ix.roadLeft) / (ix.roadRight - ix.roadLeft || 1)) * (bottom - top);
  ctx.fillStyle = COLORS.road;
  ctx.fillRect(ox(y0), top, ox(y1) - ox(y0), bottom - top);
  ctx.strokeStyle = 'rgba(236, 240, 244, 0.35)';
  ctx.lineWidth = 1;
  for (let k = 1; k < ix.lanes.length; k++) {
    const py = Math.round(oy((ix.lanes[k - 1].right + ix.lanes[k].left) / 2)) + 0.5;
    ctx.beginPath();
    ctx.moveTo(ox(y0), py);
    ctx.lineTo(ox(y1), py);
    ctx.stroke();
  }
  if (m.ranged && m.egoCar) {
    const rx = (m.rangeM / (y1 - y0)) * (w - 2 * pad);
    ctx.fillStyle = 'rgba(255, 255, 255, 0.16)';
    ctx.fillRect(ox(m.egoCar.y) - rx, top, 2 * rx, bottom - top);
  }
  for (const car of m.cars) {
    const st = car.status;
    ctx.fillStyle = st === 'pred' ? colorOf(car.pred) : st === 'none' ? '#9aa1a9' : st === 'out' ? '#6e767f' : COLORS.pending;
    const a = ox(car.y - car.len), b = ox(car.y);
    ctx.fillRect(a, oy(car.x) - 1.5, Math.max(2, b - a), 3);
  }
  if (m.egoCar) {
    const px = ox(m.egoCar.y);
    ctx.fillStyle = COLORS.ego;
    ctx.beginPath();
    ctx.moveTo(px - 5, 2);
    ctx.lineTo(px + 5, 2);
    ctx.lineTo(px, 10);
    ctx.closePath();
    ctx.fill();
  }
  // The main view's window.
  const a = ox(view.worldY(0)), b = ox(view.worldY(view.w));
  ctx.strokeStyle = '#1f6fb2';
  ctx.lineWidth = 2;
  ctx.strokeRect(Math.max(1, a), top - 3, Math.min(w - 1, b) - Math.max(1, a), bottom - top + 6);
  ctx.font = '10.5px system-ui, sans-serif';
  ctx.fillStyle = '#56606b';
  ctx.textBaseline = 'top';
  ctx.textAlign = 'left';
  ctx.fillText(`${Math.round(ix.yMin)} m`, pad, 1);
  ctx.textAlign = 'right';
  ctx.fillText(`${Math.round(ix.yMax)} m  ·  whole recorded stretch, lateral not to scale`, w - pad, 1);
  return { ox, y0, y1, pad };
}
