// Replays (the library's `Replay` JSON) indexed for the page: who is on the road at a
// frame, the scene the predictor is given, the ego's plan, ground-truth futures and errors.
// Units: metres in NGSIM's road-following frame (x lateral, grows to the right; y along
// the road, in the direction of travel). Positions are NGSIM's: the front centre of a vehicle.

export const FRAME_S = 0.1;
/** Frames of history before the current one: 3 s at 10 Hz (31 points with the current). */
export const HISTORY_FRAMES = 30;
/** Frames of prediction horizon: 5 s at 10 Hz; predictions have 25 points at 5 Hz. */
export const HORIZON_FRAMES = 50;
/** Prediction point index of each whole second (1..5 s) in the 5 Hz output. */
export const SECOND_INDICES = [4, 9, 14, 19, 24];
/** Drawing sizes where NGSIM has none (0). */
export const DEFAULT_LENGTH_M = 4.5;
export const DEFAULT_WIDTH_M = 1.8;
/** The neighbour grid of CSP/FC-CSP around an agent: +-18 ft lateral, +-90 ft longitudinal. */
export const GRID_HALF_WIDTH_M = 18 * 0.3048;
export const GRID_REACH_M = 90 * 0.3048;

function fail(what) {
  throw new Error(`not a replay: ${what}`);
}

/** A replay with per-frame lookups. Throws an Error naming what is wrong with malformed input. */
export class ReplayIndex {
  constructor(replay, source) {
    if (!replay || typeof replay !== 'object') fail('expected an object');
    if (!Number.isInteger(replay.frames) || replay.frames < 1) fail('"frames" must be a positive integer');
    if (!Array.isArray(replay.vehicles)) fail('"vehicles" must be an array');
    if (!Array.isArray(replay.lanes)) fail('"lanes" must be an array');
    this.replay = replay;
    this.source = source; // { kind: 'scene' | 'file', key, label }
    this.frames = replay.frames;
    this.frameS = replay.frameS || FRAME_S;
    const byFrame = Array.from({ length: this.frames }, () => []);
    const byId = new Map();
    let yMin = Infinity, yMax = -Infinity, xMin = Infinity, xMax = -Infinity;
    replay.vehicles.forEach((v, t) => {
      if (!Array.isArray(v.x) || !Array.isArray(v.y) || v.x.length !== v.y.length) fail(`vehicles[${t}] needs x and y of equal length`);
      for (let k = 0; k < v.x.length; k++) {
        const f = v.start + k;
        if (f >= 0 && f < this.frames) byFrame[f].push(t);
        const x = v.x[k], y = v.y[k];
        if (y < yMin) yMin = y;
        if (y > yMax) yMax = y;
        if (x < xMin) xMin = x;
        if (x > xMax) xMax = x;
      }
      if (!byId.has(v.id)) byId.set(v.id, []);
      byId.get(v.id).push(t);
    });
    this.byFrame = byFrame;
    this.byId = byId;
    const lanes = [...replay.lanes].sort((a, b) => a.left - b.left);
    this.lanes = lanes;
    // The lanes' extent (edge lines) and the paved surface: the lanes plus wherever vehicles
    // drove outside them (ramps, shoulders: NGSIM merges US-101's ramp lanes into lane 6).
    if (!Number.isFinite(xMin)) { xMin = 0; xMax = 3.66; }
    this.laneLeft = lanes.length ? lanes[0].left : xMin - 1.83;
    this.laneRight = lanes.length ? lanes[lanes.length - 1].right : xMax + 1.83;
    this.roadLeft = Math.min(this.laneLeft, xMin - 1.2);
    this.roadRight = Math.max(this.laneRight, xMax + 1.2);
    this.yMin = Number.isFinite(yMin) ? yMin : 0;
    this.yMax = Number.isFinite(yMax) ? yMax : 100;
    // Vehicles with a full 3 s history, per frame: where a scene can be predicted.
    this.predictable = byFrame.map((ts, f) => ts.filter((t) => f - replay.vehicles[t].start >= HISTORY_FRAMES).length);
    /** The stretches of frames with nothing to predict (no vehicle has 3 s of history): [{ from, to }]. */
    this.emptyRuns = [];
    this.predictable.forEach((n, f) => {
      const run = this.emptyRuns[this.emptyRuns.length - 1];
      if (n) return;
      if (run && run.to === f - 1) run.to = f; else this.emptyRuns.push({ from: f, to: f });
    });
  }

  get name() { return this.replay.name; }

