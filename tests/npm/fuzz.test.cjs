// The JS API under fuzz, from the npm package as a user imports it: 10,000 generated bad
// calls of predict, readNgsim and a plan session's updatePlan (wrong types, missing and extra fields, typed arrays, huge
// arrays, numbers out of range). Each one must throw a JS Error whose message names the
// field it is about, none may trap (WebAssembly.RuntimeError), the same Predictor must then
// answer a good call exactly as before, and wasm memory must stay within a bound.
// FUZZ_CALLS (default 10000) and FUZZ_SEED (default 1) change the run.
const { test } = require("node:test");
const { execFileSync } = require("node:child_process");
const fs = require("node:fs");
const os = require("node:os");
const path = require("node:path");
const assert = require("node:assert");
const { mfrbp, wasmBytes, MB } = require("./wasm-memory.cjs");
const { Predictor, readNgsim } = mfrbp;

const CALLS = Number(process.env.FUZZ_CALLS || 10000);
const SEED = Number(process.env.FUZZ_SEED || 1);
/** Wasm memory may grow by at most this much over the run (the largest bad input read). */
const MEMORY_BOUND = 32 * MB;

// A small deterministic generator (xorshift32), so that a failure can be replayed.
let state = SEED >>> 0 || 1;
function rand() {
  state ^= state << 13;
  state >>>= 0;
  state ^= state >>> 17;
  state ^= state << 5;
  state >>>= 0;
  return state / 2 ** 32;
}
const pick = (xs) => xs[Math.floor(rand() * xs.length)];
const int = (n) => Math.floor(rand() * n);

function history(x, y0, n = 16) {
  return Array.from({ length: n }, (_, k) => [x, y0 + 4 * (k - n + 1) * (16 / n)]);
}
function goodScene(n = 6) {
  const agents = [];
  for (let i = 0; i < n; i++) {
    const lane = (i % 3) + 1;
    agents.push({ id: i + 1, history: history(3.66 * lane - 1.83, 15 * Math.floor(i / 3)), lane, length: 4.5, width: 1.8 });
  }
  return { agents };
}
const GOOD_OPTIONS = [
  { configuration: "rbp" },
  { configuration: "mfrbp", ego: 2, rangeM: 60 },
  { configuration: "planning", ego: 2, rangeM: 60, plan: [[5.49, 4], [5.49, 8]] },
];
const clone = (v) => JSON.parse(JSON.stringify(v));

// Values of the wrong kind for any field.
const WRONG = [undefined, null, true, "x", "", 7, -1, 1.5, NaN, Infinity, -Infinity, 10n, [], [1], {}, { a: 1 }, () => 1, Symbol("s"), new Date(0), new Map(), new Float64Array(2), new Uint8Array(16)];
// Large arrays, made once: past every limit (1000 agents, 31 history points, 25 plan points).
const HUGE_AGENTS = Array.from({ length: 10000 }, (_, i) => ({ id: i + 1, history: history(1.83, 0) }));
const HUGE_HISTORY = Array.from({ length: 100000 }, () => [1.83, 0]);

