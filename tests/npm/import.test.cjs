// The npm package as a user imports it: by its name, from a project that installed it.
const { test } = require("node:test");
const assert = require("node:assert");
const { Predictor } = require("mfrbp");

function scene(n) {
  const agents = [];
  for (let i = 0; i < n; i++) {
    const lane = (i % 3) + 1;
    const x = 3.66 * lane - 1.83;
    const y0 = 15 * Math.floor(i / 3);
    const history = Array.from({ length: 16 }, (_, k) => [x, y0 + 4 * (k - 15)]);
    agents.push({ id: i + 1, history, lane, length: 4.5, width: 1.8 });
  }
  return { agents };
}

test("predicts a scene with the embedded weights", () => {
  const p = new Predictor();
  const out = p.predict(scene(9), { configuration: "mfrbp", ego: 5, rangeM: 60 });
  assert.ok(out.length > 0);
  for (const a of out) {
    assert.strictEqual(a.mean.length, 25);
    assert.strictEqual(a.sigma.length, 25);
    assert.ok(["CV", "CSP", "FC-CSP"].includes(a.policy));
  }
  const ego = out.find((a) => a.id === 5);
  assert.strictEqual(ego.level, 1);
});

test("bad input throws an Error with a message", () => {
  const p = new Predictor();
  assert.throws(() => p.predict({ agents: [] }, { configuration: "rbp" }), /no agents/);
  assert.throws(() => p.predict(scene(3), { configuration: "mfrbp", ego: 42, rangeM: 60 }), /ego 42 is not in the scene/);
});
