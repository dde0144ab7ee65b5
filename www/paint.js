// The canvas primitives the road view's drawing shares (draw.js, forecast.js): the colours,
// paths, ellipses of a Gaussian, labels on pills, and the placing of labels so that they do
// not overlap.

/** Okabe-Ito colours: readable by colour-blind viewers, distinct on the grey road. */
export const COLORS = {
  CV: '#E69F00',
  CSP: '#009E73',
  'FC-CSP': '#56B4E9',
  plan: '#CC79A7',
  none: '#8b929a', // grey means one thing: less than 3 s of history
  pending: '#f1f4f7', // predictable, awaiting its prediction: near white, not grey
  ego: '#D55E00',
  truth: '#F0E442',
  road: '#40474f',
  shoulder: '#5a626b',
  roadEdge: '#f4f6f8',
  divider: 'rgba(236, 240, 244, 0.78)',
  offroad: '#e4e8ec',
  range: 'rgba(255, 255, 255, 0.07)',
  rangeLine: 'rgba(255, 255, 255, 0.75)',
  rangeLineOff: 'rgba(64, 71, 79, 0.55)',
};

/** `hex` (#rrggbb) with opacity `a`, mixed with white by `tint` (0..1) to stand out on the dark road. */
export function withAlpha(hex, a, tint = 0) {
  const n = parseInt(hex.slice(1), 16);
  const mix = (c) => Math.round(c + (255 - c) * tint);
  return `rgba(${mix((n >> 16) & 255)}, ${mix((n >> 8) & 255)}, ${mix(n & 255)}, ${a})`;
}

/**
 * The k-sigma ellipse of a bivariate Gaussian at world (x, y) with sigma_x, sigma_y, rho,
 * in screen terms: centre, radii and rotation (canvas radians).
 */
export function ellipseOf(view, x, y, sx, sy, rho, k) {
  // Screen X is world y, screen Y is world x (times the lateral exaggeration).
  const gx = sy * view.ppm, gy = sx * view.ppm * view.lat;
  const a = gx * gx, c = gy * gy, b = rho * gx * gy;
  const mid = (a + c) / 2, diff = Math.sqrt(((a - c) / 2) ** 2 + b * b);
  const l1 = Math.max(mid + diff, 0), l2 = Math.max(mid - diff, 0);
  const theta = 0.5 * Math.atan2(2 * b, a - c);
  return { cx: view.sx(y), cy: view.sy(x), r1: k * Math.sqrt(l1), r2: k * Math.sqrt(l2), theta };
}

/** An ellipse of ellipseOf as the current path. */
export function traceEllipse(ctx, e) {
  ctx.beginPath();
  ctx.ellipse(e.cx, e.cy, Math.max(e.r1, 0.5), Math.max(e.r2, 0.5), e.theta, 0, 2 * Math.PI);
}

/** A polyline from world `start` through world `points`. */
export function drawPath(ctx, view, start, points, color, width, dash) {
  ctx.beginPath();
  ctx.moveTo(view.sx(start[1]), view.sy(start[0]));
  for (const [x, y] of points) ctx.lineTo(view.sx(y), view.sy(x));
  ctx.setLineDash(dash || []);
  ctx.lineWidth = width;
  ctx.strokeStyle = color;
  ctx.stroke();
  ctx.setLineDash([]);
}

export const LABEL_FONT = '600 11px system-ui, sans-serif';
const LABEL_H = 16;

/** The box (CSS px) of a label of `text` anchored at (x, y): { x, y, w, h }, x and y its top left. */
export function labelBox(ctx, x, y, text, align = 'center', font = LABEL_FONT) {
  ctx.font = font;
  const w = ctx.measureText(text).width + 8;
  const left = align === 'center' ? x - w / 2 : align === 'right' ? x - w : x;
  return { x: left, y: y - LABEL_H / 2, w, h: LABEL_H };
}

/** A label on a rounded pill, anchored at (x, y) by `align`; returns its box. */
export function label(ctx, x, y, text, bg, fg, align = 'center', font = LABEL_FONT) {
  const b = labelBox(ctx, x, y, text, align, font);
  ctx.fillStyle = bg;
  roundRect(ctx, b.x, b.y, b.w, b.h, 3);
  ctx.fill();
  ctx.fillStyle = fg;
  ctx.textAlign = 'left';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, b.x + 4, b.y + b.h / 2 + 0.5);
  return b;
}

export function roundRect(ctx, x, y, w, h, r) {
  ctx.beginPath();
  ctx.moveTo(x + r, y);
  ctx.arcTo(x + w, y, x + w, y + h, r);
  ctx.arcTo(x + w, y + h, x, y + h, r);
  ctx.arcTo(x, y + h, x, y, r);
  ctx.arcTo(x, y, x + w, y, r);
  ctx.closePath();
}

/** True when boxes a and b ({ x, y, w, h }) overlap, `gap` px apart counting as touching. */
export function overlaps(a, b, gap = 0) {
  return a.x < b.x + b.w + gap && b.x < a.x + a.w + gap && a.y < b.y + b.h + gap && b.y < a.y + a.h + gap;
}

/**
 * Places boxes ({ x, y, w, h }, the most important first) inside `bounds` so that none
 * overlaps another, nor (where there is room) a box of `avoid`: each is kept inside, then
 * moved up or down by whole label heights to the nearest free place. Returns the placed
 * boxes (same order, new objects).
 */
export function placeBoxes(boxes, bounds, avoid = []) {
  const placed = [];
  const steps = Math.min(80, 2 * (boxes.length + avoid.length) + 2);
  const free = (c, all) => !placed.some((p) => overlaps(p, c, 1)) && (!all || !avoid.some((p) => overlaps(p, c, 1)));
  for (const b of boxes) {
    const x = Math.min(Math.max(b.x, bounds.x), bounds.x + bounds.w - b.w);
    const clampY = (y) => Math.min(Math.max(y, bounds.y), bounds.y + bounds.h - b.h);
    let best = null;
    // Clear of the other labels and of what they must not cover (`avoid`: vehicles, the
    // scale bar), else at least of the other labels.
    for (const all of [true, false]) {
      for (let k = 0; k <= steps && !best; k++) {
        const step = (k % 2 ? 1 : -1) * Math.ceil(k / 2) * (b.h + 2);
        const c = { ...b, x, y: clampY(b.y + step) };
        if (free(c, all)) best = c;
      }
      if (best) break;
    }
    placed.push(best || { ...b, x, y: clampY(b.y) });
  }
  return placed;
}
