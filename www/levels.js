// The recursion on screen: each level's colour and line style, every level's mean path of
// the focused vehicle (or of all, on the toggle) side by side with a tag per level, and what
// the top level changed against the level below (the library's shiftM, metres at 5 s).
// Level 0 is drawn dotted, level 1 solid, level 2 dashed, level 3 and above dash-dotted; an
// FC-CSP prediction above level 1 also takes a colour of its own (blue, violet), so that L2
// and L3 never look like L1.

import { COLORS, withAlpha, drawPath } from './paint.js';

/** FC-CSP's colour per level (1, 2, 3 and above). */
const FCCSP_BY_LEVEL = [COLORS['FC-CSP'], COLORS['FC-CSP'], '#2F7FD8', '#9A7BFF'];

/** Line dashes per level (0, 1, 2, 3 and above), in CSS px. */
const DASHES = [[2, 4], [], [9, 5], [10, 4, 2, 4]];

/** A prediction's fill and stroke colour: its policy's, and for FC-CSP its level's. */
export function colorOf(p) {
  if (p.policy === 'FC-CSP') return FCCSP_BY_LEVEL[Math.min(p.level, 3)];
  return COLORS[p.policy] || COLORS.pending;
}

/** The line dash of a level's path. */
export function dashOf(level) {
  return DASHES[Math.min(level, 3)];
}

/** The text colour that reads on a fill (dark on light fills, white on dark). */
export function inkOn(hex) {
  const n = parseInt(hex.slice(1), 16);
  const lum = 0.2126 * ((n >> 16) & 255) + 0.7152 * ((n >> 8) & 255) + 0.0722 * (n & 255);
  return lum > 120 ? 'rgba(10, 12, 15, 0.85)' : '#ffffff';
}

/** The legend's entries of the level styles (0 to 3 and above). */
export function levelLegend() {
  const items = [];
  for (let level = 0; level <= 3; level++) {
    const color = level === 0 ? COLORS.CSP : FCCSP_BY_LEVEL[level];
    const dash = dashOf(level).join(' ');
    const name = level === 0 ? 'level 0 (CSP, CV or plan)' : level === 3 ? 'level ≥ 3' : `level ${level}`;
    items.push(`<span class="item" data-level="${level}"><svg viewBox="0 0 26 14"><line x1="1" y1="7" x2="25" y2="7" stroke="${color}" stroke-width="2.4" stroke-dasharray="${dash}"/></svg>${name}</span>`);
  }
  return items;
}

/**
 * The mean paths of every level below the top of `car`'s prediction (`p.levels`, from the
 * library with allLevels), each in its level's colour and dash, and where their tags go:
 * labels for drawEndLabels (forecast.js) at each level's 5 s point, the top level's too.
 * The strong (focused) vehicle's 5 s points are marked, one shape per level. The levels in
 * `opts.hiddenLevels` (the level toggles) are left out, but for the top one.
 */
export function drawLevels(ctx, view, car, p, strong, opts = null) {
  if (!p.levels || !p.levels.length) return [];
  const start = car.predStart || [car.x, car.y];
  const tags = [];
  const hidden = opts && opts.hiddenLevels ? opts.hiddenLevels : [];
  for (const lv of p.levels) {
    if (lv.level < p.level && hidden.includes(lv.level)) continue;
    const color = colorOf(lv);
    if (lv.level < p.level) {
      // Drawn over the top level's path: a dashed casing, so that the gaps show the path beneath.
      drawPath(ctx, view, start, lv.mean, 'rgba(15, 18, 22, 0.7)', strong ? 4.6 : 2.6, dashOf(lv.level));
      drawPath(ctx, view, start, lv.mean, strong ? withAlpha(color, 1, 0.15) : withAlpha(color, 0.8), strong ? 2.6 : 1.2, dashOf(lv.level));
    }
    const end = lv.mean[lv.mean.length - 1];
    if (end && strong) endMark(ctx, view.sx(end[1]), view.sy(end[0]), lv.level, color);
    if (end) tags.push({ kind: 'level', level: lv.level, policy: lv.policy, px: view.sx(end[1]), py: view.sy(end[0]), text: `L${lv.level} ${lv.policy}`, bg: color, fg: inkOn(color) });
  }
  return tags;
}

/**
 * What the top level changed against the level below, from the library's shiftM of each agent
 * predicted at the maximum level `k`: { k, n, moved, max, id } (moved: shifted more than
 * `minM` metres at 5 s), or null below level 1.
 */
export function levelShift(predictions, k, minM = 0.01) {
  if (k < 1) return null;
  const top = predictions.filter((p) => p.level === k && p.shiftM !== null && p.shiftM !== undefined);
  let max = 0, id = null, moved = 0;
  for (const p of top) {
    if (p.shiftM > minM) moved += 1;
    if (p.shiftM > max) { max = p.shiftM; id = p.id; }
  }
  return { k, n: top.length, moved, max, id };
}

/** A level's 5 s point: level 0 a square, 1 a circle, 2 a diamond, 3 and above a triangle, in its colour with a dark rim. */
export function endMark(ctx, x, y, level, color) {
  const r = 4.5;
  ctx.beginPath();
  if (level === 0) ctx.rect(x - r, y - r, 2 * r, 2 * r);
  else if (level === 1) ctx.arc(x, y, r, 0, 2 * Math.PI);
  else if (level === 2) { ctx.moveTo(x, y - r - 1); ctx.lineTo(x + r + 1, y); ctx.lineTo(x, y + r + 1); ctx.lineTo(x - r - 1, y); ctx.closePath(); }
  else { ctx.moveTo(x, y - r - 1); ctx.lineTo(x + r + 1, y + r); ctx.lineTo(x - r - 1, y + r); ctx.closePath(); }
  ctx.fillStyle = color;
  ctx.fill();
  ctx.lineWidth = 1.5;
  ctx.strokeStyle = 'rgba(15, 18, 22, 0.9)';
  ctx.setLineDash([]);
  ctx.stroke();
}
