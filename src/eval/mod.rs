//! Evaluation: RMSE and NLL per horizon, as the reference evaluate.py, the coverage of the
//! predicted Gaussians and the multi-modal displacement metrics ([`uncertainty`]), the
//! paper's protocol for the ego-centric experiments, and bootstrap intervals; [`table`]
//! assembles Table 1 from them, [`calibration`] fits the σ calibration on validation.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

pub mod calibration;
#[cfg(not(target_arch = "wasm32"))]
pub mod reactions;
#[cfg(not(target_arch = "wasm32"))]
pub mod table;
pub mod uncertainty;

use crate::error::Result;
use crate::ngsim::{Agent, Scene, Split};
use crate::policy::nn::calibration::predicted_speed;
use crate::policy::{Policy, Prediction};
use crate::rng::Rng;
use crate::scheduler::{is_peripheral, AgentPrediction, Configuration, EgoRole, Policies};
use crate::units::{FUT_LEN, M_PER_FT};
use uncertainty::{regions, MISS_M, REGIONS};

/// 0-based future steps of 1, 2, 3, 4 and 5 s.
pub const HORIZON_STEPS: [usize; 5] = [4, 9, 14, 19, 24];

/// Accumulated errors per future step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Errors {
    /// Sum of squared 2-D Euclidean errors (feet^2).
    pub sq: Vec<f64>,
    /// Sum of the Gaussian negative log-likelihood (nats, positions in metres).
    pub nll: Vec<f64>,
    /// Samples per step.
    pub count: Vec<u64>,
    /// Per step, how many truths lay in each of [`uncertainty::regions`].
    pub within: Vec<[u64; REGIONS]>,
    /// Per step, each sample's offset in σ units with ρ, the probability of its most likely
    /// mode and the prediction's mean speed (m/s): (dx/σx, dy/σy, ρ, p, v), what a
    /// calibration is fitted to.
    #[serde(skip)]
    pub standardized: Vec<Vec<[f32; 5]>>,
    /// Sum of the NLL of the mixture of the modes (nats, metres).
    pub nll_mixture: Vec<f64>,
    /// Sums (metres) of ADE, FDE, minADE and minFDE up to / at each step.
    pub displacement: Vec<[f64; 4]>,
    /// Samples whose minFDE at the step is above [`MISS_M`].
    pub misses: Vec<u64>,
    /// The same squared errors and counts per vehicle id, for `bootstrap_ratio`. Vehicles of
    /// different recordings that share an id fall into one cluster, which only widens the
    /// intervals (Table 1 is evaluated on one recording).
    #[serde(skip)]
    pub by_vehicle: BTreeMap<u32, VehicleErrors>,
    /// Sum (metres) and count of the 5 s mean's displacement from the level below (columns
    /// of level k >= 1).
    pub shift_m: f64,
    /// Number of those displacements.
    pub shifts: u64,
}

/// One vehicle's sums of squared errors (feet^2) and counts per future step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VehicleErrors {
    /// Sum of squared errors per step, feet^2.
    pub sq: [f64; FUT_LEN],
    /// Samples per step.
    pub count: [u64; FUT_LEN],
    /// Per step, how many truths lay in each region.
    pub within: [[u64; REGIONS]; FUT_LEN],
}

impl Default for Errors {
    fn default() -> Self {
        Errors {
            sq: vec![0.0; FUT_LEN],
            nll: vec![0.0; FUT_LEN],
            count: vec![0; FUT_LEN],
            within: vec![[0; REGIONS]; FUT_LEN],
            standardized: vec![Vec::new(); FUT_LEN],
            nll_mixture: vec![0.0; FUT_LEN],
            displacement: vec![[0.0; 4]; FUT_LEN],
            misses: vec![0; FUT_LEN],
            by_vehicle: BTreeMap::new(),
            shift_m: 0.0,
            shifts: 0,
        }
    }
}

