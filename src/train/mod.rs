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
pub mod loss;

use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::ngsim::samples::{FUT_LEN, LAT_MODES};
use crate::ngsim::{Scene, Split};
use crate::policy::batch::{Inputs, Part};
use crate::policy::{cv, Csp, CspConfig, FcCsp, Plan, Policy};
use crate::rng::Rng;
use crate::scheduler::{ego_roles, within_range, EgoRole};
use adam::Adam;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Experiment {
    /// CSP alone, the reference CS-LSTM (the baseline column of Table 1).
    Csp,
    Rbp,
    Mfrbp,
    Planning,
}

impl std::str::FromStr for Experiment {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "csp" => Ok(Experiment::Csp),
            "rbp" => Ok(Experiment::Rbp),
            "mfrbp" => Ok(Experiment::Mfrbp),
            "planning" => Ok(Experiment::Planning),
            _ => Err(Error::invalid(format!("unknown experiment {s:?}: expected csp, rbp, mfrbp or planning"))),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub experiment: Experiment,
    pub model: CspConfig,
    /// Loss targets per batch (the reference: 128 samples).
    pub batch_size: usize,
    pub lr: f64,
    /// Global gradient-norm clip (the reference: 10).
    pub clip: f64,
    /// Epochs of masked MSE, then of masked NLL + maneuver cross-entropy (upper bounds:
    /// each phase stops early after `patience` epochs without a better validation loss).
    pub mse_epochs: usize,
    pub nll_epochs: usize,
    pub patience: usize,
    pub seed: u64,
    /// Sensor range of the MFRBP experiments (feet).
    pub range_ft: f32,
    /// Whether FC-CSP's gradient flows into CSP through CSP's predictions.
    pub detach_futures: bool,
    /// Augmentation: mirror half of the training scenes left-right (see [`mirror`]).
    #[serde(default)]
    pub mirror: bool,
    /// Decoupled weight decay of the weight matrices (AdamW; 0: plain Adam, the reference).
    #[serde(default)]
    pub weight_decay: f64,
    /// Dropout on CSP's and FC-CSP's contexts (the decoders' and maneuver heads' input)
    /// while training; 0: none, the reference.
    #[serde(default)]
    pub dropout: f64,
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
            range_ft: 60.0 / crate::ngsim::M_PER_FT,
            detach_futures: true,
            mirror: false,
            weight_decay: 0.0,
            dropout: 0.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    Mse,
    Nll,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    pub epoch: usize,
    pub phase: Phase,
    pub train_loss: f64,
    pub val_loss: f64,
    pub samples_per_s: f64,
    pub seconds: f64,
}

/// Everything needed to resume: saved beside the weights in `checkpoint/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    pub epochs_done: usize,
    pub phase: Phase,
    pub phase_best: Option<f64>,
    pub stale: usize,
    pub rng: Rng,
    pub adam_step: u64,
    pub log: Vec<EpochLog>,
    pub finished: bool,
}

/// One scene of a batch as the experiment sees it.
struct PartData {
    scene: Scene,
    /// Agents predicted by CSP then FC-CSP.
    level1: Vec<usize>,
    /// Level-0 predictions (absolute means) of the other agents: CV or the ego's plan.
    fixed: Vec<Option<Vec<[f32; 2]>>>,
    /// Per level-1 agent: does it count in the loss (its split, a known future)?
    counts: Vec<bool>,
}

pub struct Trainer {
    pub cfg: TrainConfig,
    csp_vars: VarMap,
    fc_vars: VarMap,
    csp: Csp,
    fc: FcCsp,
    adam: Adam,
    pub state: TrainState,
    device: Device,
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
    pub fn new(cfg: TrainConfig) -> Result<Self> {
        let device = Device::Cpu;
        let (csp_vars, fc_vars) = (VarMap::new(), VarMap::new());
        let csp = Csp::new(&cfg.model, VarBuilder::from_varmap(&csp_vars, DType::F32, &device))?;
        let fc = FcCsp::new(&cfg.model, VarBuilder::from_varmap(&fc_vars, DType::F32, &device))?;
        let mut rng = Rng::new(cfg.seed);
        seeded_init(&csp_vars, &mut rng)?;
        seeded_init(&fc_vars, &mut rng)?;
        let mut vars = sorted_vars(&csp_vars, "csp.");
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
        Ok(Trainer { cfg, csp_vars, fc_vars, csp, fc, adam, state, device })
    }

