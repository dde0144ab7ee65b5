// The page's input: one function per group of controls, each wiring its event handlers to
// the actions (actions.js), the replays (replays.js) and the view (road.js). wireControls()
// wires them all, once, at the start.

import { el } from './dom.js';
import { state, view, CONFIGS, RANGE_MIN, RANGE_MAX, clamp, hashOf, parseHash } from './state.js';
import { onStateChanged, setFrame, setEgo, setConfiguration, setRange, setMaxLevel, pause, togglePlay, changeSpeed } from './actions.js';
import { syncControls } from './bar.js';
import { toast, dismissHint } from './messages.js';
import { loadScene, openFile, applyHash } from './replays.js';
import { renderTable } from './panels.js';
import { download } from './exports.js';
import { wireWeights } from './weights.js';
import { pointer, render, resetView, defaultPpm, carAt, hoverAt, setHover, hideTooltip } from './road.js';
import { wirePlanEditor, planHandleAt, startPlanDrag, movePlanDrag, endPlanDrag } from './plan-editor.js';

export function wireControls() {
  wireSceneMenu();
  wireConfiguration();
  wirePlanEditor();
  wireRange();
  wireViewOptions();
  wirePlayback();
  wireLink();
  wirePanels();
  wireKeyboard();
  wireRoadView();
  wireOverview();
  wireFileDrop();
  wireWeights();
}

/** The scene menu and the two file inputs (top bar, the empty page). */
function wireSceneMenu() {
  el.scene.addEventListener('change', () => { if (el.scene.value) loadScene(el.scene.value); });
  for (const input of [el.file, el.fileEmpty]) {
    input.addEventListener('change', () => { openFile(input.files[0]); input.value = ''; });
  }
}

/** The configuration radio group (click, arrow keys) and the maximum level. */
function wireConfiguration() {
  el.config.addEventListener('click', (e) => {
    const b = e.target.closest('button[data-config]');
    if (b) setConfiguration(b.dataset.config);
  });
  el.config.addEventListener('keydown', (e) => {
    if (e.key !== 'ArrowLeft' && e.key !== 'ArrowRight') return;
    e.preventDefault();
    e.stopPropagation();
    const k = clamp(CONFIGS.indexOf(state.configuration) + (e.key === 'ArrowRight' ? 1 : -1), 0, 2);
    setConfiguration(CONFIGS[k]);
    el.config.querySelector(`[data-config="${CONFIGS[k]}"]`).focus();
  });
  el.maxLevel.addEventListener('change', () => setMaxLevel(el.maxLevel.value));
}

/** The sensor range: slider and number. */
function wireRange() {
  el.rangeSlider.addEventListener('input', () => setRange(el.rangeSlider.value));
  el.rangeNumber.addEventListener('change', () => setRange(el.rangeNumber.value));
  el.rangeNumber.addEventListener('input', () => {
    const v = Number(el.rangeNumber.value);
    if (el.rangeNumber.value !== '' && v >= RANGE_MIN && v <= RANGE_MAX) setRange(v);
  });
}

/** What is drawn (truth, paths, uncertainty, modes), the lateral scale, follow and reset. */
function wireViewOptions() {
  el.showTruth.addEventListener('change', () => { state.opts.showTruth = el.showTruth.checked; render(); });
  el.showPaths.addEventListener('change', () => { state.opts.showPaths = el.showPaths.checked; render(); });
  el.uncertainty.addEventListener('change', () => { state.opts.uncertainty = el.uncertainty.value; render(); });
  el.showModes.addEventListener('change', () => { state.opts.showModes = el.showModes.checked; onStateChanged(); });
  el.levels.addEventListener('change', () => { state.opts.levels = el.levels.value; syncControls(); render(); });
  el.levelToggles.addEventListener('change', (e) => {
    const box = e.target.closest('input[data-level]');
    if (!box) return;
    const l = Number(box.dataset.level);
    state.opts.hiddenLevels = box.checked ? state.opts.hiddenLevels.filter((x) => x !== l) : [...state.opts.hiddenLevels, l];
    render();
  });
  el.latScale.addEventListener('change', () => {
    view.lat = Number(el.latScale.value);
    view.ppm = defaultPpm();
    render();
  });
  el.follow.addEventListener('click', () => { state.follow = !state.follow; render(); syncControls(); });
  el.resetView.addEventListener('click', () => { resetView(); render(); syncControls(); });
  new ResizeObserver(() => render()).observe(el.wrap);
}

