//! Training batches: each scene as the experiment sees it (who is level 1, the others'
//! fixed level-0 predictions), batches of about `batch_size` loss targets, their ground
//! truth, and the level-0 futures FC-CSP is conditioned on.

use candle_core::{Device, Tensor};

use super::augment::mirror;
use super::{Experiment, Phase, Trainer};
use crate::error::{Error, Result};
use crate::ngsim::{Prepared, Scene, Split};
use crate::policy::nn::batch::{Inputs, NeighbourFrame};
use crate::policy::nn::decode;
use crate::policy::{cv, Plan, Policy};
use crate::rng::Rng;
use crate::scheduler::{ego_roles, within_range, EgoRole};
use crate::units::FUT_LEN;

use super::loss;
use super::shard::{map_in_order, BatchCount, Shard};

/// Per agent of a scene: its fixed level-0 prediction (absolute means), if it has one.
pub(super) type Fixed = Vec<Option<Vec<[f32; 2]>>>;

/// One scene of a batch as the experiment sees it.
pub(super) struct PartData {
    pub scene: Scene,
    /// Agents predicted by CSP then FC-CSP.
    pub level1: Vec<usize>,
    /// Level-0 predictions (absolute means) of the other agents: CV or the ego's plan.
    pub fixed: Fixed,
    /// Per level-1 agent: does it count in the loss (its split, a known future)?
    pub counts: Vec<bool>,
}

