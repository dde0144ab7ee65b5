// Drawing one agent's forecast on the road view: its recorded future (ground truth), the
// predicted mean path, the 1σ / 2σ ellipses at 1..5 s and the 6 maneuver modes with their
// probabilities. The focused vehicle's are drawn strong (light tints, opaque, thick), the
// others light, so that the focused one reads clearly on the dark road.

import { SECOND_INDICES } from './scene.js';
import { COLORS, withAlpha, ellipseOf, traceEllipse, drawPath, label, labelBox, placeBoxes } from './paint.js';
import { colorOf } from './levels.js';

/** The recorded future: yellow dashes with a dark casing, a dot at every whole second. */
export function drawTruth(ctx, view, car, strong) {
  if (!car.future.length) return;
  ctx.save();
  const start = [car.x, car.y];
  drawPath(ctx, view, start, car.future, `rgba(15, 18, 22, ${strong ? 0.7 : 0.4})`, strong ? 4.4 : 2.8);
  drawPath(ctx, view, start, car.future, strong ? COLORS.truth : withAlpha(COLORS.truth, 0.9), strong ? 2.4 : 1.4, strong ? [7, 4] : [4, 3]);
  ctx.fillStyle = COLORS.truth;
  ctx.strokeStyle = 'rgba(15, 18, 22, 0.7)';
  ctx.lineWidth = 1;
  for (let k = 9; k < car.future.length; k += 10) {
    const [x, y] = car.future[k];
    ctx.beginPath();
    ctx.arc(view.sx(y), view.sy(x), strong ? 3 : 1.8, 0, 2 * Math.PI);
    ctx.fill();
    if (strong) ctx.stroke();
  }
  ctx.restore();
}

/** 1σ (solid) and 2σ (dashed) ellipses at 1..5 s, the farthest first: the regions that
 * hold 39.3 % and 86.5 %, at the radii the prediction gives (p.radii; [1, 2] for a Gaussian). */
function drawUncertainty(ctx, view, p, color, strong) {
  for (let s = SECOND_INDICES.length - 1; s >= 0; s--) {
    const k = SECOND_INDICES[s];
    const m = p.mean[k], sg = p.sigma[k];
    if (!m || !sg) continue;
    const [r1, r2] = p.radii[k];
    const e2 = ellipseOf(view, m[0], m[1], sg[0], sg[1], sg[2], r2);
    const e1 = ellipseOf(view, m[0], m[1], sg[0], sg[1], sg[2], r1);
    traceEllipse(ctx, e2);
    ctx.fillStyle = withAlpha(color, strong ? 0.13 : 0.03, strong ? 0.3 : 0);
    ctx.fill();
    ctx.setLineDash(strong ? [5, 3] : [3, 3]);
    ctx.lineWidth = strong ? 1.6 : 0.8;
    ctx.strokeStyle = withAlpha(color, strong ? 1 : 0.2, strong ? 0.35 : 0);
    ctx.stroke();
    ctx.setLineDash([]);
    traceEllipse(ctx, e1);
    ctx.fillStyle = withAlpha(color, strong ? 0.3 : 0.07, strong ? 0.3 : 0);
    ctx.fill();
    if (strong) { // a dark casing first: the light outline then reads on the road and off it
      ctx.lineWidth = 3.6;
      ctx.strokeStyle = 'rgba(15, 18, 22, 0.45)';
      ctx.stroke();
    }
    ctx.lineWidth = strong ? 2 : 0.8;
    ctx.strokeStyle = withAlpha(color, strong ? 1 : 0.38, strong ? 0.35 : 0);
    ctx.stroke();
  }
}

/**
 * The mean path (and the ellipses, as `opts.uncertainty` says) of prediction `p` of `car`.
 * The planning ego's points that extend a plan past its record (`extrapolated`) are dashed.
 */