/** Play/pause, step, speed, the timeline. */
function wirePlayback() {
  el.play.addEventListener('click', togglePlay);
  el.stepBack.addEventListener('click', () => { pause(); setFrame(state.frame - 1); });
  el.stepForward.addEventListener('click', () => { pause(); setFrame(state.frame + 1); });
  el.speed.addEventListener('change', () => { state.speed = Number(el.speed.value); syncControls(); });
  el.timeline.addEventListener('input', () => setFrame(Number(el.timeline.value)));
}

/** Copy link, and the address's hash changed by hand or by history. */
function wireLink() {
  el.share.addEventListener('click', async () => {
    history.replaceState(null, '', hashOf());
    try {
      await navigator.clipboard.writeText(location.href);
      toast('Link to this view copied.');
    } catch {
      toast('The address bar now holds the link to this view.');
    }
  });
  window.addEventListener('hashchange', () => applyHash(parseHash()));
}

/** The export buttons of the prediction card; the table's rows (hover: focus, click: ego). */
function wirePanels() {
  el.perf.addEventListener('click', (e) => {
    const b = e.target.closest('[data-download]');
    if (b) download(b.dataset.download);
  });
  el.agentsBody.addEventListener('click', (e) => {
    const tr = e.target.closest('tr[data-id]');
    if (tr) setEgo(Number(tr.dataset.id));
  });
  el.agentsBody.addEventListener('mouseover', (e) => {
    const tr = e.target.closest('tr[data-id]');
    setHover(tr ? Number(tr.dataset.id) : null);
  });
  el.agentsBody.addEventListener('mouseleave', () => setHover(null));
  el.agentsHead.addEventListener('click', (e) => {
    const th = e.target.closest('th[data-sort]');
    if (!th) return;
    const key = th.dataset.sort;
    // Numbers from the largest first, ids and lanes from the smallest.
    state.sort = { key, dir: state.sort.key === key ? -state.sort.dir : key === 'shift' || key === 'moved' ? -1 : 1 };
    renderTable();
  });
}

function isTyping(t) {
  return t instanceof HTMLElement && (t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' || (t.tagName === 'INPUT' && !['range', 'checkbox', 'radio', 'button', 'file'].includes(t.type)));
}

/** Space: play/pause; arrows: one frame (Shift: 1 s); + and -: speed. */
function wireKeyboard() {
  window.addEventListener('keydown', (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || isTyping(e.target)) return;
    const onRange = e.target instanceof HTMLInputElement && e.target.type === 'range';
    if (e.key === ' ' || e.code === 'Space') {
      e.preventDefault();
      togglePlay();
    } else if ((e.key === 'ArrowLeft' || e.key === 'ArrowRight') && !onRange) {
      e.preventDefault();
      pause();
      setFrame(state.frame + (e.key === 'ArrowRight' ? 1 : -1) * (e.shiftKey ? 10 : 1));
    } else if (e.key === '+' || e.key === '=') {
      changeSpeed(1);
    } else if (e.key === '-' || e.key === '_') {
      changeSpeed(-1);
    }
  });
  window.addEventListener('keyup', (e) => {
    if ((e.key === ' ' || e.code === 'Space') && !isTyping(e.target)) e.preventDefault();
  });
}

/**
 * A new zoom, keeping the road point (wy, wx) under the canvas point (x, y) unless the view
 * follows the ego (then only the zoom changes).
 */
function zoomTo(ppm, x, y, wy, wx) {
  view.ppm = clamp(ppm, 1, 80);
  view.userZoomed = true; // the view no longer zooms itself to fit the plan (road.js)
  if (!state.follow) {
    view.cy = wy - (x - view.w / 2) / view.ppm;
    view.cx = wx - (y - view.h / 2) / (view.ppm * view.lat);
  }
  render();
}

