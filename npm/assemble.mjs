// Assembles the one npm package `mfrbp` from two wasm-bindgen outputs of the same .wasm
// (tests/npm/pack.sh makes them): the `web` target (an ES module with `init()` and
// `initSync()`, for browsers and bundlers) and the `nodejs` target (CommonJS that reads and
// instantiates the .wasm as it loads). Both glue files import the same wasm, which ships once.
//
//   node npm/assemble.mjs WEB_DIR NODE_DIR OUT_DIR
//
// OUT_DIR gets:
//   mfrbp_bg.wasm                  the library, weights embedded (one copy)
//   mfrbp.js, mfrbp.d.ts           browsers and bundlers: wasm-bindgen's web glue as it is
//   mfrbp.cjs, mfrbp.d.cts         Node require(): the nodejs glue, its snippets as .cjs, plus
//                                  init()/initSync() that do nothing (the wasm is loaded)
//   mfrbp.node.mjs, .d.mts         Node import: re-exports mfrbp.cjs, so that import and
//                                  require in one process share one wasm instance
//   snippets/**                    the inline JS of src/wasm.rs (ES module and CommonJS)
//   package.json, README.md, LICENSE
// and fails when the two targets' .wasm differ or their exports disagree.
import { createRequire } from "node:module";
import { cpSync, existsSync, mkdirSync, readdirSync, readFileSync, rmSync, statSync, writeFileSync } from "node:fs";
import { dirname, join, relative, resolve } from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

const [web, node, out] = process.argv.slice(2);
if (!out) {
  console.error("usage: node npm/assemble.mjs WEB_DIR NODE_DIR OUT_DIR");
  process.exit(2);
}
const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, "..");
const fail = (message) => {
  console.error(`npm/assemble.mjs: ${message}`);
  process.exit(1);
};

const wasmWeb = readFileSync(join(web, "mfrbp_bg.wasm"));
const wasmNode = readFileSync(join(node, "mfrbp_bg.wasm"));
if (!wasmWeb.equals(wasmNode)) fail(`${web}/mfrbp_bg.wasm and ${node}/mfrbp_bg.wasm differ: the entries could not share one .wasm`);

rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });
for (const f of ["mfrbp_bg.wasm", "mfrbp.js", "mfrbp.d.ts", "snippets"]) cpSync(join(web, f), join(out, f), { recursive: true });

// The nodejs glue requires its snippets as ./snippets/<crate-hash>/inlineN.js, written as ES
// modules; a package of "type": "module" needs CommonJS ones named .cjs.
const files = (dir) => readdirSync(dir).flatMap((f) => (statSync(join(dir, f)).isDirectory() ? files(join(dir, f)) : [join(dir, f)]));
let glue = readFileSync(join(node, "mfrbp.js"), "utf8");
for (const file of files(join(node, "snippets"))) {
  const rel = relative(node, file).split("\\").join("/");
  const names = [];
  const cjs = readFileSync(file, "utf8").replace(/^export function (\w+)/gm, (_, name) => {
    names.push(name);
    return `function ${name}`;
  });
  if (/^\s*export\b/m.test(cjs)) fail(`${rel}: an export other than "export function" (the CommonJS conversion knows only those)`);
  writeFileSync(join(out, rel.replace(/\.js$/, ".cjs")), `${cjs}\n${names.map((n) => `exports.${n} = ${n};`).join("\n")}\n`);
  const from = "`./" + rel + "`";
  if (!glue.includes(from)) fail(`the nodejs glue does not require ${from}`);
  glue = glue.split(from).join(from.replace(/\.js`$/, ".cjs`"));
}
glue = glue.replace('/* @ts-self-types="./mfrbp.d.ts" */', '/* @ts-self-types="./mfrbp.d.cts" */');
glue += `
// Added by npm/assemble.mjs. The wasm above is instantiated as this file loads; these are for
// code shared with the browser entry, whose init() fetches and compiles it.
exports.init = function init() { return Promise.resolve(); };
exports.initSync = function initSync() {};
`;
writeFileSync(join(out, "mfrbp.cjs"), glue);

const pkg = JSON.parse(readFileSync(join(here, "package.json"), "utf8"));
const crate = readFileSync(join(root, "Cargo.toml"), "utf8").match(/^version = "([^"]+)"/m)[1];
if (pkg.version !== crate) fail(`npm/package.json has version ${pkg.version}, Cargo.toml ${crate}`);
writeFileSync(join(out, "package.json"), JSON.stringify(pkg, null, 2) + "\n");
const require = createRequire(import.meta.url);
const cjs = require(resolve(out, "mfrbp.cjs"));
const names = Object.keys(cjs).filter((n) => n !== "init" && n !== "initSync").sort();
const webNames = Object.keys(await import(pathToFileURL(resolve(out, "mfrbp.js")).href)).filter((n) => n !== "default" && n !== "initSync").sort();
if (names.join() !== webNames.join()) fail(`the nodejs exports (${names}) differ from the web ones (${webNames})`);
if (!names.includes("Predictor")) fail(`no Predictor among the exports (${names})`);
writeFileSync(join(out, "mfrbp.node.mjs"),
  `// Node's ES module entry: the CommonJS one (mfrbp.cjs reads and instantiates mfrbp_bg.wasm as it\n` +
  `// loads), so that import and require in one process share one wasm instance.\n` +
  `import m from "./mfrbp.cjs";\n\nexport const { ${names.join(", ")}, initSync } = m;\nexport default m.init;\n`);

// Types: the API as wasm-bindgen declares it (the same for both targets), then each entry's init.
const api = readFileSync(join(node, "mfrbp.d.ts"), "utf8");
if (!readFileSync(join(web, "mfrbp.d.ts"), "utf8").startsWith(api.trimEnd())) fail("the web and nodejs type definitions declare different APIs");
const initDoc = (what) =>
  `\n/** Node instantiates the wasm as the package loads: this ${what} (it is here for code shared with the\n` +
  ` * browser entry, whose \`init\` fetches and compiles the wasm and \`initSync\` compiles it from bytes). */\n`;
writeFileSync(join(out, "mfrbp.d.cts"), api +
  `${initDoc("resolves at once")}export function init(input?: unknown): Promise<void>;\n` +
  `${initDoc("does nothing")}export function initSync(input?: unknown): void;\n`);
writeFileSync(join(out, "mfrbp.node.d.mts"), api +
  `${initDoc("resolves at once")}export default function init(input?: unknown): Promise<void>;\n` +
  `${initDoc("does nothing")}export function initSync(input?: unknown): void;\n`);

for (const f of pkg.files) if (!existsSync(join(out, f))) fail(`package.json's files names ${f}, which is not built`);
cpSync(join(here, "README.md"), join(out, "README.md"));
cpSync(join(root, "LICENSE"), join(out, "LICENSE"));
