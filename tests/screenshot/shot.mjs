// The README's screenshot (docs/screenshot.png): the demo page on the committed simulated scene
// (SUMO traffic, no NGSIM rows), planning-aware L1-MFRBP at level 2, the ego braking at
// 4 m/s^2 in the middle of the road. Run by tests/screenshot.sh with the page served at URL.
//   node shot.mjs URL SCENES_DIR OUT.png
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";

const [url, scenes, out] = process.argv.slice(2);
const index = JSON.parse(readFileSync(join(scenes, "index.json"), "utf8"));
const entry = (index.scenes || index)[0];
const replay = JSON.parse(readFileSync(join(scenes, entry.path), "utf8"));
// The frame in the middle of the replay, and the vehicle there nearest the middle of the
// traffic in lane 3 with a full 3 s history.
const frame = Math.floor(replay.frames / 2);
const here = replay.vehicles.filter((v) => frame - v.start >= 30 && frame - v.start < v.x.length);
const ys = here.map((v) => v.y[frame - v.start]).sort((a, b) => a - b);
const mid = ys[Math.floor(ys.length / 2)];
const ego = here.filter((v) => v.lane[frame - v.start] === 3).sort((a, b) => Math.abs(a.y[frame - a.start] - mid) - Math.abs(b.y[frame - b.start] - mid))[0];
const hash = new URLSearchParams({ scene: entry.path, frame, ego: ego.id, range: 60, config: "planning", level: 2, plan: "brake_4" });

const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"] });
const page = await browser.newPage({ viewport: { width: 1280, height: 800 }, deviceScaleFactor: 1 });
const errors = [];
page.on("pageerror", (e) => errors.push(e.message));
await page.goto(`${url}#${hash}`);
await page.waitForFunction(() => window.mfrbpState && window.mfrbpState.settled && window.mfrbpState.ego !== null, null, { timeout: 120000 });
await page.waitForTimeout(300);
const s = await page.evaluate(() => ({ ego: window.mfrbpState.ego, configuration: window.mfrbpState.configuration, frame: window.mfrbpState.frame, plan: window.mfrbpState.plan }));
await page.screenshot({ path: out });
await browser.close();
if (errors.length) throw new Error(`page errors: ${errors.join("; ")}`);
console.log(`${out}: ${entry.name}, frame ${s.frame}, ego ${s.ego}, ${s.configuration}, plan ${JSON.stringify(s.plan)}`);