  /** Vehicles on the road at `frame`: { t (track), v (the track), i (index in it) }. */
  present(frame) {
    const ts = this.byFrame[frame] || [];
    return ts.map((t) => {
      const v = this.replay.vehicles[t];
      return { t, v, i: frame - v.start };
    });
  }

  /** The track of vehicle `id` holding `frame`, or null. */
  track(id, frame) {
    for (const t of this.byId.get(id) || []) {
      const v = this.replay.vehicles[t];
      const i = frame - v.start;
      if (i >= 0 && i < v.x.length) return { t, v, i };
    }
    return null;
  }

  /** True when vehicle `id` has a full 3 s history at `frame` (it can be predicted). */
  isPredictable(id, frame) {
    const tr = this.track(id, frame);
    return !!tr && tr.i >= HISTORY_FRAMES;
  }

  /**
   * The predictor's SceneInput at `frame`: every vehicle with a full 3 s history, 31 points at
   * 10 Hz, oldest first; its lane and size where known.
   */
  sceneAt(frame) {
    const agents = [];
    const seen = new Set();
    for (const { v, i } of this.present(frame)) {
      if (i < HISTORY_FRAMES || seen.has(v.id)) continue;
      seen.add(v.id);
      const history = [];
      for (let k = i - HISTORY_FRAMES; k <= i; k++) history.push([v.x[k], v.y[k]]);
      const a = { id: v.id, history };
      if (Array.isArray(v.lane) && v.lane[i] >= 1) a.lane = v.lane[i];
      if (v.length > 0) a.length = v.length;
      if (v.width > 0) a.width = v.width;
      agents.push(a);
    }
    return { agents, frame };
  }

  /**
   * The scene of planning-aware MFRBP at `frame`: sceneAt's, with the road's lanes (for
   * lane changes and the road's extent) and the ego's recorded future (its plan "recorded").
   */
  planningSceneAt(frame, ego) {
    const scene = this.sceneAt(frame);
    const a = scene.agents.find((x) => x.id === ego);
    const future = this.recordedPlan(ego, frame);
    if (a && future.length) a.future = future;
    if (this.lanes.length) scene.lanes = this.lanes.map(({ id, left, center, right }) => ({ id, left, center, right }));
    return scene;
  }

  /** A vehicle's recorded future at 5 Hz from t + 0.2 s (<= 25 points): the ego's plan "recorded". */
  recordedPlan(id, frame) {
    const tr = this.track(id, frame);
    if (!tr) return [];
    const plan = [];
    for (let k = tr.i + 2; k <= tr.i + HORIZON_FRAMES && k < tr.v.x.length; k += 2) plan.push([tr.v.x[k], tr.v.y[k]]);
    return plan;
  }

  /** Recorded future of a track from index i (10 Hz, up to 5 s, current point excluded). */
  futureOf(v, i) {
    const out = [];
    for (let k = i + 1; k <= i + HORIZON_FRAMES && k < v.x.length; k++) out.push([v.x[k], v.y[k]]);
    return out;
  }

  /** A frame to open on: the first whose predictable vehicles are at least 80 % of the busiest. */
  defaultFrame() {
    const max = Math.max(0, ...this.predictable);
    if (max === 0) return Math.min(this.frames - 1, HISTORY_FRAMES);
    return this.predictable.findIndex((n) => n >= 0.8 * max);
  }

  /** True when vehicle `id` can be the ego at `frame`: a full 3 s history and a recorded future. */
  canLead(id, frame) {
    const tr = this.track(id, frame);
    return !!tr && tr.i >= HISTORY_FRAMES && tr.i < tr.v.x.length - 1;
  }

  /**
   * An ego the page picks itself (on opening, or when the ego's track ends): of the vehicles
   * that can be the ego at `frame`, those within `radiusM` of `near` ({ x, y }; default the
   * middle of the traffic), else the 3 nearest, the one whose recorded track lasts longest,
   * so that it stays the ego for long. Null when there is none.
   */
  pickEgo(frame, near = null, radiusM = 60) {
    const cands = this.present(frame).filter(({ v, i }) => i >= HISTORY_FRAMES && i < v.x.length - 1)
      .map(({ v, i }) => ({ id: v.id, x: v.x[i], y: v.y[i], left: v.x.length - 1 - i }));
    if (!cands.length) return null;
    if (!near) {
      const mid = (xs) => [...xs].sort((a, b) => a - b)[xs.length >> 1];
      near = { x: mid(cands.map((c) => c.x)), y: mid(cands.map((c) => c.y)) };
    }
    for (const c of cands) c.d = Math.hypot(c.x - near.x, c.y - near.y);
    cands.sort((a, b) => a.d - b.d);
    const within = cands.filter((c) => c.d <= radiusM);
    const pool = within.length ? within : cands.slice(0, 3);
    pool.sort((a, b) => b.left - a.left || a.d - b.d);
    return pool[0].id;
  }