export function drawPrediction(ctx, view, car, p, opts, strong) {
  const color = colorOf(p);
  if (opts.uncertainty === 'all' || (opts.uncertainty === 'focus' && strong)) drawUncertainty(ctx, view, p, color, strong);
  if (opts.showPaths || strong) {
    const start = car.predStart || [car.x, car.y];
    const n = p.extrapolated ? p.extrapolated.indexOf(true) : -1;
    const planned = n < 0 ? p.mean : p.mean.slice(0, n);
    drawPath(ctx, view, start, planned, 'rgba(15, 18, 22, 0.55)', strong ? 5 : 2.6);
    drawPath(ctx, view, start, planned, strong ? withAlpha(color, 1, 0.2) : withAlpha(color, 0.8), strong ? 2.8 : 1.2);
    if (n >= 0) {
      const from = n > 0 ? p.mean[n - 1] : start;
      drawPath(ctx, view, from, p.mean.slice(n), 'rgba(15, 18, 22, 0.4)', strong ? 4 : 2.2, [7, 6]);
      drawPath(ctx, view, from, p.mean.slice(n), withAlpha(color, strong ? 0.95 : 0.7, 0.45), strong ? 2 : 1, [7, 6]);
    }
    ctx.fillStyle = color;
    for (const k of SECOND_INDICES) {
      const m = p.mean[k];
      if (!m) continue;
      ctx.beginPath();
      ctx.arc(view.sx(m[1]), view.sy(m[0]), strong ? 3.4 : 1.7, 0, 2 * Math.PI);
      ctx.fill();
      ctx.lineWidth = 1;
      ctx.strokeStyle = 'rgba(15, 18, 22, 0.7)';
      ctx.stroke();
    }
  }
}

/**
 * The 6 maneuver modes' mean paths of the focused agent (white, dashed, bolder when likelier).
 * Returns where their labels go (all 6, the likeliest first): see modeLabelItems.
 */
export function drawModes(ctx, view, car, p) {
  if (!p.modes) return [];
  const start = car.predStart || [car.x, car.y];
  const ends = [];
  for (const md of p.modes) {
    const a = 0.45 + 0.55 * Math.min(1, md.probability);
    drawPath(ctx, view, start, md.mean, 'rgba(15, 18, 22, 0.45)', 3 + 2 * md.probability);
    drawPath(ctx, view, start, md.mean, `rgba(255, 255, 255, ${a})`, 1.4 + 2 * md.probability, [5, 4]);
    const end = md.mean[md.mean.length - 1];
    if (end) ends.push({ p: md.probability, lat: md.lat, lon: md.lon, px: view.sx(end[1]), py: view.sy(end[0]) });
  }
  return ends.sort((a, b) => b.p - a.p);
}

const MODE_LAT = ['keep', 'left', 'right'];

/** drawModes' ends as labels for drawEndLabels: every mode, named, with its probability ("left · brake 3%"). */
export function modeLabelItems(ends) {
  const pct = (p) => (p < 0.005 ? '<1%' : `${(p * 100).toFixed(0)}%`);
  return ends.map(({ p, lat, lon, px, py }) => ({
    kind: 'mode', px, py, text: `${MODE_LAT[lat] ?? lat}${lon ? ' · brake' : ''} ${pct(p)}`,
    bg: p >= 0.05 ? 'rgba(20, 25, 31, 0.88)' : 'rgba(20, 25, 31, 0.6)', fg: '#fff',
  }));
}

/**
 * Labels at paths' ends ({ kind, px, py, text, bg, fg }, the most important first: the modes'
 * probabilities, the level tags), right of the end where they do not collide, else moved up
 * or down (with a leader line), all inside the view right of `left`, clear of the boxes of
 * `avoid` (vehicles, the scale bar) where there is room. Returns the labels
 * drawn: { kind, x, y, w, h, text }.
 */
export function drawEndLabels(ctx, view, ends, left, avoid = []) {
  const texts = ends.map((e) => e.text);
  const boxes = ends.map(({ px, py }, k) => labelBox(ctx, px + 6, py, texts[k], 'left'));
  const placed = placeBoxes(boxes, { x: left + 2, y: 2, w: view.w - left - 4, h: view.h - 4 }, avoid);
  return placed.map((b, k) => {
    const { px, py, bg, fg, kind } = ends[k];
    if (b.x !== boxes[k].x || b.y !== boxes[k].y) {
      ctx.beginPath();
      ctx.moveTo(px, py);
      ctx.lineTo(Math.min(Math.max(px, b.x), b.x + b.w), b.y + b.h / 2);
      ctx.lineWidth = 1;
      ctx.strokeStyle = 'rgba(255, 255, 255, 0.85)';
      ctx.stroke();
    }
    label(ctx, b.x, b.y + b.h / 2, texts[k], bg, fg, 'left');
    return { ...b, kind, text: texts[k] };
  });
}
