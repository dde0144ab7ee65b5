// The planning ego's plan as the page holds it: its recorded future, a maneuver (keep lane,
// lane change left / right over a duration, brake, speed up at an acceleration) or a path
// dragged by hand. A dragged plan's points are held as offsets (metres) from the ego's
// position, so that a link restores it exactly; the library gets them in road metres
// (its `Plan` type, see pkg/mfrbp.d.ts). No state here: state.js holds the plan.

/** Index of the plan's midpoint handle in the 25 points (t + 2.6 s, the library's `mid`). */
export const MID_INDEX = 12;

/** Each maneuver's parameter: the library's bounds and default, the control's step. */
export const PLAN_PARAMS = {
  laneChange: { name: 'durationS', label: 'Duration', unit: 's', min: 1, max: 10, step: 0.5, value: 4 },
  brake: { name: 'accelMps2', label: 'Deceleration', unit: 'm/s²', min: 0.5, max: 8, step: 0.5, value: 3 },
  speedUp: { name: 'accelMps2', label: 'Acceleration', unit: 'm/s²', min: 0.5, max: 3, step: 0.25, value: 1.5 },
};

export const RECORDED = Object.freeze({ kind: 'recorded' });

/** The plan of kind `kind` (a direction for a lane change), with its parameter's default. */
export function planOfKind(kind, direction = 'left') {
  if (kind === 'laneChange') return { kind, direction, durationS: PLAN_PARAMS.laneChange.value };
  if (kind === 'brake' || kind === 'speedUp') return { kind, accelMps2: PLAN_PARAMS[kind].value };
  if (kind === 'keepLane') return { kind };
  return RECORDED;
}

/** The plan with its maneuver's parameter set to `v` (within the library's bounds). */
/** The plan a maneuver button asks for, given the current plan: of its kind, keeping the current parameter where the kind is the same. */
export function buttonPlan(kind, direction, current) {
  const next = planOfKind(kind, direction);
  return PLAN_PARAMS[kind] && current.kind === kind ? withParam(next, current[PLAN_PARAMS[kind].name]) : next;
}

/** The maneuver buttons ({ kind, direction }) whose plans the risk panel compares. */
export const MANEUVER_BUTTONS = Object.freeze([
  { kind: 'recorded' }, { kind: 'keepLane' }, { kind: 'laneChange', direction: 'left' }, { kind: 'laneChange', direction: 'right' }, { kind: 'brake' }, { kind: 'speedUp' },
]);

export function withParam(plan, v) {
  const p = PLAN_PARAMS[plan.kind];
  if (!p || !Number.isFinite(v)) return plan;
  return { ...plan, [p.name]: Math.min(p.max, Math.max(p.min, v)) };
}

const r2 = (v) => Math.round(v * 100) / 100;

/** A dragged plan: its 5 s point `end` and optional 2.6 s point `mid`, offsets from the ego (metres, to the cm). */
export function dragPlan(end, mid = null) {
  const plan = { kind: 'drag', end: [r2(end[0]), r2(end[1])] };
  if (mid) plan.mid = [r2(mid[0]), r2(mid[1])];
  return plan;
}

/** The library's plan for the ego at `at` ([x, y] metres): a dragged plan's offsets made road metres. */
export function libraryPlan(plan, at) {
  if (plan.kind !== 'drag') return { ...plan };
  const abs = (d) => [r2(at[0] + d[0]), r2(at[1] + d[1])];
  const out = { kind: 'drag', end: abs(plan.end) };
  if (plan.mid) out.mid = abs(plan.mid);
  return out;
}

/** The plan as the address holds it: recorded, keepLane, laneChange_left_4, brake_3, speedUp_1.5, drag_dx_dy[_mx_my]. */
export function planToken(plan) {
  switch (plan.kind) {
    case 'laneChange': return `laneChange_${plan.direction}_${plan.durationS}`;
    case 'brake': case 'speedUp': return `${plan.kind}_${plan.accelMps2}`;
    case 'drag': return ['drag', ...plan.end, ...(plan.mid || [])].join('_');
    default: return plan.kind;
  }
}

/** The plan of an address token (planToken), or an Error naming what is wrong with it. */
export function parsePlanToken(token) {
  const [kind, ...rest] = token.split('_');
  const nums = rest.map(Number);
  const bad = (why) => new Error(`the link's plan "${token}": ${why}`);
  if (kind === 'recorded' || kind === 'keepLane') return rest.length ? bad('takes no parameters') : planOfKind(kind);
  if (kind === 'laneChange') {
    if (rest[0] !== 'left' && rest[0] !== 'right') return bad('expected laneChange_left_SECONDS or laneChange_right_SECONDS');
    const plan = planOfKind(kind, rest[0]);
    return rest.length > 1 ? checked(plan, Number(rest[1]), bad) : plan;
  }
  if (kind === 'brake' || kind === 'speedUp') return rest.length ? checked(planOfKind(kind), nums[0], bad) : planOfKind(kind);
  if (kind === 'drag') {
    if ((nums.length !== 2 && nums.length !== 4) || !nums.every(Number.isFinite)) return bad('expected drag_DX_DY or drag_DX_DY_MX_MY (metres from the ego)');
    return dragPlan(nums.slice(0, 2), nums.length === 4 ? nums.slice(2) : null);
  }
  return bad('unknown kind (recorded, keepLane, laneChange, brake, speedUp, drag)');
}

function checked(plan, v, bad) {
  const p = PLAN_PARAMS[plan.kind];
  if (!Number.isFinite(v) || v < p.min || v > p.max) return bad(`${p.label.toLowerCase()} must be ${p.min} to ${p.max} ${p.unit}`);
  return withParam(plan, v);
}

/** The plan in words, for the page's messages. */
export function planText(plan) {
  switch (plan.kind) {
    case 'recorded': return 'recorded future';
    case 'keepLane': return 'keep lane';
    case 'laneChange': return `lane change ${plan.direction} over ${plan.durationS} s`;
    case 'brake': return `brake at ${plan.accelMps2} m/s²`;
    case 'speedUp': return `speed up at ${plan.accelMps2} m/s²`;
    case 'drag': return `dragged to ${plan.end[1] >= 0 ? '+' : ''}${plan.end[1].toFixed(1)} m ahead, ${plan.end[0] >= 0 ? '+' : ''}${plan.end[0].toFixed(1)} m lateral`;
    default: return plan.kind;
  }
}
