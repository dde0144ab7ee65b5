// The page's modules flow one way: no module of www/ imports one that imports it back,
// directly or through others. Reads every www/*.js, takes its static imports and
// re-exports of page modules (`import … from './x.js'`, `export … from './x.js'`,
// `import('./x.js')`), and fails, naming the cycle, when the graph has one.
// Run: node tests/browser/imports.mjs [DIR] (tests/browser.sh runs it on www/).
import { readdirSync, readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';

const dir = resolve(process.argv[2] || join(import.meta.dirname, '../../www'));
const files = readdirSync(dir).filter((f) => f.endsWith('.js'));
const graph = new Map();
const spec = /(?:^|[;\s])(?:import|export)\s[^;'"]*?from\s*['"]\.\/([\w.-]+\.js)['"]|(?:^|[;\s])import\s*['"]\.\/([\w.-]+\.js)['"]|import\(\s*['"]\.\/([\w.-]+\.js)['"]\s*\)/g;
for (const f of files) {
  // Comments are no imports.
  const src = readFileSync(join(dir, f), 'utf8').replace(/\/\*[\s\S]*?\*\//g, '').replace(/^\s*\/\/.*$/gm, '');
  const deps = new Set();
  for (const m of src.matchAll(spec)) {
    const dep = m[1] || m[2] || m[3];
    if (files.includes(dep)) deps.add(dep);
  }
  graph.set(f, [...deps].sort());
}

// Depth-first search; a grey node reached again closes a cycle.
const colour = new Map(), stack = [], cycles = [];
function visit(f) {
  colour.set(f, 'grey');
  stack.push(f);
  for (const d of graph.get(f)) {
    if (colour.get(d) === 'grey') cycles.push([...stack.slice(stack.indexOf(d)), d]);
    else if (!colour.has(d)) visit(d);
  }
  stack.pop();
  colour.set(f, 'black');
}
for (const f of [...graph.keys()].sort()) if (!colour.has(f)) visit(f);

const edges = [...graph.values()].reduce((n, d) => n + d.length, 0);
if (cycles.length) {
  console.error(`import cycles among ${dir}'s ${files.length} modules (${edges} imports):`);
  for (const c of cycles) console.error(`  ${c.join(' → ')}`);
  process.exit(1);
}
console.log(`no import cycle among ${files.length} modules of ${dir} (${edges} imports)`);