    pub fn csp(&self) -> &Csp {
        &self.csp
    }
    pub fn fccsp(&self) -> &FcCsp {
        &self.fc
    }

    fn part(&self, scene: &Scene, split: Split, rng: &mut Rng) -> Result<Option<PartData>> {
        let mirrored;
        let scene = if self.cfg.mirror && split == Split::Train && rng.uniform() < 0.5 {
            mirrored = mirror(scene)?;
            &mirrored
        } else {
            scene
        };
        let counts = |s: &Scene, i: usize| s.agents[i].split == Some(split) && !s.agents[i].fut.is_empty();
        let (scene, level1, fixed) = match self.cfg.experiment {
            Experiment::Csp | Experiment::Rbp => (scene.clone(), (0..scene.len()).collect(), vec![None; scene.len()]),
            Experiment::Mfrbp | Experiment::Planning => {
                let planning = self.cfg.experiment == Experiment::Planning;
                let candidates: Vec<usize> = (0..scene.len()).filter(|&i| !planning || !scene.agents[i].fut.is_empty()).collect();
                if candidates.is_empty() {
                    return Ok(None);
                }
                let ego = scene.agents[candidates[rng.below(candidates.len())]].id;
                let (sub, e) = within_range(scene, ego, self.cfg.range_ft)?;
                let roles = |planning: bool| -> Result<(Vec<usize>, Vec<Option<Vec<[f32; 2]>>>)> {
                    let mut plan = Plan::new();
                    if planning {
                        plan.insert(ego, sub.agents[e].fut.clone())?;
                    }
                    let mut level1 = Vec::new();
                    let mut fixed = vec![None; sub.len()];
                    for (i, role) in ego_roles(&sub, e, self.cfg.range_ft, planning).into_iter().enumerate() {
                        match role {
                            EgoRole::Plan => fixed[i] = Some(plan.predict(&sub, &[e], &[])?[0].means().collect()),
                            EgoRole::Periphery => fixed[i] = Some(cv::extrapolate(&sub.agents[i]).to_vec()),
                            EgoRole::Full => level1.push(i),
                        }
                    }
                    Ok((level1, fixed))
                };
                let (mut level1, mut fixed) = roles(planning)?;
                // An ego alone in its range (most scenes of the single-vehicle files) leaves
                // planning nobody to predict; such a scene still teaches both levels the
                // vehicle's own dynamics, as in MFRBP, so it is kept without a plan.
                if planning && !level1.iter().any(|&i| counts(&sub, i)) {
                    (level1, fixed) = roles(false)?;
                }
                (sub, level1, fixed)
            }
        };
        let c: Vec<bool> = level1.iter().map(|&i| counts(&scene, i)).collect();
        if !c.iter().any(|&x| x) {
            return Ok(None);
        }
        Ok(Some(PartData { scene, level1, fixed, counts: c }))
    }

