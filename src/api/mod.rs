//! The JavaScript-facing API in plain Rust: scene and option types in metres, their checks
//! and their conversion to the library's scenes and configurations. The wasm layer
//! (`wasm.rs`) only moves these types across the boundary.
//!
//! Units: metres in the road-following frame (x lateral, growing to the right; y
//! longitudinal, in the direction of travel), 5 Hz histories of 16 points (3 s, oldest
//! first, the last is the current position) or 10 Hz histories of 31 points (downsampled).

use serde::{Deserialize, Serialize};

pub mod limits;
mod plan;
mod predictor;
mod risk;
mod session;

pub use plan::{Direction, LaneInput, PlanInput, PlanJson};
pub use predictor::{Models, Predictor};
pub use risk::{risk, RiskAgent, RiskOutput};
pub use session::{PlanSession, PlanUpdate};

use crate::error::{Error, Result};
use crate::ngsim::{read_replays, Agent, ReadOptions, Replay, Scene};
use crate::policy::maneuver::Road;
use crate::policy::nn::Experiment;
use crate::policy::{Gaussian, Prediction};
use crate::scheduler::{AgentPrediction, Configuration, EgoRole, ScenePrediction};
use crate::units::{FRAME_S, FUT_LEN, HIST_FRAMES, HIST_LEN, LANE_WIDTH_FT, M_PER_FT, STEP};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
/// One agent of a scene as the JS API takes it (metres).
pub struct AgentInput {
    /// The vehicle's id, unique in the scene.
    pub id: u32,
    /// [x, y] metres, 16 points at 5 Hz or 31 at 10 Hz.
    #[serde(deserialize_with = "limits::history")]
    pub history: Vec<[f32; 2]>,
    /// 1 = leftmost; derived from x (12 ft lanes from x = 0) when absent.
    pub lane: Option<u8>,
    /// Metres.
    pub length: Option<f32>,
    /// Metres.
    pub width: Option<f32>,
    /// The recorded future where known: [x, y] metres at 5 Hz from t + 0.2 s, up to 25
    /// points (the planning ego's plan `{"kind": "recorded"}`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub future: Option<Vec<[f32; 2]>>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
/// A scene as the JS API takes it: the agents with their histories, in metres.
pub struct SceneInput {
    #[serde(deserialize_with = "limits::agents")]
    /// The agents, at most 1000 ([`limits`]).
    pub agents: Vec<AgentInput>,
    #[serde(default)]
    /// The scene's frame number (NGSIM Frame_ID, 10 Hz), kept with the scene; 0 when absent.
    pub frame: u32,
    /// The road's lanes (as a replay's `lanes`), for plans: lane changes and the road's
    /// extent. Absent: 12 ft lanes from x = 0 for the agents' lanes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lanes: Option<Vec<LaneInput>>,
}

/// A configuration of the JS API by name: "rbp", "mfrbp" or "planning", each run with the
/// weights of the experiment of the same name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(try_from = "String")]
pub enum ConfigurationKind {
    /// L1-RBP: every agent at the top level.
    Rbp,
    /// L1-MFRBP: ego-centric, agents within the ego's sensor range.
    Mfrbp,
    /// Planning-aware L1-MFRBP: the ego's plan replaces its level-0 prediction.
    Planning,
}

impl ConfigurationKind {
    /// Its name in the JS API ("rbp", "mfrbp", "planning").
    pub fn name(self) -> &'static str {
        self.experiment().name()
    }

    /// The experiment whose weights it runs.
    pub fn experiment(self) -> Experiment {
        match self {
            ConfigurationKind::Rbp => Experiment::Rbp,
            ConfigurationKind::Mfrbp => Experiment::Mfrbp,
            ConfigurationKind::Planning => Experiment::Planning,
        }
    }
}

