// The page's inference worker (a module Web Worker): loads the wasm package with its
// embedded weights once, then answers
//   { type: 'predict', id, scene, options, session } -> { type: 'prediction', id, predictions, ms, op, recomputed }
//   { type: 'parse', id, name, bytes }               -> { type: 'replays', id, replays, ms }
//   { type: 'weights', id, embedded, config, csp, fccsp } -> { type: 'weights', id, ms }
// (a weight set's config.json text and safetensors bytes, or back to the embedded weights)
// and { type: 'error', id, op, message } when the library throws. `ms` is measured here,
// around the library call only (no messaging, no serialisation to the page).
// A planning request names its `session` (the scene and settings but the plan): the worker
// keeps that scene's PlanSession, and a request for the same session with another plan is
// answered by `updatePlan` (op 'update': only the agents the plan reaches are recomputed,
// `recomputed` lists them per level), any other by `prepare` (op 'prepare') or `predict'.

import init, { Predictor, readNgsim } from './pkg/mfrbp.js';

let embedded = null; // kept, to go back to without rebuilding
let predictor = null;
let session = null; // { key, plans: PlanSession }

const ready = (async () => {
  const t0 = performance.now();
  await init({ module_or_path: new URL('./pkg/mfrbp_bg.wasm', import.meta.url) });
  const t1 = performance.now();
  embedded = new Predictor();
  predictor = embedded;
  postMessage({ type: 'ready', compileMs: t1 - t0, modelMs: performance.now() - t1 });
})().catch((e) => {
  postMessage({ type: 'fatal', message: messageOf(e) });
  throw e;
});

function messageOf(e) {
  if (e instanceof Error) return e.message || String(e);
  return String(e);
}

self.onmessage = async (ev) => {
  const msg = ev.data;
  try {
    await ready;
  } catch {
    return; // 'fatal' was posted
  }
  if (msg.type === 'predict') {
    try {
      const t0 = performance.now();
      const { predictions, op, recomputed } = predict(msg);
      const ms = performance.now() - t0;
      postMessage({ type: 'prediction', id: msg.id, predictions, ms, op, recomputed });
    } catch (e) {
      postMessage({ type: 'error', id: msg.id, op: 'predict', message: messageOf(e) });
    }
  } else if (msg.type === 'weights') {
    try {
      const t0 = performance.now();
      useWeights(msg);
      postMessage({ type: 'weights', id: msg.id, ms: performance.now() - t0 });
    } catch (e) {
      postMessage({ type: 'error', id: msg.id, op: 'weights', message: messageOf(e) }); // the predictor in use stays
    }
  } else if (msg.type === 'parse') {
    try {
      const t0 = performance.now();
      const replays = readNgsim(new Uint8Array(msg.bytes), msg.name, { maxSeconds: 120 });
      postMessage({ type: 'replays', id: msg.id, name: msg.name, replays, ms: performance.now() - t0 });
    } catch (e) {
      postMessage({ type: 'error', id: msg.id, op: 'parse', message: messageOf(e) }); // the library's message names the file and line
    }
  }
};

/** A prediction: a plan update of the kept session, a new session, or a plain prediction. */
function predict({ scene, options, session: key }) {
  if (!key) return { predictions: predictor.predict(scene, options), op: 'predict', recomputed: null };
  if (session && session.key === key) {
    const u = session.plans.updatePlan(options.plan); // a bad plan throws and leaves the session as it was
    return { predictions: u.agents, op: 'update', recomputed: u.recomputed };
  }
  if (session) session.plans.free();
  session = null;
  const plans = predictor.prepare(scene, options);
  session = { key, plans };
  return { predictions: plans.predictions(), op: 'prepare', recomputed: null };
}

/** Switches the predictor; a set the library refuses throws before anything changes. */
function useWeights({ embedded: back, config, csp, fccsp }) {
  const next = back ? embedded : Predictor.fromSafetensors(config, new Uint8Array(csp), new Uint8Array(fccsp));
  if (predictor !== embedded) predictor.free();
  predictor = next;
  if (session) session.plans.free();
  session = null; // made with the previous weights
}
