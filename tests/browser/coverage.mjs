// The uncertainty legend's figures, as measured: writes www/coverage.json from the model
// card's evaluation weights/eval-uncertainty-embedded-test.json (per horizon, per column:
// the share of the test split's ground truth inside the 1σ and 2σ ellipses), which the
// page reads at start. With --check it writes nothing and fails when www/coverage.json is
// not what the evaluation holds (tests/browser.sh runs it so), so the page's figure can
// never drift from the evaluation's. Run: node tests/browser/coverage.mjs [--check]
import fs from 'node:fs';
import path from 'node:path';

const root = path.resolve(import.meta.dirname, '../..');
const src = 'weights/eval-uncertainty-embedded-test.json';
const out = path.join(root, 'www/coverage.json');
const ev = JSON.parse(fs.readFileSync(path.join(root, src), 'utf8'));
const horizons = ev.table.map((row) => {
  const columns = {};
  for (const [name, c] of Object.entries(row.columns)) {
    columns[name] = { '1σ': c.coverage['1σ'].observed, '2σ': c.coverage['2σ'].observed, count: c.count };
  }
  return { horizonS: row.horizon_s, columns };
});
const json = `${JSON.stringify({ source: src, split: ev.split, weights: 'embedded', horizons }, null, 1)}\n`;
if (process.argv.includes('--check')) {
  const have = fs.existsSync(out) ? fs.readFileSync(out, 'utf8') : '';
  if (have !== json) {
    console.error(`www/coverage.json is not what ${src} holds: run node tests/browser/coverage.mjs`);
    process.exit(1);
  }
  console.log(`www/coverage.json matches ${src}`);
} else {
  fs.writeFileSync(out, json);
  console.log(`wrote www/coverage.json from ${src}`);
}