impl TryFrom<String> for ConfigurationKind {
    type Error = Error;
    fn try_from(name: String) -> Result<Self> {
        match name.as_str() {
            "rbp" => Ok(ConfigurationKind::Rbp),
            "mfrbp" => Ok(ConfigurationKind::Mfrbp),
            "planning" => Ok(ConfigurationKind::Planning),
            _ => Err(Error::invalid(format!("unknown configuration {name:?}: expected \"rbp\", \"mfrbp\" or \"planning\""))),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
/// The options of a prediction, as the JS API takes them (camelCase, unknown fields refused).
pub struct Options {
    /// Which configuration predicts the scene.
    pub configuration: ConfigurationKind,
    /// The ego's vehicle id (mfrbp and planning).
    pub ego: Option<u32>,
    /// Sensor range (metres) of mfrbp and planning.
    pub range_m: Option<f32>,
    /// The ego's plan (planning): points ([x, y] metres at 5 Hz from t + 0.2 s, 1 to 25) or
    /// a maneuver; see [`PlanInput`].
    #[serde(default, deserialize_with = "plan::deserialize_plan")]
    pub plan: Option<PlanInput>,
    /// Default 1.
    pub max_level: Option<usize>,
    /// Include all 6 maneuver modes of the multimodal policies.
    #[serde(default)]
    pub all_modes: bool,
    /// Include every level's prediction of each agent (`levels`), not only the last.
    #[serde(default)]
    pub all_levels: bool,
    /// The networks' raw σ, without the calibration the weights carry (see the model card).
    #[serde(default)]
    pub uncalibrated: bool,
    /// Levels above 0 answer the vehicles ahead as drivers do (the reactive step, see
    /// [`crate::policy::reactive`]), and the periphery's CV holds its lane; false gives
    /// FC-CSP's learned predictions alone and the paper's CV. Default true.
    pub reactive: Option<bool>,
}

impl Options {
    /// Whether the reactive step runs (the default).
    pub fn is_reactive(&self) -> bool {
        self.reactive.unwrap_or(true)
    }
}

#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
/// One of the 6 maneuver modes of a multimodal prediction (`allModes`).
pub struct ModeOutput {
    /// 0 keep lane, 1 left, 2 right; 0 normal, 1 braking.
    pub lat: u8,
    /// The longitudinal maneuver: 0 normal, 1 braking.
    pub lon: u8,
    /// The mode's probability (lateral times longitudinal).
    pub probability: f32,
    /// 25 points at 5 Hz from t + 0.2 s, metres.
    pub mean: Vec<[f64; 2]>,
    /// Per point: sigma_x, sigma_y (metres), rho.
    pub sigma: Vec<[f32; 3]>,
}

#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
/// One agent's prediction as the JS API returns it (metres, 5 Hz).
pub struct AgentOutput {
    /// The agent's vehicle id.
    pub id: u32,
    /// The level it was predicted at (0 = history only).
    pub level: usize,
    /// The policy that predicted it: "CV", "CSP", "FC-CSP" or "plan".
    pub policy: String,
    /// "full" (the level-k assignment), "periphery" (level 0, CV, at the edge of the ego's
    /// sensor range) or "plan" (the planning ego). Agents beyond the range are not returned.
    pub role: EgoRole,
    /// 25 points at 5 Hz from t + 0.2 s, metres.
    pub mean: Vec<[f64; 2]>,
    /// Per point: sigma_x, sigma_y (metres), rho.
    pub sigma: Vec<[f32; 3]>,
    /// Per point: the radii, in σ, of the ellipses that hold the truth 39.3 % ("1σ") and
    /// 86.5 % ("2σ") of the time: [1, 2] for a Gaussian; under a radius calibration the inner
    /// one differs (see [`crate::policy::Prediction::radial_power`]). Every mode shares them.
    pub radii: Vec<[f32; 2]>,
    /// Lateral maneuver probabilities (keep lane, left, right); None for CV and plans.
    pub lat_probs: Option<[f32; 3]>,
    /// Longitudinal maneuver probabilities (normal, braking); None for CV and plans.
    pub lon_probs: Option<[f32; 2]>,
    /// With `allModes`: every maneuver mode of CSP and FC-CSP.
    pub modes: Option<Vec<ModeOutput>>,
    /// How far (metres) the 5 s mean moved from the agent's level below (level k against
    /// k - 1); None at level 0.
    pub shift_m: Option<f64>,
    /// The planning ego only: per point, whether it extends a plan that ended earlier (at the
    /// velocity of its last step) rather than being planned.
    pub extrapolated: Option<Vec<bool>>,
    /// With `allLevels`: the prediction at each level 0..=level.
    pub levels: Option<Vec<LevelOutput>>,
    /// Where the reactive step changed this prediction: whom it answered, from when, how hard.
    pub reaction: Option<ReactionOutput>,
    /// The other agents whose predicted mean footprint (length x width) this one's meets, with
    /// the first time it does (pairs overlapping already now are left out).
    pub overlaps: Vec<OverlapOutput>,
    /// The planning ego only: one line when the plan brakes harder than the training data's
    /// 99th percentile (see [`crate::policy::maneuver::plan_note`]).
    pub plan_note: Option<String>,
}

/// Why a prediction differs from the learned one (see [`crate::policy::Reaction`]).
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ReactionOutput {
    /// The id of the vehicle it answered.
    pub to: u32,
    /// From when (s after now) its path differs from the learned one.
    pub from_s: f32,
    /// The strongest deceleration of its re-driven path, m/s².
    pub max_decel_mps2: f32,
    /// How far back (m) its 5 s point is from the learned one.
    pub shift_m: f32,
}

impl From<crate::policy::Reaction> for ReactionOutput {
    fn from(r: crate::policy::Reaction) -> Self {
        ReactionOutput { to: r.to, from_s: (r.from_step + 1) as f32 * crate::units::DT_S, max_decel_mps2: r.max_decel_mps2, shift_m: r.shift_m }
    }
}

/// A predicted overlap of two agents' footprints.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct OverlapOutput {
    /// The other agent's id.
    pub with: u32,
    /// The first time (s after now) they meet.
    pub t_s: f32,
}

/// One level's prediction of an agent (`allLevels`).
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct LevelOutput {
    /// The level (0..=the agent's level).
    pub level: usize,
    /// The policy at that level: "CV", "CSP", "FC-CSP" or "plan".
    pub policy: String,
    /// 25 points at 5 Hz from t + 0.2 s, metres.
    pub mean: Vec<[f64; 2]>,
    /// Per point: sigma_x, sigma_y (metres), rho.
    pub sigma: Vec<[f32; 3]>,
    /// As [`AgentOutput::radii`], for this level.
    pub radii: Vec<[f32; 2]>,
    /// As [`AgentOutput::shift_m`], for this level.
    pub shift_m: Option<f64>,
    /// As [`AgentOutput::reaction`], for this level.
    pub reaction: Option<ReactionOutput>,
}

// The models are invariant to a shift along the road, so `predict` works with y measured
// from the scene's own origin: f32 resolves 0.06 mm at y = 600 m but 0.004 mm at 50 m.
// Without the shift, rounding alone moved predictions on a 640 m recording by 2 ulps
// (1.2e-4 m) between native and wasm builds.

/// Feet, y from `y0` metres.
fn ft(p: [f32; 2], y0: f64) -> [f32; 2] {
    [p[0] / M_PER_FT, ((f64::from(p[1]) - y0) / f64::from(M_PER_FT)) as f32]
}

/// Metres, y from 0 again.
fn m(p: [f32; 2], y0: f64) -> [f64; 2] {
    let m_per_ft = f64::from(M_PER_FT);
    [f64::from(p[0]) * m_per_ft, f64::from(p[1]) * m_per_ft + y0]
}

/// The scene's longitudinal origin (metres): the agents' median current y, to the metre.
fn y_origin(input: &SceneInput) -> f64 {
    let mut ys: Vec<f64> = input.agents.iter().filter_map(|a| a.history.last()).map(|p| f64::from(p[1])).filter(|y| y.is_finite()).collect();
    ys.sort_by(f64::total_cmp);
    ys.get(ys.len() / 2).map_or(0.0, |y| y.round())
}

/// The library's scene (feet) of a JS scene (metres), with every problem named.
pub fn scene_of(input: &SceneInput) -> Result<Scene> {
    scene_from(input, 0.0)
}

/// `scene_of` with y measured from `y0` metres.
fn scene_from(input: &SceneInput, y0: f64) -> Result<Scene> {
    if input.agents.is_empty() {
        return Err(Error::invalid("the scene has no agents"));
    }
    limits::check_scene(input.agents.len())?;
    let agents = input
        .agents
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let bad = |what: String| Error::invalid(format!("agents[{k}] (id {}): {what}", a.id));
            let n = a.history.len();
            let points: Vec<[f32; 2]> = match n {
                HIST_LEN => a.history.clone(),
                n if n == HIST_FRAMES + 1 => a.history.iter().step_by(STEP).copied().collect(),
                _ => return Err(bad(format!("history has {n} points; expected {HIST_LEN} at 5 Hz or {} at 10 Hz (3 s)", HIST_FRAMES + 1))),
            };
            if let Some(i) = points.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
                return Err(bad(format!("history point {i} is not finite")));
            }
            let hist: [[f32; 2]; HIST_LEN] = std::array::from_fn(|i| ft(points[i], y0));
            let lane = match a.lane {
                Some(0) => return Err(bad("lane must be at least 1 (1 = leftmost)".into())),
                Some(l) => l,
                None => ((hist[HIST_LEN - 1][0] / LANE_WIDTH_FT).floor().clamp(0.0, 254.0) as u8) + 1,
            };
            let size = |v: Option<f32>, what: &str| match v {
                Some(x) if !x.is_finite() || x < 0.0 => Err(bad(format!("{what} must be a non-negative number of metres"))),
                Some(x) => Ok(x / M_PER_FT),
                None => Ok(0.0),
            };
            let fut = match &a.future {
                Some(f) if f.len() > FUT_LEN => return Err(bad(format!("future has {} points; at most {FUT_LEN} (5 Hz, 5 s)", f.len()))),
                Some(f) => match f.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
                    Some(i) => return Err(bad(format!("future point {i} is not finite"))),
                    None => f.iter().map(|&p| ft(p, y0)).collect(),
                },
                None => Vec::new(),
            };
            Ok(Agent { id: a.id, lane, length: size(a.length, "length")?, width: size(a.width, "width")?, hist, fut, maneuver: None, split: None })
        })
        .collect::<Result<Vec<_>>>()?;
    Scene::new(input.frame, agents)
}

