// The npm package as a user imports it, plus the size of its WebAssembly memory: the
// package's glue instantiates its module with `new WebAssembly.Instance`, so the instance is
// seen here on the way (the package itself exports no memory).
let instance = null;
const Instance = WebAssembly.Instance;
WebAssembly.Instance = function (module, imports) {
  instance = new Instance(module, imports);
  return instance;
};
WebAssembly.Instance.prototype = Instance.prototype;
const mfrbp = require("mfrbp");
WebAssembly.Instance = Instance;
if (!instance) throw new Error("the mfrbp package did not instantiate its module with new WebAssembly.Instance");

/** Bytes of the package's wasm memory now (it grows, it never shrinks). */
function wasmBytes() {
  return instance.exports.memory.buffer.byteLength;
}

const MB = 1 << 20;
module.exports = { mfrbp, wasmBytes, MB };