impl Errors {
    /// Adds the error of `pred` against `agent`'s ground-truth future (where it reaches).
    pub fn add(&mut self, agent: &Agent, pred: &Prediction) {
        let vehicle = self.by_vehicle.entry(agent.id).or_default();
        let regions = regions();
        let displacements = uncertainty::displacements(pred, &agent.fut);
        let (p_best, speed) = (uncertainty::best_mode_probability(pred), predicted_speed(pred));
        for (k, ((truth, g), d)) in agent.fut.iter().zip(&pred.steps).zip(displacements).enumerate() {
            let (dx, dy) = ((truth[0] - g.mean[0]) as f64, (truth[1] - g.mean[1]) as f64);
            self.sq[k] += dx * dx + dy * dy;
            self.count[k] += 1;
            vehicle.sq[k] += dx * dx + dy * dy;
            vehicle.count[k] += 1;
            // NLL in metres, so that it does not depend on the unit of the data.
            let z = uncertainty::standardized(g, *truth);
            let (d2, power) = (uncertainty::scaled_mahalanobis_sq(z, [1.0, 1.0]), pred.radial_power_at(k));
            self.nll[k] += uncertainty::radial_nll(d2, power) + uncertainty::log_norm_m(g);
            self.nll_mixture[k] += uncertainty::mixture_nll_m(pred, k, *truth);
            self.standardized[k].push([z[0], z[1], z[2], p_best, speed]);
            let d2 = uncertainty::radial_d2(d2, power);
            for (j, region) in regions.iter().enumerate() {
                let inside = u64::from(d2 <= region.d2);
                self.within[k][j] += inside;
                vehicle.within[k][j] += inside;
            }
            self.displacement[k].iter_mut().zip(d).for_each(|(s, x)| *s += x);
            self.misses[k] += u64::from(d[3] > MISS_M);
        }
    }

    /// Adds how far `pred`'s 5 s mean lies from `below`'s (the same agent one level down).
    pub fn add_shift(&mut self, pred: &Prediction, below: &Prediction) {
        if let (Some(a), Some(b)) = (pred.steps.last(), below.steps.last()) {
            self.shift_m += f64::from((a.mean[0] - b.mean[0]).hypot(a.mean[1] - b.mean[1]) * M_PER_FT);
            self.shifts += 1;
        }
    }

    /// Mean displacement (metres) of the 5 s mean from the level below; None where not measured.
    pub fn mean_shift_m(&self) -> Option<f64> {
        (self.shifts > 0).then(|| self.shift_m / self.shifts as f64)
    }

    /// Adds another set of errors to these.
    pub fn merge(&mut self, o: &Errors) {
        self.shift_m += o.shift_m;
        self.shifts += o.shifts;
        for k in 0..FUT_LEN {
            self.sq[k] += o.sq[k];
            self.nll[k] += o.nll[k];
            self.count[k] += o.count[k];
            (0..REGIONS).for_each(|j| self.within[k][j] += o.within[k][j]);
            self.standardized[k].extend_from_slice(&o.standardized[k]);
            self.nll_mixture[k] += o.nll_mixture[k];
            (0..4).for_each(|j| self.displacement[k][j] += o.displacement[k][j]);
            self.misses[k] += o.misses[k];
        }
        for (id, v) in &o.by_vehicle {
            let mine = self.by_vehicle.entry(*id).or_default();
            for k in 0..FUT_LEN {
                mine.sq[k] += v.sq[k];
                mine.count[k] += v.count[k];
                (0..REGIONS).for_each(|j| mine.within[k][j] += v.within[k][j]);
            }
        }
    }

    /// RMSE (metres) at future step k: sqrt(sum of squared errors / count) * 0.3048.
    pub fn rmse_m(&self, k: usize) -> f64 {
        (self.sq[k] / self.count[k].max(1) as f64).sqrt() * M_PER_FT as f64
    }

    /// Mean NLL (nats, metres) at future step k.
    pub fn mean_nll(&self, k: usize) -> f64 {
        self.nll[k] / self.count[k].max(1) as f64
    }

    /// Mean NLL of the mixture of the modes at step k.
    pub fn mean_nll_mixture(&self, k: usize) -> f64 {
        self.nll_mixture[k] / self.count[k].max(1) as f64
    }

