// The planning ego's plan on the road, over its path (forecast.js): where its record ends
// and the extension at constant velocity begins (a label), and the handles that drag the
// plan by hand (its 5 s point and its 2.6 s point; while dragging, under the pointer).

import { COLORS, label } from './paint.js';
import { MID_INDEX } from './plan.js';

const STEP_S = 0.2;

/**
 * Draws the extension's label and the handles of the ego's plan `p` (a prediction with
 * policy 'plan'). Returns { handles: { end, mid } (canvas px), extension: { from, box } | null }.
 */
export function drawPlanExtras(ctx, view, p, drag, coarse) {
  let extension = null;
  const n = p.extrapolated ? p.extrapolated.indexOf(true) : -1;
  if (n >= 0) {
    const at = p.mean[Math.max(0, n - 1)];
    const text = n === 0 ? 'no record: extended at its last velocity' : `record ends at ${(n * STEP_S).toFixed(1)} s · extended at its last velocity (dashed)`;
    // Below the path, from where the record ends (the ego's tag is above the ego).
    const box = label(ctx, view.sx(at[1]) + 4, view.sy(at[0]) + 17, text, 'rgba(255, 255, 255, 0.92)', '#6b2d57', 'left');
    extension = { from: n, box: { ...box, text } };
  }
  const px = (q) => ({ x: view.sx(q[1]), y: view.sy(q[0]) });
  const handles = { end: px(p.mean[p.mean.length - 1]), mid: px(p.mean[MID_INDEX]) };
  if (drag && drag.at) handles[drag.which] = px(drag.at);
  const r = coarse ? 11 : 8;
  for (const which of ['mid', 'end']) {
    const h = handles[which];
    ctx.beginPath();
    ctx.arc(h.x, h.y, which === 'end' ? r : r - 1.5, 0, 2 * Math.PI);
    ctx.fillStyle = drag && drag.which === which ? COLORS.plan : 'rgba(255, 255, 255, 0.95)';
    ctx.fill();
    ctx.lineWidth = 3;
    ctx.strokeStyle = COLORS.plan;
    ctx.stroke();
    if (which === 'mid') { // a cross: the midpoint's handle is not the plan's end
      ctx.beginPath();
      ctx.moveTo(h.x - 3, h.y);
      ctx.lineTo(h.x + 3, h.y);
      ctx.moveTo(h.x, h.y - 3);
      ctx.lineTo(h.x, h.y + 3);
      ctx.lineWidth = 1.5;
      ctx.strokeStyle = COLORS.plan;
      ctx.stroke();
    }
    ctx.lineWidth = 1;
    ctx.strokeStyle = 'rgba(15, 18, 22, 0.8)';
    ctx.stroke();
  }
  return { handles, extension };
}
