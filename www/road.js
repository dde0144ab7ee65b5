// The road view and the overview strip on screen: the canvases' sizes, the default zoom,
// drawing (draw.js) on the next animation frame, the vehicle under the pointer, the hover
// and the tooltip. Its input handlers are wired in controls.js.

import { el } from './dom.js';
import { state, view, clamp, ranged, currentKey, shownPrediction } from './state.js';
import { refreshCars, shownCars } from './cars.js';
import { drawRoadView, drawOverview } from './draw.js';
import { renderFocus, highlightRows, tooltipHtml } from './panels.js';
import { currentChanges } from './changes.js';

const NOTHING_DRAWN = Object.freeze({ modeLabels: [], levelTags: [], movedTags: [], levelPaths: [], ghosts: [], handles: null, extension: null, answers: [], overlaps: [], overlapTags: [] });

/** What the road view's input handlers share with the drawing. */
export const pointer = {
  mouse: null, // the pointer over the road canvas (CSS pixels), null when elsewhere
  overview: null, // the overview strip's mapping as last drawn: { ox, y0, y1, pad }
  drawn: NOTHING_DRAWN, // what the road view's last draw placed (drawRoadView)
};

let dpr = 1;

export function sizeCanvases() {
  dpr = window.devicePixelRatio || 1;
  for (const c of [el.road, el.overview]) {
    const r = c.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  }
  const r = el.road.getBoundingClientRect();
  view.w = r.width;
  view.h = r.height;
}

/** The zoom that shows about 150 m of road (less on a narrow screen, so that a car is large
 * enough to tap), all of its width. */
export function defaultPpm() {
  const ix = state.index;
  const roadW = ix ? ix.roadRight - ix.roadLeft : 22;
  let ppm = Math.max(view.w / 150, 6);
  ppm = Math.min(ppm, (view.h - 80) / (roadW * view.lat));
  return clamp(ppm, 1.5, 60);
}

export function resetView() {
  sizeCanvases();
  const ix = state.index;
  view.ppm = defaultPpm();
  view.userZoomed = false;
  fitted = null;
  if (ix) {
    view.cx = (ix.roadLeft + ix.roadRight) / 2;
    const cars = ix.present(state.frame);
    const ys = cars.map(({ v, i }) => v.y[i]).sort((a, b) => a - b);
    view.cy = ys.length ? ys[Math.floor(ys.length / 2)] : (ix.yMin + ix.yMax) / 2;
  }
  state.follow = true;
}

let renderQueued = false;

/** Draws the road view and the overview on the next animation frame (once however often asked). */
export function render() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => { renderQueued = false; renderNow(); });
}

function renderNow() {
  sizeCanvases();
  const cars = refreshCars();
  const egoCar = cars.find((c) => c.id === state.ego) || null;
  if (state.follow && egoCar) follow(egoCar);
  const focusId = state.hover ?? state.ego;
  const m = {
    index: state.index, cars, egoCar, egoId: state.ego, rangeM: state.rangeM, ranged: ranged(),
    // Faded while the shown prediction answers other settings (not while playing, when it
    // lags the replay by a frame or a few).
    focusId, opts: state.opts, stale: !state.playing && !!state.last && state.last.key !== currentKey() && !state.planDrag,
    planning: state.configuration === 'planning', changes: currentChanges(), planDrag: state.planDrag, coarse: matchMedia('(pointer: coarse)').matches,
    predictions: shownPrediction() && !shownPrediction().notice ? shownPrediction().predictions : null,
  };
  const ctx = el.road.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  pointer.drawn = drawRoadView(ctx, view, m) || NOTHING_DRAWN;
  const octx = el.overview.getContext('2d');
  octx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const r = el.overview.getBoundingClientRect();
  pointer.overview = drawOverview(octx, r.width, r.height, m, view);
  el.follow.setAttribute('aria-pressed', String(state.follow));
  if (pointer.mouse && !el.road.classList.contains('panning')) hoverAt(pointer.mouse.x, pointer.mouse.y);
}

let fitted = null; // the ego whose plan the narrow view was zoomed out to fit

/**
 * The view follows the ego: a third from the left. On a narrow screen in planning, the ego
 * goes further left and, unless the user zoomed, the view zooms out (once per ego) so that
 * the plan's 5 s point, its handle, starts in view.
 */
function follow(egoCar) {
  const narrow = view.w < 600 && state.configuration === 'planning';
  view.cy = egoCar.y - egoCar.len / 2 + (narrow ? 0.3 : 0.17) * view.spanM;
  if (!narrow || view.userZoomed) return;
  const p = egoCar.pred && egoCar.pred.policy === 'plan' ? egoCar.pred : null;
  const end = p ? p.mean[p.mean.length - 1] : null;
  const key = `${state.sceneKey}|${state.ego}`;
  if (!end || fitted === key) return;
  fitted = key;
  const ahead = end[1] - egoCar.y;
  const room = view.w * 0.72; // from the ego (a fifth in) to the handle, clear of the right edge
  if (ahead * view.ppm > room) view.ppm = clamp(room / Math.max(ahead, 1), 1.5, view.ppm);
  view.cy = egoCar.y - egoCar.len / 2 + 0.3 * view.spanM;
}

/** The car under a canvas point (CSS pixels), the nearest when several. A touch (a coarse
 * pointer) gets a margin around each car: a finger is larger than a car on a phone. */
export function carAt(px, py) {
  let best = null, bestD = Infinity;
  const padM = (matchMedia('(pointer: coarse)').matches ? 12 : 4) / view.ppm;
  const wx = view.worldX(py), wy = view.worldY(px);
  for (const car of shownCars()) {
    // In the car's frame: along (from the front, negative backwards) and across.
    const dx = wx - car.x, dy = wy - car.y;
    const along = dx * Math.sin(car.heading) + dy * Math.cos(car.heading);
    const across = dx * Math.cos(car.heading) - dy * Math.sin(car.heading);
    const padLat = padM / view.lat;
    if (along <= padM && along >= -car.len - padM && Math.abs(across) <= car.wid / 2 + padLat) {
      const d = Math.abs(along + car.len / 2) + Math.abs(across) * 3;
      if (d < bestD) { bestD = d; best = car; }
    }
  }
  return best;
}

/** Makes vehicle `id` (or null) the hovered one: the focus card, the table and the view follow. */
export function setHover(id) {
  if (id === state.hover) return;
  state.hover = id;
  renderFocus();
  highlightRows();
  render();
}

/** Hover state and tooltip for the pointer at canvas (x, y); also after every draw, since
 * the view (following the ego) or the frame may have moved the vehicles under it. */
export function hoverAt(x, y) {
  const car = carAt(x, y);
  el.road.classList.toggle('hover', !!car);
  setHover(car ? car.id : null);
  if (!car) { hideTooltip(); return; }
  const tip = el.tooltip;
  tip.innerHTML = tooltipHtml(car);
  tip.hidden = false;
  const w = tip.offsetWidth, h = tip.offsetHeight;
  tip.style.left = `${clamp(x + 14, 4, view.w - w - 4)}px`;
  tip.style.top = `${y + 16 + h > view.h ? y - h - 10 : y + 16}px`;
}

export function hideTooltip() {
  el.tooltip.hidden = true;
}