  /**
   * The ego at `frame` of a page whose ego is `id` (keepEgo, actions.js): `id` while it can
   * be; else the vehicle picked near where it was last (pickEgo; null when there is none),
   * with why `id` was lost: { id, lost }.
   */
  egoAt(id, frame, radiusM) {
    const lost = this.egoLost(id, frame);
    return lost ? { id: this.pickEgo(frame, lost.at, radiusM), lost } : { id, lost: null };
  }

  /**
   * Why vehicle `id` cannot be the ego at `frame`, and where it was last: { why, at: { x, y } }
   * (its track's nearest point), or null when it can be.
   */
  egoLost(id, frame) {
    if (this.canLead(id, frame)) return null;
    const tracks = (this.byId.get(id) || []).map((t) => this.replay.vehicles[t]);
    if (!tracks.length) return { why: `vehicle ${id} is not in this replay`, at: null };
    const gap = (v) => Math.max(v.start - frame, frame - (v.start + v.x.length - 1), 0);
    const v = tracks.reduce((a, b) => (gap(b) < gap(a) ? b : a));
    const end = v.start + v.x.length - 1;
    const k = Math.max(0, Math.min(v.x.length - 1, frame - v.start));
    const at = { x: v.x[k], y: v.y[k] };
    if (frame >= end) return { why: `ego ${id}'s recorded track ends at frame ${end}`, at };
    if (frame < v.start) return { why: `ego ${id}'s recorded track starts at frame ${v.start}`, at };
    return { why: `ego ${id} has ${(k * this.frameS).toFixed(1)} s of history at frame ${frame} (3 s needed)`, at };
  }

  /** The first frame at or after `frame` with something to predict (frames - 1 when none). */
  nextBusy(frame) {
    for (let f = frame; f < this.frames; f++) if (this.predictable[f]) return f;
    return this.frames - 1;
  }
}

/** Heading (radians, 0 = along +y, positive toward +x) from the last 0.5 s of a track. */
export function headingOf(v, i) {
  const [a, b] = span(v, i);
  const dx = v.x[b] - v.x[a], dy = v.y[b] - v.y[a];
  if (Math.hypot(dx, dy) < 0.5) return 0;
  return Math.max(-0.6, Math.min(0.6, Math.atan2(dx, dy)));
}

/** Speed (m/s) over the last 0.5 s (or the next, at a track's start). */
export function speedOf(v, i, frameS = FRAME_S) {
  const [a, b] = span(v, i);
  if (b === a) return 0;
  return Math.hypot(v.x[b] - v.x[a], v.y[b] - v.y[a]) / ((b - a) * frameS);
}

/** Track indices of the 0.5 s ending at i, or starting at i where the track is younger. */
function span(v, i) {
  return i >= 5 ? [i - 5, i] : [i, Math.min(v.x.length - 1, i + 5)];
}

/**
 * Displacement errors of predictions made at `frame` against the recorded futures:
 * perAgent id -> [e1..e5] (metres, null where the future is not recorded that far) and per
 * second h the RMSE over the agents with a known future (the ego's plan, being the ground
 * truth, is left out).
 */
export function errorsOf(index, frame, predictions) {
  const perAgent = new Map();
  const sums = [0, 0, 0, 0, 0], counts = [0, 0, 0, 0, 0];
  for (const p of predictions) {
    const tr = index.track(p.id, frame);
    if (!tr) continue;
    const errs = SECOND_INDICES.map((pi, h) => {
      const k = tr.i + 10 * (h + 1);
      if (k >= tr.v.x.length || !p.mean[pi]) return null;
      return Math.hypot(p.mean[pi][0] - tr.v.x[k], p.mean[pi][1] - tr.v.y[k]);
    });
    perAgent.set(p.id, errs);
    if (p.policy === 'plan') continue;
    errs.forEach((e, h) => {
      if (e !== null) { sums[h] += e * e; counts[h] += 1; }
    });
  }
  const rmse = sums.map((s, h) => (counts[h] ? Math.sqrt(s / counts[h]) : null));
  return { perAgent, rmse, counts, sq: sums };
}
