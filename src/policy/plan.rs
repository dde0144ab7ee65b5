//! Plan: the ego's planned trajectory as its prediction (planning-aware MFRBP, the paper's
//! experiment 3, where the ground-truth future stands in for the plan).

use std::collections::HashMap;

use super::{Gaussian, Policy, Prediction};
use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::units::FUT_LEN;

/// A plan is known to the planner: its standard deviation is nominal (feet).
pub const PLAN_SIGMA_FT: f32 = 0.1;

/// Whether `p` is a plan's: no maneuvers, and every σ the plan's nominal one (a fitted
/// policy's, CV's, is wider from the first step).
pub fn is_plan(p: &Prediction) -> bool {
    p.lat_probs.is_none() && p.steps.iter().all(|g| g.sigma_x <= PLAN_SIGMA_FT && g.sigma_y <= PLAN_SIGMA_FT)
}

#[derive(Debug, Clone, Default)]
/// The planning ego's policy: each planned agent's given points (feet, scene frame, 5 Hz).
pub struct Plan {
    plans: HashMap<u32, Vec<[f32; 2]>>,
}

impl Plan {
    /// A policy with no plans yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// `points`: 5 Hz positions (feet, scene frame) from t + 0.2 s, 1 to 25 of them; a
    /// shorter plan is extended at the velocity of its last step (or of the agent's last
    /// second where it has a single point).
    pub fn insert(&mut self, agent_id: u32, points: Vec<[f32; 2]>) -> Result<()> {
        if points.is_empty() || points.len() > FUT_LEN {
            return Err(Error::invalid(format!("plan of agent {agent_id} has {} points; expected 1 to {FUT_LEN}", points.len())));
        }
        if let Some(k) = points.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
            return Err(Error::invalid(format!("plan of agent {agent_id}: point {k} is not finite")));
        }
        self.plans.insert(agent_id, points);
        Ok(())
    }
}

impl Policy for Plan {
    fn name(&self) -> &str {
        "plan"
    }
    fn predict(&self, scene: &Scene, targets: &[usize], _others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        super::check_targets(scene, targets)?;
        targets
            .iter()
            .map(|&i| {
                let agent = &scene.agents[i];
                let plan = self.plans.get(&agent.id).ok_or_else(|| Error::invalid(format!("agent {} was given the plan policy but has no plan", agent.id)))?;
                let mut pts = plan.clone();
                let n = pts.len();
                let v = if n >= 2 { [pts[n - 1][0] - pts[n - 2][0], pts[n - 1][1] - pts[n - 2][1]] } else { super::cv::velocity_per_step(&agent.hist) };
                while pts.len() < FUT_LEN {
                    let l = pts[pts.len() - 1];
                    pts.push([l[0] + v[0], l[1] + v[1]]);
                }
                let steps = pts.into_iter().map(|mean| Gaussian { mean, sigma_x: PLAN_SIGMA_FT, sigma_y: PLAN_SIGMA_FT, rho: 0.0 }).collect();
                Ok(Prediction::of_steps(steps))
            })
            .collect()
    }
}
