//! The WebAssembly API (wasm-bindgen): a thin layer moving [`crate::api`]'s types across the
//! JS boundary. Every error becomes a JS `Error` with the library's message.

use wasm_bindgen::prelude::*;

use crate::api::{self, Options, PlanJson, ReadNgsimOptions, SceneInput};
use crate::policy::nn::WeightSet;

#[wasm_bindgen(typescript_custom_section)]
const TYPES: &'static str = r#"
/** Metres in NGSIM's road-following frame: x lateral (grows to the right), y along the road. */
export type Point = [number, number];
export interface AgentInput {
  id: number;
  /** 16 points at 5 Hz or 31 at 10 Hz (3 s), oldest first; the last is the current position. */
  history: Point[];
  /** 1 = leftmost; derived from x (12 ft lanes from x = 0) when absent. */
  lane?: number;
  /** Metres. */
  length?: number;
  width?: number;
  /** The recorded future where known: up to 25 points at 5 Hz from t + 0.2 s (plan "recorded"). */
  future?: Point[];
}
/** A lane as a replay's `lanes` entry: NGSIM Lane_ID (1 = leftmost), lateral extent in metres. */
export interface LaneInput { id: number; left: number; center: number; right: number }
export interface SceneInput {
  agents: AgentInput[];
  frame?: number;
  /** The road's lanes, for plans (lane changes, the road's extent); absent: 12 ft lanes from
   * x = 0 for the agents' lanes. */
  lanes?: LaneInput[];
}
/** The planning ego's plan: points (metres, 5 Hz from t + 0.2 s, 1 to 25; a shorter list is
 * extended at its last step's velocity, flagged in `extrapolated`) or a maneuver from the ego's
 * current state (position, velocity of its last second). Errors name what is wrong (a lane that
 * does not exist, a point off the road, a bound). */
export type Plan =
  | Point[]
  | { kind: "points"; points: Point[] }
  /** The ego's `future` in the scene. */
  | { kind: "recorded" }
  /** Hold the speed, settle on the lane centre (quintic) over durationS (1 to 10, default 3). */
  | { kind: "keepLane"; durationS?: number }
  /** Quintic lateral move to the adjacent lane's centre over durationS (1 to 10, default 4), speed held. */
  | { kind: "laneChange"; direction: "left" | "right"; durationS?: number }
  /** Constant deceleration accelMps2 (0.5 to 8 m/s^2, default 3) down to a stop. */
  | { kind: "brake"; accelMps2?: number }
  /** Constant acceleration accelMps2 (0.5 to 3 m/s^2, default 1.5) up to 40 m/s. */
  | { kind: "speedUp"; accelMps2?: number }
  /** A smooth path to `end` at t + 5 s, through `mid` at t + 2.6 s (point 12 of 0..24); inside the road, never backwards. */
  | { kind: "drag"; end: Point; mid?: Point };
