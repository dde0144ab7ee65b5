//! Algorithm 1 of the MFRBP paper: level-k recursive prediction over a scene, and its
//! configurations (L1-RBP, L1-MFRBP, planning-aware L1-MFRBP, at any maximum level).
//!
//! The scheduler sees models only through [`Policy`]; it knows nothing of candle.

use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::policy::{Plan, Policy, Prediction, ReactiveLevels};
use crate::units::{GRID_HALF_WIDTH_FT, GRID_REACH_FT, M_PER_FT};

/// An agent's reasoning level k_i and its policies pi_{i,0..=k_i}.
pub struct Assignment<'p> {
    /// The agent's level k_i (0 = history only).
    pub level: usize,
    /// The policy at each level 0..=level.
    pub policies: Vec<&'p dyn Policy>,
}

/// What the scheduler computed for one agent.
#[derive(Debug, Clone)]
pub struct AgentPrediction {
    /// Vehicle id.
    pub id: u32,
    /// Its level.
    pub level: usize,
    /// Policy names at levels 0..=level.
    pub policies: Vec<String>,
    /// Predictions at levels 0..=level; the last is the agent's answer.
    pub predictions: Vec<Prediction>,
}

impl AgentPrediction {
    /// The prediction at its own level (its answer).
    pub fn prediction(&self) -> &Prediction {
        self.predictions.last().expect("every agent has a level-0 prediction")
    }
    /// The name of the policy at its own level.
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
    let mut predictions: Vec<Vec<Prediction>> = vec![Vec::new(); scene.len()];
    levels(scene, &assignments, &mut predictions, None)?;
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

/// Algorithm 1 over `predictions` (per agent, levels 0..=k_i). With `changed` None every
/// prediction is computed (`predictions` empty). With `changed` Some, `predictions` holds a
/// previous run's and only the level-0 predictions of the agents `changed` are stale: it is
/// Algorithm 1 with memoisation. At level k an agent is recomputed when an agent its level-k
/// policy reads ([`Policy::reads`]: its grid, and for a reactive policy the vehicles that
/// could lead it) changed its highest prediction below k, so a change reaches the k-hop
/// neighbourhood by level k and nothing else is touched.
/// Returns the indices recomputed at each level.
pub fn levels(scene: &Scene, assignments: &[Assignment], predictions: &mut [Vec<Prediction>], changed: Option<&[usize]>) -> Result<Vec<Vec<usize>>> {
    if assignments.len() != scene.len() || predictions.len() != scene.len() {
        return Err(Error::invalid(format!("{} assignments and {} predictions for a scene of {} agents", assignments.len(), predictions.len(), scene.len())));
    }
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
        let expected = if changed.is_some() { a.level + 1 } else { 0 };
        if predictions[i].len() != expected {
            return Err(Error::invalid(format!("agent {}: {} stored predictions, {expected} expected", scene.agents[i].id, predictions[i].len())));
        }
    }
    if let Some(&i) = changed.into_iter().flatten().find(|&&i| i >= scene.len()) {
        return Err(Error::invalid(format!("changed agent index {i} is outside the scene ({} agents)", scene.len())));
    }
    let max_level = assignments.iter().map(|a| a.level).max().unwrap_or(0);
    // The agents whose highest prediction so far differs from the previous run's.
    let mut moved: Vec<bool> = vec![false; scene.len()];
    let mut recomputed = Vec::with_capacity(max_level + 1);
    for k in 0..=max_level {
        let targets: Vec<usize> = match changed {
            None => (0..scene.len()).filter(|&i| assignments[i].level >= k).collect(),
            Some(c) if k == 0 => c.to_vec(),
            Some(_) => {
                (0..scene.len()).filter(|&i| assignments[i].level >= k && assignments[i].policies[k].reads(scene, i).iter().any(|&n| moved[n])).collect()
            }
        };
        // Group the targets by policy (identity), in order of first appearance.
        let mut groups: Vec<(&dyn Policy, Vec<usize>)> = Vec::new();
        for &i in &targets {
            let p = assignments[i].policies[k];
            match groups.iter_mut().find(|(q, _)| std::ptr::addr_eq(*q as *const dyn Policy, p as *const dyn Policy)) {
                Some((_, members)) => members.push(i),
                None => groups.push((p, vec![i])),
            }
        }
        let mut new = Vec::with_capacity(targets.len());
        {
            // Every agent's highest prediction below level k: level min(k_j, k - 1).
            let others: Vec<Option<&Prediction>> = predictions.iter().map(|p| if k == 0 { None } else { p.get(k - 1).or(p.last()) }).collect();
            for (policy, members) in &groups {
                let out = policy.predict(scene, members, &others)?;
                if out.len() != members.len() {
                    return Err(Error::invalid(format!("policy {} returned {} predictions for {} agents", policy.name(), out.len(), members.len())));
                }
                new.extend(members.iter().copied().zip(out));
            }
        }
        // An agent above this level now shows its level-k prediction: moved only if recomputed.
        for (i, a) in assignments.iter().enumerate() {
            if a.level >= k {
                moved[i] = false;
            }
        }
        for (i, p) in new {
            if changed.is_some() {
                predictions[i][k] = p;
            } else {
                predictions[i].push(p);
            }
            moved[i] = true;
        }
        recomputed.push(targets);
    }
    Ok(recomputed)
}

