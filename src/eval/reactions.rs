//! The reaction benchmark: do the others answer the ego's plan as drivers would? On a split's
//! scenes, every ego with a recorded 5 s future is given scripted plans (brake at 3 and
//! 6 m/s^2, a lane change left and right where the target lane holds a vehicle behind it,
//! speeding up toward a leader) and each column's predictions are measured against the same
//! column under the recorded plan: predicted collisions (mean footprints overlapping), the
//! answering vehicle's 5 s displacement, its deceleration against what the gap requires, and
//! how far back along the queue the answer travels (levels 1, 2, 3).
//!
//! Columns: planning-aware L-k MFRBP as learned (FC-CSP alone) and with the reactive step
//! ([`crate::policy::Reactive`]), CSP (level 0: no answer), CV, and the physical reference: the
//! Intelligent Driver Model driving the followers (each answering the one ahead, at once).

use std::collections::BTreeMap;

use serde::Serialize;

use super::Interval;
use crate::error::Result;
use crate::ngsim::{Agent, Scene, Split};
use crate::policy::maneuver::{PlanSpec, Road, Side, LANE_CHANGE_S};
use crate::policy::reactive::{footprint_ft, footprints_overlap, idm_reference, overlaps, LeadersAnswer, LeadersLevel, MultiAnticipation};
use crate::policy::{cv, Policy, Prediction, ReactionConfig, ReactiveLevels};
use crate::rng::Rng;
use crate::scheduler::{within_range, Configuration, Policies};
use crate::units::{DT_S, FUT_LEN, M_PER_FT};

/// Gap bins (m, bumper to bumper, now) of the answering vehicle; "beside" is a gap below 0.
pub const GAP_BINS_M: [(&str, f32, f32); 4] = [("beside", f32::NEG_INFINITY, 0.0), ("0-27 m", 0.0, 27.0), ("27-60 m", 27.0, 60.0), ("60-100 m", 60.0, 100.0)];

/// The scripted plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Intervention {
    /// Brake at 3 m/s^2.
    Brake3,
    /// Brake at 6 m/s^2.
    Brake6,
    /// Change to the lane on the left.
    LaneChangeLeft,
    /// Change to the lane on the right.
    LaneChangeRight,
    /// Speed up at 2 m/s^2 toward a leader.
    SpeedUp,
}

impl Intervention {
    /// Every intervention, in table order.
    pub const ALL: [Intervention; 5] =
        [Intervention::Brake3, Intervention::Brake6, Intervention::LaneChangeLeft, Intervention::LaneChangeRight, Intervention::SpeedUp];

    /// Its row's name in the tables: every case (`None`), or a lane change's cases split by
    /// whether its plan runs into a vehicle that is not one answering behind it.
    pub fn row(self, into_vehicle: Option<bool>) -> String {
        match into_vehicle {
            None => self.name().to_string(),
            Some(false) => format!("{}, clear of others", self.name()),
            Some(true) => format!("{}, into a vehicle", self.name()),
        }
    }

    /// Whether a lane change can run into a vehicle ahead (braking and speeding up stay in lane).
    fn changes_lane(self) -> bool {
        matches!(self, Intervention::LaneChangeLeft | Intervention::LaneChangeRight)
    }

    /// Its name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Intervention::Brake3 => "brake 3 m/s^2",
            Intervention::Brake6 => "brake 6 m/s^2",
            Intervention::LaneChangeLeft => "lane change left",
            Intervention::LaneChangeRight => "lane change right",
            Intervention::SpeedUp => "speed up 2 m/s^2 toward a leader",
        }
    }

    fn spec(self) -> PlanSpec {
        match self {
            Intervention::Brake3 => PlanSpec::Brake { mps2: 3.0 },
            Intervention::Brake6 => PlanSpec::Brake { mps2: 6.0 },
            Intervention::LaneChangeLeft => PlanSpec::LaneChange { side: Side::Left, duration_s: LANE_CHANGE_S },
            Intervention::LaneChangeRight => PlanSpec::LaneChange { side: Side::Right, duration_s: LANE_CHANGE_S },
            Intervention::SpeedUp => PlanSpec::SpeedUp { mps2: 2.0 },
        }
    }

    /// Who must answer it: the nearest vehicle behind the ego in the lane it ends in (for
    /// speeding up: its leader, which does not answer a car behind; the collision rate then
    /// says how often the plan itself runs into it). `None` where the lane does not exist.
    fn lane(self, ego: &Agent) -> Option<u8> {
        match self {
            Intervention::LaneChangeLeft => ego.lane.checked_sub(1).filter(|&l| l >= 1),
            Intervention::LaneChangeRight => ego.lane.checked_add(1),
            _ => Some(ego.lane),
        }
    }
}