export interface PredictOptions {
  configuration: "rbp" | "mfrbp" | "planning";
  /** Vehicle id of the ego (mfrbp, planning). */
  ego?: number;
  /** Sensor range in metres (mfrbp, planning). */
  rangeM?: number;
  /** The ego's plan (planning). */
  plan?: Plan;
  /** Default 1, at most 8. */
  maxLevel?: number;
  /** Include the 6 maneuver modes of CSP and FC-CSP. */
  allModes?: boolean;
  /** Include every level's prediction of each agent (`levels`). */
  allLevels?: boolean;
  /** The networks' raw sigma, without the calibration the weights carry (default false: calibrated). */
  uncalibrated?: boolean;
  /** Levels above 0 answer the vehicles ahead as drivers do (IDM, bounded braking); the periphery's CV holds its lane and answers too; false: FC-CSP as learned, the paper's CV at level 0. Default true. */
  reactive?: boolean;
}
/** Where the reactive step changed a prediction: whom it answered, from when, how hard. */
export interface Reaction {
  /** The id of the vehicle it answered. */
  to: number;
  /** From when (s after now) its path differs from the learned one. */
  fromS: number;
  maxDecelMps2: number;
  /** How far back (m) its 5 s point is from the learned one. */
  shiftM: number;
}
/** A predicted overlap of two agents' mean footprints (length x width). */
export interface Overlap {
  /** The other agent's id. */
  with: number;
  /** The first time (s after now) they meet. */
  tS: number;
}
export interface ModePrediction {
  /** 0 keep lane, 1 left, 2 right. */
  lat: number;
  /** 0 normal, 1 braking. */
  lon: number;
  probability: number;
  mean: Point[];
  sigma: [number, number, number][];
}
export interface AgentPrediction {
  id: number;
  level: number;
  policy: "CV" | "CSP" | "FC-CSP" | "plan";
  /** The scheduler's rule: "full" (level k), "periphery" (CV at the edge of the ego's sensor
   * range: level 0, and with the reactive step answering at every level above) or "plan"
   * (the planning ego). Agents beyond the range are not returned. */
  role: "full" | "periphery" | "plan";
  /** 25 points at 5 Hz from t + 0.2 s, metres. */
  mean: Point[];
  /** Per point: sigma_x, sigma_y (metres), rho. */
  sigma: [number, number, number][];
  /** Per point: the radii, in sigma, of the ellipses that hold the truth 39.3 % ("1σ") and
   * 86.5 % ("2σ") of the time: [1, 2] for a Gaussian, the inner one other under a radius
   * calibration. The modes share them. */
  radii: [number, number][];
  latProbs: [number, number, number] | null;
  lonProbs: [number, number] | null;
  modes: ModePrediction[] | null;
  /** Metres between the 5 s mean and the agent's level-below 5 s mean (level k against k - 1); null at level 0. */
  shiftM: number | null;
  /** The planning ego only: per point, true where it extends a plan that ended earlier (draw dashed). */
  extrapolated: boolean[] | null;
  /** With `allLevels`: the prediction at each level 0..=level. */
  levels: LevelPrediction[] | null;
  /** Set where the reactive step changed this prediction. */
  reaction: Reaction | null;
  /** The agents whose predicted footprint this one's meets (pairs overlapping already now left out). */
  overlaps: Overlap[];
  /** The planning ego only: one line when the plan asks for more than the training data holds, else null. */
  planNote: string | null;
}
export interface LevelPrediction {
  level: number;
  policy: "CV" | "CSP" | "FC-CSP" | "plan";
  mean: Point[];
  sigma: [number, number, number][];
  /** As AgentPrediction.radii, for this level. */
  radii: [number, number][];
  /** As AgentPrediction.shiftM, for this level. */
  shiftM: number | null;
  /** As AgentPrediction.reaction, for this level. */
  reaction: Reaction | null;
}
/** A plan's risk against the others' predictions (`planRisk`): metres, seconds after now. */
export interface PlanRisk {
  /** The smallest gap, bumper to bumper along the road, to a vehicle sharing the ego's lane
   * corridor (their footprints overlap laterally) at that time; 0 where they overlap; null
   * when none ever shares it. */
  minGapM: number | null;
  minGapWith: number | null;
  minGapTS: number | null;
  /** The smallest time to collision: that gap over the speed at which it closes; null when none closes. */
  ttcS: number | null;
  ttcWith: number | null;
  ttcTS: number | null;
  /** The others whose footprint meets the ego's, first when. */
  overlaps: Overlap[];
}
export interface PlanUpdate {
  /** Every predicted agent, as `predict` returns them for the new plan. */
  agents: AgentPrediction[];
  /** Per level 0..=maxLevel, the ids of the agents recomputed there (level 0: the ego). */
  recomputed: number[][];
}

/** A recording as the page replays it (see `readNgsim`). Metres, NGSIM's 10 Hz frames. */
export interface Replay {
  /** The file name, plus location and period when the file holds several recordings. */
  name: string;
  file: string;
  location: string;
  /** True for traffic from `mfrbp simulate` (its file names say "simulated"). */
  simulated: boolean;
  /** Seconds per frame (0.1). */
  frameS: number;
  /** NGSIM Frame_ID of frame 0. */
  firstFrame: number;
  frames: number;
  /** Left to right; lateral extent and median position in metres. */
  lanes: { id: number; left: number; center: number; right: number }[];
  /** One per contiguous track: positions per frame from `start`. */
  vehicles: { id: number; length: number; width: number; start: number; x: number[]; y: number[]; lane: number[] }[];
}
export interface ReadNgsimOptions {
  /** Keep, per recording, the window of at most this many seconds with the most traffic. */
  maxSeconds?: number;
  /** Skip malformed rows instead of failing on the first. */
  lenient?: boolean;
  /** Location of .txt files (they carry none), e.g. "us-101"; guessed from the name if absent. */
  location?: string;
}
"#;

