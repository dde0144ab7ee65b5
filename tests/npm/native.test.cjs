// The package's predictions equal the native library's (`mfrbp predict`) within 1e-4 m (1e-3 m with the reactive step).
const { test } = require("node:test");
const assert = require("node:assert");
const { execFileSync } = require("node:child_process");
const fs = require("node:fs");
const path = require("node:path");
const { Predictor } = require("mfrbp");

// A scene made in code: 30 agents on 5 lanes with curving, accelerating histories.
function scene() {
  const agents = [];
  for (let i = 0; i < 30; i++) {
    const lane = (i % 5) + 1;
    const y0 = 12 * Math.floor(i / 5) + 3 * Math.sin(i);
    const v = 15 + (i % 7);
    const history = Array.from({ length: 16 }, (_, k) => {
      const t = (k - 15) * 0.2;
      return [3.66 * lane - 1.83 + 0.05 * t * t * ((i % 3) - 1), y0 + v * t + 0.3 * t * t];
    });
    agents.push({ id: 100 + i, history, lane, length: 4.5, width: 1.8 });
  }
  return { agents };
}

// The ego's plan: 10 points at 5 Hz straight ahead at 20 m/s.
function planAhead(agent) {
  const [x, y] = agent.history[15];
  return Array.from({ length: 10 }, (_, k) => [x, y + 4 * (k + 1)]);
}

// The agents of a replay (readNgsim's output) with 3 s of track at `frame`, as the page sends them.
function sceneOfReplay(replay, frame) {
  const agents = [];
  for (const v of replay.vehicles) {
    const i = frame - v.start;
    if (i < 30 || i >= v.x.length) continue;
    const history = [];
    for (let k = i - 30; k <= i; k++) history.push([v.x[k], v.y[k]]);
    agents.push({ id: v.id, history, lane: v.lane[i], length: v.length, width: v.width });
  }
  return { agents };
}

// Real scenes where NGSIM data is present: the busiest frame of the busiest replay of each file.
function realScenes() {
  const dir = process.env.NGSIM_DIR || path.join(process.env.MFRBP_ROOT || "", "..", "shared", "ngsim");
  if (!fs.existsSync(dir)) {
    console.log(`# no NGSIM data in ${dir}: real scenes skipped`);
    return [];
  }
  const { readNgsim } = require("mfrbp");
  return fs.readdirSync(dir).filter((n) => /\.(csv|txt)(\.gz)?$/i.test(n)).map((name) => {
    const replay = readNgsim(fs.readFileSync(path.join(dir, name)), name, { maxSeconds: 60 })[0];
    let best = { agents: [] };
    for (let f = 30; f < replay.frames; f += 25) {
      const s = sceneOfReplay(replay, f);
      if (s.agents.length > best.agents.length) best = s;
    }
    return [name, best];
  }).filter(([, s]) => s.agents.length > 1);
}

// The reactive step (the default) integrates IDM car following over 25 steps; its sensitivity
// to the gap amplifies the networks' last-bit wasm/native differences (measured up to 2e-4 m),
// so its predictions are held to 1e-3 m and the learned ones ("reactive": false) to 1e-4 m.
function compare(label, s, options, p) {
  const learned = compareWithin(label, s, { ...options, reactive: false }, p, 1e-4);
  const reactive = compareWithin(label, s, options, p, 1e-3);
  return learned[0] >= reactive[0] ? learned : reactive;
}

function compareWithin(label, s, options, p, tolerance) {
  const file = path.join(process.cwd(), "scene.json");
  fs.writeFileSync(file, JSON.stringify(s));
  const native = JSON.parse(execFileSync(process.env.MFRBP_BIN, ["predict", "--scene", file, "--options", JSON.stringify(options)]).toString());
  const wasm = p.predict(s, options);
  assert.strictEqual(wasm.length, native.length);
  let worst = 0;
  const cmp = (a, b) => { for (let i = 0; i < a.length; i++) for (let j = 0; j < a[i].length; j++) worst = Math.max(worst, Math.abs(a[i][j] - b[i][j])); };
  wasm.forEach((a, i) => {
    const b = native[i];
    assert.strictEqual(a.id, b.id);
    assert.strictEqual(a.level, b.level);
    assert.strictEqual(a.policy, b.policy);
    cmp(a.mean, b.mean);
    cmp(a.sigma, b.sigma);
    (a.modes || []).forEach((m, k) => { cmp(m.mean, b.modes[k].mean); worst = Math.max(worst, Math.abs(m.probability - b.modes[k].probability)); });
  });
  const kind = options.reactive === false ? "learned" : "reactive";
  assert.ok(worst < tolerance, `${label}, ${options.configuration} (${kind}): wasm and native differ by ${worst}`);
  return [worst, `${label}, ${options.configuration} (${kind})`];
}