// Each case: [the field its message must name, a function making the call]. Values that are
// acceptable for a field (null for an optional one, say) are left out of its list.
function sceneCase() {
  const s = goodScene(1 + int(8));
  const a = s.agents[int(s.agents.length)];
  const o = clone(pick(GOOD_OPTIONS));
  // The scene passed is `s` unless one is given (undefined included).
  const call = (field, ...scene) => [field, () => PREDICTOR.predict(scene.length ? scene[0] : s, o)];
  switch (int(15)) {
    case 0:
      return call("scene", pick([undefined, null, true, "x", 7, [], () => 1, Symbol("s"), 10n, new Uint8Array(4)]));
    case 1:
      s.agents = pick([...WRONG.filter((v) => !Array.isArray(v) || v.length > 0), [], HUGE_AGENTS, [null], [7]]);
      return call("agents");
    case 2:
      delete s.agents;
      return call("agents");
    case 3:
      a.id = pick([undefined, null, -1, 1.5, "1", NaN, Infinity, 2 ** 32, 1e20, [], {}]);
      if (a.id === undefined) delete a.id;
      return call("id");
    case 4:
      a.id = s.agents[int(s.agents.length)].id;
      if (s.agents.length < 2 || s.agents.filter((b) => b.id === a.id).length < 2) s.agents.push({ ...clone(a) });
      return call("id");
    case 5:
      a.history = pick([undefined, null, "x", 5, {}, [], HUGE_HISTORY, new Float32Array(32), new Uint8Array(32)]);
      if (a.history === undefined) delete a.history;
      return call("history");
    case 6: {
      const n = pick([1, 2, 15, 17, 30, 32, 40].concat(Array.from({ length: 8 }, () => int(64)).filter((k) => k !== 16 && k !== 31)));
      a.history = history(1.83, 0, n);
      return call("history");
    }
    case 7: {
      const k = int(a.history.length);
      a.history[k] = pick([[1], [1, 2, 3], ["a", 1], [NaN, 1], [1, Infinity], [null, 1], [1e39, 0], { x: 1, y: 2 }, Float64Array.of(1, 2, 3), "1,2", 5, null]);
      return call("history");
    }
    case 8:
      a.lane = pick([0, -1, 256, 1.5, "2", NaN, true, [], {}]);
      return call("lane");
    case 9:
      a.length = pick([-1, NaN, Infinity, -Infinity, "4.5", [], {}, true]);
      return call("length");
    case 10:
      a.width = pick([-1, NaN, Infinity, "1.8", [], {}]);
      return call("width");
    case 11:
      s.frame = pick([-1, 1.5, "x", 2 ** 32, NaN, [], {}, true]);
      return call("frame");
    case 14: {
      // Values that run code or cannot be written as JSON: the scene as a whole is named.
      const k = int(5);
      if (k === 0) Object.defineProperty(a, "history", { get() { throw new Error("a getter that throws"); }, enumerable: true });
      if (k === 1) return call("scene", new Proxy(s, { ownKeys() { throw new Error("a proxy that throws"); } }));
      if (k === 2) s.agents.push(s);
      if (k === 3) Object.defineProperty(a, "id", { get() { throw new Error("an id getter that throws"); }, enumerable: true });
      if (k === 4) a.toJSON = () => { throw new Error("toJSON throws"); };
      return call("scene");
    }
    case 12: {
      const extra = pick(["foo", "velocity", "Id", "historyM", "__proto__x"]);
      a[extra] = 1;
      return call(extra);
    }
    default: {
      const extra = pick(["bogus", "egoId", "agent"]);
      s[extra] = [];
      return call(extra);
    }
  }
}

function optionsCase() {
  const s = goodScene(6);
  const o = clone(pick(GOOD_OPTIONS));
  const call = (field, ...options) => [field, () => PREDICTOR.predict(s, options.length ? options[0] : o)];
  switch (int(10)) {
    case 0:
      return call("options", pick([undefined, null, 5, "rbp", [], true, () => 1, 1n]));
    case 1:
      o.configuration = pick([undefined, "RBP", "", "mfrbp2", 5, null, ["rbp"], {}]);
      if (o.configuration === undefined) delete o.configuration;
      return call("configuration");
    case 2:
      o.configuration = pick(["mfrbp", "planning"]);
      o.plan = [[5.49, 4]];
      o.rangeM = 60;
      o.ego = pick([undefined, -1, 1.5, "2", NaN, 2 ** 32, [], {}, 424242]);
      if (o.ego === undefined) delete o.ego;
      return call("ego");
    case 3:
      o.rangeM = pick([NaN, -1, 0, 1000.5, 1e9, Infinity, -Infinity, "60", [], {}, true]);
      return call("rangeM");
    case 4:
      o.configuration = pick(["mfrbp", "planning"]);
      o.ego = 2;
      o.plan = [[5.49, 4]];
      delete o.rangeM;
      return call("rangeM");
    case 5:
      o.configuration = "planning";
      o.ego = 2;
      o.rangeM = 60;
      o.plan = pick([undefined, [], "x", 5, {}, [[NaN, 1]], [[1]], [[1, 2, 3]], [["a", 1]], Array.from({ length: 26 }, () => [5.49, 4]), HUGE_HISTORY, new Float64Array(4)]);
      if (o.plan === undefined) delete o.plan;
      return call("plan");
    case 6:
      o.maxLevel = pick([9, 100, -1, 1.5, "1", NaN, 1e20, 2 ** 53, [], {}, true]);
      return call("maxLevel");
    case 7:
      o.allModes = pick(["yes", 1, 0, [], {}, "true"]);
      return call("allModes");
    default: {
      const extra = pick(["bogus", "range", "max_level", "Ego"]);
      o[extra] = 1;
      return call(extra);
    }
  }
}

