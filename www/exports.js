// The prediction card's exports: the last prediction's input (the scene given to the
// library) and output as JSON files, and the names they are saved under, which the card's
// CLI hint repeats.

import { state } from './state.js';

/** The file name of a prediction's export: its input ('scene') or output ('predictions'). */
export function exportName(last, kind) {
  const base = (state.index ? state.index.name : 'scene').replace(/[^A-Za-z0-9_-]+/g, '-');
  return `${base}-f${last.frame}-${kind}.json`;
}

/** Saves the last prediction's input ('scene') or output ('predictions') as JSON. */
export function download(kind) {
  const last = state.last;
  if (!last || !last.scene) return;
  const body = kind === 'scene' ? last.scene
    : { replay: state.index ? state.index.name : null, frame: last.frame, timeS: last.frame * (state.index ? state.index.frameS : 0.1), options: last.options, predictMs: last.ms, predictions: last.predictions };
  const url = URL.createObjectURL(new Blob([JSON.stringify(body, null, 1)], { type: 'application/json' }));
  const a = document.createElement('a');
  a.href = url;
  a.download = exportName(last, kind);
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 2000);
}
