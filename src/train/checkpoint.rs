//! What a run leaves on disk: its best weights (a [`WeightSet`]), a resumable checkpoint
//! (the weights, Adam's moments, the run's state) and `train.log`, one JSON line an epoch.

use std::collections::HashMap;
use std::path::Path;

use candle_core::Tensor;
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};

use super::{Phase, TrainConfig, Trainer};
use crate::error::{Error, Result};
use crate::policy::nn::WeightSet;
use crate::rng::Rng;

/// One epoch's figures: a line of `train.log`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// The epoch's number in the run, from 1.
    pub epoch: usize,
    /// The phase it trained in.
    pub phase: Phase,
    /// Mean training loss over the epoch's batches (as they were trained).
    pub train_loss: f64,
    /// Validation loss after the epoch.
    pub val_loss: f64,
    /// Training loss targets per second (validation not counted).
    pub samples_per_s: f64,
    /// Wall time of the epoch with its validation, seconds.
    pub seconds: f64,
    /// Threads the epoch trained on (logs from before data-parallel steps: 0, unknown).
    #[serde(default)]
    pub threads: usize,
}

/// Everything needed to resume: saved beside the weights in `checkpoint/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Epochs trained so far.
    pub epochs_done: usize,
    /// The phase the next epoch trains in.
    pub phase: Phase,
    /// The phase's best validation loss so far.
    pub phase_best: Option<f64>,
    /// Epochs since the phase's validation loss last improved.
    pub stale: usize,
    /// The run's generator (training order, egos, mirroring, dropout seeds).
    pub rng: Rng,
    /// Adam's update count.
    pub adam_step: u64,
    /// Every epoch's figures.
    pub log: Vec<EpochLog>,
    /// Both phases ended: the final weights are written.
    pub finished: bool,
}

impl Trainer {
    /// The models' weights as a weight set recording this run's configuration.
    pub fn weight_set(&self) -> Result<WeightSet> {
        let fccsp = self.cfg.experiment.has_fccsp().then(|| tensors(&self.fc_vars));
        WeightSet::from_tensors(&self.cfg, &tensors(&self.csp_vars), fccsp.as_ref())
    }

    /// Writes the weights as a weight set to `dir`.
    pub fn save_weights(&self, dir: &Path) -> Result<()> {
        self.weight_set()?.save(dir)
    }

    /// The weights in `dir` (a weight set of this experiment, or of one with the same
    /// networks), stored in any of `mfrbp store`'s formats (f32, f16, q8).
    pub fn load_weights(&mut self, dir: &Path) -> Result<()> {
        let set = WeightSet::load(dir)?;
        let (csp, fccsp) = set.tensors()?;
        set_vars(&self.csp_vars, &csp, &dir.join("csp.safetensors"))?;
        if self.cfg.experiment.has_fccsp() {
            let fccsp = fccsp.ok_or_else(|| Error::invalid(format!("{}: no FC-CSP weights (experiment {})", dir.display(), set.experiment.name())))?;
            set_vars(&self.fc_vars, &fccsp, &dir.join("fccsp.safetensors"))?;
        }
        Ok(())
    }

    /// Writes everything a resumed run needs to `dir`: weights, Adam's moments, the state.
    pub fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        self.save_weights(dir)?;
        candle_core::safetensors::save(&self.adam.state(), dir.join("adam.safetensors"))?;
        let state = serde_json::to_string_pretty(&self.state).expect("state serialises");
        std::fs::write(dir.join("state.json"), state).map_err(|e| Error::io(dir, e))
    }

    /// A trainer continuing from `dir` (a `checkpoint/` written by [`Trainer::fit`]).
    pub fn resume(dir: &Path) -> Result<Self> {
        let cfg: TrainConfig = WeightSet::load(dir)?.config()?;
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| Error::io(&dir.join(f), e));
        let state: TrainState = serde_json::from_str(&read("state.json")?).map_err(|e| Error::invalid(format!("{}: {e}", dir.display())))?;
        let mut t = Trainer::new(cfg)?;
        t.load_weights(dir)?;
        let adam = candle_core::safetensors::load(dir.join("adam.safetensors"), &t.device)?;
        t.adam.load_state(&adam, state.adam_step)?;
        t.state = state;
        Ok(t)
    }
}

/// The variables of `vm` as named tensors.
fn tensors(vm: &VarMap) -> HashMap<String, Tensor> {
    vm.data().lock().unwrap().iter().map(|(k, v)| (k.clone(), v.as_tensor().clone())).collect()
}

/// Sets every variable of `vm` from `tensors` (read from `path`).
fn set_vars(vm: &VarMap, tensors: &HashMap<String, Tensor>, path: &Path) -> Result<()> {
    for (name, var) in vm.data().lock().unwrap().iter() {
        let t = tensors.get(name).ok_or_else(|| Error::invalid(format!("{}: no tensor {name}", path.display())))?;
        var.set(t).map_err(|e| Error::invalid(format!("{}: {name}: {e}", path.display())))?;
    }
    Ok(())
}

pub(super) fn append_log(out: &Path, log: &EpochLog) -> Result<()> {
    use std::io::Write;
    let path = out.join("train.log");
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(|e| Error::io(&path, e))?;
    writeln!(f, "{}", serde_json::to_string(log).expect("log serialises")).map_err(|e| Error::io(&path, e))
}
