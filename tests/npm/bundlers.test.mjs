// The package in a browser (tests/npm.sh runs this in the project that installed the tarball):
// one page (page/) built by Vite, webpack 5 and esbuild, and served without a bundler (an
// import map, init() and initSync() from bytes); each page in headless Chromium must predict
// what Node predicts with the same package.
import { test, before, after } from "node:test";
import assert from "node:assert";
import { createServer } from "node:http";
import { createRequire } from "node:module";
import { readFileSync, writeFileSync, existsSync, statSync } from "node:fs";
import { extname, join, resolve } from "node:path";
import { build as viteBuild, createServer as viteServer } from "vite";
import webpack from "webpack";
import { build as esbuild } from "esbuild";
import { chromium } from "playwright-core";

const require = createRequire(import.meta.url);
const { Predictor } = require("mfrbp");
const here = resolve(".");
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";

// 12 agents on 4 lanes, moving at different speeds (metres, 5 Hz).
function scene() {
  const agents = [];
  for (let i = 0; i < 12; i++) {
    const lane = (i % 4) + 1;
    const v = 14 + (i % 5);
    const y0 = 18 * Math.floor(i / 4) + 2 * Math.sin(i);
    const history = Array.from({ length: 16 }, (_, k) => [3.66 * lane - 1.83 + 0.02 * (k - 15) * ((i % 3) - 1), y0 + v * 0.2 * (k - 15)]);
    agents.push({ id: 10 + i, history, lane, length: 4.5, width: 1.8 });
  }
  return { agents, lanes: [1, 2, 3, 4].map((id) => ({ id, left: 3.66 * (id - 1), center: 3.66 * id - 1.83, right: 3.66 * id })) };
}
const cases = [
  { options: { configuration: "rbp" } },
  { options: { configuration: "mfrbp", ego: 15, rangeM: 40, maxLevel: 2, allModes: true } },
  { options: { configuration: "planning", ego: 15, rangeM: 60, plan: { kind: "keepLane" } }, update: { kind: "brake", accelMps2: 4 } },
];

let server;
let browser;
let origin;
const built = {};