/// The three policies of the paper's experiments.
#[derive(Clone, Copy)]
pub struct Policies<'p> {
    /// Level 0 at the periphery of the sensor range (constant velocity).
    pub cv: &'p dyn Policy,
    /// Level 0 (history only: CSP).
    pub csp: &'p dyn Policy,
    /// Levels above 0 (conditioned on the others' predictions: FC-CSP).
    pub fccsp: &'p dyn Policy,
    /// Levels above 0 at the periphery: None, the paper's periphery (level 0 only, CV); Some,
    /// a low-fidelity policy that answers the others (CV with the reactive step), at every
    /// level as the agents in range, so that a braking follower's own follower answers it
    /// where it is beyond the full-fidelity region.
    pub periphery: Option<&'p dyn Policy>,
}

impl<'p> Policies<'p> {
    /// CV, CSP and at the levels above 0 `fccsp` itself, or with `reactive` its reactive step
    /// (and the periphery's).
    pub fn levels(cv: &'p dyn Policy, csp: &'p dyn Policy, fccsp: &'p dyn Policy, reactive: Option<&'p ReactiveLevels<'p>>) -> Self {
        match reactive {
            Some(r) => Policies { cv, csp, fccsp: &r.fccsp, periphery: Some(&r.periphery) },
            None => Policies { cv, csp, fccsp, periphery: None },
        }
    }
}

/// Levels beyond this are rejected (each level is one more forward of every agent).
pub const MAX_LEVEL: usize = 8;
/// Sensor ranges beyond this are rejected as absurd (1 km).
pub const MAX_RANGE_FT: f32 = 1000.0 / M_PER_FT;

#[derive(Debug, Clone, PartialEq)]
/// Which agents are predicted at which level with which policy (the paper's configurations).
pub enum Configuration {
    /// L-k RBP: every agent at `max_level`; CSP at level 0, FC-CSP above (the paper: 1).
    Rbp {
        /// The level of every agent.
        max_level: usize,
    },
    /// L-k MFRBP: only agents within `range_ft` of the ego are in the scene; peripheral
    /// agents (see [`is_peripheral`]) get CV at level 0 (and [`Policies::periphery`] above, if
    /// given), the others RBP's assignment.
    Mfrbp {
        /// The ego's vehicle id.
        ego: u32,
        /// The ego's sensor range, feet.
        range_ft: f32,
        /// The level of the agents not at the periphery.
        max_level: usize,
    },
    /// Planning-aware MFRBP: as `Mfrbp`, and the ego's plan (5 Hz, feet, scene frame, 1..=25
    /// points) is its level-0 and only prediction.
    Planning {
        /// The ego's vehicle id.
        ego: u32,
        /// The ego's sensor range, feet.
        range_ft: f32,
        /// The level of the agents not at the periphery.
        max_level: usize,
        /// The ego's plan: 1 to 25 points at 5 Hz from t + 0.2 s, feet.
        plan: Vec<[f32; 2]>,
    },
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
    /// The scene predicted (for MFRBP, the agents within range).
    pub scene: Scene,
    /// Each agent's levels and predictions, in the scene's order.
    pub agents: Vec<AgentPrediction>,
    /// Each agent's role (RBP: every agent [`EgoRole::Full`]), in the same order.
    pub roles: Vec<EgoRole>,
}

