//! Algorithm 1 of the MFRBP paper: level-k recursive prediction over a scene, and its
//! configurations (L1-RBP, L1-MFRBP, planning-aware L1-MFRBP, at any maximum level).
//!
//! The scheduler sees models only through [`Policy`]; it knows nothing of candle.

use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::policy::{Plan, Policy, Prediction};
use crate::units::{GRID_HALF_WIDTH_FT, GRID_REACH_FT, M_PER_FT};

/// An agent's reasoning level k_i and its policies pi_{i,0..=k_i}.
pub struct Assignment<'p> {
    pub level: usize,
    pub policies: Vec<&'p dyn Policy>,
}

/// What the scheduler computed for one agent.
#[derive(Debug, Clone)]
pub struct AgentPrediction {
    pub id: u32,
    pub level: usize,
    /// Policy names at levels 0..=level.
    pub policies: Vec<String>,
    /// Predictions at levels 0..=level; the last is the agent's answer.
    pub predictions: Vec<Prediction>,
}

impl AgentPrediction {
    pub fn prediction(&self) -> &Prediction {
        self.predictions.last().expect("every agent has a level-0 prediction")
    }
    pub fn policy(&self) -> &str {
        self.policies.last().expect("every agent has a level-0 policy")
    }
}

/// Algorithm 1. `assign(scene, i)` gives agent i's level and policies (the paper's
/// AssignReasoningLevel and AssignPolicyModels). For k = 0..=max level, every agent with
/// k_i >= k is predicted by pi_{i,k}, conditioned on every other agent j's prediction at
/// level min(k_j, k - 1). Agents sharing a policy at a level are predicted in one call.
pub fn run<'p>(scene: &Scene, mut assign: impl FnMut(&Scene, usize) -> Assignment<'p>) -> Result<Vec<AgentPrediction>> {
    let assignments: Vec<Assignment<'p>> = (0..scene.len()).map(|i| assign(scene, i)).collect();
    for (i, a) in assignments.iter().enumerate() {
        if a.policies.len() != a.level + 1 {
            return Err(Error::invalid(format!(
                "agent {}: level {} needs {} policies, {} were assigned",
                scene.agents[i].id,
                a.level,
                a.level + 1,
                a.policies.len()
            )));
        }
    }
    let max_level = assignments.iter().map(|a| a.level).max().unwrap_or(0);
    let mut predictions: Vec<Vec<Prediction>> = vec![Vec::new(); scene.len()];
    for k in 0..=max_level {
        // Group the agents of this level by policy (identity), in order of first appearance.
        let mut groups: Vec<(&dyn Policy, Vec<usize>)> = Vec::new();
        for (i, a) in assignments.iter().enumerate().filter(|(_, a)| a.level >= k) {
            let p = a.policies[k];
            match groups.iter_mut().find(|(q, _)| std::ptr::addr_eq(*q as *const dyn Policy, p as *const dyn Policy)) {
                Some((_, members)) => members.push(i),
                None => groups.push((p, vec![i])),
            }
        }
        // Every agent's highest prediction below level k: level min(k_j, k - 1).
        let others: Vec<Option<&Prediction>> = predictions.iter().map(|p| p.last()).collect();
        let mut new = Vec::new();
        for (policy, targets) in &groups {
            let out = policy.predict(scene, targets, &others)?;
            if out.len() != targets.len() {
                return Err(Error::invalid(format!("policy {} returned {} predictions for {} agents", policy.name(), out.len(), targets.len())));
            }
            new.extend(targets.iter().copied().zip(out));
        }
        for (i, p) in new {
            predictions[i].push(p);
        }
    }
    Ok(assignments
        .into_iter()
        .zip(predictions)
        .enumerate()
        .map(|(i, (a, predictions))| AgentPrediction {
            id: scene.agents[i].id,
            level: a.level,
            policies: a.policies.iter().map(|p| p.name().to_string()).collect(),
            predictions,
        })
        .collect())
}

/// The three policies of the paper's experiments.
#[derive(Clone, Copy)]
pub struct Policies<'p> {
    pub cv: &'p dyn Policy,
    pub csp: &'p dyn Policy,
    pub fccsp: &'p dyn Policy,
}

/// Levels beyond this are rejected (each level is one more forward of every agent).
pub const MAX_LEVEL: usize = 8;
/// Sensor ranges beyond this are rejected as absurd (1 km).
pub const MAX_RANGE_FT: f32 = 1000.0 / M_PER_FT;

#[derive(Debug, Clone, PartialEq)]
pub enum Configuration {
    /// L-k RBP: every agent at `max_level`; CSP at level 0, FC-CSP above (the paper: 1).
    Rbp { max_level: usize },
    /// L-k MFRBP: only agents within `range_ft` of the ego are in the scene; peripheral
    /// agents (see [`is_peripheral`]) get level 0 and CV, the others RBP's assignment.
    Mfrbp { ego: u32, range_ft: f32, max_level: usize },
    /// Planning-aware MFRBP: as `Mfrbp`, and the ego's plan (5 Hz, feet, scene frame, 1..=25
    /// points) is its level-0 and only prediction.
    Planning { ego: u32, range_ft: f32, max_level: usize, plan: Vec<[f32; 2]> },
}

