// The soak (soak.cjs) in short: four passes over every configuration; wasm memory flat after
// the first, the JS heap within its bound. The full 100,000 predictions: bash tests/npm/soak.sh
const { test } = require("node:test");
const assert = require("node:assert");
const { soak, report, CONFIGS } = require("./soak.cjs");

test(`soak: ${4 * CONFIGS.length} predictions across ${CONFIGS.length} configurations, memory flat`, () => {
  const { text, problems } = report(soak(4 * CONFIGS.length));
  console.log(text.replace(/^/gm, "# "));
  assert.deepStrictEqual(problems, []);
});