/// The library's configuration of JS options for a JS scene (a plan's maneuver starts from
/// the ego's state in it).
pub fn configuration_of(o: &Options, scene: &SceneInput) -> Result<Configuration> {
    Ok(configured(scene, o, 0.0)?.config)
}

/// A JS scene and options in the library's terms, y measured from `y0` metres.
struct Configured {
    scene: Scene,
    config: Configuration,
    road: Road,
    /// The planning ego's points that were planned (the rest extends them).
    planned: Option<usize>,
}

fn configured(input: &SceneInput, o: &Options, y0: f64) -> Result<Configured> {
    limits::check_options(o)?;
    let scene = scene_from(input, y0)?;
    let road = plan::road_of(input, &scene)?;
    let max_level = o.max_level.unwrap_or(1);
    let name = o.configuration.name();
    let ego = || o.ego.ok_or_else(|| Error::invalid(format!("configuration {name:?} needs an ego id")));
    let range_ft = || match o.range_m {
        Some(r) => Ok(r / M_PER_FT),
        None => Err(Error::invalid(format!("configuration {name:?} needs rangeM (the sensor range in metres)"))),
    };
    let (config, planned) = match o.configuration {
        ConfigurationKind::Rbp => (Configuration::Rbp { max_level }, None),
        ConfigurationKind::Mfrbp => (Configuration::Mfrbp { ego: ego()?, range_ft: range_ft()?, max_level }, None),
        ConfigurationKind::Planning => {
            let input = o.plan.as_ref().ok_or_else(|| Error::invalid("configuration \"planning\" needs the ego's plan"))?;
            let (ego, range_ft) = (ego()?, range_ft()?);
            let plan = plan::points_of(input, &scene, ego, &road, y0)?;
            let planned = plan.len();
            (Configuration::Planning { ego, range_ft, max_level, plan }, Some(planned))
        }
    };
    Ok(Configured { scene, config, road, planned })
}

