//! A planning session: one scene's planning-aware prediction kept with all its levels, so
//! that a new plan re-runs only the agents it reaches (Algorithm 1 with memoisation, see
//! [`crate::scheduler::levels`]). The page's plan editor drives it.

use serde::Serialize;

use super::plan::points_of;
use super::{configured, outputs, y_origin, AgentOutput, ConfigurationKind, Include, Options, PlanInput, Predictor, SceneInput};
use crate::error::{Error, Result};
use crate::policy::maneuver::Road;
use crate::policy::memo::{Encodings, Memoised};
use crate::policy::reactive::InnerMemo;
use crate::policy::{Csp, Cv, FcCsp, ReactionConfig, ReactiveLevels};
use crate::scheduler::{Policies, ScenePrediction};
use std::cell::RefCell;

/// What a plan change gives back.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PlanUpdate {
    /// Every predicted agent, as [`Predictor::predict`] would return it for the new plan.
    pub agents: Vec<AgentOutput>,
    /// Per level 0..=max level, the ids of the agents recomputed there (level 0: the ego).
    pub recomputed: Vec<Vec<u32>>,
}

/// A scene under planning-aware MFRBP whose plan can change.
#[derive(Debug, Clone)]
pub struct PlanSession {
    cv: Cv,
    csp: Csp,
    fccsp: FcCsp,
    /// FC-CSP's encodings of the scene's histories and of the predictions seen so far.
    encodings: RefCell<Encodings>,
    /// FC-CSP's learned predictions before the reactive step, by what they read.
    learned: InnerMemo,
    y0: f64,
    road: Road,
    ego: u32,
    include: Include,
    /// Whether levels above 0 run the reactive step.
    reactive: bool,
    prediction: ScenePrediction,
}

impl PlanSession {
    /// Predicts `scene` under `options` (configuration "planning") and keeps every level.
    pub fn new(predictor: &Predictor, scene: &SceneInput, options: &Options) -> Result<PlanSession> {
        if options.configuration != ConfigurationKind::Planning {
            return Err(Error::invalid(format!("a plan session needs configuration \"planning\", not {:?}", options.configuration.name())));
        }
        let y0 = y_origin(scene);
        let c = configured(scene, options, y0)?;
        let (cv, csp, fccsp) = predictor.policies(options);
        let encodings = RefCell::new(Encodings::default());
        let memo = Memoised { net: &fccsp, memo: &encodings };
        let learned = InnerMemo::default();
        let reactive = options.is_reactive().then(|| ReactiveLevels::new(&cv, &memo, ReactionConfig::default(), Some(&learned))).transpose()?;
        let prediction = c.config.predict(&c.scene, Policies::levels(&cv, &csp, &memo, reactive.as_ref()))?;
        let ego = options.ego.ok_or_else(|| Error::invalid("configuration \"planning\" needs an ego id"))?;
        let reactive = options.is_reactive();
        Ok(PlanSession { cv, csp, fccsp, encodings, learned, y0, road: c.road, ego, include: Include::of(options, c.planned), reactive, prediction })
    }

    /// The current predictions (as [`Predictor::predict`] returns them).
    pub fn predictions(&self) -> Vec<AgentOutput> {
        outputs(&self.prediction, self.y0, self.include)
    }

    /// Replaces the ego's plan and recomputes the agents it reaches: at level k, those whose
    /// neighbour grid holds an agent whose prediction below k changed. Equals a full
    /// prediction with the new plan. On an error (a bad plan) the session is unchanged.
    pub fn update_plan(&mut self, plan: &PlanInput) -> Result<PlanUpdate> {
        let points = points_of(plan, &self.prediction.scene, self.ego, &self.road, self.y0)?;
        let planned = points.len();
        let memo = Memoised { net: &self.fccsp, memo: &self.encodings };
        let reactive = self.reactive.then(|| ReactiveLevels::new(&self.cv, &memo, ReactionConfig::default(), Some(&self.learned))).transpose()?;
        let recomputed = self.prediction.replan(points, Policies::levels(&self.cv, &self.csp, &memo, reactive.as_ref()))?;
        self.include.planned = Some(planned);
        let p = &self.prediction;
        let agents = outputs(p, self.y0, self.include);
        let ids = recomputed.into_iter().map(|level| level.into_iter().map(|i| p.scene.agents[i].id).collect()).collect();
        Ok(PlanUpdate { agents, recomputed: ids })
    }
}
