// The plan editor of planning-aware MFRBP: the ego's plan as its recorded future or a
// maneuver (buttons, and the maneuver's duration or acceleration), or dragged by hand on
// the road (the handles at the plan's 5 s and 2.6 s points). Every change re-predicts at
// once (the worker's plan session recomputes only what the plan reaches); a plan the
// library refuses is named in the editor's message and the plan goes back to the last one.

import { el, esc, fmt } from './dom.js';
import { state, view, clamp, shownPrediction } from './state.js';
import { setPlan } from './actions.js';
import { captureBase, holdBase } from './changes.js';
import { MID_INDEX, PLAN_PARAMS, MANEUVER_BUTTONS, buttonPlan, withParam, dragPlan, planText, planToken } from './plan.js';
import { pointer, render } from './road.js';
import { toast } from './messages.js';

export function wirePlanEditor() {
  el.planKinds.addEventListener('click', (e) => {
    const b = e.target.closest('button[data-plan]');
    if (!b) return;
    const kind = b.dataset.plan;
    if (kind === 'drag') { freezeAsDrag(); return; }
    const same = state.plan.kind === kind && (kind !== 'laneChange' || state.plan.direction === b.dataset.direction);
    if (same) return;
    captureBase();
    setPlan(buttonPlan(kind, b.dataset.direction, state.plan));
  });
  let sliding = false;
  el.planValue.addEventListener('input', () => {
    if (!sliding) { holdBase(true); sliding = true; }
    setPlan(withParam(state.plan, Number(el.planValue.value)));
  });
  el.planValue.addEventListener('change', () => { sliding = false; holdBase(false); });
}

/** "Dragged" turns the shown plan into a dragged one through its 5 s and 2.6 s points, to adjust on the road. */
function freezeAsDrag() {
  if (state.plan.kind === 'drag') return;
  const ego = egoPlan();
  if (!ego) return;
  const [x, y] = ego.at;
  const off = (p) => [p[0] - x, p[1] - y];
  captureBase();
  setPlan(dragPlan(off(ego.p.mean[ego.p.mean.length - 1]), off(ego.p.mean[MID_INDEX])));
  toast('Drag the round handles at the end of the ego\'s plan (5 s) and at 2.6 s on the road.');
}

/** The ego's shown plan: { p (its prediction), at ([x, y] now) }, or null. */
function egoPlan() {
  const last = shownPrediction();
  if (state.configuration !== 'planning' || !last || last.notice || !state.index) return null;
  const p = last.byId.get(state.ego);
  const tr = state.index.track(state.ego, last.frame);
  if (!p || p.policy !== 'plan' || !tr) return null;
  return { p, at: [tr.v.x[tr.i], tr.v.y[tr.i]] };
}

/** The handle ('end' or 'mid') under canvas point (x, y), or null (handles as last drawn). */
export function planHandleAt(x, y) {
  const hs = pointer.drawn.handles;
  if (!hs || state.configuration !== 'planning') return null;
  const reach = matchMedia('(pointer: coarse)').matches ? 20 : 11;
  let best = null, bestD = reach;
  for (const which of ['end', 'mid']) {
    const h = hs[which];
    const d = h ? Math.hypot(h.x - x, h.y - y) : Infinity;
    if (d <= bestD) { best = which; bestD = d; }
  }
  return best;
}

/** Starts dragging handle `which` (the base of the change is held until the drag ends). */
export function startPlanDrag(which) {
  const ego = egoPlan();
  if (!ego) return false;
  holdBase(true);
  const [x, y] = ego.at;
  const off = (p) => [p[0] - x, p[1] - y];
  const cur = state.plan.kind === 'drag' ? state.plan : { end: off(ego.p.mean[ego.p.mean.length - 1]), mid: null };
  state.planDrag = { which, origin: ego.at, end: cur.end, mid: which === 'mid' ? off(ego.p.mean[MID_INDEX]) : cur.mid, at: null };
  return true;
}

/** The dragged handle to canvas point (px, py): kept on the lanes and ahead of the ego. */
export function movePlanDrag(px, py) {
  const d = state.planDrag;
  if (!d || !state.index) return;
  const ix = state.index;
  const wx = clamp(view.worldX(py), ix.laneLeft + 0.5, ix.laneRight - 0.5);
  const wy = Math.max(view.worldY(px), d.origin[1] + (d.which === 'mid' ? 1 : 2));
  d.at = [wx, wy];
  const off = [wx - d.origin[0], wy - d.origin[1]];
  if (d.which === 'end') d.end = off; else d.mid = off;
  setPlan(dragPlan(d.end, d.mid));
}

export function endPlanDrag() {
  state.planDrag = null;
  holdBase(false);
  render();
}