before(async () => {
  const s = scene();
  writeFileSync("cases.json", JSON.stringify({ scene: s, cases }));
  // The package README's browser example, as a page of its own.
  const readme = readFileSync("node_modules/mfrbp/README.md", "utf8");
  writeFileSync("readme.html", `<!doctype html><meta charset="utf-8"><link rel="icon" href="data:,">\n${readme.match(/## Browser[\s\S]*?```html\n([\s\S]*?)```/)[1]}`);
  let t = Date.now();
  await viteBuild({ root: join(here, "page"), base: "./", logLevel: "warn", build: { outDir: join(here, "dist/vite"), emptyOutDir: true } });
  built.vite = Date.now() - t;
  t = Date.now();
  await new Promise((ok, fail) =>
    webpack({ mode: "production", context: join(here, "page"), entry: "./main.js", output: { path: join(here, "dist/webpack"), filename: "main.js" }, performance: { hints: false } },
      (err, stats) => (err || stats.hasErrors() ? fail(err || new Error(stats.toString("errors-only"))) : ok())));
  writeFileSync("dist/webpack/index.html", '<!doctype html><meta charset="utf-8"><link rel="icon" href="data:,"><title>mfrbp, webpack</title><script src="main.js"></script>\n');
  built.webpack = Date.now() - t;
  t = Date.now();
  await esbuild({ entryPoints: ["page/main-esbuild.js"], bundle: true, format: "esm", platform: "browser", outdir: "dist/esbuild", loader: { ".wasm": "file" }, logLevel: "warning" });
  writeFileSync("dist/esbuild/index.html", '<!doctype html><meta charset="utf-8"><link rel="icon" href="data:,"><title>mfrbp, esbuild</title><script type="module" src="./main-esbuild.js"></script>\n');
  built.esbuild = Date.now() - t;
  console.log(`built in ${built.vite} ms (Vite), ${built.webpack} ms (webpack), ${built.esbuild} ms (esbuild)`);

  const types = { ".html": "text/html", ".js": "text/javascript", ".mjs": "text/javascript", ".json": "application/json", ".wasm": "application/wasm" };
  server = createServer((req, res) => {
    const path = join(here, decodeURIComponent(new URL(req.url, "http://x").pathname));
    if (!path.startsWith(here) || !existsSync(path) || !statSync(path).isFile()) {
      res.writeHead(404).end();
      return;
    }
    res.writeHead(200, { "content-type": types[extname(path)] || "application/octet-stream" }).end(readFileSync(path));
  });
  await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
  origin = `http://127.0.0.1:${server.address().port}`;
  browser = await chromium.launch({ executablePath: CHROMIUM, args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"] });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.close();
});

function expected() {
  const p = new Predictor();
  const s = scene();
  return cases.map(({ options, update }) => (update ? p.prepare(s, options).updatePlan(update).agents : p.predict(s, options)));
}

/** The largest difference between two predictions' numbers; throws when their shapes differ. */
function maxDiff(a, b, where = "") {
  if (typeof a === "number" && typeof b === "number") return Math.abs(a - b);
  if (Array.isArray(a) && Array.isArray(b)) {
    assert.strictEqual(a.length, b.length, `${where}: lengths`);
    return a.reduce((m, x, i) => Math.max(m, maxDiff(x, b[i], `${where}[${i}]`)), 0);
  }
  if (a && b && typeof a === "object" && typeof b === "object") {
    assert.deepStrictEqual(Object.keys(a).sort(), Object.keys(b).sort(), `${where}: fields`);
    return Object.keys(a).reduce((m, k) => Math.max(m, maxDiff(a[k], b[k], `${where}.${k}`)), 0);
  }
  assert.deepStrictEqual(a, b, where);
  return 0;
}

test("the README's browser example shows the prediction", async () => {
  const page = await browser.newPage();
  const problems = [];
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  page.on("response", (r) => { if (r.status() >= 400) problems.push(`${r.status()}: ${r.url()}`); });
  await page.goto(`${origin}/readme.html`);
  await page.waitForFunction(() => document.body && document.body.textContent.startsWith("in 5 s"), null, { timeout: 120000 });
  const text = await page.evaluate(() => document.body.textContent);
  await page.close();
  assert.deepStrictEqual(problems, []);
  assert.match(text, /^in 5 s: x -?\d+\.\d\d m, y -?\d+\.\d\d m$/);
  console.log(`README example: ${text}`);
});

test("Vite's dev server, mfrbp left out of its pre-bundling (the package README's advice), predicts what Node does", async () => {
  const dev = await viteServer({ root: here, logLevel: "error", server: { port: 0, host: "127.0.0.1" }, optimizeDeps: { exclude: ["mfrbp"] }, publicDir: false });
  await dev.listen();
  try {
    const page = await browser.newPage();
    const problems = [];
    page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
    page.on("response", (r) => { if (r.status() >= 400) problems.push(`${r.status()}: ${r.url()}`); });
    await page.goto(new URL("page/index.html", dev.resolvedUrls.local[0]).href);
    await page.waitForFunction(() => window.result || window.error, null, { timeout: 120000 });
    const { result, error } = await page.evaluate(() => ({ result: window.result, error: window.error }));
    await page.close();
    assert.strictEqual(error, undefined, error);
    assert.deepStrictEqual(problems, []);
    assert.strictEqual(maxDiff(result, expected(), "Vite dev"), 0);
  } finally {
    await dev.close();
  }
});

const pages = {
  "Vite": "/dist/vite/index.html",
  "webpack 5": "/dist/webpack/index.html",
  "esbuild": "/dist/esbuild/index.html",
  "no bundler, init()": "/page/plain.html",
  "no bundler, initSync() from bytes": "/page/plain.html?init=sync",
};
for (const [name, path] of Object.entries(pages)) {
  test(`${name}: the page predicts what Node does`, async () => {
    const page = await browser.newPage();
    const problems = [];
    page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
    page.on("console", (m) => { if (m.type() === "error" || m.type() === "warning") problems.push(`console ${m.type()}: ${m.text()}`); });
    page.on("requestfailed", (r) => problems.push(`request failed: ${r.url()}`));
    page.on("response", (r) => { if (r.status() >= 400) problems.push(`${r.status()}: ${r.url()}`); });
    await page.goto(origin + path);
    await page.waitForFunction(() => window.result || window.error, null, { timeout: 120000 });
    const { result, error } = await page.evaluate(() => ({ result: window.result, error: window.error }));
    await page.close();
    assert.strictEqual(error, undefined, `${name}: ${error}`);
    assert.deepStrictEqual(problems, []);
    const want = expected();
    const d = maxDiff(result, want, name);
    const agents = want.reduce((n, c) => n + c.length, 0);
    console.log(`${name}: ${agents} agent predictions in ${cases.length} cases, largest difference from Node's ${d} m`);
    assert.strictEqual(d, 0, `${name}: the browser's predictions differ from Node's by up to ${d} m`);
  });
}