/// How the benchmark runs.
#[derive(Debug, Clone)]
pub struct ReactionOptions {
    /// Sensor range (feet) of planning-aware MFRBP.
    pub range_ft: f32,
    /// Levels 1..=max_level are measured.
    pub max_level: usize,
    /// Every `stride`-th scene of the split is used (consecutive scenes are 0.1 s apart).
    pub stride: usize,
    /// The reactive step's parameters.
    pub reaction: ReactionConfig,
    /// The IDM reference's parameters (its free-road term drives toward `desired_mps`).
    pub reference: ReactionConfig,
    /// The IDM reference's desired speed, m/s.
    pub desired_mps: f32,
    /// Bootstrap resamples for the collision rates' intervals.
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
}

impl Default for ReactionOptions {
    fn default() -> Self {
        ReactionOptions {
            range_ft: 100.0 / M_PER_FT,
            max_level: 3,
            stride: 2,
            reaction: ReactionConfig::default(),
            reference: ReactionConfig {
                own_time_gap: false,
                multi_anticipation: MultiAnticipation::Off,
                leaders_answer: LeadersAnswer::Off,
                leaders_level: LeadersLevel::Below,
                side_touch_m: 0.0,
                ..ReactionConfig::default()
            },
            desired_mps: 120.0 / 3.6,
            bootstrap: 1000,
            seed: 1,
        }
    }
}

/// One column's predicted paths of every agent of the sub-scene (25 points, feet).
type Paths = Vec<Vec<[f32; 2]>>;

/// What one column predicts for one case.
#[derive(Debug, Clone, Copy, Default)]
struct Outcome {
    collided: bool,
    recorded_collided: bool,
    scene_overlap: bool,
    recorded_scene_overlap: bool,
    /// 5 s displacement back from the recorded plan's (m), of the answering vehicle and the
    /// two behind it.
    response_m: [Option<f32>; 3],
    max_decel_mps2: f32,
    max_jerk_mps3: f32,
}

/// One intervention on one ego.
struct Case {
    ego: u32,
    intervention: Intervention,
    bin: usize,
    /// A lane change whose plan meets, on the CV paths, a vehicle other than those answering
    /// behind it (the target lane's vehicle it cuts in on, or one ahead): the plan itself
    /// collides, and the IDM reference, which drives only the vehicles behind, holds no answer
    /// of the vehicle cut in on.
    into_vehicle: bool,
    /// The constant deceleration (m/s^2) the answering vehicle needs to stay behind the plan.
    required_decel_mps2: f32,
    /// Per column.
    outcomes: Vec<Outcome>,
}

