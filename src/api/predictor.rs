//! The Predictor: the weights of each configuration and the one way to predict a JS scene
//! with them. wasm's `Predictor`, the CLI's `predict` and the benchmarks wrap it.

use super::{configured, outputs, y_origin, AgentOutput, ConfigurationKind, Include, Options, PlanSession, SceneInput};
use crate::error::{Error, Result};
use crate::policy::nn::{Experiment, WeightSet};
use crate::policy::reactive::InnerMemo;
use crate::policy::{Csp, Cv, FcCsp, Modes, ReactionConfig, ReactiveLevels};
use crate::scheduler::Policies;

/// The networks of one configuration.
#[derive(Debug, Clone)]
pub struct Models {
    /// CSP, the level-0 network.
    pub csp: Csp,
    /// FC-CSP, the network of levels above 0.
    pub fccsp: FcCsp,
}

impl Models {
    /// The networks of a weight set (which must hold an FC-CSP).
    pub fn of(set: &WeightSet) -> Result<Self> {
        let dev = candle_core::Device::Cpu;
        let fccsp =
            set.fccsp(&dev)?.ok_or_else(|| Error::invalid(format!("weights of experiment {} have no FC-CSP to predict with", set.experiment.name())))?;
        Ok(Models { csp: set.csp(&dev)?, fccsp })
    }
}

/// Predicts scenes: CV and, per configuration (rbp, mfrbp, planning), the CSP and FC-CSP
/// trained for it.
#[derive(Debug, Clone)]
pub struct Predictor {
    cv: Cv,
    rbp: Models,
    mfrbp: Models,
    planning: Models,
}

impl Predictor {
    /// The weights embedded in the library: each configuration its own experiment's.
    pub fn embedded() -> Result<Self> {
        let models = |e| Models::of(&WeightSet::embedded(e)?);
        Ok(Predictor { cv: Cv::default(), rbp: models(Experiment::Rbp)?, mfrbp: models(Experiment::Mfrbp)?, planning: models(Experiment::Planning)? })
    }

    /// One weight set for every configuration (e.g. a user's own training run).
    pub fn with_weights(set: &WeightSet) -> Result<Self> {
        let m = Models::of(set)?;
        Ok(Predictor { cv: Cv::default(), rbp: m.clone(), mfrbp: m.clone(), planning: m })
    }

    /// The networks a configuration runs.
    pub fn models(&self, configuration: ConfigurationKind) -> &Models {
        match configuration {
            ConfigurationKind::Rbp => &self.rbp,
            ConfigurationKind::Mfrbp => &self.mfrbp,
            ConfigurationKind::Planning => &self.planning,
        }
    }

    /// The periphery's CV policy and the networks of `options`' configuration, decoding the
    /// modes it asks for. With the reactive step (the default) the periphery's CV holds its
    /// lane; without it, it is the paper's (both axes extrapolated).
    pub(super) fn policies(&self, options: &Options) -> (Cv, Csp, FcCsp) {
        let ms = self.models(options.configuration);
        // Decoding all 6 modes costs 6 times the most likely one's decoder: only on request.
        let modes = if options.all_modes { Modes::All } else { Modes::MostLikely };
        let (mut csp, mut fccsp) = (ms.csp.clone().with_modes(modes), ms.fccsp.clone().with_modes(modes));
        if options.uncalibrated {
            (csp, fccsp) = (csp.with_calibration(None), fccsp.with_calibration(None));
        }
        let cv = if options.is_reactive() { self.cv.clone().holding_lane() } else { self.cv.clone() };
        (cv, csp, fccsp)
    }

    /// Predicts a JS scene under `options` with the weights of its configuration: one output
    /// per predicted agent (for MFRBP and planning, those within the sensor range).
    pub fn predict(&self, scene: &SceneInput, options: &Options) -> Result<Vec<AgentOutput>> {
        let y0 = y_origin(scene);
        let c = configured(scene, options, y0)?;
        let (cv, csp, fccsp) = self.policies(options);
        // One scene: the periphery's step reads the learned leaders' predictions the network's own step made.
        let memo = InnerMemo::default();
        let reactive = options.is_reactive().then(|| ReactiveLevels::new(&cv, &fccsp, ReactionConfig::default(), Some(&memo))).transpose()?;
        let out = c.config.predict(&c.scene, Policies::levels(&cv, &csp, &fccsp, reactive.as_ref()))?;
        Ok(outputs(&out, y0, Include::of(options, c.planned)))
    }

    /// A planning-aware prediction kept for plan changes: [`PlanSession::update_plan`]
    /// recomputes only the agents a new plan reaches. `options` must be "planning".
    pub fn prepare(&self, scene: &SceneInput, options: &Options) -> Result<PlanSession> {
        PlanSession::new(self, scene, options)
    }
}
