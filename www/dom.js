// The page's elements (index.html), looked up once, and the small HTML helpers the panels
// share. No state, no imports.

const $ = (id) => document.getElementById(id);

export const el = {
  engine: $('engine'), engineText: $('engine-text'), errors: $('errors'),
  scene: $('scene'), file: $('file'), fileEmpty: $('file-empty'), config: $('config'), maxLevel: $('max-level'),
  rangeControl: $('range-control'), configHelp: $('config-help'), rangeSlider: $('range-slider'), rangeNumber: $('range-number'), rangeHint: $('range-hint'), rangeWhy: $('range-why'),
  overview: $('overview'), wrap: $('canvas-wrap'), road: $('road'), tooltip: $('tooltip'), notice: $('notice'),
  empty: $('empty'), drop: $('drop'), legend: $('legend'), hint: $('hint'),
  showTruth: $('show-truth'), showPaths: $('show-paths'), uncertainty: $('uncertainty'), showModes: $('show-modes'),
  latScale: $('lat-scale'), follow: $('follow'), resetView: $('reset-view'),
  stepBack: $('step-back'), play: $('play'), stepForward: $('step-forward'), speed: $('speed'), timeline: $('timeline'), timelineGaps: $('timeline-gaps'),
  time: $('time'), share: $('share'), keepup: $('keepup'),
  focusTitle: $('focus-title'), focusBody: $('focus-body'), accuracy: $('accuracy'), perf: $('perf'),
  agentsBody: document.querySelector('#agents tbody'), agentsHead: document.querySelector('#agents thead'), agentsCount: $('agents-count'),
  planEditor: $('plan-editor'), planKinds: $('plan-kinds'), planParam: $('plan-param'), planParamLabel: $('plan-param-label'),
  weightsName: $('weights-name'), weightsFiles: $('weights-files'), weightsDir: $('weights-dir'), weightsEmbedded: $('weights-embedded'),
  planValue: $('plan-value'), planValueOut: $('plan-value-out'), planMsg: $('plan-msg'), planNote: $('plan-note'), planRisk: $('plan-risk'), changeLine: $('change-line'), levels: $('levels'), levelToggles: $('level-toggles'),
};

/** A number with `d` decimals, '–' where there is none. */
export function fmt(v, d = 2) {
  return v === null || v === undefined || !Number.isFinite(v) ? '–' : v.toFixed(d);
}

/** Text made safe to put into HTML. */
export function esc(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}
