// Which weights the page runs: the ones embedded in the wasm package (ours), or a converted
// weight set the user chose (a directory made by `mfrbp import-torch --with-fccsp` or
// `mfrbp train`: config.json, csp.safetensors, fccsp.safetensors, and LICENSE where there is
// one). The files are read here and built into a Predictor in the worker; until the worker
// says it was built, and whenever it fails, the weights that ran before keep running.

import { el, esc } from './dom.js';
import { state, EMBEDDED, emit } from './state.js';
import { sendWeights, requestPrediction, onWeightsLost } from './predict.js';
import { showError, clearBanner, setEngine, engineIdle } from './messages.js';

const CSP_ONLY = 'a CSP-only set (csp.safetensors without fccsp.safetensors) cannot make a predictor: every configuration runs FC-CSP at level 1. '
  + 'Choose the rbp/ directory made by `mfrbp import-torch FILE --out DIR --with-fccsp` (its FC-CSP is built from the imported CSP).';

let seq = 0;

/** The weights control in the top bar: the files or the directory picked, and the way back. */
export function wireWeights() {
  for (const input of [el.weightsFiles, el.weightsDir]) {
    input.addEventListener('change', () => { loadWeightFiles([...input.files]); input.value = ''; });
  }
  el.weightsEmbedded.addEventListener('click', () => switchTo(EMBEDDED, null));
  // A new worker (after a crash) that refuses the set the old one ran runs the embedded weights.
  onWeightsLost((message) => {
    showError(`Weights lost in the restart (${state.weights.label})`, `${message}\nNow running: ${EMBEDDED.summary}. Choose the weights again.`, null, 'weights');
    seq += 1; // a choice still in flight no longer answers
    state.weights = EMBEDDED;
    showWeights();
    requestPrediction();
  });
  showWeights();
}

/** Reads a chosen weight set and asks the worker to build it; a bad set is reported and changes nothing. */
export async function loadWeightFiles(files) {
  const where = setName(files);
  let set;
  try {
    set = await readSet(files, where);
  } catch (e) {
    showError(`Weights not loaded (${where})`, `${e.message}\nStill running: ${state.weights.summary}.`, null, 'weights');
    return;
  }
  switchTo(set.weights, set.bytes);
}

function switchTo(weights, bytes) {
  if (!state.workerReady) {
    showError('Not ready', state.workerDead ? 'the inference worker stopped after crashing: reload the page' : 'the model is still loading; choose the weights again in a moment', null, 'weights');
    return;
  }
  if (!bytes && state.weights.kind === 'embedded') return;
  const id = ++seq;
  setEngine('busy', `Loading weights: ${weights.label}…`);
  sendWeights(bytes ? { ...bytes, embedded: false } : { embedded: true }, (msg) => {
    if (id !== seq) return; // a later choice answers
    engineIdle();
    if (msg.type === 'error') {
      showError(`Weights not loaded (${weights.label})`, `${msg.message}\nStill running: ${state.weights.summary}.`, null, 'weights');
      return;
    }
    state.weights = { ...weights, key: bytes ? `set${id}` : EMBEDDED.key, loadMs: msg.ms }; // each set loaded is a new key: predicted afresh
    clearBanner('weights');
    showWeights();
    requestPrediction(); // the key names the weights: every setting is predicted again
  });
}

/** The directory (or the files) chosen, for messages. */
function setName(files) {
  const rel = files.map((f) => f.webkitRelativePath).filter(Boolean);
  if (rel.length) return rel[0].split('/').slice(0, -1).join('/') || rel[0];
  return files.map((f) => f.name).join(', ') || 'no files';
}

async function readSet(files, where) {
  const byName = new Map();
  for (const f of files) {
    if (byName.has(f.name)) throw new Error(`two files named ${f.name}: choose one weight directory (e.g. weights/imported-cslstm/rbp), not a folder of several`);
    byName.set(f.name, f);
  }
  const need = (name, why) => {
    const f = byName.get(name);
    if (!f) throw new Error(`no ${name} among the chosen files (${[...byName.keys()].join(', ') || 'none'}): ${why}`);
    return f;
  };
  const configText = await need('config.json', 'a weight directory holds config.json, csp.safetensors and fccsp.safetensors').text();
  let config;
  try {
    config = JSON.parse(configText);
  } catch (e) {
    throw new Error(`config.json is not JSON: ${e.message}`);
  }
  if (!config || typeof config !== 'object' || typeof config.model !== 'object') throw new Error('config.json has no "model" section: it is not the config.json of a weight directory');
  const csp = need('csp.safetensors', 'the level-0 CSP weights');
  if (!byName.has('fccsp.safetensors')) throw new Error(config.experiment === 'csp' || config.imported_from ? CSP_ONLY : `no fccsp.safetensors among the chosen files: ${CSP_ONLY}`);
  const fccsp = byName.get('fccsp.safetensors');
  const licence = byName.has('LICENSE') ? await byName.get('LICENSE').text() : null;
  const [cspBytes, fccspBytes] = await Promise.all([csp.arrayBuffer(), fccsp.arrayBuffer()]);
  return { weights: describe(config, licence, where), bytes: { config: configText, csp: cspBytes, fccsp: fccspBytes } };
}

/** What a chosen set is, from its config.json (import-torch records where it came from). */
export function describe(config, licenceText, where) {
  const licence = licenceName(config, licenceText);
  const rows = [['Chosen', where], ['Experiment', String(config.experiment ?? '?')]];
  const src = config.imported_from;
  if (src) {
    const sha = String(src.sha256 || '');
    rows.push(['Imported from', `${src.file} (${src.format || 'PyTorch checkpoint'}${src.parameters ? `, ${src.parameters} parameters` : ''})`], ['SHA-256', sha]);
    if (config.note) rows.push(['Note', config.note]);
    if (config.input_convention) rows.push(['Input convention', config.input_convention]);
    rows.push(['Licence', licence]);
    const label = `imported: ${src.file} (${sha.slice(0, 12)})`;
    return { kind: 'imported', label, summary: `${label}${config.note ? `, ${config.note}` : ''}, licence ${licence}`, provenance: rows };
  }
  if (config.note) rows.push(['Note', config.note]);
  rows.push(['Licence', licence]);
  const label = `chosen: ${where}`;
  return { kind: 'chosen', label, summary: `${label} (experiment ${config.experiment}), licence ${licence}`, provenance: rows };
}

function licenceName(config, text) {
  if (text && /^\s*MIT License/i.test(text)) return 'MIT';
  if (text) return `see ${config.license || 'LICENSE'}: ${text.trim().split('\n')[0]}`;
  return config.license ? `${config.license} (not among the chosen files)` : 'not stated';
}

/** The top bar's weights readout: the short label, the full provenance on hover. */
function showWeights() {
  const w = state.weights;
  el.weightsName.textContent = w.label;
  el.weightsName.title = w.summary;
  el.weightsName.dataset.kind = w.kind;
  el.weightsEmbedded.hidden = w.kind === 'embedded';
  emit('perf');
}
