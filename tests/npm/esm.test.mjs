// The npm package through Node's ES module entry (import), beside the CommonJS one (require):
// the same classes of one wasm instance, the same predictions, and init() for shared code.
import { test } from "node:test";
import assert from "node:assert";
import { createRequire } from "node:module";
import init, { initSync, Predictor, PlanSession, readNgsim } from "mfrbp";

const cjs = createRequire(import.meta.url)("mfrbp");

function scene(n) {
  const agents = [];
  for (let i = 0; i < n; i++) {
    const lane = (i % 3) + 1;
    const history = Array.from({ length: 16 }, (_, k) => [3.66 * lane - 1.83, 15 * Math.floor(i / 3) + 4 * (k - 15)]);
    agents.push({ id: i + 1, history, lane, length: 4.5, width: 1.8 });
  }
  return { agents };
}

test("import and require give the same instance's classes", async () => {
  assert.strictEqual(await init(), undefined);
  assert.strictEqual(initSync(), undefined);
  assert.strictEqual(Predictor, cjs.Predictor);
  assert.strictEqual(PlanSession, cjs.PlanSession);
  assert.strictEqual(readNgsim, cjs.readNgsim);
});

test("import predicts as require does", () => {
  const options = { configuration: "mfrbp", ego: 5, rangeM: 60 };
  const a = new Predictor().predict(scene(9), options);
  const b = new cjs.Predictor().predict(scene(9), options);
  assert.deepStrictEqual(a, b);
  assert.strictEqual(a.find((x) => x.id === 5).level, 1);
  const session = new Predictor().prepare(scene(9), { configuration: "planning", ego: 5, rangeM: 60, plan: { kind: "keepLane" } });
  assert.ok(session instanceof cjs.PlanSession);
  assert.ok(session.updatePlan({ kind: "brake", accelMps2: 3 }).agents.length > 0);
});
