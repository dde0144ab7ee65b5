// The table of predicted agents: id, lane, level, policy, role, maneuver, errors at 1, 3 and
// 5 s, how far the agent's level-k mean moved from its level k-1 mean at 5 s (the library's
// shiftM) and how far its mean moved with the last change of plan or level (changes.js).
// Sorted by the header the user clicked (state.sort).

import { el, esc, fmt } from './dom.js';
import { state, shownPrediction } from './state.js';
import { colorOf, inkOn } from './levels.js';
import { currentChanges } from './changes.js';

export const LAT_NAMES = ['keep lane', 'left', 'right'];

/** A prediction's level and policy on a pill of its colour. */
export function policyBadge(p) {
  const c = colorOf(p);
  return `<span class="badge" style="background:${c};color:${inkOn(c)}">L${p.level} ${esc(p.policy)}</span>`;
}

/** The value a column sorts by (null last, whatever the direction). */
function sortValue(key, p, lane, moved) {
  if (key === 'lane') return lane ?? null;
  if (key === 'level') return p.level;
  if (key === 'shift') return p.shiftM ?? null;
  if (key === 'moved') return moved ? moved.d5 : null;
  return p.id;
}

export function renderTable() {
  const last = shownPrediction();
  const ch = currentChanges();
  const scene = new Map((last && last.scene ? last.scene.agents : []).map((a) => [a.id, a]));
  const { key, dir } = state.sort;
  const rows = (last ? last.predictions : []).map((p) => {
    const a = scene.get(p.id), moved = ch ? ch.moved.get(p.id) || null : null;
    return { p, a, moved, v: sortValue(key, p, a && a.lane, moved) };
  });
  rows.sort((x, y) => (x.v === null) - (y.v === null) || (x.v === null ? 0 : dir * (x.v - y.v)) || x.p.id - y.p.id);
  for (const th of el.agentsHead.querySelectorAll('th[data-sort]')) {
    th.setAttribute('aria-sort', th.dataset.sort === key ? (dir > 0 ? 'ascending' : 'descending') : 'none');
  }
  el.agentsCount.textContent = last && !last.notice ? `· ${rows.length} at frame ${last.frame}` : '';
  if (!rows.length) {
    el.agentsBody.innerHTML = `<tr><td colspan="12" class="empty-row">${last && last.notice ? esc(last.notice) : 'No prediction yet.'}</td></tr>`;
    return;
  }
  const frag = document.createDocumentFragment();
  for (const { p, a, moved } of rows) {
    const tr = document.createElement('tr');
    Object.assign(tr.dataset, { id: String(p.id), level: String(p.level), policy: p.policy, role: p.role });
    if (p.shiftM !== null && p.shiftM !== undefined) tr.dataset.shift = String(p.shiftM);
    if (moved) tr.dataset.moved = String(moved.d5);
    const errs = last.errors ? last.errors.perAgent.get(p.id) : null;
    let lat = '–', brake = '–';
    if (p.latProbs) {
      const k = p.latProbs.indexOf(Math.max(...p.latProbs));
      lat = `${LAT_NAMES[k]} ${(p.latProbs[k] * 100).toFixed(0)}%`;
    }
    if (p.lonProbs) brake = `${(p.lonProbs[1] * 100).toFixed(0)}%`;
    const e = (h) => (errs && errs[h] !== null && p.policy !== 'plan' ? fmt(errs[h]) : '–');
    const shift = p.shiftM === null || p.shiftM === undefined ? '–' : fmt(p.shiftM);
    const change = moved ? `<span class="moved">${fmt(moved.d5)}</span>` : ch ? '≤ 0.05' : '–';
    tr.innerHTML = `<td>${p.id}</td><td>${a && a.lane ? a.lane : '–'}</td><td>${p.level}</td><td>${policyBadge(p)}</td><td>${esc(p.role)}</td><td>${lat}</td><td>${brake}</td><td>${e(0)}</td><td>${e(2)}</td><td>${e(4)}</td><td>${shift}</td><td>${change}</td>`;
    frag.append(tr);
  }
  el.agentsBody.replaceChildren(frag);
  highlightRows();
}

export function highlightRows() {
  const focus = state.hover ?? state.ego;
  for (const tr of el.agentsBody.children) {
    const id = Number(tr.dataset.id);
    tr.classList.toggle('focus', id === focus);
    tr.classList.toggle('ego', id === state.ego);
  }
}