impl Trainer {
    pub(super) fn part(&self, scene: &Scene, split: Split, rng: &mut Rng) -> Result<Option<PartData>> {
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
                let roles = |planning: bool| -> Result<(Vec<usize>, Fixed)> {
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
        // Targets in road order: a shard then takes a stretch of road, whose neighbours are
        // mostly its own targets (in id order two shards of a dense scene encode 65 % more
        // rows than one).
        let mut level1 = level1;
        level1.sort_by(|&a, &b| scene.agents[a].position()[1].total_cmp(&scene.agents[b].position()[1]).then(a.cmp(&b)));
        let c: Vec<bool> = level1.iter().map(|&i| counts(&scene, i)).collect();
        if !c.iter().any(|&x| x) {
            return Ok(None);
        }
        Ok(Some(PartData { scene, level1, fixed, counts: c }))
    }

    /// Batches of scenes holding about `batch_size` loss targets, in `order`. Each scene
    /// draws from a generator of its own, seeded in order from `rng`, so the scenes are
    /// prepared in parallel and the batches are the same on any number of threads.
    pub(super) fn batches(&self, scenes: &[Scene], order: &[usize], split: Split, rng: &mut Rng) -> Result<Vec<Vec<PartData>>> {
        let seeded: Vec<(usize, u64)> = order.iter().map(|&k| (k, rng.next_u64())).collect();
        let parts = map_in_order(&self.pool, &seeded, |&(k, seed)| self.part(&scenes[k], split, &mut Rng::new(seed)))?;
        let mut out = Vec::new();
        let mut cur: Vec<PartData> = Vec::new();
        let mut count = 0;
        for p in parts.into_iter().flatten() {
            count += p.counts.iter().filter(|&&c| c).count();
            cur.push(p);
            if count >= self.cfg.batch_size {
                out.push(std::mem::take(&mut cur));
                count = 0;
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
        Ok(out)
    }
}

/// The loss targets of a shard: ground truth relative to each target's position, masks and
/// maneuver labels, in the order of `Inputs::target_agents`.
pub(super) struct Truth {
    fut: Tensor,
    /// (B, 25): 1 where the ground truth exists and the target counts.
    mask: Tensor,
    lat: Tensor,
    lon: Tensor,
    /// (B,): 1 where the target counts (its split, a known future).
    weight: Tensor,
    /// (B, 5): each target's true maneuver, one-hot.
    pub onehot: Tensor,
    /// The whole batch's counts the loss sums are divided by.
    count: BatchCount,
}

impl Truth {
    /// The truth of `shard`'s targets (`inp` built from `shard.parts(parts)`).
    pub fn new(parts: &[PartData], shard: &Shard, inp: &Inputs, count: BatchCount, dev: &Device) -> Result<Self> {
        let b = inp.n_targets();
        let (mut fut, mut mask, mut lat, mut lon, mut weight, mut modes) =
            (vec![0f32; b * FUT_LEN * 2], vec![0f32; b * FUT_LEN], vec![0u32; b], vec![0u32; b], vec![0f32; b], vec![0usize; b]);
        for (t, &(piece, a)) in inp.target_agents.iter().enumerate() {
            let part = &parts[shard.0[piece].0];
            let agent = &part.scene.agents[a];
            let o = agent.position();
            let k = part.level1.iter().position(|&x| x == a).ok_or_else(|| Error::invalid(format!("target {} is not level 1", agent.id)))?;
            let m = agent.maneuver.unwrap_or_default();
            (lat[t], lon[t], modes[t]) = (m.lat as u32, m.lon as u32, decode::mode_index(m));
            if part.counts[k] {
                weight[t] = 1.0;
                for (s, q) in agent.fut.iter().take(FUT_LEN).enumerate() {
                    fut[(t * FUT_LEN + s) * 2] = q[0] - o[0];
                    fut[(t * FUT_LEN + s) * 2 + 1] = q[1] - o[1];
                    mask[t * FUT_LEN + s] = 1.0;
                }
            }
        }
        let weight = Tensor::from_vec(weight, b, dev)?;
        let mask = Tensor::from_vec(mask, (b, FUT_LEN), dev)?.broadcast_mul(&weight.unsqueeze(1)?)?;
        Ok(Truth {
            fut: Tensor::from_vec(fut, (b, FUT_LEN, 2), dev)?,
            mask,
            lat: Tensor::from_vec(lat, b, dev)?,
            lon: Tensor::from_vec(lon, b, dev)?,
            weight,
            onehot: decode::onehot(&modes, dev)?,
            count,
        })
    }

    /// One head's loss over the shard, as its share of the batch's mean: masked MSE, or
    /// masked NLL plus the maneuver cross-entropies.
    pub fn loss(&self, phase: Phase, traj: &Tensor, lat_logits: &Tensor, lon_logits: &Tensor) -> Result<Tensor> {
        let steps = self.count.steps;
        Ok(match phase {
            Phase::Mse => (loss::squared_error_sum(traj, &self.fut, &self.mask)? / steps)?,
            Phase::Nll => {
                let ce = (loss::cross_entropy_sum(lat_logits, &self.lat, &self.weight)? + loss::cross_entropy_sum(lon_logits, &self.lon, &self.weight)?)?;
                ((loss::nll_sum(traj, &self.fut, &self.mask)? / steps)? + (ce / self.count.targets.max(1) as f64)?)?
            }
        })
    }
}

/// Every encoded row's level-0 future relative to its row's origin, (M, 25, 2), for the
/// shard `inp` was built from: CSP's most likely mode for the level-1 agents (`table`,
/// (targets of the batch, 25, 2), relative to each target's position, in the order of
/// `target_of`), else the fixed one (CV or the ego's plan). In the `Target` frame a
/// neighbour row's origin is its target's position, so CSP's future is shifted there.
pub(super) fn level0_futures(parts: &[PartData], shard: &Shard, inp: &Inputs, table: Tensor, target_of: &[Vec<Option<usize>>]) -> Result<Tensor> {
    let (dev, b) = (table.device().clone(), table.dim(0)?);
    let mut fixed = Vec::new();
    let mut index = Vec::with_capacity(inp.rows.len());
    let mut shift = Vec::with_capacity(inp.rows.len() * 2);
    for (&(piece, a), o) in inp.rows.iter().zip(&inp.origins) {
        let p = shard.0[piece].0;
        let agent = &parts[p].scene.agents[a];
        match target_of[p][a] {
            Some(t) => {
                index.push(t as u32);
                let q = agent.position();
                shift.extend([q[0] - o[0], q[1] - o[1]]);
            }
            None => {
                let f = parts[p].fixed[a].as_ref().ok_or_else(|| Error::invalid(format!("agent {} has no level-0 prediction", agent.id)))?;
                index.push((b + fixed.len() / (FUT_LEN * 2)) as u32);
                fixed.extend(f.iter().flat_map(|q| [q[0] - o[0], q[1] - o[1]]));
                shift.extend([0.0, 0.0]);
            }
        }
    }
    let table = if fixed.is_empty() {
        table
    } else {
        let rows = fixed.len() / (FUT_LEN * 2);
        Tensor::cat(&[table, Tensor::from_vec(fixed, (rows, FUT_LEN, 2), &dev)?], 0)?
    };
    let n_rows = index.len();
    let futures = table.index_select(&Tensor::from_vec(index, n_rows, &dev)?, 0)?;
    Ok(match inp.frame {
        // Every row's origin is its own agent's position: nothing to shift.
        NeighbourFrame::Own => futures,
        NeighbourFrame::Target => futures.broadcast_add(&Tensor::from_vec(shift, (n_rows, 1, 2), &dev)?)?,
    })
}

/// Scenes of `recordings` in which at least one agent of `split` has a future.
pub fn scenes_for(prepared: &[&Prepared], split: Split) -> Vec<Scene> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ngsim::{prepare, read_recordings, ReadOptions};
    use crate::policy::nn::batch::Part;
    use crate::policy::Prediction;
    use crate::synth::{csv_bytes, SynthConfig};
    use crate::train::TrainConfig;

    /// FC-CSP trains on the level-0 futures it is given at inference, in either input
    /// convention: the training table equals `Inputs::with_predictions` of CSP's predictions.
    #[test]
    fn level0_futures_are_those_inference_conditions_fccsp_on_in_either_frame() {
        let synth = SynthConfig { lanes: 3, road_ft: 500.0, rows: 20_000, ..Default::default() };
        let (mut recs, _) = read_recordings(&csv_bytes(&synth)[..], "synth.csv", &ReadOptions::default()).unwrap();
        let p = prepare(recs.remove(0));
        let scene = (0..p.scenes.len()).map(|k| p.scene(k)).max_by_key(|s| s.len()).unwrap();
        let n = scene.len();
        assert!(n >= 8, "a scene with neighbours: {n} agents");
        let dev = Device::Cpu;
        for frame in [NeighbourFrame::Own, NeighbourFrame::Target] {
            let mut cfg = TrainConfig { experiment: Experiment::Rbp, ..Default::default() };
            cfg.model.neighbour_frame = frame;
            let t = Trainer::new(cfg).unwrap();
            let level1: Vec<usize> = (0..n).collect();
            let parts = [PartData { scene: scene.clone(), level1: level1.clone(), fixed: vec![None; n], counts: vec![true; n] }];
            let ps = [Part { scene: &scene, targets: &level1 }];
            let inp = Inputs::in_frame(&ps, frame, &dev).unwrap();
            let ctx = t.csp.context(&inp).unwrap();
            let (lat, lon) = t.csp.maneuver_logits(&ctx).unwrap();
            let best = decode::onehot(&decode::most_likely(&lat, &lon).unwrap(), &dev).unwrap();
            let csp_best = t.csp.decode(&inp, &ctx, Some(&best)).unwrap().traj.get(0).unwrap().narrow(2, 0, 2).unwrap().contiguous().unwrap();
            let shard = Shard(vec![(0, 0..n)]);
            let trained = level0_futures(&parts, &shard, &inp, csp_best, &super::super::shard::target_index(&parts)).unwrap();

            let preds = t.csp.predict(&scene, &level1, &[]).unwrap();
            let others: Vec<Option<&Prediction>> = preds.iter().map(Some).collect();
            let inferred = Inputs::in_frame(&ps, frame, &dev).unwrap().with_predictions(&ps, &[&others]).unwrap().fut.unwrap();
            assert_eq!(trained.dims(), inferred.dims());
            // Rows in no target's grid (in the `Target` frame, the targets' own) are unused.
            let mut used: Vec<u32> = inp.grid.to_vec1::<u32>().unwrap().into_iter().filter(|&r| (r as usize) < inp.rows.len()).collect();
            used.sort_unstable();
            used.dedup();
            assert!(used.len() > n / 2, "{frame:?}: {} neighbour rows", used.len());
            let used = Tensor::from_vec(used.clone(), used.len(), &dev).unwrap();
            let (trained, inferred) = (trained.index_select(&used, 0).unwrap(), inferred.index_select(&used, 0).unwrap());
            let diff = (trained - inferred).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(diff < 1e-3, "{frame:?}: training's level-0 futures differ from inference's by {diff} ft");
        }
    }
}