/// The figures of one column in one (intervention, gap bin) cell.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// The column (configuration and level) measured.
    pub column: String,
    /// Cases in the cell.
    pub cases: usize,
    /// Share of cases whose answering vehicle's predicted footprint meets the ego's plan.
    pub collision: Interval,
    /// The same under the recorded plan (a floor: NGSIM holds no collision).
    pub recorded_collision: f64,
    /// Share of cases with any two predicted agents overlapping (the ego, planned, left out: its
    /// plan's own overlaps are the collision rate's, or, speeding up, the plan's), pairs
    /// overlapping already now left out; and under the recorded plan.
    pub scene_overlap: f64,
    /// The same share under the recorded plan.
    pub recorded_scene_overlap: f64,
    /// The answering vehicle's 5 s displacement back from the recorded plan's (m): p10, median, p90.
    pub response_m: [f64; 3],
    /// Its strongest deceleration implied by the predicted path (m/s^2): median, and the share over 9.
    pub max_decel_median_mps2: f64,
    /// Share of cases whose strongest deceleration is over 9 m/s^2.
    pub decel_over_9: f64,
    /// Its largest jerk (m/s^3), 95th percentile.
    pub jerk_p95_mps3: f64,
    /// What the gap requires: the constant deceleration to stay behind the plan (median, m/s^2).
    pub required_decel_median_mps2: f64,
    /// Where the answering vehicle must brake (the IDM reference moves it over 0.5 m): the
    /// median response of the second and third vehicle behind, and their counts.
    pub second_response_m: Option<f64>,
    /// The median response (m) of the third vehicle behind.
    pub third_response_m: Option<f64>,
    /// Cases where the answering vehicle must brake (those two medians' count).
    pub propagation_cases: usize,
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize)]
pub struct ReactionReport {
    /// Egos the interventions were applied to.
    pub egos: usize,
    /// The columns measured, in order.
    pub columns: Vec<String>,
    /// Per row name ([`Intervention::row`]: a lane change's cases also split by whether its plan runs into a vehicle), per gap bin name: one cell per column.
    pub cells: BTreeMap<String, BTreeMap<String, Vec<Cell>>>,
}

/// The columns, in order; `lk` and `raw k` are planning-aware L-k MFRBP with and without the reactive step.
fn column_names(max_level: usize) -> Vec<String> {
    let mut c = vec!["CV".to_string(), "CSP (level 0)".to_string()];
    c.extend((1..=max_level).map(|k| format!("L{k} learned")));
    c.extend((1..=max_level).map(|k| format!("L{k} reactive")));
    c.push("IDM reference".to_string());
    c
}

/// The vehicles behind `from` (index) in `lane`, nearest first, with their gaps (m) to the vehicle ahead of each.
fn queue(scene: &Scene, from: usize, lane: u8) -> Vec<(usize, f32)> {
    let mut behind: Vec<usize> =
        (0..scene.len()).filter(|&j| j != from && scene.agents[j].lane == lane && scene.agents[j].position()[1] < scene.agents[from].position()[1]).collect();
    behind.sort_by(|&a, &b| scene.agents[b].position()[1].total_cmp(&scene.agents[a].position()[1]));
    let mut ahead = from;
    behind
        .into_iter()
        .map(|j| {
            let gap = (scene.agents[ahead].position()[1] - footprint_ft(&scene.agents[ahead]).0 - scene.agents[j].position()[1]) * M_PER_FT;
            ahead = j;
            (j, gap)
        })
        .collect()
}

/// The nearest vehicle ahead of `from` in its lane, with the gap (m).
fn leader(scene: &Scene, from: usize) -> Option<(usize, f32)> {
    let me = &scene.agents[from];
    (0..scene.len())
        .filter(|&j| j != from && scene.agents[j].lane == me.lane && scene.agents[j].position()[1] > me.position()[1])
        .min_by(|&a, &b| scene.agents[a].position()[1].total_cmp(&scene.agents[b].position()[1]))
        .map(|j| (j, (scene.agents[j].position()[1] - footprint_ft(&scene.agents[j]).0 - me.position()[1]) * M_PER_FT))
}

/// Whether agent `a`'s path meets `b`'s at any step.
fn meets(scene: &Scene, paths: &Paths, a: usize, b: usize) -> bool {
    let (sa, sb) = (footprint_ft(&scene.agents[a]), footprint_ft(&scene.agents[b]));
    paths[a].iter().zip(&paths[b]).any(|(p, q)| footprints_overlap(*p, sa, *q, sb))
}

