// What every test page runs (tests/npm/bundlers.test.mjs): initialise the package the way the
// page says, make the predictions of /cases.json, and leave them (or the error) on window for
// the test to compare with Node's.
import init, { initSync, Predictor } from "mfrbp";

export async function run(how) {
  try {
    const { scene, cases } = await (await fetch("/cases.json")).json();
    if (how === "sync") {
      // The synchronous form: compile from bytes the page already has.
      const bytes = new Uint8Array(await (await fetch("/node_modules/mfrbp/mfrbp_bg.wasm")).arrayBuffer());
      initSync({ module: bytes });
    } else {
      await init(how); // undefined: mfrbp_bg.wasm beside the module, as the bundler placed it
    }
    const p = new Predictor();
    window.result = cases.map(({ options, update }) =>
      update ? p.prepare(scene, options).updatePlan(update).agents : p.predict(scene, options));
  } catch (e) {
    window.error = String((e && e.stack) || e);
  }
}