    /// The fraction of truths at step k inside region j of [`uncertainty::regions`].
    pub fn coverage(&self, k: usize, region: usize) -> f64 {
        self.within[k][region] as f64 / self.count[k].max(1) as f64
    }

    /// Mean (metres) at step k of ADE, FDE, minADE, minFDE (index 0..4).
    pub fn mean_displacement(&self, k: usize, which: usize) -> f64 {
        self.displacement[k][which] / self.count[k].max(1) as f64
    }

    /// The fraction of samples at step k whose minFDE is above [`MISS_M`].
    pub fn miss_rate(&self, k: usize) -> f64 {
        self.misses[k] as f64 / self.count[k].max(1) as f64
    }
}

/// The coverage of region `region` at step k with a 95% interval from a bootstrap over
/// vehicles (as [`bootstrap_ratio`]); None without samples there.
pub fn bootstrap_coverage(e: &Errors, k: usize, region: usize, resamples: usize, rng: &mut Rng) -> Option<Interval> {
    let cells: Vec<[f64; 2]> = e.by_vehicle.values().filter(|v| v.count[k] > 0).map(|v| [v.within[k][region] as f64, v.count[k] as f64]).collect();
    bootstrap_sums(&cells, resamples, rng, |s| s[0] / s[1])
}

/// RMSE (metres) at step k with a 95% interval from a bootstrap over vehicles.
pub fn bootstrap_rmse(e: &Errors, k: usize, resamples: usize, rng: &mut Rng) -> Option<Interval> {
    let cells: Vec<[f64; 2]> = e.by_vehicle.values().filter(|v| v.count[k] > 0).map(|v| [v.sq[k], v.count[k] as f64]).collect();
    bootstrap_sums(&cells, resamples, rng, |s| (s[0] / s[1]).sqrt() * M_PER_FT as f64)
}