test("wasm predictions equal native predictions within 1e-4 (learned) and 1e-3 m (reactive)", (t) => {
  const p = new Predictor();
  const s = scene();
  let largest = [0, ""];
  const check = (...args) => { const r = compare(...args); if (r[0] > largest[0]) largest = r; };
  for (const options of [
    { configuration: "rbp", allModes: true },
    { configuration: "mfrbp", ego: 112, rangeM: 40 },
    { configuration: "planning", ego: 112, rangeM: 40, plan: planAhead(s.agents[12]) },
  ]) {
    check("made in code", s, options, p);
  }
  const reals = realScenes();
  t.diagnostic(`real NGSIM scenes compared: ${reals.map(([n, r]) => `${n} (${r.agents.length} agents)`).join(", ") || "none"}`);
  for (const [name, real] of reals) {
    const ego = real.agents[Math.floor(real.agents.length / 2)];
    for (const options of [
      { configuration: "rbp" },
      { configuration: "mfrbp", ego: ego.id, rangeM: 60 },
      { configuration: "planning", ego: ego.id, rangeM: 60, plan: planAhead(ego) },
    ]) {
      check(`${name} (${real.agents.length} agents)`, real, options, p);
    }
  }
  t.diagnostic(`largest wasm-native difference: ${largest[0].toExponential(2)} m (${largest[1]})`);
});

test("plan session updates equal native predictions of the same plan within 1e-4", (t) => {
  const p = new Predictor();
  const cases = [["made in code", scene(), 112]];
  for (const [name, real] of realScenes()) cases.push([name, real, real.agents[Math.floor(real.agents.length / 2)].id]);
  let worst = 0;
  let updates = 0;
  for (const [label, s, ego] of cases) {
    const agent = s.agents.find((a) => a.id === ego);
    const [x, y] = agent.history[agent.history.length - 1];
    const options = { configuration: "planning", ego, rangeM: 60, maxLevel: 2, allLevels: true, plan: { kind: "keepLane" } };
    const session = p.prepare(s, options);
    for (const plan of [{ kind: "brake", accelMps2: 2 }, { kind: "drag", end: [x, y + 90], mid: [x, y + 45] }, planAhead(agent)]) {
      let update;
      try {
        update = session.updatePlan(plan);
      } catch (e) {
        // A real scene's ego may sit where a maneuver leaves the road: the same error natively.
        assert.match(String(e), /off the road|no lane|backwards/, `${label}: ${e}`);
        continue;
      }
      const file = path.join(process.cwd(), "plan-scene.json");
      fs.writeFileSync(file, JSON.stringify(s));
      const native = JSON.parse(execFileSync(process.env.MFRBP_BIN, ["predict", "--scene", file, "--options", JSON.stringify({ ...options, plan })]).toString());
      assert.strictEqual(update.agents.length, native.length);
      update.agents.forEach((a, i) => {
        assert.strictEqual(a.id, native[i].id);
        a.levels.forEach((l, k) => l.mean.forEach((m, j) => { worst = Math.max(worst, Math.abs(m[0] - native[i].levels[k].mean[j][0]), Math.abs(m[1] - native[i].levels[k].mean[j][1])); }));
      });
      assert.deepStrictEqual(update.recomputed[0], [ego]);
      updates += 1;
    }
  }
  assert.ok(updates >= 3, `${updates} updates compared`);
  assert.ok(worst < 1e-4, `wasm plan updates and native predictions differ by ${worst}`);
  t.diagnostic(`${updates} plan updates compared with native predictions; largest difference ${worst.toExponential(2)} m`);
});
