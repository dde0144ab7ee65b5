// Every vehicle on the road at the shown frame, with what is known of it: its track, pose and
// size, its recorded future, and what the library answered for it: its prediction, or why
// there is none.

import { HISTORY_FRAMES, DEFAULT_LENGTH_M, DEFAULT_WIDTH_M, headingOf } from './scene.js';
import { state, ranged, shownPrediction } from './state.js';

let latest = [];

/** The vehicles as last computed: those drawn, hovered and inspected. */
export function shownCars() {
  return latest;
}

/** Computes the vehicles of the shown frame afresh (see shownCars). */
export function refreshCars() {
  latest = carsNow();
  return latest;
}

/**
 * Each vehicle on the road at the shown frame: { id, t, v (track), i (index in it), x, y,
 * heading, len, wid, lane, predictable, pred, status, stale, future, predStart }, where
 * status is 'pred' (predicted), 'none' (less than 3 s of history), 'out' (beyond the ego's
 * sensor range) or 'pending'.
 */
function carsNow() {
  const ix = state.index;
  if (!ix) return [];
  const f = state.frame;
  const last = shownPrediction();
  const stale = !!last && last.frame !== f;
  const egoTr = state.ego !== null ? ix.track(state.ego, f) : null;
  const cars = [];
  for (const { t, v, i } of ix.present(f)) {
    const car = {
      id: v.id, t, v, i, x: v.x[i], y: v.y[i], heading: headingOf(v, i),
      len: v.length > 0 ? v.length : DEFAULT_LENGTH_M, wid: v.width > 0 ? v.width : DEFAULT_WIDTH_M,
      lane: v.lane ? v.lane[i] : null, predictable: i >= HISTORY_FRAMES, pred: null, status: 'none', stale,
      future: state.opts.showTruth ? ix.futureOf(v, i) : [], predStart: null,
    };
    if (car.predictable) {
      const p = last ? last.byId.get(v.id) : null;
      if (p) {
        car.pred = p;
        car.status = 'pred';
        if (stale) {
          const k = last.frame - v.start;
          if (k >= 0 && k < v.x.length) car.predStart = [v.x[k], v.y[k]];
        }
      } else if (ranged() && egoTr && Math.hypot(car.x - egoTr.v.x[egoTr.i], car.y - egoTr.v.y[egoTr.i]) > state.rangeM) {
        car.status = 'out';
      } else if (ranged() && last && !stale && !last.notice && egoTr) {
        car.status = 'out';
      } else {
        car.status = 'pending';
      }
    }
    cars.push(car);
  }
  return cars;
}