    /// The joint loss of CSP and FC-CSP on a batch, and the number of loss targets.
    /// `dropout`: the generator of the dropout masks while training (None: no dropout).
    fn loss(&self, parts: &[PartData], phase: Phase, mut dropout: Option<&mut Rng>) -> Result<(Tensor, usize)> {
        let dev = &self.device;
        let ps: Vec<Part> = parts.iter().map(|p| Part { scene: &p.scene, targets: &p.level1 }).collect();
        let mut inp = Inputs::new(&ps, dev)?;
        let b = inp.n_targets();
        // Ground truth, relative to each target's position.
        let (mut fut, mut mask, mut lat, mut lon, mut weight, mut onehot) =
            (vec![0f32; b * FUT_LEN * 2], vec![0f32; b * FUT_LEN], vec![0u32; b], vec![0u32; b], vec![0f32; b], vec![0f32; b * 5]);
        let mut n = 0;
        let mut target_of: Vec<Vec<Option<usize>>> = parts.iter().map(|p| vec![None; p.scene.len()]).collect();
        for (t, &(p, a)) in inp.target_agents.iter().enumerate() {
            let part = &parts[p];
            let agent = &part.scene.agents[a];
            target_of[p][a] = Some(t);
            let o = agent.position();
            let k = part.level1.iter().position(|&x| x == a).expect("targets are level 1");
            let m = agent.maneuver.unwrap_or_default();
            (lat[t], lon[t]) = (m.lat as u32, m.lon as u32);
            onehot[t * 5 + m.lat as usize] = 1.0;
            onehot[t * 5 + LAT_MODES + m.lon as usize] = 1.0;
            if part.counts[k] {
                weight[t] = 1.0;
                n += 1;
                for (s, q) in agent.fut.iter().enumerate() {
                    fut[(t * FUT_LEN + s) * 2] = q[0] - o[0];
                    fut[(t * FUT_LEN + s) * 2 + 1] = q[1] - o[1];
                    mask[t * FUT_LEN + s] = 1.0;
                }
            }
        }
        let fut = Tensor::from_vec(fut, (b, FUT_LEN, 2), dev)?;
        let mask = Tensor::from_vec(mask, (b, FUT_LEN), dev)?;
        let onehot = Tensor::from_vec(onehot, (b, 5), dev)?;
        let (lat, lon, weight) = (Tensor::from_vec(lat, b, dev)?, Tensor::from_vec(lon, b, dev)?, Tensor::from_vec(weight, b, dev)?);

        let mask = mask.broadcast_mul(&weight.unsqueeze(1)?)?;
        let head_loss = |traj: &Tensor, la: &Tensor, lo: &Tensor| -> Result<Tensor> {
            Ok(match phase {
                Phase::Mse => loss::masked_mse(traj, &fut, &mask)?,
                Phase::Nll => {
                    let ce = (loss::weighted_cross_entropy(la, &lat, &weight)? + loss::weighted_cross_entropy(lo, &lon, &weight)?)?;
                    (loss::masked_nll(traj, &fut, &mask)? + ce)?
                }
            })
        };
        // CSP: the true mode for its loss and the most likely mode for FC-CSP's input.
        let p = self.cfg.dropout;
        let mut drop = |ctx: Tensor| -> Result<Tensor> {
            match dropout.as_deref_mut() {
                Some(rng) if p > 0.0 => dropout_mask(&ctx, p, rng),
                _ => Ok(ctx),
            }
        };
        let ctx = drop(self.csp.context(&inp)?)?;
        let (lat_l, lon_l) = self.csp.maneuver_logits(&ctx)?;
        if self.cfg.experiment == Experiment::Csp {
            let traj = self.csp.decode(&inp, &ctx, Some(&onehot))?.traj.get(0)?;
            return Ok((head_loss(&traj, &lat_l, &lon_l)?, n));
        }
        let best = best_mode_onehot(&lat_l, &lon_l)?;
        let (csp_true, csp_best) = if self.cfg.detach_futures {
            // The most likely mode decoded from a detached context: no backward through it.
            let best = self.csp.decode(&inp, &ctx.detach(), Some(&best))?.traj.get(0)?;
            (self.csp.decode(&inp, &ctx, Some(&onehot))?.traj.get(0)?, best.detach())
        } else {
            let out = self.csp.decode(&inp, &ctx, Some(&Tensor::cat(&[&onehot, &best], 0)?))?;
            (out.traj.get(0)?, out.traj.get(1)?)
        };
        let csp_best = csp_best.narrow(2, 0, 2)?.contiguous()?;
        // Every encoded agent's level-0 future: CSP's for level-1 agents, else the fixed one.
        let mut fixed = Vec::new();
        let mut index = Vec::with_capacity(inp.rows.len());
        for &(p, a) in &inp.rows {
            match target_of[p][a] {
                Some(t) => index.push(t as u32),
                None => {
                    let agent = &parts[p].scene.agents[a];
                    let f = parts[p].fixed[a].as_ref().ok_or_else(|| Error::invalid(format!("agent {} has no level-0 prediction", agent.id)))?;
                    let o = agent.position();
                    index.push((b + fixed.len() / (FUT_LEN * 2)) as u32);
                    fixed.extend(f.iter().flat_map(|q| [q[0] - o[0], q[1] - o[1]]));
                }
            }
        }
        let table = if fixed.is_empty() {
            csp_best
        } else {
            let rows = fixed.len() / (FUT_LEN * 2);
            Tensor::cat(&[csp_best, Tensor::from_vec(fixed, (rows, FUT_LEN, 2), dev)?], 0)?
        };
        let n_rows = index.len();
        inp.fut = Some(table.index_select(&Tensor::from_vec(index, n_rows, dev)?, 0)?);
        let ctx_fc = drop(self.fc.context(&inp)?)?;
        let (fc_lat, fc_lon) = self.fc.maneuver_logits(&ctx_fc)?;
        let fc_true = self.fc.decode(&inp, &ctx_fc, Some(&onehot))?.traj.get(0)?;

        Ok(((head_loss(&csp_true, &lat_l, &lon_l)? + head_loss(&fc_true, &fc_lat, &fc_lon)?)?, n))
    }

