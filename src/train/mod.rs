//! Joint training of CSP (level 0) and FC-CSP (level 1), the paper's experiments 1-3, on
//! the very model code inference uses.
//!
//! One batch is a set of scenes. For each scene the experiment decides who is level 1 and
//! what the others' level-0 predictions are: RBP, everyone level 1; MFRBP, a random ego's
//! sensor range with CV for the periphery; planning, MFRBP with the ego's ground-truth future
//! as its prediction. CSP predicts the level-1 agents (its loss on the true maneuver mode);
//! FC-CSP is conditioned on CSP's most likely mode for them and on the fixed predictions of
//! the others, as at inference.

pub mod adam;
mod augment;
mod batch;
mod checkpoint;
mod config;
pub mod loss;
mod shard;

use std::path::Path;
use std::time::Instant;

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};

use crate::error::{Error, Result};
use crate::ngsim::{Scene, Split};
use crate::policy::nn::batch::Inputs;
use crate::policy::nn::decode;
use crate::policy::{Csp, FcCsp};
use crate::rng::Rng;
use adam::Adam;
use augment::dropout_mask;
pub use augment::mirror;
pub use batch::scenes_for;
use batch::{level0_futures, PartData, Truth};
use checkpoint::append_log;
pub use checkpoint::{EpochLog, TrainState};
pub use config::{default_out, Experiment, Phase, Provenance, TrainConfig};
pub use shard::thread_count;
use shard::{map_in_order, shards, target_index, BatchCount, Shard};

/// A training run of one experiment: CSP and (but for the csp baseline) FC-CSP, their
/// optimiser and the run's state. `fit` trains to the end, checkpointing every epoch.
/// Steps are data-parallel over [`Trainer::set_threads`] threads (1 unless set).
pub struct Trainer {
    /// The run's settings.
    pub cfg: TrainConfig,
    csp_vars: VarMap,
    fc_vars: VarMap,
    csp: Csp,
    fc: FcCsp,
    adam: Adam,
    /// Where the run is: epochs, phase, generator, log (what a checkpoint resumes).
    pub state: TrainState,
    device: Device,
    /// The run's threads: [`Trainer::threads`] is its size.
    pool: rayon::ThreadPool,
}

/// The seeds of one step's dropout masks (see [`augment::dropout_mask`]).
#[derive(Debug, Clone, Copy)]
struct DropoutSeeds {
    csp: u64,
    fccsp: u64,
}

/// A shard's CSP half of a step: its inputs and truth, CSP's loss (unless frozen or not
/// trained) and its most likely mode for FC-CSP's input.
struct CspShard {
    inp: Inputs,
    truth: Truth,
    loss: Option<Tensor>,
    best: Option<Tensor>,
}