/// Whether two predicted agents (the ego's plan is no prediction) meet.
fn predicted_overlap(scene: &Scene, paths: &Paths, ego_at: usize) -> bool {
    overlaps(scene, paths).iter().any(|&(a, b, _)| a != ego_at && b != ego_at)
}

/// The strongest deceleration (m/s^2) and jerk (m/s^3) of a path from `agent`'s position.
pub fn decel_and_jerk(agent: &Agent, path: &[[f32; 2]]) -> (f32, f32) {
    let ys: Vec<f32> = std::iter::once(agent.position()[1]).chain(path.iter().map(|p| p[1])).collect();
    let v: Vec<f32> = ys.windows(2).map(|w| (w[1] - w[0]) / DT_S * M_PER_FT).collect();
    let a: Vec<f32> = v.windows(2).map(|w| (w[1] - w[0]) / DT_S).collect();
    let decel = a.iter().fold(0.0f32, |m, &x| m.max(-x));
    let jerk = a.windows(2).fold(0.0f32, |m, w| m.max(((w[1] - w[0]) / DT_S).abs()));
    (decel, jerk)
}

/// The constant deceleration (m/s^2, from now, down to a stop) that keeps `agent` behind
/// `ahead` (its footprint `ahead_len` ft long) at every step; 30 where none up to 30 does.
pub fn required_decel(agent: &Agent, ahead: &[[f32; 2]], ahead_len: f32) -> f32 {
    let v0 = cv::speed_ft_s(agent) * M_PER_FT;
    let y0 = agent.position()[1] * M_PER_FT;
    let behind = |d: f32| {
        ahead.iter().enumerate().all(|(k, q)| {
            let t = (k + 1) as f32 * DT_S;
            let tt = if d > 0.0 { t.min(v0.max(0.0) / d) } else { t };
            y0 + v0 * tt - 0.5 * d * tt * tt <= (q[1] - ahead_len) * M_PER_FT
        })
    };
    if behind(0.0) {
        return 0.0;
    }
    if !behind(30.0) {
        return 30.0;
    }
    let (mut lo, mut hi) = (0.0f32, 30.0f32);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if behind(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The model columns' paths (all but the IDM reference) of every agent of `sub` under `plan`
/// (the ego at `ego_at`).
fn model_paths(sub: &Scene, ego_at: usize, plan: &[[f32; 2]], raw: &Policies, reactive: &Policies, opts: &ReactionOptions) -> Result<Vec<Paths>> {
    let cfg = Configuration::Planning { ego: sub.agents[ego_at].id, range_ft: opts.range_ft, max_level: opts.max_level, plan: plan.to_vec() };
    let (learned, answered) = (cfg.predict(sub, *raw)?, cfg.predict(sub, *reactive)?);
    let at_level =
        |p: &crate::scheduler::ScenePrediction, k: usize| -> Paths { p.agents.iter().map(|a| a.predictions[k.min(a.level)].means().collect()).collect() };
    let plan_path: Vec<[f32; 2]> = learned.agents[ego_at].prediction().means().collect();
    // CV: every other agent extrapolated.
    let mut cols: Vec<Paths> = vec![(0..sub.len()).map(|i| if i == ego_at { plan_path.clone() } else { cv::extrapolate(&sub.agents[i]).to_vec() }).collect()];
    cols.extend((0..=opts.max_level).map(|k| at_level(&learned, k)));
    cols.extend((1..=opts.max_level).map(|k| at_level(&answered, k)));
    Ok(cols)
}

/// The IDM reference's paths: `cv` (the CV column, the plan included) with the vehicles of
/// `chain` (front to back) each driven by IDM answering the paths as they are then.
fn idm_paths(sub: &Scene, cv: &Paths, chain: &[usize], opts: &ReactionOptions) -> Paths {
    let mut idm = cv.clone();
    for &j in chain {
        let preds: Vec<Prediction> = idm
            .iter()
            .map(|p| Prediction::of_steps(p.iter().map(|&mean| crate::policy::Gaussian { mean, sigma_x: 1.0, sigma_y: 1.0, rho: 0.0 }).collect()))
            .collect();
        let others: Vec<Option<&Prediction>> = preds.iter().enumerate().map(|(i, p)| (i != j).then_some(p)).collect();
        idm[j] = idm_reference(&opts.reference, sub, j, &others, opts.desired_mps);
    }
    idm
}

/// Runs the benchmark on `scenes` (egos from `split`) with the learned policies `policies`
/// (the reactive step wraps their FC-CSP; the reactive columns' periphery is `held`, the
/// library's CV that holds its lane).
pub fn evaluate(
    scenes: &[Scene],
    split: Option<Split>,
    policies: Policies,
    held: &dyn Policy,
    opts: &ReactionOptions,
    progress: &dyn Fn(),
) -> Result<ReactionReport> {
    let levels = ReactiveLevels::new(held, policies.fccsp, opts.reaction, None)?;
    let reactive = Policies::levels(held, policies.csp, policies.fccsp, Some(&levels));
    let columns = column_names(opts.max_level);
    let mut cases: Vec<Case> = Vec::new();
    let mut egos = 0;
    for scene in scenes.iter().step_by(opts.stride.max(1)) {
        for ego in scene.agents.iter().filter(|a| a.fut.len() == FUT_LEN && (split.is_none() || a.split == split)) {
            let (sub, ego_at) = within_range(scene, ego.id, opts.range_ft)?;
            let lanes = sub.agents.iter().map(|a| a.lane);
            let road = Road::of_lane_ids(lanes.clone().min().unwrap_or(1), lanes.max().unwrap_or(1));
            let mut recorded: Option<Vec<Paths>> = None;
            let mut counted = false;
            for iv in Intervention::ALL {
                let Some(lane) = iv.lane(ego).filter(|&l| road.lane(l).is_some()) else { continue };
                // The answering vehicle and the queue behind it (for speeding up: the leader).
                let (subject, gap, chain): (usize, f32, Vec<usize>) = if iv == Intervention::SpeedUp {
                    match leader(&sub, ego_at) {
                        Some((j, gap)) if gap <= 60.0 => (j, gap, Vec::new()),
                        _ => continue,
                    }
                } else {
                    // The target lane's queue behind the ego's front (a lane change: within 60 m).
                    let q = queue(&sub, ego_at, lane);
                    match q.first() {
                        Some(&(j, gap)) if gap <= if lane == ego.lane { 100.0 } else { 60.0 } => (j, gap, q.iter().take(3).map(|&(j, _)| j).collect()),
                        _ => continue,
                    }
                };
                let Some(bin) = GAP_BINS_M.iter().position(|&(_, lo, hi)| gap >= lo && gap < hi) else { continue };
                let Ok(plan) = iv.spec().points(&sub.agents[ego_at], &road) else { continue };
                if recorded.is_none() {
                    recorded = Some(model_paths(&sub, ego_at, &ego.fut, &policies, &reactive, opts)?);
                }
                let mut rec = recorded.clone().unwrap_or_default();
                let mut planned = model_paths(&sub, ego_at, &plan, &policies, &reactive, opts)?;
                // The IDM reference drives the same chain under both plans.
                rec.push(idm_paths(&sub, &rec[0], &chain, opts));
                planned.push(idm_paths(&sub, &planned[0], &chain, opts));
                counted = true;
                let ego_len = footprint_ft(&sub.agents[ego_at]).0;
                let required_decel_mps2 = if iv == Intervention::SpeedUp { 0.0 } else { required_decel(&sub.agents[subject], &plan, ego_len) };
                // planned[0]: the CV column (the plan and every other agent's CV path).
                let into_vehicle = iv.changes_lane() && (0..sub.len()).any(|j| j != ego_at && !chain.contains(&j) && meets(&sub, &planned[0], j, ego_at));
                let outcomes = planned
                    .iter()
                    .zip(&rec)
                    .map(|(p, r)| {
                        let response = |i: usize| chain.get(i).map(|&j| (r[j][FUT_LEN - 1][1] - p[j][FUT_LEN - 1][1]) * M_PER_FT);
                        let (max_decel_mps2, max_jerk_mps3) = decel_and_jerk(&sub.agents[subject], &p[subject]);
                        Outcome {
                            collided: meets(&sub, p, subject, ego_at),
                            recorded_collided: meets(&sub, r, subject, ego_at),
                            scene_overlap: predicted_overlap(&sub, p, ego_at),
                            recorded_scene_overlap: predicted_overlap(&sub, r, ego_at),
                            response_m: if iv == Intervention::SpeedUp { [None; 3] } else { [response(0), response(1), response(2)] },
                            max_decel_mps2,
                            max_jerk_mps3,
                        }
                    })
                    .collect();
                cases.push(Case { ego: ego.id, intervention: iv, bin, into_vehicle, required_decel_mps2, outcomes });
            }
            egos += usize::from(counted);
        }
        progress();
    }
    Ok(ReactionReport { egos, cells: cells(&cases, &columns, opts), columns })
}

fn quantile(v: &mut [f32], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f32::total_cmp);
    f64::from(v[((v.len() - 1) as f64 * q).round() as usize])
}

/// A share with a 95% interval from a bootstrap over egos (cases of one ego move together).
fn share(flags: &[(u32, bool)], resamples: usize, rng: &mut Rng) -> Interval {
    let mut by_ego: BTreeMap<u32, (f64, f64)> = BTreeMap::new();
    for &(e, f) in flags {
        let c = by_ego.entry(e).or_default();
        c.0 += f64::from(u8::from(f));
        c.1 += 1.0;
    }
    let clusters: Vec<(f64, f64)> = by_ego.into_values().collect();
    let total = clusters.iter().fold((0.0, 0.0), |s, c| (s.0 + c.0, s.1 + c.1));
    let value = if total.1 > 0.0 { total.0 / total.1 } else { f64::NAN };
    let mut draws: Vec<f64> = (0..if clusters.is_empty() { 0 } else { resamples })
        .map(|_| {
            let s = (0..clusters.len()).map(|_| clusters[rng.below(clusters.len())]).fold((0.0, 0.0), |s, c| (s.0 + c.0, s.1 + c.1));
            s.0 / s.1
        })
        .collect();
    draws.sort_by(f64::total_cmp);
    let at = |q: f64| draws.get(((draws.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(value);
    Interval { value, low: at(0.025), high: at(0.975), clusters: clusters.len() }
}

/// The tables' rows in order: each intervention, and after a lane change its cases clear of
/// others and into a vehicle.
fn rows() -> Vec<(Intervention, Option<bool>)> {
    let mut rows = Vec::new();
    for iv in Intervention::ALL {
        rows.push((iv, None));
        if iv.changes_lane() {
            rows.extend([(iv, Some(false)), (iv, Some(true))]);
        }
    }
    rows
}

fn cells(cases: &[Case], columns: &[String], opts: &ReactionOptions) -> BTreeMap<String, BTreeMap<String, Vec<Cell>>> {
    let mut rng = Rng::new(opts.seed);
    let reference = columns.len() - 1;
    let mut out: BTreeMap<String, BTreeMap<String, Vec<Cell>>> = BTreeMap::new();
    for (iv, into_vehicle) in rows() {
        for (b, (bin, _, _)) in GAP_BINS_M.iter().enumerate() {
            let here: Vec<&Case> = cases.iter().filter(|c| c.intervention == iv && into_vehicle.is_none_or(|v| c.into_vehicle == v) && c.bin == b).collect();
            if here.is_empty() {
                continue;
            }
            let mut required: Vec<f32> = here.iter().map(|c| c.required_decel_mps2).collect();
            let required_median = quantile(&mut required, 0.5);
            let must_brake: Vec<&&Case> = here.iter().filter(|c| c.outcomes[reference].response_m[0].is_some_and(|r| r > 0.5)).collect();
            let row = columns
                .iter()
                .enumerate()
                .map(|(k, name)| {
                    let o: Vec<&Outcome> = here.iter().map(|c| &c.outcomes[k]).collect();
                    let rate = |f: fn(&Outcome) -> bool| o.iter().filter(|x| f(x)).count() as f64 / o.len() as f64;
                    let mut resp: Vec<f32> = o.iter().filter_map(|x| x.response_m[0]).collect();
                    let mut decel: Vec<f32> = o.iter().map(|x| x.max_decel_mps2).collect();
                    let mut jerk: Vec<f32> = o.iter().map(|x| x.max_jerk_mps3).collect();
                    let behind = |i: usize| {
                        let mut v: Vec<f32> = must_brake.iter().filter_map(|c| c.outcomes[k].response_m[i]).collect();
                        (!v.is_empty()).then(|| quantile(&mut v, 0.5))
                    };
                    Cell {
                        column: name.clone(),
                        cases: o.len(),
                        collision: share(&here.iter().map(|c| (c.ego, c.outcomes[k].collided)).collect::<Vec<_>>(), opts.bootstrap, &mut rng),
                        recorded_collision: rate(|x| x.recorded_collided),
                        scene_overlap: rate(|x| x.scene_overlap),
                        recorded_scene_overlap: rate(|x| x.recorded_scene_overlap),
                        response_m: [quantile(&mut resp, 0.1), quantile(&mut resp, 0.5), quantile(&mut resp, 0.9)],
                        max_decel_median_mps2: quantile(&mut decel, 0.5),
                        decel_over_9: rate(|x| x.max_decel_mps2 > 9.0),
                        jerk_p95_mps3: quantile(&mut jerk, 0.95),
                        required_decel_median_mps2: required_median,
                        second_response_m: behind(1),
                        third_response_m: behind(2),
                        propagation_cases: must_brake.len(),
                    }
                })
                .collect();
            out.entry(iv.row(into_vehicle)).or_default().insert(bin.to_string(), row);
        }
    }
    out
}

impl ReactionReport {
    /// The report as text: per intervention and gap bin, a row per column.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let pct = |x: f64| if x.is_nan() { "-".to_string() } else { format!("{:.1}", 100.0 * x) };
        let num = |x: Option<f64>| x.filter(|v| !v.is_nan()).map_or("-".to_string(), |v| format!("{v:.2}"));
        for (iv, into_vehicle) in rows() {
            let name = iv.row(into_vehicle);
            let Some(bins) = self.cells.get(&name) else { continue };
            for (bin, _, _) in GAP_BINS_M {
                let Some(row) = bins.get(bin) else { continue };
                let _ =
                    writeln!(s, "\n{} — answering vehicle {} ({} cases; needs {:.2} m/s^2 median)", name, bin, row[0].cases, row[0].required_decel_median_mps2);
                let _ = writeln!(
                    s,
                    "{:<16} {:>22} {:>7} {:>8} {:>8} {:>22} {:>8} {:>6} {:>8} {:>7} {:>7}",
                    "column", "collision % [95%]", "rec %", "scene %", "rec sc %", "response m p10/50/90", "decel", ">9 %", "jerk p95", "2nd m", "3rd m"
                );
                for c in row {
                    let _ = writeln!(
                        s,
                        "{:<16} {:>22} {:>7} {:>8} {:>8} {:>22} {:>8} {:>6} {:>8} {:>7} {:>7}",
                        c.column,
                        format!("{} [{}, {}]", pct(c.collision.value), pct(c.collision.low), pct(c.collision.high)),
                        pct(c.recorded_collision),
                        pct(c.scene_overlap),
                        pct(c.recorded_scene_overlap),
                        format!("{}/{}/{}", num(Some(c.response_m[0])), num(Some(c.response_m[1])), num(Some(c.response_m[2]))),
                        num(Some(c.max_decel_median_mps2)),
                        pct(c.decel_over_9),
                        num(Some(c.jerk_p95_mps3)),
                        num(c.second_response_m),
                        num(c.third_response_m),
                    );
                }
            }
        }
        s
    }
}
