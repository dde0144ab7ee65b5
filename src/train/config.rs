//! What a training run is: the experiment, the model sizes and the schedule, checked
//! before anything runs.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
pub use crate::policy::nn::Experiment;
use crate::policy::CspConfig;
use crate::units::M_PER_FT;

/// One training run's settings, recorded in the `config.json` of the weights it makes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// What is trained: CSP alone, or CSP and FC-CSP for one of the paper's experiments.
    pub experiment: Experiment,
    /// The networks' sizes and input convention (CSP's; FC-CSP has the same).
    pub model: CspConfig,
    /// Loss targets per batch (the reference: 128 samples).
    pub batch_size: usize,
    /// Adam's learning rate (the reference: 0.001).
    pub lr: f64,
    /// Global gradient-norm clip (the reference: 10).
    pub clip: f64,
    /// Epochs of masked MSE, then of masked NLL + maneuver cross-entropy (upper bounds:
    /// each phase stops early after `patience` epochs without a better validation loss).
    pub mse_epochs: usize,
    /// Epochs of masked NLL + maneuver cross-entropy (upper bound).
    pub nll_epochs: usize,
    /// Epochs without a better validation loss before a phase stops.
    pub patience: usize,
    /// Seeds the initial weights, the training order, the egos drawn and the dropout masks.
    pub seed: u64,
    /// Sensor range of the MFRBP experiments (feet).
    pub range_ft: f32,
    /// Whether FC-CSP's gradient flows into CSP through CSP's predictions.
    pub detach_futures: bool,
    /// Augmentation: mirror half of the training scenes left-right (see [`crate::train::mirror`]).
    #[serde(default)]
    pub mirror: bool,
    /// Decoupled weight decay of the weight matrices (AdamW; 0: plain Adam, the reference).
    #[serde(default)]
    pub weight_decay: f64,
    /// Dropout on CSP's and FC-CSP's contexts (the decoders' and maneuver heads' input)
    /// while training; 0: none, the reference.
    #[serde(default)]
    pub dropout: f64,
    /// Train FC-CSP alone over a fixed CSP (e.g. imported weights): CSP's weights, its loss
    /// and its dropout are left out, so level 0 stays exactly the model it was.
    #[serde(default)]
    pub freeze_csp: bool,
    /// Where the starting weights came from, when they record it (imported ones do): kept
    /// with every set trained from them, caveat and licence included.
    #[serde(default, flatten)]
    pub provenance: Provenance,
}

/// What a weight set trained from others (`--init-from`) carries of their origin, under the
/// keys `mfrbp import-torch` writes (so the evaluation and the page read it alike).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The directory of the weights the run started from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub started_from: Option<String>,
    /// What `mfrbp import-torch` recorded of the checkpoint they were imported from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported_from: Option<serde_json::Value>,
    /// The input convention the imported weights were trained in, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_convention: Option<String>,
    /// What was done to the weights since, and their caveats.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// The licence file that goes along with weights derived from them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub license: Option<String>,
}

impl Provenance {
    /// The origin of weights whose `config.json` is `start` (read from `dir`), once `trained`
    /// (what training did to them) is added to their note.
    pub fn carried(dir: &str, start: &serde_json::Value, trained: &str) -> Provenance {
        let text = |k: &str| start.get(k).and_then(|v| v.as_str()).map(str::to_string);
        let imported_from = start.get("imported_from").cloned();
        // An imported FC-CSP's "untrained" is no longer true once it is trained.
        let note = match text("note") {
            Some(n) => Some(format!("{}; {trained}", n.replace(&format!("; {}", crate::policy::nn::torch_import::UNTRAINED_FCCSP), ""))),
            // Weights of other origin say what was done to them; ours keep that in the config.
            None => imported_from.is_some().then(|| trained.to_string()),
        };
        Provenance { started_from: Some(dir.to_string()), input_convention: text("input_convention"), note, imported_from, license: text("license") }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            experiment: Experiment::Rbp,
            model: CspConfig::default(),
            batch_size: 128,
            lr: 1e-3,
            clip: 10.0,
            mse_epochs: 5,
            nll_epochs: 3,
            patience: 3,
            seed: 1,
            range_ft: 60.0 / M_PER_FT,
            detach_futures: true,
            mirror: false,
            weight_decay: 0.0,
            dropout: 0.0,
            freeze_csp: false,
            provenance: Provenance::default(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
/// A phase of the training schedule: the loss it minimises.
pub enum Phase {
    /// Masked mean squared error of the means (pretraining).
    Mse,
    /// Masked Gaussian NLL plus the maneuver cross-entropies.
    Nll,
}

impl TrainConfig {
    /// An error naming the first setting that cannot train.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::invalid(what));
        if self.batch_size == 0 {
            return bad("batch size must be at least 1".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad(format!("learning rate {} must be a positive number", self.lr));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad(format!("dropout {} is not a probability below 1", self.dropout));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay * self.lr < 1.0) {
            return bad(format!("weight decay {} must be at least 0 and below 1 / lr ({})", self.weight_decay, 1.0 / self.lr));
        }
        if !(self.range_ft.is_finite() && self.range_ft > 0.0) {
            return bad(format!("sensor range {} m must be a positive number", self.range_ft * M_PER_FT));
        }
        if !(self.model.pos_scale.is_finite() && self.model.pos_scale > 0.0) {
            return bad(format!("position scale {} must be a positive number", self.model.pos_scale));
        }
        if self.freeze_csp && !self.experiment.has_fccsp() {
            return bad(format!("experiment {} trains CSP alone: freezing it leaves nothing to train", self.experiment.name()));
        }
        Ok(())
    }
}

/// Where `mfrbp train` writes by default.
pub fn default_out(experiment: Experiment) -> PathBuf {
    PathBuf::from("weights").join(experiment.name())
}