fn steps_m(steps: &[Gaussian], y0: f64) -> (Vec<[f64; 2]>, Vec<[f32; 3]>) {
    let mean = steps.iter().map(|g| m(g.mean, y0)).collect();
    let sigma = steps.iter().map(|g| [g.sigma_x * M_PER_FT, g.sigma_y * M_PER_FT, g.rho]).collect();
    (mean, sigma)
}

/// The radii of the 39.3 % and 86.5 % ellipses at each step of `p`.
fn radii(p: &Prediction) -> Vec<[f32; 2]> {
    (0..p.steps.len()).map(|k| p.ellipse_radii(k)).collect()
}

/// The 5 s mean's distance (metres) between two predictions.
fn shift_m(a: &Prediction, b: &Prediction) -> Option<f64> {
    let (p, q) = (a.steps.last()?.mean, b.steps.last()?.mean);
    let (dx, dy) = (f64::from(p[0] - q[0]), f64::from(p[1] - q[1]));
    Some((dx * dx + dy * dy).sqrt() * f64::from(M_PER_FT))
}

/// What the outputs include.
#[derive(Debug, Clone, Copy)]
struct Include {
    all_modes: bool,
    all_levels: bool,
    /// The planning ego's planned points (the rest are flagged extrapolated).
    planned: Option<usize>,
}