    /// Batches of scenes holding about `batch_size` loss targets, in `order`.
    fn batches(&self, scenes: &[Scene], order: &[usize], split: Split, rng: &mut Rng) -> Result<Vec<Vec<PartData>>> {
        let mut out = Vec::new();
        let mut cur: Vec<PartData> = Vec::new();
        let mut count = 0;
        for &k in order {
            if let Some(p) = self.part(&scenes[k], split, rng)? {
                count += p.counts.iter().filter(|&&c| c).count();
                cur.push(p);
                if count >= self.cfg.batch_size {
                    out.push(std::mem::take(&mut cur));
                    count = 0;
                }
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
        Ok(out)
    }

    /// Mean loss over a split (no update); ego sampling from a fixed seed.
    pub fn evaluate_loss(&self, scenes: &[Scene], split: Split, phase: Phase) -> Result<f64> {
        if !scenes.iter().any(|s| s.agents.iter().any(|a| a.split == Some(split) && !a.fut.is_empty())) {
            return Err(Error::invalid(format!("no {} samples to evaluate the loss on", split.name())));
        }
        let mut rng = Rng::new(self.cfg.seed ^ 0x5eed);
        let order: Vec<usize> = (0..scenes.len()).collect();
        let (mut sum, mut n) = (0.0, 0usize);
        for batch in self.batches(scenes, &order, split, &mut rng)? {
            let (l, k) = self.loss(&batch, phase, None)?;
            sum += l.to_scalar::<f32>()? as f64 * k as f64;
            n += k;
        }
        Ok(sum / n.max(1) as f64)
    }

    /// One optimisation step on the given scenes; returns (loss, loss targets).
    pub fn step(&mut self, scenes: &[Scene], phase: Phase) -> Result<(f64, usize)> {
        let mut rng = self.state.rng.clone();
        let order: Vec<usize> = (0..scenes.len()).collect();
        let parts: Vec<PartData> = self.batches(scenes, &order, Split::Train, &mut rng)?.into_iter().flatten().collect();
        self.state.rng = rng;
        self.update(&parts, phase)
    }

    fn update(&mut self, parts: &[PartData], phase: Phase) -> Result<(f64, usize)> {
        let mut rng = self.state.rng.clone();
        let (loss, n) = self.loss(parts, phase, Some(&mut rng))?;
        self.state.rng = rng;
        let grads = loss.backward()?;
        self.adam.step(&grads, self.cfg.clip)?;
        self.state.adam_step = self.adam.step;
        Ok((loss.to_scalar::<f32>()? as f64, n))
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
        std::fs::create_dir_all(out.join("checkpoint")).map_err(|e| io(out, e))?;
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

    pub fn save_weights(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        self.csp_vars.save(dir.join("csp.safetensors"))?;
        if self.cfg.experiment != Experiment::Csp {
            self.fc_vars.save(dir.join("fccsp.safetensors"))?;
        }
        let cfg = serde_json::to_string_pretty(&self.cfg).expect("config serialises");
        std::fs::write(dir.join("config.json"), cfg + "\n").map_err(|e| io(dir, e))
    }

    /// The weights in `dir`, stored in any of `mfrbp store`'s formats (f32, f16, q8).
    pub fn load_weights(&mut self, dir: &Path) -> Result<()> {
        load_vars(&self.csp_vars, &dir.join("csp.safetensors"))?;
        if self.cfg.experiment != Experiment::Csp {
            load_vars(&self.fc_vars, &dir.join("fccsp.safetensors"))?;
        }
        Ok(())
    }

    pub fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        self.save_weights(dir)?;
        candle_core::safetensors::save(&self.adam.state(), dir.join("adam.safetensors"))?;
        let state = serde_json::to_string_pretty(&self.state).expect("state serialises");
        std::fs::write(dir.join("state.json"), state).map_err(|e| io(dir, e))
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

    /// A trainer continuing from `dir` (a `checkpoint/` written by [`Trainer::fit`]).
    pub fn resume(dir: &Path) -> Result<Self> {
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| io(&dir.join(f), e));
        let cfg: TrainConfig = serde_json::from_str(&read("config.json")?).map_err(|e| Error::invalid(format!("{}: {e}", dir.display())))?;
        let state: TrainState = serde_json::from_str(&read("state.json")?).map_err(|e| Error::invalid(format!("{}: {e}", dir.display())))?;
        let mut t = Trainer::new(cfg)?;
        t.load_weights(dir)?;
        let adam = candle_core::safetensors::load(dir.join("adam.safetensors"), &t.device)?;
        t.adam.load_state(&adam, state.adam_step)?;
        t.state = state;
        Ok(t)
    }
}

/// The scene mirrored left-right: lateral positions negated, lanes renumbered from the other
/// side, left and right lane changes swapped. Vehicle kinematics are symmetric; the road is
/// not quite (ramps are on the right), which is why this is measured, not assumed.
pub fn mirror(scene: &Scene) -> Result<Scene> {
    // lane -> lo + hi - lane keeps the scene's lane range, so mirroring twice is the identity.
    let lo = scene.agents.iter().map(|a| a.lane).min().unwrap_or(1);
    let hi = scene.agents.iter().map(|a| a.lane).max().unwrap_or(1);
    let flip = |p: &[f32; 2]| [-p[0], p[1]];
    let agents = scene
        .agents
        .iter()
        .map(|a| {
            let mut m = a.clone();
            m.lane = lo + hi - a.lane;
            m.hist = a.hist.map(|p| flip(&p));
            m.fut = a.fut.iter().map(flip).collect();
            m.maneuver = a.maneuver.map(|mut v| {
                v.lat = [0, 2, 1][v.lat as usize];
                v
            });
            m
        })
        .collect();
    Scene::new(scene.frame, agents)
}

/// Inverted dropout: each value kept with probability 1 - p and scaled by 1 / (1 - p), the
/// mask drawn from the run's seeded generator so that a resumed run repeats it.
fn dropout_mask(xs: &Tensor, p: f64, rng: &mut Rng) -> Result<Tensor> {
    let keep = 1.0 / (1.0 - p) as f32;
    let mask: Vec<f32> = (0..xs.elem_count()).map(|_| if (rng.uniform() as f64) < p { 0.0 } else { keep }).collect();
    Ok((xs * Tensor::from_vec(mask, xs.dims(), xs.device())?)?)
}

/// One-hot (B, 5) of each target's most likely mode: argmax lat, argmax lon.
fn best_mode_onehot(lat: &Tensor, lon: &Tensor) -> Result<Tensor> {
    let la = lat.argmax(1)?.to_vec1::<u32>()?;
    let lo = lon.argmax(1)?.to_vec1::<u32>()?;
    let mut v = vec![0f32; la.len() * 5];
    for i in 0..la.len() {
        v[i * 5 + la[i] as usize] = 1.0;
        v[i * 5 + LAT_MODES + lo[i] as usize] = 1.0;
    }
    Ok(Tensor::from_vec(v, (la.len(), 5), lat.device())?)
}

/// Sets every variable of `vm` from a safetensors file of any storage, as f32.
fn load_vars(vm: &VarMap, path: &Path) -> Result<()> {
    let tensors = crate::policy::weights::load(candle_core::safetensors::load(path, &Device::Cpu)?)?;
    for (name, var) in vm.data().lock().unwrap().iter() {
        let t = tensors.get(name).ok_or_else(|| Error::invalid(format!("{}: no tensor {name}", path.display())))?;
        var.set(t).map_err(|e| Error::invalid(format!("{}: {name}: {e}", path.display())))?;
    }
    Ok(())
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io { path: path.display().to_string(), source: e }
}

fn append_log(out: &Path, log: &EpochLog) -> Result<()> {
    use std::io::Write;
    let path = out.join("train.log");
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(|e| io(&path, e))?;
    writeln!(f, "{}", serde_json::to_string(log).expect("log serialises")).map_err(|e| io(&path, e))
}

/// Scenes of `recordings` in which at least one agent of `split` has a future.
pub fn scenes_for(prepared: &[&crate::ngsim::Prepared], split: Split) -> Vec<Scene> {
    let mut out = Vec::new();
    for p in prepared {
        for k in 0..p.scenes.len() {
            let r = p.scenes[k];
            let has = p.samples[r.start as usize..(r.start + r.len) as usize].iter().any(|s| s.split == split && s.fut_len > 0);
            if has {
                out.push(p.scene(k));
            }
        }
    }
    out
}

/// Where `mfrbp train` writes by default.
pub fn default_out(experiment: Experiment) -> PathBuf {
    PathBuf::from(format!("weights/{}", serde_json::to_value(experiment).unwrap().as_str().unwrap()))
}