// A plan session's updatePlan with a bad plan: the message names the plan (or the field it
// does not know); the session must go on as it was.
const KINDS = ["keepLane", "laneChange", "brake", "speedUp", "drag", "recorded", "points"];
function planCase() {
  const call = (field, plan) => [field, () => SESSION.updatePlan(plan)];
  switch (int(6)) {
    case 0:
      return call("plan", pick([undefined, null, 5, "x", "", true, {}, () => 1, 7n, Symbol("s"), new Float64Array(4), new Uint8Array(8), [], HUGE_HISTORY]));
    case 1: {
      const points = Array.from({ length: 1 + int(30) }, (_, k) => [5.49, 4 * (k + 1)]);
      if (points.length <= 25) points[int(points.length)] = pick([[NaN, 1], [1, Infinity], [1], [1, 2, 3], ["a", 1], null, 5, { x: 1, y: 2 }, Float64Array.of(1, 2, 3)]);
      return call("plan", points);
    }
    case 2:
      return call("plan", { kind: pick([undefined, "", "fly", "Brake", 5, null, [], {}]) });
    case 3: {
      const [kind, field, values] = pick([
        ["brake", "accelMps2", [-1, 0, 0.1, 9, 1e9, NaN, Infinity, "3", [], {}, true]],
        ["speedUp", "accelMps2", [-1, 0, 9, NaN, "x", []]],
        ["laneChange", "direction", ["up", "", 5, null, [], {}]],
        ["laneChange", "durationS", [-2, 0, 0.5, 11, 1e9, NaN, "4", []]],
        ["drag", "end", [5, "x", [], [1], [NaN, 1], {}]],
      ]);
      const plan = { kind, [field]: pick(values) };
      if (kind === "laneChange" && field === "durationS") plan.direction = "left";
      return call("plan", plan);
    }
    case 4: {
      const extra = pick(["bogus", "Kind", "accel", "points2", "durationMs"]);
      return call(extra, { kind: pick(["keepLane", "brake", "speedUp"]), [extra]: 1 });
    }
    default: {
      // Values that run code: the plan as a whole is named.
      const plan = { kind: pick(KINDS) };
      if (int(2)) Object.defineProperty(plan, "kind", { get() { throw new Error("a getter that throws"); }, enumerable: true });
      else plan.toJSON = () => { throw new Error("toJSON throws"); };
      return call("plan", plan);
    }
  }
}

// A good NGSIM file, made at run time by the CLI's synthetic generator (MFRBP_BIN, which
// tests/npm.sh sets): no rows are kept in this file.
function synthesized() {
  const bin = process.env.MFRBP_BIN;
  if (!bin) throw new Error("set MFRBP_BIN to the mfrbp CLI (tests/npm.sh does): the fuzz's good NGSIM file comes from `mfrbp synth`");
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "mfrbp-fuzz-"));
  try {
    execFileSync(bin, ["synth", "--out", path.join(dir, "good.csv"), "--rows", "40", "--seed", "1"]);
    return fs.readFileSync(path.join(dir, "good.csv"));
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
}
const GOOD_FILE = synthesized();
const HEADER = GOOD_FILE.subarray(0, GOOD_FILE.indexOf(10) + 1);
function readCase() {
  const name = `fuzz-${int(1000)}.csv`;
  const good = GOOD_FILE;
  const call = (field, bytes, options) => [field, () => readNgsim(bytes, name, options)];
  switch (int(6)) {
    case 0:
      return call("bytes", pick([undefined, null, 5, "abc", [1, 2, 3], {}, true, new Float32Array(4), new DataView(new ArrayBuffer(4)), Symbol("s")]));
    case 1: {
      // Random bytes, sometimes behind a gzip header or the CSV header: the file is named.
      const body = Buffer.from(Array.from({ length: int(4096) }, () => int(256)));
      const head = pick([Buffer.alloc(0), Buffer.from([0x1f, 0x8b, 8, 0]), HEADER]);
      return call(name, Buffer.concat([head, body]));
    }
    case 2: {
      // A good file, one byte of it changed to one that breaks its row (a letter in a number
      // field, a line break inside a row, or a non-UTF-8 byte).
      const bytes = Buffer.from(good);
      bytes[HEADER.length + int(good.length - HEADER.length - 3)] = pick([0x78, 0xff, 0x2c]);
      return [name, () => readNgsim(bytes, name), true];
    }
    case 3:
      return call("options", good, pick([5, "x", [], true, () => 1, 1n]));
    case 4: {
      const [field, value] = pick([
        ["maxSeconds", pick([NaN, -1, 0, 0.01, "60", [], {}, Infinity, true])],
        ["lenient", pick(["yes", 1, [], {}])],
        ["location", pick([5, [], {}, true])],
        ["bogus", 1],
      ]);
      return call(field, good, { [field]: value });
    }
    default:
      return call("bytes", pick([new Float64Array(8), new Int32Array(2), new DataView(new ArrayBuffer(8)), "x".repeat(100)]));
  }
}