/** The road view: hover, click or tap (ego), drag (pan), wheel or pinch (zoom). */
function wireRoadView() {
  let drag = null;
  // The pointers down and, while two are, the pinch: the zoom and the road point under the
  // fingers' midpoint when it began. The road canvas takes every touch (touch-action: none),
  // so without this a phone could not zoom out to see the 5 s forecasts.
  const down = new Map();
  let pinch = null;
  const spread = () => {
    const [a, b] = [...down.values()];
    return { d: Math.hypot(a[0] - b[0], a[1] - b[1]), x: (a[0] + b[0]) / 2, y: (a[1] + b[1]) / 2 };
  };
  const canvas = el.road;
  const pos = (e) => { const r = canvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
  const lift = (e) => {
    down.delete(e.pointerId);
    if (pinch && down.size < 2) pinch = null;
  };
  canvas.addEventListener('pointerdown', (e) => {
    if (e.button !== 0) return;
    down.set(e.pointerId, pos(e));
    if (down.size === 2 && !(drag && drag.plan)) {
      // A second finger: a pinch, not a tap or a pan of the first.
      drag = null;
      canvas.classList.remove('panning');
      const s = spread();
      pinch = { d: Math.max(s.d, 1), ppm: view.ppm, wy: view.worldY(s.x), wx: view.worldX(s.y) };
      hideTooltip();
      return;
    }
    if (down.size > 1) return;
    const [x, y] = pos(e);
    const handle = planHandleAt(x, y);
    if (handle && startPlanDrag(handle)) {
      drag = { plan: true, id: e.pointerId };
      canvas.setPointerCapture(e.pointerId);
      canvas.classList.add('panning');
      return;
    }
    drag = { x, y, cx: view.cx, cy: view.cy, moved: false, id: e.pointerId };
  });
  canvas.addEventListener('pointermove', (e) => {
    const [x, y] = pos(e);
    if (down.has(e.pointerId)) down.set(e.pointerId, [x, y]);
    if (pinch) {
      const s = spread();
      zoomTo(pinch.ppm * Math.max(s.d, 1) / pinch.d, s.x, s.y, pinch.wy, pinch.wx);
      return;
    }
    pointer.mouse = { x, y };
    if (drag && drag.plan) {
      movePlanDrag(x, y);
      return;
    }
    if (drag) {
      if (!drag.moved && Math.hypot(x - drag.x, y - drag.y) > 4) {
        drag.moved = true;
        state.follow = false;
        canvas.setPointerCapture(drag.id);
        canvas.classList.add('panning');
        syncControls();
      }
      if (drag.moved) {
        view.cy = drag.cy - (x - drag.x) / view.ppm;
        view.cx = drag.cx - (y - drag.y) / (view.ppm * view.lat);
        hideTooltip();
        render();
        return;
      }
    }
    canvas.classList.toggle('grab', !!planHandleAt(x, y));
    hoverAt(x, y);
  });
  canvas.addEventListener('pointercancel', (e) => {
    lift(e);
    if (drag && drag.plan) endPlanDrag();
    drag = null;
    canvas.classList.remove('panning');
  });
  canvas.addEventListener('pointerup', (e) => {
    lift(e);
    const d = drag;
    drag = null;
    canvas.classList.remove('panning');
    if (d && d.plan) { endPlanDrag(); return; }
    if (!d || d.moved) return;
    const [x, y] = pos(e);
    const car = carAt(x, y);
    if (!car) return;
    if (!car.predictable) {
      toast(`Vehicle ${car.id} has ${(car.i * state.index.frameS).toFixed(1)} s of history: it can be the ego once it has 3 s.`);
      return;
    }
    setEgo(car.id);
    dismissHint(); // the first-visit line said just that
  });
  canvas.addEventListener('pointerleave', () => {
    if (drag && (drag.moved || drag.plan)) return;
    pointer.mouse = null;
    setHover(null);
    hideTooltip();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const [x, y] = pos(e);
    const delta = e.deltaMode === 1 ? e.deltaY * 16 : e.deltaY;
    zoomTo(view.ppm * Math.exp(-delta * 0.0015), x, y, view.worldY(x), view.worldX(y));
  }, { passive: false });
}

/** The overview strip: click or drag to move the view there. */
function wireOverview() {
  let ovDrag = false;
  const ovMove = (e) => {
    if (!pointer.overview) return;
    const r = el.overview.getBoundingClientRect();
    const px = e.clientX - r.left;
    const { pad, y0, y1 } = pointer.overview;
    view.cy = y0 + ((px - pad) / (r.width - 2 * pad)) * (y1 - y0);
    state.follow = false;
    syncControls();
    render();
  };
  el.overview.addEventListener('pointerdown', (e) => { ovDrag = true; el.overview.setPointerCapture(e.pointerId); ovMove(e); });
  el.overview.addEventListener('pointermove', (e) => { if (ovDrag) ovMove(e); });
  el.overview.addEventListener('pointerup', () => { ovDrag = false; });
}

/** Drop a file anywhere on the page. */
function wireFileDrop() {
  let depth = 0;
  const hasFiles = (e) => e.dataTransfer && [...e.dataTransfer.types].includes('Files');
  document.addEventListener('dragenter', (e) => { if (hasFiles(e)) { depth++; el.drop.hidden = false; e.preventDefault(); } });
  document.addEventListener('dragover', (e) => { if (hasFiles(e)) e.preventDefault(); });
  document.addEventListener('dragleave', () => { depth = Math.max(0, depth - 1); if (!depth) el.drop.hidden = true; });
  document.addEventListener('drop', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    depth = 0;
    el.drop.hidden = true;
    openFile(e.dataTransfer.files[0]);
  });
}