impl Configuration {
    /// The configuration's maximum level.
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
        match self {
            Configuration::Rbp { max_level } => {
                let agents = run(scene, |_, _| rbp_assignment(*max_level, policies))?;
                Ok(ScenePrediction { scene: scene.clone(), roles: vec![EgoRole::Full; agents.len()], agents })
            }
            Configuration::Mfrbp { ego, range_ft, max_level } | Configuration::Planning { ego, range_ft, max_level, .. } => {
                let (sub, ego_at) = within_range(scene, *ego, *range_ft)?;
                let mut plan = Plan::new();
                if let Configuration::Planning { plan: points, .. } = self {
                    plan.insert(*ego, points.clone())?;
                }
                let roles = ego_roles(&sub, ego_at, *range_ft, matches!(self, Configuration::Planning { .. }));
                let agents = run(&sub, |_, i| role_assignment(roles[i], *max_level, policies, &plan))?;
                Ok(ScenePrediction { scene: sub, agents, roles })
            }
        }
    }
}

/// RBP's assignment: CSP at level 0, FC-CSP above.
fn rbp_assignment(level: usize, policies: Policies) -> Assignment {
    let mut p = vec![policies.csp];
    p.extend(std::iter::repeat_n(policies.fccsp, level));
    Assignment { level, policies: p }
}

/// The assignment of an agent of an ego-centric scene by its role.
fn role_assignment<'p>(role: EgoRole, max_level: usize, policies: Policies<'p>, plan: &'p Plan) -> Assignment<'p> {
    match role {
        EgoRole::Plan => Assignment { level: 0, policies: vec![plan] },
        EgoRole::Periphery => match policies.periphery {
            None => Assignment { level: 0, policies: vec![policies.cv] },
            Some(above) => Assignment { level: max_level, policies: std::iter::once(policies.cv).chain(std::iter::repeat_n(above, max_level)).collect() },
        },
        EgoRole::Full => rbp_assignment(max_level, policies),
    }
}

impl ScenePrediction {
    /// The index of the planning ego, if this is a planning-aware prediction.
    pub fn ego_at(&self) -> Option<usize> {
        self.roles.iter().position(|&r| r == EgoRole::Plan)
    }

    /// Replaces the planning ego's plan and recomputes only what it reaches (see [`levels`]):
    /// the same predictions as [`Configuration::predict`] with the new plan, `policies`
    /// being those of the first prediction. Returns the indices recomputed per level (level
    /// 0: the ego). On an error (a bad plan, a failing policy) nothing is changed.
    pub fn replan(&mut self, points: Vec<[f32; 2]>, policies: Policies) -> Result<Vec<Vec<usize>>> {
        let ego_at = self.ego_at().ok_or_else(|| Error::invalid("only a planning-aware prediction has a plan to change"))?;
        let max_level = self.agents.iter().map(|a| a.level).max().unwrap_or(0);
        let mut plan = Plan::new();
        plan.insert(self.agents[ego_at].id, points)?;
        let assignments: Vec<Assignment> = self.roles.iter().map(|&r| role_assignment(r, max_level, policies, &plan)).collect();
        let mut predictions: Vec<Vec<Prediction>> = self.agents.iter().map(|a| a.predictions.clone()).collect();
        let recomputed = levels(&self.scene, &assignments, &mut predictions, Some(&[ego_at]))?;
        for (a, p) in self.agents.iter_mut().zip(predictions) {
            a.predictions = p;
        }
        Ok(recomputed)
    }
}

/// What an agent of an ego-centric scene (MFRBP, planning) is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EgoRole {
    /// The ego of planning-aware MFRBP: its plan is its level-0 and only prediction.
    Plan,
    /// At the periphery of the sensor range: CV at level 0 (and, with [`Policies::periphery`], a low-fidelity reactive policy above).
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