/** The editor shows the state: shown in planning only, the plan's kind, its parameter, the message, the library's note on the plan. */
export function syncPlanEditor() {
  const on = state.configuration === 'planning';
  el.planEditor.hidden = !on;
  if (!on) return;
  const plan = state.plan;
  for (const b of el.planKinds.querySelectorAll('button[data-plan]')) {
    const checked = b.dataset.plan === plan.kind && (plan.kind !== 'laneChange' || b.dataset.direction === plan.direction);
    b.setAttribute('aria-checked', String(checked));
  }
  const param = PLAN_PARAMS[plan.kind];
  el.planParam.hidden = !param;
  if (param) {
    el.planParamLabel.textContent = param.label;
    Object.assign(el.planValue, { min: String(param.min), max: String(param.max), step: String(param.step) });
    el.planValue.value = String(plan[param.name]);
    el.planValueOut.textContent = `${plan[param.name]} ${param.unit}`;
  }
  // The library's note on the shown plan (it brakes harder than the training data holds).
  const last = shownPrediction();
  const ego = last && !last.notice && last.plan ? last.byId.get(state.ego) : null;
  const note = ego && ego.policy === 'plan' ? ego.planNote : null;
  el.planNote.hidden = !note;
  el.planNote.textContent = note ? note.replace(/m\/s\^2/g, 'm/s²') : '';
  renderRisk();
  const r = state.refusal;
  el.planMsg.dataset.kind = r ? 'refused' : 'hint';
  el.planMsg.innerHTML = r
    ? `<strong>Refused (${esc(planText(r.plan))}):</strong> ${esc(r.message)}`
    : `Plan: ${esc(planText(plan))}. Drag the round handle at the end of the ego's plan (or the small one at 2.6 s) to draw it by hand.`;
}

const BUTTON_NAMES = { recorded: 'Recorded', keepLane: 'Keep lane', 'laneChange:left': '← Change left', 'laneChange:right': 'Change right →', brake: 'Brake', speedUp: 'Speed up' };

/** One plan's risk in words: the smallest gap, the time to collision, the first overlap. */
function riskCells(r) {
  if (!r) return '<td colspan="3" class="muted">–</td>';
  const who = (id) => (id === state.ego ? `ego ${id}` : `${id}`);
  const gap = r.minGapM === null ? '<td data-gap="none">no one in its lane</td>' : `<td data-gap="${r.minGapM}">${fmt(r.minGapM, 1)} m <span class="sub">to ${who(r.minGapWith)} at ${fmt(r.minGapTS, 1)} s</span></td>`;
  const ttc = r.ttcS === null ? '<td data-ttc="none">never closing</td>' : `<td data-ttc="${r.ttcS}"${r.ttcS < 2 ? ' class="warn"' : ''}>${fmt(r.ttcS, 1)} s <span class="sub">${who(r.ttcWith)} at ${fmt(r.ttcTS, 1)} s</span></td>`;
  const ov = r.overlaps.length ? `<td class="overlap" data-overlaps="${r.overlaps.length}">${r.overlaps.map((o) => `${who(o.with)} at ${fmt(o.tS, 1)} s`).join(', ')}</td>` : '<td data-overlaps="0">none</td>';
  return gap + ttc + ov;
}

/** The risk panel beside the buttons: for the shown plan and each maneuver button, the library's planRisk against the others' answers. */
function renderRisk() {
  const last = shownPrediction();
  const rk = state.risk;
  // The figures of this scene, frame and ego; dimmed while those of the shown plan are being computed.
  const on = state.configuration === 'planning' && !state.playing && last && !last.notice && rk && rk.setting === last.setting && (rk.current || rk.error);
  el.planRisk.hidden = !on;
  if (!on) {
    delete el.planRisk.dataset.key;
    delete el.planRisk.dataset.state;
    return;
  }
  el.planRisk.dataset.key = rk.key;
  if (rk.pending || rk.key !== last.key) { el.planRisk.dataset.state = 'pending'; return; } // the last figures stay until the new ones come
  el.planRisk.dataset.state = rk.error ? 'error' : 'ready';
  if (rk.error) { el.planRisk.innerHTML = `<p class="muted">Risk not computed: ${esc(rk.error)}</p>`; return; }
  const shown = planToken(state.plan);
  const rows = [`<tr class="current" data-plan="current"><th scope="row">This plan <span class="sub">(${esc(planText(state.plan))})</span></th>${riskCells(rk.current)}</tr>`];
  for (const b of MANEUVER_BUTTONS) {
    const p = buttonPlan(b.kind, b.direction, state.plan);
    const t = planToken(p);
    const a = rk.buttons[t];
    if (!a) continue;
    const name = BUTTON_NAMES[b.direction ? `${b.kind}:${b.direction}` : b.kind];
    const cells = a.refused ? `<td colspan="3" class="muted" title="${esc(a.refused)}">refused: ${esc(a.refused.split(':').slice(-1)[0].trim().slice(0, 80))}</td>` : riskCells(a.risk);
    rows.push(`<tr data-plan="${esc(t)}"${t === shown ? ' class="is-shown"' : ''}><th scope="row">${esc(name)}${PLAN_PARAMS[p.kind] ? ` <span class="sub">${p[PLAN_PARAMS[p.kind].name]} ${PLAN_PARAMS[p.kind].unit}</span>` : ''}</th>${cells}</tr>`);
  }
  el.planRisk.innerHTML = `<table class="risk"><caption>Risk against the others' answers (predicted means; the library's planRisk)</caption><thead><tr><th></th><th scope="col" title="The smallest gap, bumper to bumper along the road, to a vehicle in the ego's lane corridor">smallest gap</th><th scope="col" title="The smallest time to collision: the gap over the speed at which it closes">time to collision</th><th scope="col" title="Predicted footprints that meet the ego's">overlap</th></tr></thead><tbody>${rows.join('')}</tbody></table>`;
}
