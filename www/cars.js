// Every vehicle on the road at the shown frame, with what is known of it: its track, pose and
// size, its recorded future, and what the library answered for it: its prediction and role
// (`role`: "full", "periphery" or "plan", the scheduler's own), or why there is none.
//
// Who is within the ego's sensor range is the library's rule, not the page's: a vehicle is
// 'out' when an ego-centric prediction was asked for a scene that held it and left it out.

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
 * heading, len, wid, lane, predictable, pred, role, status, stale, future, predStart }, where
 * status is 'pred' (predicted), 'none' (less than 3 s of history), 'out' (left out by an
 * ego-centric prediction: beyond the ego's sensor range) or 'pending'.
 */
function carsNow() {
  const ix = state.index;
  if (!ix) return [];
  const f = state.frame;
  const last = shownPrediction();
  const stale = !!last && last.frame !== f;
  // The agents of the scene the last ego-centric prediction was given: those it did not
  // return are beyond the ego's sensor range.
  const asked = last && !last.notice && last.scene && last.options && ranged(last.options.configuration)
    ? new Set(last.scene.agents.map((a) => a.id)) : null;
  const cars = [];
  for (const { t, v, i } of ix.present(f)) {
    const car = {
      id: v.id, t, v, i, x: v.x[i], y: v.y[i], heading: headingOf(v, i),
      len: v.length > 0 ? v.length : DEFAULT_LENGTH_M, wid: v.width > 0 ? v.width : DEFAULT_WIDTH_M,
      lane: v.lane ? v.lane[i] : null, predictable: i >= HISTORY_FRAMES, pred: null, role: null, status: 'none', stale,
      future: state.opts.showTruth ? ix.futureOf(v, i) : [], predStart: null,
    };
    if (car.predictable) {
      const p = last ? last.byId.get(v.id) : null;
      if (p) {
        car.pred = p;
        car.role = p.role;
        car.status = 'pred';
        if (stale) {
          const k = last.frame - v.start;
          if (k >= 0 && k < v.x.length) car.predStart = [v.x[k], v.y[k]];
        }
      } else if (ranged() && asked && asked.has(v.id)) {
        car.status = 'out';
      } else {
        car.status = 'pending';
      }
    }
    cars.push(car);
  }
  return cars;
}
