// The timeline's marks: the stretches of the replay with nothing to predict (no vehicle has
// 3 s of history), which playing skips. Drawn as bands under the slider's track.

import { el } from './dom.js';

/** Marks the empty stretches of replay index `ix` (a ReplayIndex) on the timeline. */
export function markTimeline(ix) {
  const last = Math.max(1, ix.frames - 1);
  el.timelineGaps.replaceChildren(...ix.emptyRuns.map(({ from, to }) => {
    const s = document.createElement('span');
    s.dataset.from = String(from);
    s.dataset.to = String(to);
    // A run of frames [from, to] covers the slider from half a frame before to half after.
    s.style.left = `${(Math.max(0, from - 0.5) / last) * 100}%`;
    s.style.width = `${((Math.min(last, to + 0.5) - Math.max(0, from - 0.5)) / last) * 100}%`;
    s.title = `frames ${from}–${to}: no vehicle has 3 s of history; skipped while playing`;
    return s;
  }));
}