fn sorted_vars(vm: &VarMap, prefix: &str) -> Vec<(String, Var)> {
    let mut v: Vec<(String, Var)> = vm.data().lock().unwrap().iter().map(|(k, v)| (format!("{prefix}{k}"), v.clone())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// PyTorch's default initialisation, from our seeded generator (candle's CPU generator
/// cannot be seeded): U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for linear and convolution weights
/// and their biases, U(-1/sqrt(hidden), 1/sqrt(hidden)) for LSTM parameters.
fn seeded_init(vm: &VarMap, rng: &mut Rng) -> Result<()> {
    let vars = sorted_vars(vm, "");
    let shapes: std::collections::HashMap<String, Vec<usize>> = vars.iter().map(|(k, v)| (k.clone(), v.dims().to_vec())).collect();
    for (name, var) in &vars {
        let dims = var.dims();
        let bound = if name.contains(".lstm.") {
            let hidden = dims[0] / 4;
            1.0 / (hidden as f32).sqrt()
        } else {
            let w = if name.ends_with(".bias") { shapes[&name.replace(".bias", ".weight")].clone() } else { dims.to_vec() };
            1.0 / (w[1..].iter().product::<usize>() as f32).sqrt()
        };
        let n: usize = dims.iter().product();
        let vals: Vec<f32> = (0..n).map(|_| (rng.uniform() * 2.0 - 1.0) * bound).collect();
        var.set(&Tensor::from_vec(vals, dims, var.device())?)?;
    }
    Ok(())
}

impl Trainer {
    /// A run from the seeded initialisation; an error if `cfg` cannot train.
    pub fn new(cfg: TrainConfig) -> Result<Self> {
        cfg.validate()?;
        let device = Device::Cpu;
        let (csp_vars, fc_vars) = (VarMap::new(), VarMap::new());
        let csp = Csp::new(&cfg.model, VarBuilder::from_varmap(&csp_vars, DType::F32, &device))?;
        let fc = FcCsp::new(&cfg.model, VarBuilder::from_varmap(&fc_vars, DType::F32, &device))?;
        let mut rng = Rng::new(cfg.seed);
        seeded_init(&csp_vars, &mut rng)?;
        seeded_init(&fc_vars, &mut rng)?;
        let mut vars = if cfg.freeze_csp { Vec::new() } else { sorted_vars(&csp_vars, "csp.") };
        vars.extend(sorted_vars(&fc_vars, "fccsp."));
        let mut adam = Adam::new(vars, cfg.lr)?;
        adam.weight_decay = cfg.weight_decay;
        let state = TrainState {
            epochs_done: 0,
            phase: if cfg.mse_epochs > 0 { Phase::Mse } else { Phase::Nll },
            phase_best: None,
            stale: 0,
            rng,
            adam_step: 0,
            log: Vec::new(),
            finished: false,
        };
        Ok(Trainer { cfg, csp_vars, fc_vars, csp, fc, adam, state, device, pool: shard::pool(1)? })
    }

    /// Trains, evaluates and prepares samples on `threads` threads (see [`thread_count`]
    /// for what a command line should accept). Each batch is cut into that many shards.
    /// Candle's own operations are best run on one thread then (`RAYON_NUM_THREADS=1`, as
    /// `mfrbp train` and `mfrbp bench train` set it).
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        if threads == 0 {
            return Err(Error::invalid("a training run needs at least 1 thread"));
        }
        self.pool = shard::pool(threads)?;
        Ok(())
    }

    /// The threads (and shards per batch) the run trains on.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// CSP as it is now (level 0).
    pub fn csp(&self) -> &Csp {
        &self.csp
    }

    /// FC-CSP as it is now (level 1; untrained in the csp experiment).
    pub fn fccsp(&self) -> &FcCsp {
        &self.fc
    }

    /// Computes the LSTMs' recurrences fused (the default) or with plain per-step candle
    /// ops (the training benchmark's baseline); the variables stay shared.
    pub fn use_fused_recurrence(&mut self, fused: bool) {
        self.csp = self.csp.clone().with_fused_recurrence(fused);
        self.fc = self.fc.clone().with_fused_recurrence(fused);
    }

    /// The joint loss of CSP and FC-CSP on a batch as one loss per shard, `n_shards` at
    /// most (they add up to the batch's mean), and the number of loss targets. `dropout`:
    /// the seeds of the dropout masks while training (None: no dropout).
    ///
    /// `finish` runs on each shard's loss in the shard's thread (its backward, when training).
    fn shard_losses<T: Send>(
        &self,
        parts: &[PartData],
        phase: Phase,
        dropout: Option<DropoutSeeds>,
        n_shards: usize,
        finish: &(dyn Fn(Tensor) -> Result<T> + Sync),
    ) -> Result<(Vec<T>, usize)> {
        let count = BatchCount::of(parts);
        let cut = shards(parts, n_shards);
        if self.cfg.experiment == Experiment::Csp {
            let out = map_in_order(&self.pool, &cut, |shard| {
                let loss = self.csp_shard(parts, shard, count, phase, dropout)?.loss;
                finish(loss.ok_or_else(|| Error::invalid("the csp experiment trains CSP: it cannot be frozen"))?)
            })?;
            return Ok((out, count.targets));
        }
        let csp = map_in_order(&self.pool, &cut, |shard| self.csp_shard(parts, shard, count, phase, dropout))?;
        // FC-CSP's neighbours may be another shard's targets: it reads CSP's most likely
        // mode of every target of the batch.
        let best: Vec<Tensor> = csp.iter().filter_map(|c| c.best.clone()).collect();
        let table = Tensor::cat(&best, 0)?;
        let target_of = target_index(parts);
        let halves: Vec<(&Shard, CspShard)> = cut.iter().zip(csp).collect();
        let losses = map_in_order(&self.pool, &halves, |(shard, c)| {
            let mut inp = c.inp.clone();
            inp.fut = Some(level0_futures(parts, shard, &inp, table.clone(), &target_of)?);
            let ctx = self.dropout(self.fc.context(&inp)?, dropout.map(|d| d.fccsp), shard.first_target(parts))?;
            let (lat, lon) = self.fc.maneuver_logits(&ctx)?;
            let traj = self.fc.decode(&inp, &ctx, Some(&c.truth.onehot))?.traj.get(0)?;
            let fc_loss = c.truth.loss(phase, &traj, &lat, &lon)?;
            finish(match &c.loss {
                Some(csp_loss) => (csp_loss + fc_loss)?,
                None => fc_loss,
            })
        })?;
        Ok((losses, count.targets))
    }

    /// `ctx` with dropout when training (a seed given) and the run has it.
    fn dropout(&self, ctx: Tensor, seed: Option<u64>, first_row: usize) -> Result<Tensor> {
        match seed {
            Some(seed) if self.cfg.dropout > 0.0 => dropout_mask(&ctx, self.cfg.dropout, seed, first_row),
            _ => Ok(ctx),
        }
    }

    /// CSP on one shard: the true mode for its loss and the most likely mode for FC-CSP's input.
    fn csp_shard(&self, parts: &[PartData], shard: &Shard, count: BatchCount, phase: Phase, dropout: Option<DropoutSeeds>) -> Result<CspShard> {
        let inp = Inputs::in_frame(&shard.parts(parts), self.cfg.model.neighbour_frame, &self.device)?;
        let truth = Truth::new(parts, shard, &inp, count, &self.device)?;
        let ctx = self.csp.context(&inp)?;
        let ctx = if self.cfg.freeze_csp { ctx.detach() } else { self.dropout(ctx, dropout.map(|d| d.csp), shard.first_target(parts))? };
        let (lat_l, lon_l) = self.csp.maneuver_logits(&ctx)?;
        if self.cfg.experiment == Experiment::Csp {
            let traj = self.csp.decode(&inp, &ctx, Some(&truth.onehot))?.traj.get(0)?;
            let loss = truth.loss(phase, &traj, &lat_l, &lon_l)?;
            return Ok(CspShard { inp, truth, loss: Some(loss), best: None });
        }
        let best = decode::onehot(&decode::most_likely(&lat_l, &lon_l)?, &self.device)?;
        let (csp_true, csp_best) = if self.cfg.freeze_csp {
            (None, self.csp.decode(&inp, &ctx, Some(&best))?.traj.get(0)?.detach())
        } else if self.cfg.detach_futures {
            // The most likely mode decoded from a detached context: no backward through it.
            let best = self.csp.decode(&inp, &ctx.detach(), Some(&best))?.traj.get(0)?;
            (Some(self.csp.decode(&inp, &ctx, Some(&truth.onehot))?.traj.get(0)?), best.detach())
        } else {
            // FC-CSP's gradient reaches CSP through these futures, across shards too: each
            // shard's backward runs through the others' CSP graphs (correct, more work).
            let out = self.csp.decode(&inp, &ctx, Some(&Tensor::cat(&[&truth.onehot, &best], 0)?))?;
            (Some(out.traj.get(0)?), out.traj.get(1)?)
        };
        let loss = csp_true.map(|t| truth.loss(phase, &t, &lat_l, &lon_l)).transpose()?;
        Ok(CspShard { inp, truth, loss, best: Some(csp_best.narrow(2, 0, 2)?.contiguous()?) })
    }

    /// Mean loss over a split (no update); ego sampling from a fixed seed.
    pub fn evaluate_loss(&self, scenes: &[Scene], split: Split, phase: Phase) -> Result<f64> {
        if !scenes.iter().any(|s| s.agents.iter().any(|a| a.split == Some(split) && !a.fut.is_empty())) {
            return Err(Error::invalid(format!("no {} samples to evaluate the loss on", split.name())));
        }
        let mut rng = Rng::new(self.cfg.seed ^ 0x5eed);
        let order: Vec<usize> = (0..scenes.len()).collect();
        let batches = self.batches(scenes, &order, split, &mut rng)?;
        // Batches in parallel (each as one shard), summed in order.
        let per_batch = map_in_order(&self.pool, &batches, |batch| {
            let (losses, k) = self.shard_losses(batch, phase, None, 1, &|l| Ok(l.to_scalar::<f32>()? as f64))?;
            Ok((losses.iter().sum::<f64>(), k))
        })?;
        let (mut sum, mut n) = (0.0, 0usize);
        for (l, k) in per_batch {
            sum += l * k as f64;
            n += k;
        }
        Ok(sum / n.max(1) as f64)
    }

    /// One optimisation step on the given scenes; returns (loss, loss targets).
    pub fn step(&mut self, scenes: &[Scene], phase: Phase) -> Result<(f64, usize)> {
        let parts = self.step_parts(scenes)?;
        self.update(&parts, phase)
    }

    /// The gradient [`Trainer::step`] would apply to the given scenes, by variable name
    /// (`csp.` and `fccsp.` prefixes), summed over the shards, before clipping; the weights
    /// stay as they are (the run's generator advances as in a step).
    pub fn gradients(&mut self, scenes: &[Scene], phase: Phase) -> Result<Vec<(String, Tensor)>> {
        let parts = self.step_parts(scenes)?;
        let (grads, _, _) = self.backward(&parts, phase)?;
        Ok(self.adam.gradients(&grads)?)
    }

    /// The scenes of one step, in their order, as the experiment sees them.
    fn step_parts(&mut self, scenes: &[Scene]) -> Result<Vec<PartData>> {
        let mut rng = self.state.rng.clone();
        let order: Vec<usize> = (0..scenes.len()).collect();
        let parts: Vec<PartData> = self.batches(scenes, &order, Split::Train, &mut rng)?.into_iter().flatten().collect();
        self.state.rng = rng;
        Ok(parts)
    }

    /// Each shard's forward and backward on the pool: the shards' gradients, the batch's
    /// loss and its number of loss targets.
    fn backward(&mut self, parts: &[PartData], phase: Phase) -> Result<(Vec<GradStore>, f64, usize)> {
        let dropout = (self.cfg.dropout > 0.0).then(|| DropoutSeeds { csp: self.state.rng.next_u64(), fccsp: self.state.rng.next_u64() });
        let (shards, n) = self.shard_losses(parts, phase, dropout, self.threads(), &|l| Ok((l.to_scalar::<f32>()? as f64, l.backward()?)))?;
        let loss = shards.iter().map(|s| s.0).sum();
        Ok((shards.into_iter().map(|s| s.1).collect(), loss, n))
    }

    fn update(&mut self, parts: &[PartData], phase: Phase) -> Result<(f64, usize)> {
        let (grads, loss, n) = self.backward(parts, phase)?;
        self.adam.step(&grads, self.cfg.clip, &self.pool)?;
        self.state.adam_step = self.adam.step;
        Ok((loss, n))
    }

    /// One epoch over `train` (shuffled), then the validation loss. `progress(done, total,
    /// loss, samples_per_s)` is called after each batch.
    pub fn epoch(&mut self, train: &[Scene], val: &[Scene], progress: &mut dyn FnMut(usize, usize, f64, f64)) -> Result<EpochLog> {
        let phase = self.state.phase;
        let start = Instant::now();
        let mut rng = self.state.rng.clone();
        let mut order: Vec<usize> = (0..train.len()).collect();
        rng.shuffle(&mut order);
        let batches = self.batches(train, &order, Split::Train, &mut rng)?;
        self.state.rng = rng;
        let (mut sum, mut n) = (0.0, 0usize);
        let total = batches.len();
        for (i, batch) in batches.iter().enumerate() {
            let (l, k) = self.update(batch, phase)?;
            if !l.is_finite() {
                return Err(Error::invalid(format!("training diverged: loss {l} in epoch {} batch {i}", self.state.epochs_done + 1)));
            }
            sum += l * k as f64;
            n += k;
            progress(i + 1, total, sum / n.max(1) as f64, n as f64 / start.elapsed().as_secs_f64());
        }
        let train_secs = start.elapsed().as_secs_f64();
        let val_loss = self.evaluate_loss(val, Split::Val, phase)?;
        if !val_loss.is_finite() {
            return Err(Error::invalid(format!("validation loss is {val_loss} after epoch {}", self.state.epochs_done + 1)));
        }
        Ok(EpochLog {
            epoch: self.state.epochs_done + 1,
            phase,
            train_loss: sum / n.max(1) as f64,
            val_loss,
            samples_per_s: n as f64 / train_secs,
            seconds: start.elapsed().as_secs_f64(),
            threads: self.threads(),
        })
    }

    /// Trains until both phases end (or, with `stop_after`, after that many epochs of this
    /// call), saving the best weights (by validation loss, of the last phase) to `out` and a
    /// checkpoint after every epoch.
    pub fn fit(
        &mut self,
        train: &[Scene],
        val: &[Scene],
        out: &Path,
        stop_after: Option<usize>,
        progress: &mut dyn FnMut(&TrainState, usize, usize, f64, f64),
    ) -> Result<()> {
        std::fs::create_dir_all(out.join("checkpoint")).map_err(|e| Error::io(out, e))?;
        let mut epochs = 0;
        while !self.state.finished && stop_after.is_none_or(|n| epochs < n) {
            epochs += 1;
            let state = self.state.clone();
            let log = self.epoch(train, val, &mut |d, t, l, s| progress(&state, d, t, l, s))?;
            self.state.epochs_done += 1;
            append_log(out, &log)?;
            let improved = self.state.phase_best.is_none_or(|b| log.val_loss < b);
            if improved {
                self.state.phase_best = Some(log.val_loss);
                self.state.stale = 0;
                self.save_weights(&out.join("best"))?;
            } else {
                self.state.stale += 1;
            }
            self.state.log.push(log);
            let phase_epochs = self.state.log.iter().filter(|l| l.phase == self.state.phase).count();
            let limit = if self.state.phase == Phase::Mse { self.cfg.mse_epochs } else { self.cfg.nll_epochs };
            if phase_epochs >= limit || self.state.stale >= self.cfg.patience {
                // Continue from the phase's best weights.
                self.load_weights(&out.join("best"))?;
                if self.state.phase == Phase::Mse && self.cfg.nll_epochs > 0 {
                    self.state.phase = Phase::Nll;
                    self.state.phase_best = None;
                    self.state.stale = 0;
                } else {
                    self.state.finished = true;
                    self.save_weights(out)?;
                }
            }
            self.save_checkpoint(&out.join("checkpoint"))?;
        }
        Ok(())
    }

    /// New epoch caps and patience for a resumed run; a run that finished its NLL phase at
    /// the old cap (still improving) continues up to the new one.
    pub fn extend(&mut self, mse_epochs: Option<usize>, nll_epochs: Option<usize>, patience: Option<usize>) {
        self.cfg.mse_epochs = mse_epochs.unwrap_or(self.cfg.mse_epochs);
        self.cfg.nll_epochs = nll_epochs.unwrap_or(self.cfg.nll_epochs);
        self.cfg.patience = patience.unwrap_or(self.cfg.patience);
        let nll_done = self.state.log.iter().filter(|l| l.phase == Phase::Nll).count();
        if self.state.finished && self.state.phase == Phase::Nll && nll_done < self.cfg.nll_epochs && self.state.stale < self.cfg.patience {
            self.state.finished = false;
        }
    }
}