fn js_error(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// Runs as the module is instantiated: a Rust panic is reported on the console (then the call
/// throws a `RuntimeError`). Calling it again does nothing.
#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

/// Predicts scenes with the CV, CSP and FC-CSP policies and the MFRBP scheduler.
#[wasm_bindgen]
pub struct Predictor {
    inner: api::Predictor,
}

#[wasm_bindgen]
impl Predictor {
    /// A predictor with the weights embedded in the package (one set per configuration).
    #[wasm_bindgen(constructor)]
    pub fn new() -> Result<Predictor, JsError> {
        Ok(Predictor { inner: api::Predictor::embedded().map_err(js_error)? })
    }

    /// A predictor using one set of weights (from `mfrbp train`: config.json text and the
    /// csp / fccsp safetensors bytes) for every configuration.
    #[wasm_bindgen(js_name = fromSafetensors)]
    pub fn from_safetensors(config_json: &str, csp: &[u8], fccsp: &[u8]) -> Result<Predictor, JsError> {
        let set = WeightSet::from_bytes(config_json, csp.to_vec(), Some(fccsp.to_vec())).map_err(js_error)?;
        Ok(Predictor { inner: api::Predictor::with_weights(&set).map_err(js_error)? })
    }

    /// `scene`: { agents: [{ id, history: [[x, y], ...] (metres), lane?, length?, width? }] };
    /// `options`: { configuration: "rbp" | "mfrbp" | "planning", ego?, rangeM?, plan?,
    /// maxLevel?, allModes? }. Returns one object per predicted agent (see the README).
    #[wasm_bindgen(unchecked_return_type = "AgentPrediction[]")]
    pub fn predict(
        &self,
        #[wasm_bindgen(unchecked_param_type = "SceneInput")] scene: JsValue,
        #[wasm_bindgen(unchecked_param_type = "PredictOptions")] options: JsValue,
    ) -> Result<JsValue, JsError> {
        let (scene, options) = inputs(scene, options)?;
        to_js(&self.inner.predict(&scene, &options).map_err(js_error)?)
    }

    /// A plan session: `scene` predicted under `options` (configuration "planning"), kept so
    /// that `updatePlan` recomputes only the agents a new plan reaches.
    pub fn prepare(
        &self,
        #[wasm_bindgen(unchecked_param_type = "SceneInput")] scene: JsValue,
        #[wasm_bindgen(unchecked_param_type = "PredictOptions")] options: JsValue,
    ) -> Result<PlanSession, JsError> {
        let (scene, options) = inputs(scene, options)?;
        Ok(PlanSession { inner: self.inner.prepare(&scene, &options).map_err(js_error)? })
    }
}

/// A scene's planning-aware prediction whose plan can change (from `Predictor.prepare`).
#[wasm_bindgen]
pub struct PlanSession {
    inner: api::PlanSession,
}

#[wasm_bindgen]
impl PlanSession {
    /// The current predictions, as `Predictor.predict` returns them.
    #[wasm_bindgen(unchecked_return_type = "AgentPrediction[]")]
    pub fn predictions(&self) -> Result<JsValue, JsError> {
        to_js(&self.inner.predictions())
    }

    /// Replaces the ego's plan: the predictions `predict` would give for it, and the agents
    /// recomputed per level. A bad plan is an error and leaves the session as it was.
    #[wasm_bindgen(js_name = updatePlan, unchecked_return_type = "PlanUpdate")]
    pub fn update_plan(&mut self, #[wasm_bindgen(unchecked_param_type = "Plan")] plan: JsValue) -> Result<JsValue, JsError> {
        let plan: PlanJson = api::limits::js::from_js(plan, "plan").map_err(js_error)?;
        to_js(&self.inner.update_plan(&plan.0).map_err(js_error)?)
    }
}

fn inputs(scene: JsValue, options: JsValue) -> Result<(SceneInput, Options), JsError> {
    let scene: SceneInput = api::limits::js::from_js(scene, "scene").map_err(js_error)?;
    let options: Options = api::limits::js::from_js(options, "options").map_err(js_error)?;
    Ok((scene, options))
}

fn to_js(value: &impl serde::Serialize) -> Result<JsValue, JsError> {
    value.serialize(&serde_wasm_bindgen::Serializer::json_compatible()).map_err(js_error)
}

/// The risk of agent `ego`'s predicted mean against the other predictions (as `predict`
/// returns them; only `id` and `mean` are read), with the sizes and positions of `scene`:
/// the smallest gap, the smallest time to collision and the overlaps (see `PlanRisk`).
#[wasm_bindgen(js_name = planRisk, unchecked_return_type = "PlanRisk")]
pub fn plan_risk(
    #[wasm_bindgen(unchecked_param_type = "SceneInput")] scene: JsValue,
    #[wasm_bindgen(unchecked_param_type = "AgentPrediction[]")] predictions: JsValue,
    ego: u32,
) -> Result<JsValue, JsError> {
    let scene: SceneInput = api::limits::js::from_js(scene, "scene").map_err(js_error)?;
    let predictions: Vec<api::RiskAgent> = api::limits::js::from_js(predictions, "predictions").map_err(js_error)?;
    to_js(&api::risk(&scene, &predictions, ego).map_err(js_error)?)
}

#[wasm_bindgen]
extern "C" {
    /// The TypeScript type of `readNgsim`'s optional options.
    #[wasm_bindgen(typescript_type = "ReadNgsimOptions")]
    pub type ReadNgsimOptionsJs;
}

/// Reads an NGSIM file (CSV export or .txt, plain or gzip; `name` is its file name, used in
/// messages and to guess a .txt file's location) into its replays, busiest first.
#[wasm_bindgen(js_name = readNgsim, unchecked_return_type = "Replay[]")]
pub fn read_ngsim(
    #[wasm_bindgen(unchecked_param_type = "Uint8Array")] bytes: &JsValue,
    name: &str,
    options: Option<ReadNgsimOptionsJs>,
) -> Result<JsValue, JsError> {
    let bytes = api::limits::js::ngsim_bytes(bytes, name).map_err(js_error)?;
    let options: ReadNgsimOptions = match options.map(JsValue::from) {
        Some(o) if !o.is_null() && !o.is_undefined() => api::limits::js::from_js(o, "options").map_err(js_error)?,
        _ => ReadNgsimOptions::default(),
    };
    to_js(&api::read_ngsim(&bytes, name, &options).map_err(js_error)?)
}