let PREDICTOR, SESSION;

test(`${CALLS} bad calls: each a JS Error naming its field, no trap, the Predictor intact, memory bounded`, () => {
  PREDICTOR = new Predictor();
  const before = GOOD_OPTIONS.map((o) => PREDICTOR.predict(goodScene(), o));
  SESSION = PREDICTOR.prepare(goodScene(), { configuration: "planning", ego: 2, rangeM: 60, plan: { kind: "keepLane" } });
  const sessionBefore = SESSION.predictions();
  const memoryBefore = wasmBytes();
  const problems = [];
  let traps = 0, errors = 0, accepted = 0;
  const seen = new Map();
  for (let i = 0; i < CALLS; i++) {
    const [field, call, mayPass] = pick([sceneCase, sceneCase, optionsCase, readCase, planCase])();
    let result;
    try {
      result = call();
    } catch (e) {
      if (e instanceof WebAssembly.RuntimeError || /unreachable|RuntimeError/.test(String(e && e.message))) {
        traps++;
        problems.push(`call ${i} (${field}): a wasm trap: ${e}`);
      } else if (!(e instanceof Error)) {
        problems.push(`call ${i} (${field}): threw ${typeof e}, not an Error`);
      } else if (!e.message.includes(field)) {
        problems.push(`call ${i}: the message does not name ${field}: ${e.message}`);
      } else {
        errors++;
        const key = field.startsWith("fuzz-") ? "(the file)" : field;
        seen.set(key, (seen.get(key) || 0) + 1);
      }
      continue;
    }
    // A changed byte may leave a readable file (a digit for a digit): accepted, and fine.
    if (mayPass) {
      accepted++;
    } else {
      problems.push(`call ${i} (${field}): accepted, returned ${JSON.stringify(result)?.slice(0, 120)}`);
    }
  }
  // A file over readNgsim's limit: refused before it is copied into wasm memory.
  const memoryBeforeBig = wasmBytes();
  assert.throws(() => readNgsim(Buffer.alloc(600 * MB), "big.csv"), /big\.csv: the file is 600\.0 MB; readNgsim takes at most 512 MB/);
  assert.strictEqual(wasmBytes(), memoryBeforeBig, "a file over the limit is refused before it is copied into wasm memory");
  const memoryAfter = wasmBytes();
  const after = GOOD_OPTIONS.map((o) => PREDICTOR.predict(goodScene(), o));
  console.log(`# ${CALLS} bad calls (seed ${SEED}): ${errors} Errors naming their field, ${accepted} changed files still readable, ${traps} traps, ${problems.length} problems`);
  console.log(`# fields: ${[...seen.entries()].sort((a, b) => b[1] - a[1]).map(([f, n]) => `${f} ${n}`).join(", ")}`);
  console.log(`# wasm memory: ${(memoryBefore / MB).toFixed(1)} MB before, ${(memoryAfter / MB).toFixed(1)} MB after (bound: +${MEMORY_BOUND / MB} MB)`);
  assert.deepStrictEqual(problems.slice(0, 20), [], `${problems.length} problems`);
  assert.strictEqual(traps, 0);
  assert.deepStrictEqual(after, before, "the same Predictor answers a good call as before the fuzz");
  assert.deepStrictEqual(SESSION.predictions(), sessionBefore, "every bad plan left the plan session as it was");
  assert.ok(SESSION.updatePlan({ kind: "brake" }).agents.length > 0, "the plan session takes a good plan after the fuzz");
  assert.ok(memoryAfter - memoryBefore <= MEMORY_BOUND, `wasm memory grew by ${((memoryAfter - memoryBefore) / MB).toFixed(1)} MB`);
});
