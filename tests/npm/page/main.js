// The bundled pages' entry (Vite, webpack): init() finds the wasm where the bundler put it.
import { run } from "./run.js";

run();
