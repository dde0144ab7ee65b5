// The package README's Node example, as the installed package ships it, runs and prints a
// prediction per agent (its browser example runs in bundlers.test.mjs).
import { test } from "node:test";
import assert from "node:assert";
import { execFileSync } from "node:child_process";
import { readFileSync, writeFileSync } from "node:fs";

test("the README's Node example runs", () => {
  const readme = readFileSync("node_modules/mfrbp/README.md", "utf8");
  const code = readme.match(/## Node[\s\S]*?```js\n([\s\S]*?)```/)[1];
  assert.ok(code.split("\n").length <= 12, "the example stays short");
  writeFileSync("readme-example.mjs", code);
  const out = execFileSync(process.execPath, ["readme-example.mjs"], { encoding: "utf8" }).trim().split("\n");
  assert.strictEqual(out.length, 2, out.join("\n"));
  for (const line of out) assert.match(line, /^\d+ [01] (CV|CSP|FC-CSP) at 5 s:/);
});
