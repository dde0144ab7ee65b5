// Type-checked by tsc --noEmit against the package's own definitions, as CommonJS (a .cts file
// under --module nodenext: the package's "require" entry, mfrbp.d.cts).
import { init, initSync, Predictor, SceneInput, PredictOptions, AgentPrediction, readNgsim, Replay, Plan, PlanSession, PlanUpdate, LevelPrediction } from "mfrbp";

const scene: SceneInput = { agents: [{ id: 1, history: Array.from({ length: 16 }, (_, k) => [1.8, 4 * (k - 15)] as [number, number]) }] };
const options: PredictOptions = { configuration: "rbp", maxLevel: 1 };
const out: AgentPrediction[] = new Predictor().predict(scene, options);
const first: number = out[0].mean[24][1];
const level: number = out[0].level;
console.log(first, level);
// The definitions are real types, not `any`: these must be rejected.
// @ts-expect-error: configuration is one of "rbp" | "mfrbp" | "planning"
const wrong: PredictOptions = { configuration: "fast" };
// @ts-expect-error: a prediction's level is a number
const notALevel: string = out[0].level;
console.log(wrong, notALevel);
// NGSIM bytes -> replays, options optional.
const replays: Replay[] = readNgsim(new Uint8Array(0), "empty.csv");
const lanes: number = replays[0].lanes[0].right - replays[0].lanes[0].left;
const firstX: number = replays[0].vehicles[0].x[0];
console.log(lanes, firstX, readNgsim(new Uint8Array(0), "a.txt", { maxSeconds: 60, location: "us-101" }));
// @ts-expect-error: maxSeconds is a number
readNgsim(new Uint8Array(0), "a.csv", { maxSeconds: "60" });
// Plans and plan sessions.
const planScene: SceneInput = { ...scene, lanes: [{ id: 1, left: 0, center: 1.83, right: 3.66 }] };
const session: PlanSession = new Predictor().prepare(planScene, { configuration: "planning", ego: 1, rangeM: 60, plan: { kind: "keepLane" }, allLevels: true });
const plans: Plan[] = [{ kind: "laneChange", direction: "left", durationS: 4 }, { kind: "brake" }, { kind: "drag", end: [1.8, 120], mid: [1.8, 60] }, [[1.8, 4]], { kind: "recorded" }];
const update: PlanUpdate = session.updatePlan(plans[1]);
const recomputedAtLevel1: number[] = update.recomputed[1];
const dashed: boolean[] | null = update.agents[0].extrapolated;
const levels: LevelPrediction[] | null = session.predictions()[0].levels;
const shift: number | null = update.agents[0].shiftM;
console.log(recomputedAtLevel1, dashed, levels, shift);
// @ts-expect-error: a lane change says which way
session.updatePlan({ kind: "laneChange" });
// @ts-expect-error: no such maneuver
session.updatePlan({ kind: "teleport" });
// Node loads the wasm itself; init and initSync exist for code shared with the browser.
const ready: Promise<void> = init();
initSync();
console.log(ready);