impl Include {
    fn of(o: &Options, planned: Option<usize>) -> Include {
        Include { all_modes: o.all_modes, all_levels: o.all_levels, planned }
    }
}

/// The JS outputs of a configured prediction whose scene had y measured from `y0` metres.
fn outputs(out: &ScenePrediction, y0: f64, include: Include) -> Vec<AgentOutput> {
    let mut agents: Vec<AgentOutput> = out.agents.iter().zip(&out.roles).map(|(a, &role)| output(a, role, y0, include)).collect();
    let paths: Vec<Vec<[f32; 2]>> = out.agents.iter().map(|a| a.prediction().means().collect()).collect();
    if let Some(e) = out.ego_at() {
        agents[e].plan_note = crate::policy::maneuver::plan_note(&out.scene.agents[e], &paths[e]);
    }
    for (a, b, k) in crate::policy::reactive::overlaps(&out.scene, &paths) {
        let t_s = (k + 1) as f32 * crate::units::DT_S;
        agents[a].overlaps.push(OverlapOutput { with: out.agents[b].id, t_s });
        agents[b].overlaps.push(OverlapOutput { with: out.agents[a].id, t_s });
    }
    agents
}

fn output(a: &AgentPrediction, role: EgoRole, y0: f64, include: Include) -> AgentOutput {
    let p = a.prediction();
    let (mean, sigma) = steps_m(&p.steps, y0);
    let modes = include.all_modes.then(|| {
        p.modes
            .iter()
            .map(|md| {
                let (mean, sigma) = steps_m(&md.steps, y0);
                ModeOutput { lat: md.lat, lon: md.lon, probability: md.probability, mean, sigma }
            })
            .collect()
    });
    let shift = |k: usize| if k == 0 { None } else { shift_m(&a.predictions[k], &a.predictions[k - 1]) };
    let levels = include.all_levels.then(|| {
        a.predictions
            .iter()
            .enumerate()
            .map(|(k, pk)| {
                let (mean, sigma) = steps_m(&pk.steps, y0);
                LevelOutput { level: k, policy: a.policies[k].clone(), mean, sigma, radii: radii(pk), shift_m: shift(k), reaction: pk.reaction.map(Into::into) }
            })
            .collect()
    });
    let extrapolated = match (role, include.planned) {
        (EgoRole::Plan, Some(n)) => Some((0..p.steps.len()).map(|k| k >= n).collect()),
        _ => None,
    };
    AgentOutput {
        id: a.id,
        level: a.level,
        policy: a.policy().to_string(),
        role,
        mean,
        sigma,
        radii: radii(p),
        lat_probs: p.lat_probs,
        lon_probs: p.lon_probs,
        modes,
        shift_m: shift(a.predictions.len() - 1),
        extrapolated,
        levels,
        reaction: p.reaction.map(Into::into),
        overlaps: Vec::new(),
        plan_note: None,
    }
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
/// The options of `readNgsim` (camelCase, unknown fields refused).
pub struct ReadNgsimOptions {
    /// Keep, per recording, the window of at most this many seconds with the most traffic.
    pub max_seconds: Option<f32>,
    /// Skip malformed rows instead of failing on the first.
    #[serde(default)]
    pub lenient: bool,
    /// Location of files that carry none (.txt), e.g. "us-101"; guessed from the name if absent.
    pub location: Option<String>,
}

/// The replays (one per recording, busiest first) of an NGSIM file's bytes.
pub fn read_ngsim(bytes: &[u8], name: &str, o: &ReadNgsimOptions) -> Result<Vec<Replay>> {
    let max_frames = match o.max_seconds {
        Some(s) if !(s.is_finite() && s >= FRAME_S) => return Err(Error::invalid(format!("maxSeconds must be a number of seconds >= {FRAME_S}, got {s}"))),
        Some(s) => Some((s / FRAME_S).round() as u32),
        None => None,
    };
    limits::check_ngsim_bytes(bytes.len(), name)?;
    let opts = ReadOptions { lenient: o.lenient, location: o.location.clone(), max_text_bytes: Some(limits::MAX_NGSIM_TEXT_BYTES) };
    read_replays(bytes, name, &opts, max_frames)
}