/// `figure` of the summed cells (one per vehicle) with the 2.5 and 97.5 % quantiles of
/// `resamples` draws of as many cells, with replacement.
fn bootstrap_sums(cells: &[[f64; 2]], resamples: usize, rng: &mut Rng, figure: impl Fn([f64; 2]) -> f64) -> Option<Interval> {
    if cells.is_empty() {
        return None;
    }
    let sum = |it: &mut dyn Iterator<Item = [f64; 2]>| it.fold([0.0; 2], |s, c| [s[0] + c[0], s[1] + c[1]]);
    let value = figure(sum(&mut cells.iter().copied()));
    let mut draws: Vec<f64> = (0..resamples).map(|_| figure(sum(&mut (0..cells.len()).map(|_| cells[rng.below(cells.len())])))).collect();
    draws.sort_by(f64::total_cmp);
    let at = |q: f64| draws.get(((draws.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(value);
    Some(Interval { value, low: at(0.025), high: at(0.975), clusters: cells.len() })
}

/// The agents of `scene` that are evaluated on `split`: that split, with a known future.
pub fn targets(scene: &Scene, split: Option<Split>) -> Vec<usize> {
    (0..scene.len())
        .filter(|&i| {
            let a = &scene.agents[i];
            !a.fut.is_empty() && (split.is_none() || a.split == split)
        })
        .collect()
}

/// One policy alone on every target (CV, CSP): one batched call per scene.
pub fn eval_policy(scenes: &[Scene], split: Option<Split>, policy: &dyn Policy, progress: &dyn Fn()) -> Result<Errors> {
    let mut e = Errors::default();
    for s in scenes {
        let t = targets(s, split);
        if !t.is_empty() {
            let none = vec![None; s.len()];
            for (&i, p) in t.iter().zip(policy.predict(s, &t, &none)?) {
                e.add(&s.agents[i], &p);
            }
        }
        progress();
    }
    Ok(e)
}

/// Adds an agent's predictions at levels 1..=its level to `levels` (index level - 1), each
/// with its shift from the level below.
fn add_levels(levels: &mut [Errors], agent: &Agent, p: &AgentPrediction) {
    for (k, e) in levels.iter_mut().enumerate().take(p.level) {
        e.add(agent, &p.predictions[k + 1]);
        e.add_shift(&p.predictions[k + 1], &p.predictions[k]);
    }
}

/// L-k RBP on whole scenes, k = 1..=max_level at once (level k's predictions are those of
/// L-k RBP: Algorithm 1 computes level by level): the errors of each level.
pub fn eval_rbp(scenes: &[Scene], split: Option<Split>, policies: Policies, max_level: usize, progress: &dyn Fn()) -> Result<Vec<Errors>> {
    let mut levels = vec![Errors::default(); max_level];
    for s in scenes {
        let t = targets(s, split);
        if !t.is_empty() {
            let out = Configuration::Rbp { max_level }.predict(s, policies)?;
            for &i in &t {
                add_levels(&mut levels, &s.agents[i], &out.agents[i]);
            }
        }
        progress();
    }
    Ok(levels)
}

/// What one pass of the ego-centric protocol covered.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Pass {
    /// Per level 1..=max level.
    pub errors: Vec<Errors>,
    /// Egos drawn.
    pub egos: usize,
    /// Targets no ego can give a level-1 prediction (planning: a vehicle alone in range).
    pub uncoverable: usize,
}

/// The paper's protocol for L1-MFRBP (and its planning-aware version): per scene, sample
/// egos until every target has a level-1 prediction; each target's first level-1
/// prediction counts. An ego is drawn among the agents that would give a still uncovered
/// target (drawn at random) a level-1 prediction: within range of it, with the target not
/// at the periphery (planning: not the ego itself, and an ego with a known future as its plan).
/// Levels 1..=max_level are evaluated at once, on the same egos: the draws do not depend on it.
#[allow(clippy::too_many_arguments)]
pub fn eval_ego_pass(
    scenes: &[Scene],
    split: Option<Split>,
    policies: Policies,
    range_ft: f32,
    planning: bool,
    max_level: usize,
    rng: &mut Rng,
    progress: &dyn Fn(),
) -> Result<Pass> {
    let mut pass = Pass { errors: vec![Errors::default(); max_level], ..Default::default() };
    for s in scenes {
        let mut open = targets(s, split);
        while !open.is_empty() {
            let u = open[rng.below(open.len())];
            let pu = s.agents[u].position();
            let egos: Vec<usize> = (0..s.len())
                .filter(|&e| {
                    let a = &s.agents[e];
                    let pe = a.position();
                    // Not peripheral implies within range: the grid's far corner is inside it.
                    !is_peripheral(pu, pe, range_ft) && (!planning || (e != u && !a.fut.is_empty()))
                })
                .collect();
            if egos.is_empty() {
                pass.uncoverable += 1;
                open.retain(|&i| i != u);
                continue;
            }
            let ego = &s.agents[egos[rng.below(egos.len())]];
            let cfg = if planning {
                Configuration::Planning { ego: ego.id, range_ft, max_level, plan: ego.fut.clone() }
            } else {
                Configuration::Mfrbp { ego: ego.id, range_ft, max_level }
            };
            let out = cfg.predict(s, policies)?;
            pass.egos += 1;
            for ((a, p), role) in out.scene.agents.iter().zip(&out.agents).zip(&out.roles) {
                // The full-fidelity agents: the periphery is no sample of the experiment.
                if *role == EgoRole::Full {
                    if let Some(k) = open.iter().position(|&i| s.agents[i].id == a.id) {
                        add_levels(&mut pass.errors, a, p);
                        open.swap_remove(k);
                    }
                }
            }
        }
        progress();
    }
    Ok(pass)
}

/// RMSE(a) / RMSE(b) at future step k, with a 95% interval from a paired bootstrap over
/// vehicles: `resamples` draws of as many vehicles as there are, with replacement, each
/// bringing its samples of both columns. Vehicles are the clusters because one vehicle's
/// samples in consecutive scenes are far from independent. None when b has no error there.
pub fn bootstrap_ratio(a: &Errors, b: &Errors, k: usize, resamples: usize, rng: &mut Rng) -> Option<Interval> {
    let empty = VehicleErrors::default();
    let ids: BTreeSet<u32> = a.by_vehicle.keys().chain(b.by_vehicle.keys()).copied().collect();
    // Per vehicle: (sq a, n a, sq b, n b) at k.
    let cells: Vec<[f64; 4]> = ids
        .iter()
        .map(|id| {
            let (va, vb) = (a.by_vehicle.get(id).unwrap_or(&empty), b.by_vehicle.get(id).unwrap_or(&empty));
            [va.sq[k], va.count[k] as f64, vb.sq[k], vb.count[k] as f64]
        })
        .filter(|c| c[1] + c[3] > 0.0)
        .collect();
    let ratio = |sum: [f64; 4]| (sum[1] > 0.0 && sum[2] > 0.0).then(|| ((sum[0] / sum[1]) / (sum[2] / sum[3])).sqrt());
    let total = cells.iter().fold([0.0; 4], |s, c| std::array::from_fn(|j| s[j] + c[j]));
    let ratio_all = ratio(total)?;
    let mut draws: Vec<f64> = (0..resamples)
        .filter_map(|_| {
            let mut sum = [0.0; 4];
            for _ in 0..cells.len() {
                let c = &cells[rng.below(cells.len())];
                sum.iter_mut().zip(c).for_each(|(s, x)| *s += x);
            }
            ratio(sum)
        })
        .collect();
    draws.sort_by(f64::total_cmp);
    let at = |q: f64| draws.get(((draws.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(ratio_all);
    Some(Interval { value: ratio_all, low: at(0.025), high: at(0.975), clusters: cells.len() })
}

/// A figure with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The figure.
    pub value: f64,
    /// Lower end of the interval (2.5 %).
    pub low: f64,
    /// Upper end of the interval (97.5 %).
    pub high: f64,
    /// The vehicles resampled.
    pub clusters: usize,
}

/// Mean and standard deviation over passes of a per-pass figure.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::Models;
    use crate::policy::nn::{Experiment, WeightSet};
    use crate::policy::Cv;

    fn scenes() -> Vec<Scene> {
        let bytes = crate::synth::csv_bytes(&crate::synth::SynthConfig { lanes: 3, rows: 6_000, ..Default::default() });
        let (recs, _) = crate::ngsim::read_recordings(&bytes[..], "synth.csv", &Default::default()).unwrap();
        let p = crate::ngsim::prepare(recs.into_iter().next().unwrap());
        (0..p.scenes.len()).step_by(40).map(|k| p.scene(k)).filter(|s| !targets(s, None).is_empty()).collect()
    }

    #[test]
    fn a_higher_max_level_leaves_the_lower_levels_as_they_were() {
        let scenes = scenes();
        let m = Models::of(&WeightSet::embedded(Experiment::Mfrbp).unwrap()).unwrap();
        let cv = Cv::default();
        let p = Policies { cv: &cv, csp: &m.csp, fccsp: &m.fccsp, periphery: None };
        let one = eval_rbp(&scenes, None, p, 1, &|| {}).unwrap();
        let three = eval_rbp(&scenes, None, p, 3, &|| {}).unwrap();
        assert_eq!(three.len(), 3);
        assert_eq!((one[0].sq.clone(), one[0].shift_m), (three[0].sq.clone(), three[0].shift_m));
        assert!(three[1].shifts > 0 && three[1].mean_shift_m().unwrap() < three[0].mean_shift_m().unwrap(), "level 2 moves less than level 1");
        let range = 200.0;
        let (a, b) = (
            eval_ego_pass(&scenes, None, p, range, false, 1, &mut Rng::new(3), &|| {}).unwrap(),
            eval_ego_pass(&scenes, None, p, range, false, 2, &mut Rng::new(3), &|| {}).unwrap(),
        );
        assert_eq!((a.egos, a.errors[0].sq.clone()), (b.egos, b.errors[0].sq.clone()), "the same egos, the same level-1 errors");
        assert!(b.errors[1].count[0] > 0);
    }
}
