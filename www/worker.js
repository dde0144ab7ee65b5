// The page's inference worker (a module Web Worker): loads the wasm package with its
// embedded weights once, then answers
//   { type: 'predict', id, scene, options, session } -> { type: 'prediction', id, predictions, ms, op, recomputed, wasmBytes }
//   { type: 'parse', id, name, bytes }               -> { type: 'replays', id, replays, ms, wasmBytes }
//   { type: 'weights', id, embedded, config, csp, fccsp } -> { type: 'weights', id, ms, wasmBytes }
//   { type: 'risk', id, session, scene, ego, plan, alternatives } -> { type: 'risks', id, current, alternatives, ms }
//     (the plan's risk, planRisk, for the session's plan and each alternative plan)
// (a weight set's config.json text and safetensors bytes, or back to the embedded weights)
// and { type: 'error', id, op, message } when the library throws. `ms` is measured here,
// around the library call only (no messaging, no serialisation to the page); `wasmBytes` is
// the size of the wasm memory after it (the page's soak samples it).
// A planning request names its `session` (the scene and settings but the plan): the worker
// keeps that scene's PlanSession, and a request for the same session with another plan is
// answered by `updatePlan` (op 'update': only the agents the plan reaches are recomputed,
// `recomputed` lists them per level), any other by `prepare` (op 'prepare') or `predict'.
// A wasm trap (RuntimeError, e.g. "unreachable") leaves the library's memory in an unknown
// state: the worker then answers { type: 'broken', id, op, message } and nothing more, and
// the page (predict.js) replaces it. Opened with ?test (worker.js?test), it also takes
// { type: 'crash', how: 'throw' | 'trap' | 'hang' }, the page tests' way to crash it.

import init, { Predictor, readNgsim, planRisk } from './pkg/mfrbp.js';

const TEST = new URLSearchParams(self.location.search).has('test');

let wasm = null; // the instance's exports: its memory
let embedded = null; // kept, to go back to without rebuilding
let predictor = null;
let session = null; // { key, plans: PlanSession }
let broken = null; // the trap's message, once one happened

const ready = (async () => {
  const t0 = performance.now();
  wasm = await init({ module_or_path: new URL('./pkg/mfrbp_bg.wasm', import.meta.url) });
  const t1 = performance.now();
  embedded = new Predictor();
  predictor = embedded;
  postMessage({ type: 'ready', compileMs: t1 - t0, modelMs: performance.now() - t1, wasmBytes: wasmBytes() });
})().catch((e) => {
  postMessage({ type: 'fatal', message: messageOf(e) });
  throw e;
});

function messageOf(e) {
  if (e instanceof Error) return e.message || String(e);
  return String(e);
}

function wasmBytes() {
  return wasm && wasm.memory ? wasm.memory.buffer.byteLength : null;
}

/** A trap, not an error the library returned: after it the instance cannot be trusted. */
function isTrap(e) {
  return e instanceof WebAssembly.RuntimeError || /\bunreachable\b|RuntimeError/.test(messageOf(e));
}

/** Runs one library call for request `msg`: its answer, an error naming what was wrong, or 'broken' on a trap. */
function answer(msg, op, call) {
  try {
    const t0 = performance.now();
    const out = call();
    postMessage({ ...out, id: msg.id, ms: performance.now() - t0, wasmBytes: wasmBytes() });
  } catch (e) {
    if (isTrap(e)) {
      broken = `${op}: ${messageOf(e)}`;
      postMessage({ type: 'broken', id: msg.id, op, message: broken });
    } else {
      postMessage({ type: 'error', id: msg.id, op, message: messageOf(e) });
    }
  }
}

self.onmessage = async (ev) => {
  const msg = ev.data;
  try {
    await ready;
  } catch {
    return; // 'fatal' was posted
  }
  if (broken) {
    postMessage({ type: 'broken', id: msg.id, op: msg.type, message: broken });
    return;
  }
  if (msg.type === 'predict') {
    answer(msg, 'predict', () => ({ type: 'prediction', ...predict(msg) }));
  } else if (msg.type === 'weights') {
    answer(msg, 'weights', () => { useWeights(msg); return { type: 'weights' }; }); // a refused set leaves the predictor in use
  } else if (msg.type === 'risk') {
    answer(msg, 'risk', () => ({ type: 'risks', ...risks(msg) }));
  } else if (msg.type === 'parse') {
    // The library's message names the file and line.
    answer(msg, 'parse', () => ({ type: 'replays', name: msg.name, replays: readNgsim(new Uint8Array(msg.bytes), msg.name, { maxSeconds: 120 }) }));
  } else if (msg.type === 'crash' && TEST) {
    crash(msg);
  }
};

/** Test only: an uncaught exception, a real wasm trap (through the same path as a library call), or a worker that never answers. */
function crash({ id, how }) {
  if (how === 'throw') setTimeout(() => { throw new Error('test crash: an uncaught exception in the worker'); });
  else if (how === 'trap') answer({ id }, 'crash', () => unreachable());
  else if (how === 'hang') for (;;) { /* busy: only terminate() ends it */ }
}

/** A one-function wasm module whose body is `unreachable`: calling it traps (WebAssembly.RuntimeError). */
function unreachable() {
  const bytes = new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0, 1, 4, 1, 96, 0, 0, 3, 2, 1, 0, 7, 5, 1, 1, 102, 0, 0, 10, 5, 1, 3, 0, 0, 11]);
  new WebAssembly.Instance(new WebAssembly.Module(bytes)).exports.f();
}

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

/**
 * The plan's risk (the library's planRisk) for the session's current plan and for each
 * alternative ({ token, plan }): each alternative through the session's updatePlan, the
 * session's plan put back after. A plan the library refuses is named, not an error.
 */
function risks({ session: key, scene, ego, plan, alternatives }) {
  if (!session || session.key !== key) throw new Error('risk: the plan session is not this scene\'s');
  const slim = (agents) => agents.map((a) => ({ id: a.id, mean: a.mean }));
  // The shown plan's predictions, as the session computes them (the session is at that plan).
  const current = planRisk(scene, slim(session.plans.updatePlan(plan).agents), ego);
  const out = [];
  try {
    for (const alt of alternatives) {
      let agents;
      try {
        agents = session.plans.updatePlan(alt.plan).agents;
      } catch (e) {
        if (isTrap(e)) throw e;
        out.push({ token: alt.token, refused: messageOf(e) });
        continue;
      }
      out.push({ token: alt.token, risk: planRisk(scene, slim(agents), ego) });
    }
  } finally {
    session.plans.updatePlan(plan); // the shown plan again (a trap propagates: the worker is broken)
  }
  return { current, alternatives: out };
}

/** Switches the predictor; a set the library refuses throws before anything changes. */
function useWeights({ embedded: back, config, csp, fccsp }) {
  const next = back ? embedded : Predictor.fromSafetensors(config, new Uint8Array(csp), new Uint8Array(fccsp));
  if (predictor !== embedded) predictor.free();
  predictor = next;
  if (session) session.plans.free();
  session = null; // made with the previous weights
}