/// An agent is at the periphery of the ego's sensor range when its own neighbour grid
/// (lateral +-18 ft, longitudinal +-90 ft around it) reaches beyond the range: some of its
/// potential neighbours could not be sensed, so a high-fidelity social prediction of it
/// would be conditioned on an incomplete neighbourhood. Distances are Euclidean in the
/// road-following frame, from the ego's current position.
pub fn is_peripheral(agent: [f32; 2], ego: [f32; 2], range_ft: f32) -> bool {
    let dx = (agent[0] - ego[0]).abs() + GRID_HALF_WIDTH_FT;
    let dy = (agent[1] - ego[1]).abs() + GRID_REACH_FT;
    dx * dx + dy * dy > range_ft * range_ft
}

/// A configured prediction: the scene it ran on (for MFRBP, the agents within range) and
/// each of its agents' results, in the same order.
#[derive(Debug, Clone)]
pub struct ScenePrediction {
    pub scene: Scene,
    pub agents: Vec<AgentPrediction>,
    /// Each agent's role (RBP: every agent [`EgoRole::Full`]), in the same order.
    pub roles: Vec<EgoRole>,
}

impl Configuration {
    pub fn max_level(&self) -> usize {
        match self {
            Configuration::Rbp { max_level } | Configuration::Mfrbp { max_level, .. } | Configuration::Planning { max_level, .. } => *max_level,
        }
    }

    /// Runs Algorithm 1 on `scene` under this configuration with `policies` (CV for the
    /// periphery, CSP at level 0, FC-CSP above). For MFRBP and planning the result holds
    /// only the agents within the sensor range, each with its [`EgoRole`]. Errors: a level
    /// above [`MAX_LEVEL`], an unusable range, an ego not in the scene, a bad plan.
    pub fn predict(&self, scene: &Scene, policies: Policies) -> Result<ScenePrediction> {
        if self.max_level() > MAX_LEVEL {
            return Err(Error::invalid(format!("maximum level {} is too high: at most {MAX_LEVEL}", self.max_level())));
        }
        let rbp = |level: usize| {
            let mut p = vec![policies.csp];
            p.extend(std::iter::repeat_n(policies.fccsp, level));
            Assignment { level, policies: p }
        };
        match self {
            Configuration::Rbp { max_level } => {
                let agents = run(scene, |_, _| rbp(*max_level))?;
                Ok(ScenePrediction { scene: scene.clone(), roles: vec![EgoRole::Full; agents.len()], agents })
            }
            Configuration::Mfrbp { ego, range_ft, max_level } | Configuration::Planning { ego, range_ft, max_level, .. } => {
                let (sub, ego_at) = within_range(scene, *ego, *range_ft)?;
                let mut plan = Plan::new();
                if let Configuration::Planning { plan: points, .. } = self {
                    plan.insert(*ego, points.clone())?;
                }
                let roles = ego_roles(&sub, ego_at, *range_ft, matches!(self, Configuration::Planning { .. }));
                let agents = run(&sub, |_, i| match roles[i] {
                    EgoRole::Plan => Assignment { level: 0, policies: vec![&plan] },
                    EgoRole::Periphery => Assignment { level: 0, policies: vec![policies.cv] },
                    EgoRole::Full => rbp(*max_level),
                })?;
                Ok(ScenePrediction { scene: sub, agents, roles })
            }
        }
    }
}

/// What an agent of an ego-centric scene (MFRBP, planning) is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EgoRole {
    /// The ego of planning-aware MFRBP: its plan is its level-0 and only prediction.
    Plan,
    /// At the periphery of the sensor range: level 0, CV.
    Periphery,
    /// Everyone else: the full level-k assignment.
    Full,
}

/// The roles of the agents of `sub`, a scene within range of its ego (index `ego_at`).
/// The one rule inference, training and evaluation share.
pub fn ego_roles(sub: &Scene, ego_at: usize, range_ft: f32, planning: bool) -> Vec<EgoRole> {
    let ego_pos = sub.agents[ego_at].position();
    (0..sub.len())
        .map(|i| {
            if planning && i == ego_at {
                EgoRole::Plan
            } else if is_peripheral(sub.agents[i].position(), ego_pos, range_ft) {
                EgoRole::Periphery
            } else {
                EgoRole::Full
            }
        })
        .collect()
}

/// The scene restricted to the agents within `range_ft` of the ego, and the ego's index in it.
pub fn within_range(scene: &Scene, ego: u32, range_ft: f32) -> Result<(Scene, usize)> {
    if !(range_ft.is_finite() && range_ft > 0.0 && range_ft <= MAX_RANGE_FT) {
        return Err(Error::invalid(format!(
            "sensor range {range_ft} ft ({:.1} m) is not usable: expected more than 0 and at most {MAX_RANGE_FT:.0} ft (1000 m)",
            range_ft * M_PER_FT
        )));
    }
    let e = scene.index_of(ego).ok_or_else(|| {
        let ids: Vec<String> = scene.agents.iter().take(12).map(|a| a.id.to_string()).collect();
        let more = if scene.len() > 12 { ", ..." } else { "" };
        Error::invalid(format!("ego {ego} is not in the scene at frame {} (agents: {}{more})", scene.frame, ids.join(", ")))
    })?;
    let p = scene.agents[e].position();
    let keep: Vec<usize> = (0..scene.len())
        .filter(|&i| {
            let q = scene.agents[i].position();
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            dx * dx + dy * dy <= range_ft * range_ft
        })
        .collect();
    let ego_at = keep.iter().position(|&i| i == e).expect("the ego is within its own range");
    Ok((scene.subset(&keep)?, ego_at))
}
