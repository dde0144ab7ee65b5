//! Reactive: the step of a level that makes a learned prediction physical. A level-k agent's
//! learned path (FC-CSP's most likely mode) is kept where it is safe; where it would close on
//! a vehicle ahead faster than a driver would, or a vehicle ahead brakes harder than the
//! data's drivers do (its brake lights), its longitudinal motion is replaced by a
//! car-following answer to that vehicle's level-(k-1) prediction: the Intelligent Driver
//! Model's interaction term (Treiber, Hennecke & Helbing 2000, in the min form of IDM+,
//! Schakel et al. 2010), braking bounded by what tyres give and its onset by a jerk limit.
//! The lateral path is the learned one.
//!
//! A vehicle ahead is any other agent whose predicted footprint overlaps the agent's lane
//! corridor (its learned lateral position, both widths) at that step or within the
//! anticipation time, so a vehicle cutting in is answered as it starts to move in; of the
//! vehicles ahead, the one whose IDM term asks the most is answered. Because the answer at level k reads the others'
//! level-(k-1) predictions, a braking ego is answered by its follower at level 1, by the
//! follower's follower at level 2, and so on: level-k reasoning's stop-and-go wave. A
//! learned leader is taken at the follower's own level where its level below is no answer
//! ([`LeadersLevel::Fresh`]): its network's output there already answers what the level
//! below did, and a level-(k-1) path that does not would be met.
//!
//! No candle here: the wrapper runs any [`Policy`] and rewrites its means.

use foldhash::HashMap;
use std::borrow::{Borrow, Cow};
use std::cell::RefCell;
use std::rc::Rc;

use serde::{Deserialize, Serialize};

use super::{Gaussian, Policy, Prediction};
use crate::error::{Error, Result};
use crate::ngsim::{Agent, Scene};
use crate::units::{DT_S, FUT_LEN, LANE_WIDTH_FT, M_PER_FT};

/// A footprint's size where the data gives none (feet): a typical passenger car.
pub const DEFAULT_LENGTH_FT: f32 = 15.0;
/// A footprint's width where the data gives none (feet).
pub const DEFAULT_WIDTH_FT: f32 = 6.0;

/// An agent's length and width (feet), the defaults where unknown.
pub fn footprint_ft(agent: &Agent) -> (f32, f32) {
    let or = |v: f32, d: f32| if v > 0.0 { v } else { d };
    (or(agent.length, DEFAULT_LENGTH_FT), or(agent.width, DEFAULT_WIDTH_FT))
}

/// Whether two footprints overlap: `a` and `b` are front-centre positions (NGSIM's convention,
/// feet), with (length, width) sizes; the road-following frame makes them axis-aligned.
pub fn footprints_overlap(a: [f32; 2], size_a: (f32, f32), b: [f32; 2], size_b: (f32, f32)) -> bool {
    let lateral = side_by_side(a, size_a.1, b, size_b.1);
    let longitudinal = a[1] - size_a.0 < b[1] && b[1] - size_b.0 < a[1];
    lateral && longitudinal
}

/// Whether vehicles at `a` and `b` (widths `wa`, `wb`, feet) overlap across the road: one
/// is in the other's corridor.
fn side_by_side(a: [f32; 2], wa: f32, b: [f32; 2], wb: f32) -> bool {
    lateral_depth(a, wa, b, wb) > 0.0
}

/// How far (feet) vehicles at `a` and `b` (widths `wa`, `wb`) reach into each other across
/// the road: positive where one is in the other's corridor.
fn lateral_depth(a: [f32; 2], wa: f32, b: [f32; 2], wb: f32) -> f32 {
    (wa + wb) / 2.0 - (a[0] - b[0]).abs()
}

/// Every pair (a < b) of `paths` (per agent of `scene`, 25 points) whose footprints meet, with
/// the first step (0-based) they do; pairs that overlap already now are left out (that is the
/// data's, not a prediction's).
pub fn overlaps(scene: &Scene, paths: &[Vec<[f32; 2]>]) -> Vec<(usize, usize, usize)> {
    let sizes: Vec<(f32, f32)> = scene.agents.iter().map(footprint_ft).collect();
    let mut out = Vec::new();
    for a in 0..scene.len() {
        for b in a + 1..scene.len() {
            if footprints_overlap(scene.agents[a].position(), sizes[a], scene.agents[b].position(), sizes[b]) {
                continue;
            }
            if let Some(k) = paths[a].iter().zip(&paths[b]).position(|(p, q)| footprints_overlap(*p, sizes[a], *q, sizes[b])) {
                out.push((a, b, k));
            }
        }
    }
    out
}

/// The car-following law and its parameters (SI units). The defaults are the textbook
/// highway values (Treiber & Kesting, "Traffic Flow Dynamics"), chosen by measurement among
/// the variants the model card lists.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct ReactionConfig {
    /// IDM's desired time gap T (s).
    pub time_gap_s: f32,
    /// IDM's minimum gap s0 (m), bumper to bumper.
    pub min_gap_m: f32,
    /// IDM's maximum acceleration a (m/s^2).
    pub accel_mps2: f32,
    /// IDM's comfortable deceleration b (m/s^2).
    pub comfort_decel_mps2: f32,
    /// What an answer may brake at most (m/s^2): emergency braking of a passenger car (tyres
    /// give 8-10).
    pub max_decel_mps2: f32,
    /// How fast braking builds up (m/s^3).
    pub max_jerk_mps3: f32,
    /// The driver sees the vehicle ahead as it was this long ago (s); 0: at once.
    pub reaction_s: f32,
    /// A learned path is answered only where it comes closer to a vehicle in its lane than
    /// `unsafe_gap_m` plus this time gap (s) of its speed; the others are kept as learned.
    pub unsafe_gap_s: f32,
    /// The distance part (m, bumper to bumper) of that rule: 2 m (IDM's minimum gap) by
    /// default; 0 answers only paths that meet the vehicle ahead.
    pub unsafe_gap_m: f32,
    /// Cut-ins: a vehicle not in the path's corridor now that enters it ahead closer than
    /// `min_gap_m` plus this time gap (s) of the path's speed makes the path unsafe too, so it
    /// is answered as IDM answers a car cutting in (easing off to open the gap), though the
    /// learned path keeps clear of it. 0: off.
    pub cut_in_gap_s: f32,
    /// Closing on an answer: a vehicle ahead whose path is an answer (a reactive step slowed
    /// it) makes the path unsafe where the path comes closer to it than `min_gap_m` plus this
    /// time gap of the path's speed, or the driver's own time gap now where shorter: the
    /// driver behind a car that slows for what is ahead of it eases off as IDM does, though its
    /// learned path keeps clear. 0: off.
    pub answer_gap_s: f32,
    /// An unsafe learned path is answered from this long (s) before it first comes unsafe;
    /// before that it is kept as learned (5: from now on, as IDM would).
    pub answer_lead_s: f32,
    /// Brake lights: a learned path is answered, safe or not, where a vehicle ahead in its
    /// lane is predicted to brake harder than this (m/s², averaged over 1 s); 0: off. The
    /// default, 2.5, is above the training data's 99th percentile (2.0): a recorded future
    /// rarely holds such braking, so the cue answers the unusual, such as a braking plan.
    pub brake_cue_mps2: f32,
    /// An answer's brake lights: a vehicle ahead whose prediction is an answer (a reactive
    /// step slowed it) shows them where it slows harder than this (m/s², over 1 s), below the
    /// brake cue: its driver brakes because of what is ahead of it, so the one behind knows
    /// the slowing is real. 0: off.
    pub answer_cue_mps2: f32,
    /// A vehicle about to enter the corridor (its predicted footprint in it within this long,
    /// s) is answered already: a driver sees a car drifting in before it is in.
    pub anticipation_s: f32,
    /// Use the driver's own current time gap to its leader as T where it is shorter (NGSIM's
    /// drivers keep shorter gaps than the textbook's; their own gap is what they keep).
    pub own_time_gap: bool,
    /// Multi-anticipation (Treiber's Human Driver Model): which vehicles beyond the nearest
    /// one ahead are answered over their gap less the length and minimum gap of each vehicle
    /// queued between (those between now): a driver knows the car ahead must stop behind the
    /// one it follows, even where a lower level predicts it driving through.
    pub multi_anticipation: MultiAnticipation,
    /// Leaders answer too: before a follower answers a vehicle ahead, that vehicle's learned
    /// path is made to answer the vehicles ahead of it (the same step, against the same
    /// level-(k-1) predictions, `leaders_depth` deep). A driver behind a car that is cut into
    /// knows it will brake, though the level below predicts it driving on. A plan, and CV's
    /// periphery, are taken as given.
    pub leaders_answer: LeadersAnswer,
    /// How deep leaders answer: 1, each against the paths ahead of it as the level below
    /// predicts them; 2, against those vehicles' own depth-1 answers, so the vehicle ahead is
    /// answered as it answers its own leaders; 3 (the default: a queue behind a plan answers
    /// one vehicle further), against their depth-2 answers; and so on.
    pub leaders_depth: usize,
    /// Which prediction of a learned vehicle ahead a follower answers (and drives on its
    /// behalf): its level-(k-1) one, as level-k reasoning has it, or its own learned one at
    /// this level, so that the vehicles of one level answer what the others do at that level.
    pub leaders_level: LeadersLevel,
    /// What a follower reads of a vehicle predicted by CV (the periphery of an ego-centric
    /// configuration): its constant-velocity path, drift across lanes included; that path
    /// held in the lane it is in now; or nothing.
    pub periphery: PeripheryRead,
    /// Side touches: a vehicle whose footprint reaches no deeper than this (m) across the
    /// road into a path's corridor is not in it (no leader: a car passing near the lane line
    /// is not braked for), and where the two footprints would meet, the path of the one behind
    /// now is held that much (and 10 cm) to its own side at that step: drivers keep clear of a
    /// car they pass. Deeper
    /// overlaps are cut-ins, answered along the road. 0: off.
    pub side_touch_m: f32,
    /// Which vehicles ahead an answered learned path answers: every one, or only those that
    /// asked for an answer (made the path unsafe, cut in, were closed on or showed brake lights
    /// at some step). The learned path already keeps its distance from the rest; IDM+ against
    /// them too would answer them a second time, at the textbook's gap.
    pub answer_against: AnswerAgainst,
    /// What the driver's own time gap ([`ReactionConfig::own_time_gap`]) is measured to: the
    /// nearest vehicle ahead in its corridor now or about to enter it (within
    /// `anticipation_s`), or the nearest in its corridor now (a car cutting in does not set it).
    pub own_gap_to: OwnGapTo,
    /// The vehicle that asked for an answer, where it is a plan or itself answers one
    /// ([`Reaction::to_plan`]: what no recorded driver was asked), is answered at this desired
    /// time gap (s), where longer than the driver's own; the other vehicles ahead at the
    /// driver's own. 0: off. The default, 1.25 s, is inside the textbook's 1.0-1.5 s: the
    /// longest measured that keeps Table 1 within 1 % on validation (1.5 s: 1.1 %).
    pub trigger_time_gap_s: f32,
    /// Which askers the trigger gap is for: a plan or an answer to one, or only an answer to
    /// one (the plan's own followers keep their own gap to it, those behind them the trigger gap).
    pub trigger_from: TriggerFrom,
    /// How a learned path answers the plan entering its corridor ahead (a plan cutting in):
    /// only where the path comes unsafe, in IDM+'s min form as any vehicle, or easing off
    /// from then on as IDM does at any gap.
    pub plan_cut_in: PlanCutIn,
    /// How far ahead (m) another agent can be a leader; also how far a change reaches.
    pub reach_ahead_m: f32,
    /// How far behind (m) an agent can be and still become a leader (by overtaking, cutting in).
    pub reach_behind_m: f32,
}

/// Which vehicles ahead an answered learned path answers ([`ReactionConfig::answer_against`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum AnswerAgainst {
    /// Every vehicle ahead in its corridor.
    Ahead,
    /// Those that asked for the answer at some step; the learned path keeps clear of the rest.
    Askers,
}

/// What the driver's own time gap is measured to ([`ReactionConfig::own_gap_to`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum OwnGapTo {
    /// The nearest vehicle ahead in the corridor now or within the anticipation time.
    Entering,
    /// The nearest vehicle ahead in the corridor now.
    Lane,
}

/// Which askers the trigger gap is for ([`ReactionConfig::trigger_from`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum TriggerFrom {
    /// A plan, or a vehicle whose path answers one.
    PlanOrAnswer,
    /// A vehicle whose path answers a plan.
    Answer,
}

impl TriggerFrom {
    /// Whether `asker`, having asked for an answer, is answered at the trigger gap.
    fn triggers(self, asker: &Other) -> bool {
        match self {
            TriggerFrom::PlanOrAnswer => asker.traced_to_plan(),
            TriggerFrom::Answer => asker.answers_plan,
        }
    }
}

/// How a learned path answers a plan cutting in ([`ReactionConfig::plan_cut_in`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum PlanCutIn {
    /// As any vehicle: where it makes the path unsafe (closer than `min_gap_m` plus
    /// `cut_in_gap_s`), in IDM+'s min form, which brakes only inside the desired gap.
    WhenUnsafe,
    /// From the step it is anticipated in the corridor on, its IDM interaction term (at the
    /// driver's own time gap, not the trigger gap: that cost Table 1 1.1 % on validation)
    /// taken off the learned path's acceleration, as IDM eases off at any gap: no recorded
    /// driver was asked this, so the learned path holds no answer to it. The other vehicles
    /// ahead are answered as before.
    EaseOff,
}

/// Which vehicles ahead a follower answers over the room of the vehicles queued between.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum MultiAnticipation {
    /// None: each vehicle ahead over its own gap.
    Off,
    /// Those that have braked harder than the brake cue (`brake_cue_mps2`) by then: brake lights
    /// two cars ahead mean the queue will close up.
    Braking,
    /// Every one.
    Always,
}

/// Which prediction of a learned leader a follower answers ([`ReactionConfig::leaders_level`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum LeadersLevel {
    /// Its prediction one level below (level-k reasoning: the others at level k-1).
    Below,
    /// Its network's prediction at the follower's own level (before its own reactive step).
    /// Every network-predicted agent of a configuration shares one level, so a learned leader
    /// of a level-k follower is predicted at level k too.
    Same,
    /// The same level's where the level below is the network's own (at level 1: history
    /// only, CSP), the level below's where that one is an answer (a reactive step changed
    /// it): a vehicle's answer to those ahead of it is not undone by its raw prediction. Where
    /// it answers on a follower's behalf it re-drives this level's network path, as its own
    /// step does, keeping behind the level below's answer, and is read across the road where
    /// that path is.
    Fresh,
}

/// What a follower reads of a CV-predicted vehicle ([`ReactionConfig::periphery`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum PeripheryRead {
    /// Its CV path as predicted.
    Path,
    /// Its CV path's longitudinal motion in the lateral position it has now.
    Lane,
    /// Its CV path, answered once in the follower's corridor, not as it drifts toward it.
    Entered,
    /// Nothing: it leads nobody.
    Off,
}

/// Which vehicles a follower's leaders answer on its behalf ([`ReactionConfig::leaders_answer`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum LeadersAnswer {
    /// None: the leaders' paths as the level below predicts them.
    Off,
    /// Those whose paths are given, not learned: the plan (and CV's periphery). A follower
    /// knows the car ahead will answer the ego.
    Given,
    /// Every one ahead of them.
    All,
}

impl Default for ReactionConfig {
    fn default() -> Self {
        ReactionConfig {
            time_gap_s: 1.0,
            min_gap_m: 2.0,
            accel_mps2: 1.0,
            comfort_decel_mps2: 1.5,
            max_decel_mps2: 8.0,
            max_jerk_mps3: 20.0,
            reaction_s: 0.0,
            anticipation_s: 2.0,
            unsafe_gap_s: 0.0,
            unsafe_gap_m: 2.0,
            cut_in_gap_s: 1.0,
            answer_gap_s: 1.0,
            answer_lead_s: 5.0,
            brake_cue_mps2: 2.5,
            answer_cue_mps2: 0.0,
            own_time_gap: true,
            multi_anticipation: MultiAnticipation::Braking,
            leaders_answer: LeadersAnswer::All,
            leaders_depth: 3,
            leaders_level: LeadersLevel::Fresh,
            periphery: PeripheryRead::Path,
            side_touch_m: 0.5,
            answer_against: AnswerAgainst::Ahead,
            own_gap_to: OwnGapTo::Lane,
            trigger_time_gap_s: 1.25,
            trigger_from: TriggerFrom::PlanOrAnswer,
            plan_cut_in: PlanCutIn::EaseOff,
            reach_ahead_m: 150.0,
            reach_behind_m: 30.0,
        }
    }
}

impl ReactionConfig {
    /// An error naming the first parameter out of its physical range.
    pub fn check(&self) -> Result<()> {
        let checks: [(&str, f32, f32, f32); 19] = [
            ("timeGapS", self.time_gap_s, 0.1, 5.0),
            ("minGapM", self.min_gap_m, 0.0, 20.0),
            ("accelMps2", self.accel_mps2, 0.1, 10.0),
            ("comfortDecelMps2", self.comfort_decel_mps2, 0.1, 10.0),
            ("maxDecelMps2", self.max_decel_mps2, 1.0, 15.0),
            ("maxJerkMps3", self.max_jerk_mps3, 1.0, 1000.0),
            ("reactionS", self.reaction_s, 0.0, 3.0),
            ("anticipationS", self.anticipation_s, 0.0, 5.0),
            ("unsafeGapS", self.unsafe_gap_s, 0.0, 5.0),
            ("unsafeGapM", self.unsafe_gap_m, 0.0, 20.0),
            ("cutInGapS", self.cut_in_gap_s, 0.0, 5.0),
            ("answerGapS", self.answer_gap_s, 0.0, 5.0),
            ("answerLeadS", self.answer_lead_s, 0.0, 5.0),
            ("brakeCueMps2", self.brake_cue_mps2, 0.0, 15.0),
            ("answerCueMps2", self.answer_cue_mps2, 0.0, 15.0),
            ("sideTouchM", self.side_touch_m, 0.0, 1.0),
            ("triggerTimeGapS", self.trigger_time_gap_s, 0.0, 5.0),
            ("reachAheadM", self.reach_ahead_m, 1.0, 1000.0),
            ("reachBehindM", self.reach_behind_m, 0.0, 1000.0),
        ];
        if !(1..=4).contains(&self.leaders_depth) {
            return Err(Error::invalid(format!("reaction leadersDepth = {} is outside 1 to 4", self.leaders_depth)));
        }
        match checks.iter().find(|(_, v, lo, hi)| !(v.is_finite() && (lo..=hi).contains(&v))) {
            Some((name, v, lo, hi)) => Err(Error::invalid(format!("reaction {name} = {v} is outside {lo} to {hi}"))),
            None => Ok(()),
        }
    }
}

/// Why an agent's prediction differs from its learned one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Reaction {
    /// The vehicle it answered (its id): the leader at the first constrained step.
    pub to: u32,
    /// The first step (0-based, t + 0.2 s is 0) whose position the answer moved.
    pub from_step: usize,
    /// Its strongest deceleration over the 5 s (m/s^2).
    pub max_decel_mps2: f32,
    /// How far back (m) its 5 s point is from the learned one.
    pub shift_m: f32,
    /// Whether the vehicle that asked for it (made the learned path unsafe, or showed the
    /// brake lights it answers) is a plan or itself answers one.
    #[serde(skip)]
    pub to_plan: bool,
}

/// A policy whose predictions answer the vehicles ahead (see the module doc): `inner`'s
/// prediction, made physical against the others' lower-level predictions.
/// It keeps the inner policy's name: a prediction it changed says so in [`Prediction::reaction`].
pub struct Reactive<'a> {
    /// The policy whose predictions are answered (FC-CSP, or CSP; the periphery's CV).
    pub inner: &'a dyn Policy,
    /// The policy of the learned vehicles ahead, whose predictions at this level a follower
    /// may answer ([`LeadersLevel::Same`], [`LeadersLevel::Fresh`]): `inner` itself, but for
    /// the periphery's reactive CV, which answers the network-predicted agents in range.
    pub leaders: &'a dyn Policy,
    /// The reactive step's parameters.
    pub config: ReactionConfig,
    /// Inner predictions of one scene kept across calls (a plan session's): see [`InnerMemo`].
    memo: Option<&'a InnerMemo>,
}

/// The inner policy's predictions of one scene's agents, keyed by the agent and the exact bits
/// of the predictions the inner policy reads for it: a plan change reaches many agents through
/// the reactive step alone (the ego ahead of them, outside their grid), whose learned
/// prediction it does not change. Only for one scene: the key does not hold the histories.
#[derive(Debug, Clone, Default)]
pub struct InnerMemo(RefCell<HashMap<Vec<u32>, Prediction>>);

/// Entries kept at most (a long plan-editing session adds some per plan).
const MAX_MEMO: usize = 4096;

impl<'a> Reactive<'a> {
    /// `inner`'s predictions with the reactive step (`config` checked).
    pub fn new(inner: &'a dyn Policy, config: ReactionConfig) -> Result<Self> {
        config.check()?;
        Ok(Reactive { inner, leaders: inner, config, memo: None })
    }

    /// The same, with the learned vehicles ahead predicted by `leaders` (the periphery's
    /// reactive CV: its inner policy is CV, the vehicles it follows are FC-CSP's).
    fn with_leaders(self, leaders: &'a dyn Policy) -> Self {
        Reactive { leaders, ..self }
    }

    /// The same, reusing and filling `memo` (which must only ever see one scene).
    pub fn with_memo(inner: &'a dyn Policy, config: ReactionConfig, memo: &'a InnerMemo) -> Result<Self> {
        Ok(Reactive { memo: Some(memo), ..Reactive::new(inner, config)? })
    }

    /// `policy`'s predictions of `targets` (`policy`: `inner` or `leaders`), from the memo
    /// where it has them. The memo holds the leaders' policy's only (a key does not name the policy).
    fn predictions_of(&self, policy: &dyn Policy, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        let memo = self.memo.filter(|_| std::ptr::addr_eq(policy as *const dyn Policy, self.leaders as *const dyn Policy));
        let Some(memo) = memo else { return policy.predict(scene, targets, others) };
        let key = |i: usize| -> Vec<u32> {
            let mut k = vec![i as u32];
            for j in policy.reads(scene, i) {
                k.push(u32::MAX - j as u32); // separator and index
                if let Some(p) = others[j] {
                    k.extend(p.steps.iter().flat_map(|g| [g.mean[0].to_bits(), g.mean[1].to_bits()]));
                }
            }
            k
        };
        let keys: Vec<Vec<u32>> = targets.iter().map(|&i| key(i)).collect();
        let mut map = memo.0.borrow_mut();
        if map.len() > MAX_MEMO {
            map.clear();
        }
        let missing: Vec<usize> = (0..targets.len()).filter(|&t| !map.contains_key(&keys[t])).collect();
        if !missing.is_empty() {
            let picked: Vec<usize> = missing.iter().map(|&t| targets[t]).collect();
            for (&t, p) in missing.iter().zip(policy.predict(scene, &picked, others)?) {
                map.insert(keys[t].clone(), p);
            }
        }
        Ok(keys.iter().map(|k| map[k].clone()).collect())
    }
}

/// The reactive step of the levels above 0: the level network's predictions answering the
/// vehicles ahead, and the periphery's CV answering them in turn (its learned leaders read as
/// the network predicts them at that level).
pub struct ReactiveLevels<'a> {
    /// The step over the level network (FC-CSP).
    pub fccsp: Reactive<'a>,
    /// The step over the periphery's CV.
    pub periphery: Reactive<'a>,
}

impl<'a> ReactiveLevels<'a> {
    /// Over the periphery's `cv` and the level network `fccsp` (`config` checked), sharing
    /// `memo` (of one scene) for the network's predictions where given.
    pub fn new(cv: &'a dyn Policy, fccsp: &'a dyn Policy, config: ReactionConfig, memo: Option<&'a InnerMemo>) -> Result<Self> {
        let step = |inner: &'a dyn Policy| match memo {
            Some(m) => Reactive::with_memo(inner, config, m),
            None => Reactive::new(inner, config),
        };
        Ok(ReactiveLevels { fccsp: step(fccsp)?, periphery: step(cv)?.with_leaders(fccsp) })
    }
}

/// The agents that could lead agent `i` within the 5 s (by `config`'s reach).
pub fn candidates(scene: &Scene, i: usize, config: &ReactionConfig) -> Vec<usize> {
    let p = scene.agents[i].position();
    let (ahead, behind) = (config.reach_ahead_m / M_PER_FT, config.reach_behind_m / M_PER_FT);
    // Two lanes either side: both vehicles may change lanes toward each other.
    let lateral = 2.0 * LANE_WIDTH_FT + DEFAULT_WIDTH_FT;
    (0..scene.len())
        .filter(|&j| {
            let q = scene.agents[j].position();
            j != i && (q[0] - p[0]).abs() <= lateral && (-behind..=ahead).contains(&(q[1] - p[1]))
        })
        .collect()
}

/// A path as positions at steps 0..=25 (0: now, then t + 0.2 s, ...).
fn path(agent: &Agent, steps: &[Gaussian]) -> Vec<[f32; 2]> {
    std::iter::once(agent.position()).chain(steps.iter().map(|g| g.mean)).collect()
}

/// A vehicle the follower may answer: its id, its index in the scene, size, predicted path
/// (steps 0..=25) and how much it slows by each step ([`slowing`]), current speed (ft/s) and
/// whether that path is a learned one (a network's, which may be answered on its behalf:
/// [`ReactionConfig::leaders_answer`]).
#[derive(Clone)]
struct Other {
    id: u32,
    index: usize,
    size: (f32, f32),
    path: Vec<[f32; 2]>,
    slows: [f32; FUT_LEN + 1],
    speed0: f32,
    learned: bool,
    /// Whether it is answered as it is about to enter a follower's corridor
    /// ([`ReactionConfig::anticipation_s`]), not only once in it.
    anticipated: bool,
    /// Whether its path is an answer (a reactive step slowed it): [`ReactionConfig::answer_cue_mps2`].
    is_answer: bool,
    /// Whether its path is a plan.
    planned: bool,
    /// Whether its path answers a plan ([`Reaction::to_plan`]).
    answers_plan: bool,
    /// Under [`LeadersLevel::Fresh`], where `path` is the level below's answer: the
    /// network's path at this level, which it re-drives when it answers on a follower's
    /// behalf ([`Batch::drive_leader`]), as its own reactive step does.
    fresh_path: Option<Vec<[f32; 2]>>,
}

impl Other {
    fn new(id: u32, index: usize, size: (f32, f32), path: Vec<[f32; 2]>, speed0: f32, learned: bool) -> Self {
        Other {
            id,
            index,
            size,
            slows: slowing(&path),
            path,
            speed0,
            learned,
            anticipated: true,
            is_answer: false,
            planned: false,
            answers_plan: false,
            fresh_path: None,
        }
    }

    /// Whether it is a plan or answers one: it asks what no recorded driver was asked.
    fn traced_to_plan(&self) -> bool {
        self.planned || self.answers_plan
    }
}

/// How much closer (feet, about 10 cm) than the gap kept now a path must come to a vehicle
/// ahead that is an answer before it is closing on it ([`ReactionConfig::answer_gap_s`]): a path
/// that holds its gap is not.
const CLOSING_MARGIN_FT: f32 = 0.3;

/// Steps of the 1 s window brake lights look back over.
const BRAKE_WINDOW: usize = 5;

/// Per step k of `path` (0..=25), how much its speed fell over the 1 s before (m/s), from the
/// first step with 1 s behind it (before: -inf). Its brake lights are on where this is over
/// the cue's 1 s worth (`brake_cue_mps2`): computed once per path, asked by every follower.
fn slowing(path: &[[f32; 2]]) -> [f32; FUT_LEN + 1] {
    debug_assert!(path.len() == FUT_LEN + 1 && (1.0 / DT_S).round() as usize == BRAKE_WINDOW);
    std::array::from_fn(|k| if k > BRAKE_WINDOW { (speed_at(path, k - BRAKE_WINDOW) - speed_at(path, k)) * M_PER_FT } else { f32::NEG_INFINITY })
}

/// The lowest rear (feet along the road) of a vehicle of `length` on any of `paths`.
fn lowest_rear(paths: &[&[[f32; 2]]], length: f32) -> f32 {
    paths.iter().flat_map(|p| p.iter()).map(|p| p[1]).fold(f32::INFINITY, f32::min) - length
}

/// Whether `other` can ever lead, or meet, a vehicle of `width` on any of `paths` whose
/// lowest rear is `rear` ([`lowest_rear`]), however either is driven along the road: it
/// shares a corridor with one, and its front gets past that rear. An answer only holds a
/// path back (never past the path as given: `drive` caps every speed at the learned one), and
/// a driven follower never goes back, so one that fails this is never read (a foot spare for
/// rounding).
fn can_reach(other: &Other, rear: f32, width: f32, paths: &[&[[f32; 2]]]) -> bool {
    other.path.iter().any(|p| p[1] + 1.0 > rear) && paths.iter().any(|p| p.iter().zip(&other.path).any(|(&a, &b)| side_by_side(a, width, b, other.size.1)))
}

/// Whether `o` is queued behind a vehicle of `width` whose front is at `front` now: in its
/// corridor, its own front not ahead.
fn queued_behind(o: &Other, front: [f32; 2], width: f32) -> bool {
    o.path[0][1] <= front[1] && side_by_side(o.path[0], o.size.1, front, width)
}

/// One batch's vehicles ([`as_others`]) and what its followers share: which can lead which
/// ([`Batch::can_lead`]), and each learned leader's answer to every vehicle of the batch that
/// can lead it, with the vehicles that answer read ([`Answer::read`]).
struct Batch {
    pool: Vec<Option<Other>>,
    /// Per pair (l * n + r), once asked: [`Batch::can_lead`].
    leads: RefCell<Vec<Option<bool>>>,
    /// Per (depth, leader), once driven: its [`Batch::shared`] answer.
    answers: RefCell<HashMap<(usize, usize), Rc<LeaderAnswer>>>,
}

/// A leader re-driven (None: its path as given), the pool indices its drive read, and those
/// of the vehicles whose own answers it was driven against (`depth` > 1).
#[derive(Clone)]
struct LeaderAnswer {
    driven: Option<Other>,
    read: Vec<usize>,
    answered: Vec<usize>,
}

impl Batch {
    fn new(pool: Vec<Option<Other>>) -> Self {
        let n = pool.len();
        Batch { pool, leads: RefCell::new(vec![None; n * n]), answers: RefCell::new(HashMap::default()) }
    }

    /// Whether `r` can lead `l` when `l` answers on a follower's behalf (both of the pool): it
    /// [`can_reach`] it and is not queued behind it now (in its corridor, its front behind
    /// l's). A queued vehicle only comes ahead of a leader where its lower-level path drives
    /// through it, and the follower that asks is such a vehicle itself.
    fn can_lead(&self, r: &Other, l: &Other) -> bool {
        let at = l.index * self.pool.len() + r.index;
        *self.leads.borrow_mut()[at].get_or_insert_with(|| {
            let own: &[&[[f32; 2]]] = &[&l.path];
            !queued_behind(r, l.path[0], l.size.1) && can_reach(r, lowest_rear(own, l.size.0), l.size.1, own)
        })
    }

    /// Leader `l` re-driven `depth` deep against the vehicles of the batch that `in_view`
    /// keeps, `config.leaders_answer` names and can reach it, each learned one of them first
    /// answering `depth - 1` deep (`sub`).
    fn drive_leader(
        &self,
        config: &ReactionConfig,
        l: &Other,
        depth: usize,
        in_view: impl Fn(&Other) -> bool,
        sub: impl Fn(&Other) -> Option<Other>,
    ) -> LeaderAnswer {
        let mut answered = Vec::new();
        let rest: Vec<Cow<Other>> = (self.pool.iter().flatten())
            .filter(|r| in_view(r) && r.index != l.index && (config.leaders_answer == LeadersAnswer::All || !r.learned) && self.can_lead(r, l))
            .map(|r| {
                if depth < 2 || !r.learned {
                    return Cow::Borrowed(r);
                }
                answered.push(r.index);
                sub(r).map_or(Cow::Borrowed(r), Cow::Owned)
            })
            .collect();
        // A leader whose level below answered re-drives this level's network path, as its own
        // step does, and keeps behind that answer: the follower then answers the harder of the two.
        let answer = drive(config, l.size, l.fresh_path.as_deref().unwrap_or(&l.path), l.speed0, Free::Learned, &rest);
        let read = (rest.iter().zip(&answer.read)).filter(|&(_, &read)| read).map(|(r, _)| r.index).collect();
        let driven = answer.reaction.map(|_| {
            let mut l = l.clone();
            // Re-driven from its fresh path, it is where that path is across the road, as in its
            // own step (read at the level below's, a side touch with it went unseen).
            match l.fresh_path.take() {
                Some(fresh) => (l.path.iter_mut().zip(fresh).zip(answer.y)).for_each(|((p, f), y)| *p = [f[0], p[1].min(y)]),
                None => l.path.iter_mut().zip(answer.y).for_each(|(p, y)| p[1] = y),
            }
            l.slows = slowing(&l.path);
            l.is_answer = true;
            l.answers_plan = answer.reaction.is_some_and(|r| r.to_plan);
            l
        });
        LeaderAnswer { driven, read, answered }
    }

    /// `l`'s answer, `depth` deep, to every vehicle of the batch (once per batch).
    fn shared(&self, config: &ReactionConfig, l: &Other, depth: usize) -> Rc<LeaderAnswer> {
        if let Some(a) = self.answers.borrow().get(&(depth, l.index)) {
            return Rc::clone(a);
        }
        let a = Rc::new(self.drive_leader(config, l, depth, |_| true, |r| self.shared(config, r, depth - 1).driven.clone()));
        self.answers.borrow_mut().insert((depth, l.index), Rc::clone(&a));
        a
    }

    /// Whether `l`'s shared answer, `depth` deep, is its answer to what a follower sees
    /// (`seen`, per pool index): the follower sees every vehicle the drive read, and each
    /// it sees whose own answer the drive took holds that answer too. Then the follower's
    /// vehicles are a subset of the batch's that holds what the drive read, with the same
    /// paths, in the same order, and the drive is the same ([`Answer::read`]).
    fn holds(&self, config: &ReactionConfig, l: &Other, depth: usize, seen: &[bool]) -> bool {
        let a = self.shared(config, l, depth);
        a.read.iter().all(|&r| seen[r])
            && a.answered.iter().filter(|&&r| seen[r]).all(|&r| self.pool[r].as_ref().is_some_and(|r| self.holds(config, r, depth - 1, seen)))
    }

    /// `l`'s answer, `depth` deep, to the vehicles a follower sees (`view`): the shared one
    /// where it [`Batch::holds`], otherwise driven against what the follower sees.
    fn answer(&self, config: &ReactionConfig, l: &Other, depth: usize, view: &View) -> Option<Other> {
        if let Some(a) = view.answers.borrow().get(&(depth, l.index)) {
            return a.clone();
        }
        let a = match self.holds(config, l, depth, &view.seen) {
            true => self.shared(config, l, depth).driven.clone(),
            false => self.drive_leader(config, l, depth, |r| view.seen[r.index], |r| self.answer(config, r, depth - 1, view)).driven,
        };
        view.answers.borrow_mut().insert((depth, l.index), a.clone());
        a
    }
}

/// What one follower sees of a batch: per pool index, whether it is among its vehicles; and
/// the answers of those, per (depth, index), as it has them (asked again by each leader
/// whose answer reads them).
struct View {
    seen: Vec<bool>,
    answers: RefCell<HashMap<(usize, usize), Option<Other>>>,
}

impl View {
    fn of(others: &[&Other], batch: &Batch) -> Self {
        let mut seen = vec![false; batch.pool.len()];
        others.iter().for_each(|o| seen[o.index] = true);
        View { seen, answers: RefCell::new(HashMap::default()) }
    }
}

/// `others` with each learned path answering those of the rest `config.leaders_answer` names
/// (`config.leaders_depth` deep: at depth 1 the answers are driven against the paths as
/// given, at depth 2 against their own leaders' depth-1 answers), for a follower of `size`
/// on `paths` (its own and its modes'), all within what the follower sees (`others`). Only
/// those that [`can_reach`] it answer, each the rest that [`Batch::can_lead`] it; the first
/// changes no result, only the cost. The answers are shared across the `batch`'s
/// followers where they can be ([`Batch::answer`]).
fn leaders_answering<'a>(config: &ReactionConfig, others: Vec<&'a Other>, size: (f32, f32), paths: &[&[[f32; 2]]], batch: &Batch) -> Vec<Cow<'a, Other>> {
    if config.leaders_answer == LeadersAnswer::Off {
        return others.into_iter().map(Cow::Borrowed).collect();
    }
    let rear = lowest_rear(paths, size.0);
    let view = View::of(&others, batch);
    (others.iter())
        .map(|&o| match o.learned && can_reach(o, rear, size.1, paths) {
            true => batch.answer(config, o, config.leaders_depth, &view).map_or(Cow::Borrowed(o), Cow::Owned),
            false => Cow::Borrowed(o),
        })
        .collect()
}

/// What a follower does on a free road.
#[derive(Clone, Copy)]
enum Free {
    /// Its learned path's longitudinal motion (the reactive policy).
    Learned,
    /// IDM's free-road term toward this desired speed (ft/s): the physical reference.
    Idm { desired: f32 },
}

/// The longitudinal speed (ft/s) over the step of `path` that ends at step k (k >= 1).
fn speed_at(path: &[[f32; 2]], k: usize) -> f32 {
    (path[k][1] - path[k - 1][1]) / DT_S
}

/// The vehicles among `others` ahead of a follower at y at step k and in its corridor by
/// `corridor` (per other, a mask of steps): (index, gap bumper to bumper, speed).
fn ahead_in<'a>(others: &'a [&'a Other], corridor: &'a [u64], k: usize, y: f32) -> impl Iterator<Item = (usize, f32, f32)> + 'a {
    others
        .iter()
        .enumerate()
        .filter(move |&(j, o)| is_ahead_in(o, corridor[j], k, y))
        .map(move |(j, o)| (j, o.path[k][1] - o.size.0 - y, speed_at(&o.path, k.max(1))))
}

/// Whether `o` is ahead of a follower at `y` at step k and in its corridor then (`corridor`:
/// `o`'s mask of steps).
fn is_ahead_in(o: &Other, corridor: u64, k: usize, y: f32) -> bool {
    o.path[k][1] > y && corridor >> k & 1 == 1
}

/// The nearest of `others` ahead of a follower at `y` now (step 0) and in its corridor by
/// `corridor`, and the follower's time gap to it (s) at `speed` (ft/s): the gap less `s0`.
fn time_gap_now(others: &[&Other], corridor: &[u64], y: f32, s0: f32, speed: f32) -> Option<(usize, f32)> {
    ahead_in(others, corridor, 0, y).min_by(|a, b| a.1.total_cmp(&b.1)).map(|(j, s, _)| (j, (s - s0).max(0.0) / speed.max(1.0)))
}

/// What a [`drive`] gives.
struct Answer {
    /// The longitudinal positions, steps 0..=25.
    y: Vec<f32>,
    /// None: the path as given.
    reaction: Option<Reaction>,
    /// Per other, whether the answer read it: one that first made the path unsafe (or
    /// showed brake lights ahead), the nearest ahead now, and at each step the one that
    /// asked the most with those queued before it that its room counts.
    /// Driven against any of the others that holds all these, in the same order, the answer
    /// is the same: at every step the same vehicles are ahead of the same position.
    read: Vec<bool>,
}

/// The follower's longitudinal positions (steps 0..=25) along `path` (steps 0..=25: its
/// lateral positions, and under [`Free::Learned`] its desired longitudinal motion) when it
/// answers the leaders among `others`. `speed0` is its current speed (ft/s).
fn drive<O: Borrow<Other>>(config: &ReactionConfig, own_size: (f32, f32), path: &[[f32; 2]], speed0: f32, free: Free, others: &[O]) -> Answer {
    let others: Vec<&Other> = others.iter().map(Borrow::borrow).collect();
    let n = path.len();
    let ft = 1.0 / M_PER_FT;
    let (a_max, b_comf) = (config.accel_mps2 * ft, config.comfort_decel_mps2 * ft);
    let (b_max, jerk) = (config.max_decel_mps2 * ft, config.max_jerk_mps3 * ft);
    let s0 = config.min_gap_m * ft;
    let delay = (config.reaction_s / DT_S).round() as usize;
    let ahead = (config.anticipation_s / DT_S).round() as usize;
    let learned_speed = |k: usize| if k == 0 { speed0 } else { speed_at(path, k) };
    // Per other, the steps (bit m: step m; paths have 26) it is in the follower's corridor,
    // computed once: the steps below ask at every one. A side touch (no deeper across the
    // road than `side_touch_m`) is not in it: that is held clear sideways (`clear_side_touches`).
    debug_assert!(n <= 64);
    let touch = config.side_touch_m / M_PER_FT;
    let in_corridor: Vec<u64> =
        (others.iter()).map(|o| (0..n).filter(|&m| lateral_depth(o.path[m], o.size.1, path[m], own_size.1) > touch).fold(0, |mask, m| mask | 1 << m)).collect();
    // Whether `others[j]` shows brake lights at step k: slowing harder than the cue over 1 s.
    let cue = config.brake_cue_mps2 * BRAKE_WINDOW as f32 * DT_S;
    let answer_cue = config.answer_cue_mps2 * BRAKE_WINDOW as f32 * DT_S;
    let braking = |j: usize, k: usize| {
        (config.brake_cue_mps2 > 0.0 && others[j].slows[k] > cue) || (config.answer_cue_mps2 > 0.0 && others[j].is_answer && others[j].slows[k] > answer_cue)
    };
    // A learned path that keeps its distance from everything in its lane is kept: it is what
    // the data taught. One that comes closer than `unsafe_gap_m` plus `unsafe_gap_s` of its
    // own speed behind a vehicle (behind one cutting in: `min_gap_m` plus `cut_in_gap_s`;
    // behind an answer: the gap kept now, at most `answer_gap_s`), or meets one (a car cutting
    // in from beside), is answered, from now on.
    // The first step answered may be later (`answer_lead_s` before the path comes unsafe).
    let mut read = vec![false; others.len()];
    // The time gap kept now to the vehicle ahead in the corridor (closing on an answer).
    let kept_gap_s = if config.answer_gap_s > 0.0 {
        let now = time_gap_now(&others, &in_corridor, path[0][1], s0, speed0);
        if let Some((j, _)) = now {
            read[j] = true;
        }
        now.map_or(config.answer_gap_s, |(_, g)| config.answer_gap_s.min(g))
    } else {
        0.0
    };
    // Per other, whether an answer answers it ([`AnswerAgainst::Askers`]; empty: every one).
    let mut asks: Vec<bool> = Vec::new();
    // The vehicle that asked for the answer (none for IDM's free road).
    let mut asker: Option<usize> = None;
    // The plan cutting in that the answer eases off for ([`PlanCutIn::EaseOff`]): not in the
    // corridor now, ahead in it later.
    let cuts_in = |j: usize| {
        let (o, c) = (&others[j], in_corridor[j]);
        o.planned && c & 1 == 0 && (1..n).any(|k| is_ahead_in(o, c, k, path[k][1]))
    };
    let eases_off_for = match free {
        Free::Learned if config.plan_cut_in == PlanCutIn::EaseOff => (0..others.len()).find(|&j| cuts_in(j)),
        _ => None,
    };
    let first_answer = match free {
        Free::Idm { .. } => 0,
        Free::Learned => {
            // Whether others[j], ahead at gap s at step k, makes the path unsafe there.
            let too_close = |j: usize, k: usize, s: f32| {
                let v = learned_speed(k).max(0.0);
                let cut_in = in_corridor[j] & 1 == 0 && s < s0 + v * config.cut_in_gap_s;
                let closing_on_answer = others[j].is_answer && s + CLOSING_MARGIN_FT < s0 + v * kept_gap_s;
                cut_in || closing_on_answer || s < config.unsafe_gap_m * ft + v * config.unsafe_gap_s
            };
            let meets = |j: usize, k: usize| in_corridor[j] >> k & 1 == 1 && footprints_overlap(path[k], own_size, others[j].path[k], others[j].size);
            // The one (if any) that makes the path unsafe at step k.
            let unsafe_at = |k: usize| {
                (ahead_in(&others, &in_corridor, k, path[k][1]).find(|&(j, s, _)| too_close(j, k, s)).map(|(j, _, _)| j))
                    .or_else(|| (0..others.len()).find(|&j| meets(j, k)))
            };
            // Brake lights: a vehicle ahead slowing harder than the cue over 1 s (5 steps).
            let braking_ahead = |k: usize| ahead_in(&others, &in_corridor, k, path[k][1]).find(|&(j, _, _)| braking(j, k)).map(|(j, _, _)| j);
            let mut ask = |j: usize| {
                read[j] = true;
                asker = Some(j);
            };
            let first = match (1..n).find_map(|k| unsafe_at(k).map(|j| (k, j))) {
                Some((k, j)) => {
                    ask(j);
                    k.saturating_sub((config.answer_lead_s / DT_S).round() as usize)
                }
                None => match (1..n).find_map(braking_ahead).or(eases_off_for) {
                    Some(j) => {
                        ask(j);
                        0
                    }
                    None => return Answer { y: path.iter().map(|p| p[1]).collect(), reaction: None, read },
                },
            };
            if config.answer_against == AnswerAgainst::Askers {
                asks = vec![false; others.len()];
                // Each vehicle's asking depends on its own path alone, so driven against any
                // others that hold the ones read, the same of them ask.
                for (k, at) in path.iter().enumerate().skip(1) {
                    for (j, s, _) in ahead_in(&others, &in_corridor, k, at[1]) {
                        asks[j] |= too_close(j, k, s) || braking(j, k);
                    }
                    (0..others.len()).for_each(|j| asks[j] |= meets(j, k));
                }
            }
            first
        }
    };
    // The asker answered at the trigger gap, and whether the answer answers a plan.
    let trigger = asker.filter(|&j| config.trigger_from.triggers(others[j]));
    let to_plan = asker.is_some_and(|j| others[j].traced_to_plan());
    // The path is answered from here. Per other, the steps it is in the corridor then or
    // within the anticipation.
    let entering: Vec<u64> =
        (in_corridor.iter().zip(&others)).map(|(&c, o)| if o.anticipated { (0..=ahead.min(63)).fold(0, |mask, d| mask | c >> d) } else { c }).collect();
    let ahead_of = |k: usize, y: f32| ahead_in(&others, &entering, k, y);
    // The first step each has shown brake lights.
    let braked_by: Vec<Option<usize>> = (0..others.len()).map(|j| (1..n).find(|&k| braking(j, k))).collect();
    // The driver's own time gap, measured now to the vehicle ahead.
    let own_gap_to = match config.own_gap_to {
        OwnGapTo::Entering => &entering,
        OwnGapTo::Lane => &in_corridor,
    };
    let nearest = time_gap_now(&others, own_gap_to, path[0][1], s0, speed0);
    if let Some((j, _)) = nearest {
        read[j] = true;
    }
    let t_gap = match nearest {
        Some((_, g)) if config.own_time_gap => config.time_gap_s.min(g),
        _ => config.time_gap_s,
    };
    let mut y = vec![path[0][1]; n];
    let mut v = vec![speed0; n];
    let mut leaders: Vec<(usize, f32, f32)> = Vec::new();
    let mut accel_prev = match free {
        Free::Learned => (learned_speed(1) - speed0) / DT_S,
        Free::Idm { .. } => 0.0,
    };
    let mut reaction: Option<Reaction> = None;
    let mut max_decel = 0.0f32;
    for k in 1..n {
        let seen = (k - 1).saturating_sub(delay);
        // IDM's interaction term, a_max (s*/s)^2, against every vehicle ahead: the one that
        // asks the most is answered. The nearest one alone would not do: a lower level's
        // prediction of the car in between may drive through the one beyond it.
        leaders.clear();
        if k > first_answer {
            leaders.extend(ahead_of(seen, y[seen]));
        }
        // Whether j is answered over the room of the vehicles queued between (ahead of the
        // follower now, behind j now), and those vehicles.
        let anticipated = |j: usize| match config.multi_anticipation {
            MultiAnticipation::Off => false,
            MultiAnticipation::Braking => braked_by[j].is_some_and(|b| b <= seen),
            MultiAnticipation::Always => true,
        };
        let between = |j: usize| {
            let (others, y_j, y_own) = (&others, others[j].path[0][1], path[0][1]);
            leaders.iter().filter(move |&&(m, _, _)| m != j && (y_own..y_j).contains(&others[m].path[0][1])).map(|&(m, _, _)| m)
        };
        let queued = |j: usize| -> f32 {
            if !anticipated(j) {
                return 0.0;
            }
            between(j).map(|m| others[m].size.0 + s0).sum()
        };
        // IDM's interaction term for leader j; at the trigger gap where j triggered the answer
        // and `at_trigger` (easing off for a plan uses the own gap).
        let term = |j: usize, s: f32, v_lead: f32, at_trigger: bool| {
            let s = s - queued(j);
            let dv = v[seen] - v_lead;
            let t = if at_trigger && trigger == Some(j) { t_gap.max(config.trigger_time_gap_s) } else { t_gap };
            let s_star = s0 + (v[seen] * t + v[seen] * dv / (2.0 * (a_max * b_comf).sqrt())).max(0.0);
            (j, if s <= 0.0 { f32::INFINITY } else { a_max * (s_star / s).powi(2) })
        };
        let interaction =
            leaders.iter().filter(|&&(j, _, _)| asks.is_empty() || asks[j]).map(|&(j, s, v_lead)| term(j, s, v_lead, true)).max_by(|a, b| a.1.total_cmp(&b.1));
        let easing = eases_off_for.and_then(|p| leaders.iter().find(|l| l.0 == p)).map(|&(j, s, v_lead)| term(j, s, v_lead, false));
        if let Some((j, _)) = easing {
            read[j] = true;
        }
        // What this step's answer read: the vehicle that asks the most and those its room
        // counts. Without any other, the rest ask no more (fewer queued ahead of one only
        // widen its room), so the same one asks the most.
        if let Some((j, _)) = interaction {
            read[j] = true;
            if anticipated(j) {
                between(j).for_each(|m| read[m] = true);
            }
        }
        let braking = |a: f32| a.max(-b_max).max(accel_prev - jerk * DT_S);
        let (vk, answered) = match free {
            Free::Learned => {
                let v_free = learned_speed(k);
                // After an answer, back to the learned speed no faster than IDM's acceleration (or
                // the learned path's own, where higher); a path never answered is unchanged.
                let a_learned = (v_free - learned_speed(k - 1)) / DT_S;
                let v_recover = v_free.min(v[k - 1] + a_learned.max(a_max) * DT_S);
                // IDM+ (the min form): the learned path is the free-road behaviour; easing off for
                // a plan cutting in, IDM's own form with the learned acceleration as the free term.
                let follow = interaction.map(|(j, int)| (j, (v[k - 1] + braking(a_max - int) * DT_S).max(0.0)));
                let ease = easing.map(|(j, int)| (j, (v[k - 1] + braking(a_learned - int) * DT_S).max(0.0)));
                match [follow, ease].into_iter().flatten().min_by(|a, b| a.1.total_cmp(&b.1)) {
                    Some((j, v_follow)) if v_follow < v_recover => (v_follow, Some(j)),
                    _ => (v_recover, None),
                }
            }
            Free::Idm { desired } => {
                let a_free = a_max * (1.0 - (v[k - 1] / desired.max(1.0)).powi(4));
                let a = braking(a_free - interaction.map_or(0.0, |(_, int)| int));
                ((v[k - 1] + a * DT_S).max(0.0), interaction.filter(|(_, int)| *int > 0.0).map(|(j, _)| j))
            }
        };
        if let (None, Some(j)) = (reaction, answered) {
            reaction = Some(Reaction { to: others[j].id, from_step: k - 1, max_decel_mps2: 0.0, shift_m: 0.0, to_plan });
        }
        // Until the first answer a learned path is kept to the bit.
        y[k] = match (free, reaction) {
            (Free::Learned, None) => path[k][1],
            _ => y[k - 1] + vk * DT_S,
        };
        v[k] = vk;
        accel_prev = (vk - v[k - 1]) / DT_S;
        max_decel = max_decel.max(-accel_prev * M_PER_FT);
    }
    if let Some(r) = reaction.as_mut() {
        r.max_decel_mps2 = max_decel;
        r.shift_m = (path[n - 1][1] - y[n - 1]) * M_PER_FT;
    }
    Answer { y, reaction, read }
}

/// What a path held clear of a side touch keeps between the two (feet, about 10 cm): each
/// vehicle holds clear of the other as it reads it, which can differ from the path drawn
/// for it by a few centimetres.
const SIDE_CLEARANCE_FT: f32 = 0.3;

/// `steps` (a path's 25 means, along `path`'s steps 1..=25) held clear of side touches with
/// `others` ([`ReactionConfig::side_touch_m`]): at each step where the footprint of `size`
/// would meet one of theirs by at most `touch` feet across the road, moved that much (and
/// [`SIDE_CLEARANCE_FT`]) away from it. The vehicle touched first, if any.
fn clear_side_touches(steps: &mut [Gaussian], size: (f32, f32), others: &[&Other], touch: f32) -> Option<(u32, usize)> {
    let mut first = None;
    for (k, g) in steps.iter_mut().enumerate() {
        for o in others {
            let q = o.path[k + 1];
            let depth = lateral_depth(g.mean, size.1, q, o.size.1);
            if depth > 0.0 && depth <= touch && g.mean[0] != q[0] && footprints_overlap(g.mean, size, q, o.size) {
                g.mean[0] += (depth + SIDE_CLEARANCE_FT).copysign(g.mean[0] - q[0]);
                first = first.or(Some((o.id, k)));
            }
        }
    }
    first
}

/// Every agent's prediction among `others` as a vehicle a follower may answer (None without
/// a full one): built once per batch, since a batch's followers share most of their leaders.
fn as_others(config: &ReactionConfig, scene: &Scene, others: &[Option<&Prediction>]) -> Vec<Option<Other>> {
    (scene.agents.iter().zip(others).enumerate())
        .map(|(index, (a, p))| {
            let p = (*p).filter(|p| p.steps.len() == FUT_LEN)?;
            let learned = p.lat_probs.is_some();
            let cv = !learned && !super::plan::is_plan(p);
            let mut path = path(a, &p.steps);
            if cv {
                match config.periphery {
                    PeripheryRead::Path | PeripheryRead::Entered => {}
                    PeripheryRead::Lane => path.iter_mut().for_each(|q| q[0] = a.position()[0]),
                    PeripheryRead::Off => return None,
                }
            }
            let anticipated = !(cv && config.periphery == PeripheryRead::Entered);
            let (is_answer, answers_plan) = (p.reaction.is_some(), p.reaction.is_some_and(|r| r.to_plan));
            let planned = super::plan::is_plan(p);
            Some(Other { anticipated, is_answer, planned, answers_plan, ..Other::new(a.id, index, footprint_ft(a), path, super::cv::speed_ft_s(a), learned) })
        })
        .collect()
}

/// The others an agent may answer: those of its [`candidates`] with a prediction (`pool`: [`as_others`]).
fn leaders_of<'a>(candidates: &[usize], pool: &'a [Option<Other>]) -> Vec<&'a Other> {
    candidates.iter().filter_map(|&j| pool[j].as_ref()).collect()
}

/// The physical reference: agent `i` driven by the Intelligent Driver Model alone (free-road
/// term toward `desired_mps`, interaction with the leaders among the others' predictions
/// `others`), its lane kept. 25 positions from t + 0.2 s (feet).
pub fn idm_reference(config: &ReactionConfig, scene: &Scene, i: usize, others: &[Option<&Prediction>], desired_mps: f32) -> Vec<[f32; 2]> {
    let agent = &scene.agents[i];
    let speed0 = super::cv::speed_ft_s(agent);
    let p = agent.position();
    let lane: Vec<[f32; 2]> = vec![p; FUT_LEN + 1];
    let free = Free::Idm { desired: desired_mps / M_PER_FT };
    let y = drive(config, footprint_ft(agent), &lane, speed0, free, &leaders_of(&candidates(scene, i, config), &as_others(config, scene, others))).y;
    y[1..].iter().map(|&yk| [p[0], yk]).collect()
}

impl Reactive<'_> {
    /// `pred` (of agent `i`, whose [`candidates`] are `near`) made to answer the others'
    /// predictions in `batch` (steps shifted along the road, all modes too).
    fn react(&self, scene: &Scene, i: usize, near: &[usize], pred: &mut Prediction, batch: &Batch) {
        let agent = &scene.agents[i];
        // Not the vehicles queued behind it now: one comes ahead only where its lower-level
        // (or not yet answered) path drives through this one, which then is no leader.
        let (front, width) = (agent.position(), footprint_ft(agent).1);
        let leaders: Vec<&Other> = leaders_of(near, &batch.pool).into_iter().filter(|o| !queued_behind(o, front, width)).collect();
        if leaders.is_empty() || pred.steps.len() != FUT_LEN {
            return;
        }
        let speed0 = super::cv::speed_ft_s(agent);
        let size = footprint_ft(agent);
        let paths: Vec<Vec<[f32; 2]>> = std::iter::once(&pred.steps).chain(pred.modes.iter().map(|m| &m.steps)).map(|s| path(agent, s)).collect();
        let leaders = leaders_answering(&self.config, leaders, size, &paths.iter().map(Vec::as_slice).collect::<Vec<_>>(), batch);
        let apply = |steps: &mut Vec<Gaussian>, own: &[[f32; 2]]| {
            // Only those that can reach this path are read (the same answer, at less cost).
            let rear = lowest_rear(&[own], size.0);
            let reaching: Vec<&Other> = leaders.iter().map(|o| o.as_ref()).filter(|o| can_reach(o, rear, size.1, &[own])).collect();
            let Answer { y, reaction: r, .. } = drive(&self.config, size, own, speed0, Free::Learned, &reaching);
            if r.is_some() {
                for (g, &yk) in steps.iter_mut().zip(&y[1..]) {
                    g.mean[1] = yk;
                }
            }
            r
        };
        pred.reaction = apply(&mut pred.steps, &paths[0]);
        for (m, own) in pred.modes.iter_mut().zip(&paths[1..]) {
            apply(&mut m.steps, own);
        }
        if self.config.side_touch_m > 0.0 {
            // Only the vehicle behind holds clear (now, front to front; ties by id): where both
            // did, each read the other's held path at the level above, neither held, and they met.
            let ahead_of = |o: &Other| o.path[0][1] > front[1] || (o.path[0][1] == front[1] && o.id > agent.id);
            let touch = self.config.side_touch_m / M_PER_FT;
            let others: Vec<&Other> = leaders.iter().map(|o| o.as_ref()).filter(|o| ahead_of(o)).collect();
            // A lateral hold of under `touch` is no answer (no `reaction`): for the levels above
            // the path stays the learned one (`LeadersLevel::Fresh`).
            clear_side_touches(&mut pred.steps, size, &others, touch);
            for m in &mut pred.modes {
                clear_side_touches(&mut m.steps, size, &others, touch);
            }
        }
    }
}

impl Policy for Reactive<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        let mut out = self.predictions_of(self.inner, scene, targets, others)?;
        let near: Vec<Vec<usize>> = targets.iter().map(|&i| candidates(scene, i, &self.config)).collect();
        let pool = match self.config.leaders_level {
            LeadersLevel::Below => as_others(&self.config, scene, others),
            LeadersLevel::Same | LeadersLevel::Fresh => {
                // The learned vehicles the targets may answer, at this level: the targets' own
                // learned predictions, and those of the rest (a plan update's agents not
                // recomputed: from the memo, their inputs unchanged).
                let fresh = self.config.leaders_level == LeadersLevel::Fresh;
                let learned = |j: usize| others[j].is_some_and(|p| p.lat_probs.is_some());
                let at_this_level = |j: usize| learned(j) && !(fresh && others[j].is_some_and(|p| p.reaction.is_some()));
                let mut in_batch = vec![false; scene.len()];
                targets.iter().for_each(|&i| in_batch[i] = true);
                let mut rest: Vec<usize> = near.iter().flatten().copied().filter(|&j| !in_batch[j] && learned(j)).collect();
                rest.sort_unstable();
                rest.dedup();
                let rest_predictions = self.predictions_of(self.leaders, scene, &rest, others)?;
                let network_at_this_level = || targets.iter().zip(&out).chain(rest.iter().zip(&rest_predictions));
                let mut at_level: Vec<Option<&Prediction>> = others.to_vec();
                for (&i, p) in network_at_this_level().filter(|&(&i, _)| at_this_level(i)) {
                    at_level[i] = Some(p);
                }
                let mut pool = as_others(&self.config, scene, &at_level);
                // Read as the level below's answer, re-driven from this level's network path.
                for (&i, p) in network_at_this_level().filter(|&(&i, _)| learned(i) && !at_this_level(i)) {
                    if let Some(o) = pool[i].as_mut() {
                        o.fresh_path = Some(path(&scene.agents[i], &p.steps));
                    }
                }
                pool
            }
        };
        let batch = Batch::new(pool);
        for ((&i, near), p) in targets.iter().zip(&near).zip(&mut out) {
            self.react(scene, i, near, p, &batch);
        }
        Ok(out)
    }

    fn reads(&self, scene: &Scene, i: usize) -> Vec<usize> {
        // Marked, then listed in order (sorted and unique without a sort: the scheduler asks
        // this of every agent at every level of a plan update).
        let mut read = vec![false; scene.len()];
        self.inner.reads(scene, i).into_iter().for_each(|j| read[j] = true);
        for j in candidates(scene, i, &self.config) {
            read[j] = true;
            if self.config.leaders_level != LeadersLevel::Below {
                // A leader's learned prediction at this level reads its own grid.
                self.leaders.reads(scene, j).into_iter().for_each(|n| read[n] = true);
            }
        }
        (0..scene.len()).filter(|&j| read[j]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A learned leader on `path`, its current speed that of the path's first step.
    fn other(id: u32, path: Vec<[f32; 2]>) -> Other {
        Other::new(id, id as usize, CAR, path.clone(), speed_at(&path, 1), true)
    }

    fn straight(y0: f32, v_ft: f32) -> Vec<[f32; 2]> {
        (0..=FUT_LEN).map(|k| [6.0, y0 + v_ft * DT_S * k as f32]).collect()
    }

    fn stopping(y0: f32, v_ft: f32, decel_ft: f32) -> Vec<[f32; 2]> {
        (0..=FUT_LEN)
            .map(|k| {
                let t = (k as f32 * DT_S).min(v_ft / decel_ft);
                [6.0, y0 + v_ft * t - 0.5 * decel_ft * t * t]
            })
            .collect()
    }

    const CAR: (f32, f32) = (DEFAULT_LENGTH_FT, DEFAULT_WIDTH_FT);

    /// The lateral position (feet) at step k of a car moving from the next lane (x = 18) into
    /// ours (x = 6) over `over` steps from step `from`.
    fn moving_in(k: usize, from: f32, over: f32) -> f32 {
        18.0 - 12.0 * ((k as f32 - from) / over).clamp(0.0, 1.0)
    }

    impl Batch {
        /// A batch of `others`, each at its index.
        fn of(others: &[Other]) -> Self {
            let mut pool = vec![None; others.iter().map(|o| o.index + 1).max().unwrap_or(0)];
            others.iter().for_each(|o| pool[o.index] = Some(o.clone()));
            Batch::new(pool)
        }
    }

    #[test]
    fn a_side_touch_is_held_clear_sideways_and_a_cut_in_answered_along_the_road() {
        let v = 20.0 / M_PER_FT;
        // A car in the next lane, its centre 5.9 ft across (widths 6: a touch of 0.1 ft), passed.
        let beside = other(1, (0..=FUT_LEN).map(|k| [11.9, 10.0 + v * 0.5 * DT_S * k as f32]).collect());
        let mut steps: Vec<Gaussian> = straight(0.0, v)[1..].iter().map(|&mean| Gaussian { mean, sigma_x: 1.0, sigma_y: 1.0, rho: 0.0 }).collect();
        let touched = clear_side_touches(&mut steps, CAR, &[&beside], 0.3 / M_PER_FT);
        assert_eq!(touched.map(|(id, _)| id), Some(1));
        for (k, g) in steps.iter().enumerate() {
            assert!(!footprints_overlap(g.mean, CAR, beside.path[k + 1], CAR), "step {k}: still touching");
            assert!(g.mean[0] <= 6.0 && g.mean[0] > 5.5, "step {k}: held to its own side by the touch and the clearance only: {:?}", g.mean);
        }
        // Along the road it is no leader: a car passing in the next lane whose side touches
        // the corridor is not braked for (IDM's gap to it is negative: emergency braking).
        let passing = other(3, (0..=FUT_LEN).map(|k| [11.9, 10.0 + v * 1.5 * DT_S * k as f32]).collect());
        let (touching, off) = (ReactionConfig::default(), ReactionConfig { side_touch_m: 0.0, ..Default::default() });
        let braked = drive(&off, CAR, &straight(0.0, v), v, Free::Learned, std::slice::from_ref(&passing)).reaction;
        assert!(braked.is_some_and(|r| r.max_decel_mps2 > 7.0), "off: {braked:?}");
        assert!(drive(&touching, CAR, &straight(0.0, v), v, Free::Learned, std::slice::from_ref(&passing)).reaction.is_none());
        // One 2 ft into the lane is a cut-in, left to the longitudinal answer.
        let cutting = other(2, (0..=FUT_LEN).map(|k| [10.0, 10.0 + v * 0.5 * DT_S * k as f32]).collect());
        let mut kept: Vec<Gaussian> = straight(0.0, v)[1..].iter().map(|&mean| Gaussian { mean, sigma_x: 1.0, sigma_y: 1.0, rho: 0.0 }).collect();
        assert_eq!(clear_side_touches(&mut kept, CAR, &[&cutting], 0.3 / M_PER_FT), None);
        assert!(kept.iter().all(|g| g.mean[0] == 6.0));
        let cutting_in = other(4, (0..=FUT_LEN).map(|k| [10.0, 10.0 + v * 1.5 * DT_S * k as f32]).collect());
        assert!(drive(&touching, CAR, &straight(0.0, v), v, Free::Learned, &[cutting_in]).reaction.is_some(), "a cut-in is answered");
    }

    #[test]
    fn footprints_overlap_only_where_both_axes_do() {
        assert!(footprints_overlap([0.0, 100.0], CAR, [0.0, 90.0], CAR), "10 ft apart, 15 ft long");
        assert!(!footprints_overlap([0.0, 100.0], CAR, [0.0, 84.0], CAR), "16 ft apart");
        assert!(!footprints_overlap([0.0, 100.0], CAR, [12.0, 100.0], CAR), "the next lane");
        assert!(footprints_overlap([0.0, 100.0], CAR, [5.0, 100.0], CAR), "5 ft across, 6 ft wide");
    }

    #[test]
    fn a_follower_stops_behind_a_braking_leader_within_the_tyres_limit() {
        let v = 30.0 / M_PER_FT; // 30 m/s
        for gap_m in [5.0f32, 15.0, 30.0, 50.0] {
            let lead_y = gap_m / M_PER_FT + DEFAULT_LENGTH_FT;
            let lead = other(1, stopping(lead_y, v, 6.0 / M_PER_FT));
            let learned = straight(0.0, v); // the learned path drives on
            let Answer { y, reaction: r, .. } = drive(&ReactionConfig::default(), CAR, &learned, v, Free::Learned, &[lead]);
            let r = r.expect("it reacts");
            assert_eq!(r.to, 1);
            let lead_path = stopping(lead_y, v, 6.0 / M_PER_FT);
            if gap_m >= 15.0 {
                let hit = y.iter().zip(&lead_path).position(|(&yk, &b)| footprints_overlap([6.0, yk], CAR, b, CAR));
                assert_eq!(hit, None, "gap {gap_m} m: overlap");
            }
            let decel: Vec<f32> = (2..y.len()).map(|k| -((y[k] - y[k - 1]) - (y[k - 1] - y[k - 2])) / (DT_S * DT_S) * M_PER_FT).collect();
            assert!(decel.iter().all(|&d| d <= 8.0 + 1e-3), "gap {gap_m} m: braking beyond the limit: {decel:?}");
            assert!((r.max_decel_mps2 - decel.iter().cloned().fold(0.0, f32::max)).abs() < 0.6);
            assert!(y.windows(2).all(|w| w[1] >= w[0] - 1e-4), "never backwards");
        }
    }

    #[test]
    fn the_idm_reference_follows_a_stopping_leader_and_drives_free_without_one() {
        let v = 25.0 / M_PER_FT;
        let lead_y = 40.0 / M_PER_FT + DEFAULT_LENGTH_FT;
        let lead = other(1, stopping(lead_y, v, 3.0 / M_PER_FT));
        let lane = vec![[6.0, 0.0]; FUT_LEN + 1];
        let cfg = ReactionConfig::default();
        let Answer { y, reaction: r, .. } = drive(&cfg, CAR, &lane, v, Free::Idm { desired: 33.0 / M_PER_FT }, &[lead]);
        assert_eq!(r.map(|r| r.to), Some(1));
        let gap_m = (stopping(lead_y, v, 3.0 / M_PER_FT)[FUT_LEN][1] - DEFAULT_LENGTH_FT - y[FUT_LEN]) * M_PER_FT;
        assert!((2.0..25.0).contains(&gap_m), "behind the slowing leader at a following gap: {gap_m} m");
        assert!(y[FUT_LEN] - y[FUT_LEN - 1] < v * DT_S * 0.8, "and slower than it was");
        let Answer { y: free, reaction: none, .. } = drive(&cfg, CAR, &lane, v, Free::Idm { desired: 33.0 / M_PER_FT }, &[] as &[Other]);
        assert!(none.is_none() && free[FUT_LEN] > v * 5.0, "accelerates toward its desired speed");
    }

    #[test]
    fn a_safe_learned_path_is_kept_exactly() {
        let v = 20.0 / M_PER_FT;
        let lead = other(1, straight(400.0, v));
        let learned = stopping(0.0, v, 1.0 / M_PER_FT);
        let Answer { y, reaction: r, .. } = drive(&ReactionConfig::default(), CAR, &learned, v, Free::Learned, &[lead]);
        assert!(r.is_none());
        assert!(y.iter().zip(&learned).all(|(a, b)| *a == b[1]));
        // Following closely but never closer than the minimum gap is kept too: the data's.
        let close = other(3, straight(3.0 / M_PER_FT + DEFAULT_LENGTH_FT, v));
        let Answer { y, reaction: r, .. } = drive(&ReactionConfig::default(), CAR, &straight(0.0, v), v, Free::Learned, &[close]);
        assert!(r.is_none() && y.iter().zip(&straight(0.0, v)).all(|(a, b)| *a == b[1]), "a 3 m gap at an equal speed is kept");
        // A 1 m gap is answered under the default rule (under IDM's 2 m minimum gap), kept
        // where only meeting the vehicle ahead is answered (unsafe_gap_m 0).
        let tight = other(4, straight(1.0 / M_PER_FT + DEFAULT_LENGTH_FT, v));
        assert!(drive(&ReactionConfig::default(), CAR, &straight(0.0, v), v, Free::Learned, std::slice::from_ref(&tight)).reaction.is_some());
        let meet_only = ReactionConfig { unsafe_gap_m: 0.0, ..Default::default() };
        assert!(drive(&meet_only, CAR, &straight(0.0, v), v, Free::Learned, &[tight]).reaction.is_none());
        // A leader 60 m ahead braking at 3 m/s² from the same speed, a learned path that keeps
        // its speed and stays 18 m behind it at 5 s: kept, unless brake lights are answered
        // (the default), and kept under a leader braking at 2 m/s², below the cue.
        let (vb, braking) = (25.0 / M_PER_FT, other(5, stopping(60.0 / M_PER_FT + DEFAULT_LENGTH_FT, 25.0 / M_PER_FT, 3.0 / M_PER_FT)));
        let slowing = straight(0.0, vb);
        let no_cue = ReactionConfig { brake_cue_mps2: 0.0, ..Default::default() };
        assert!(drive(&no_cue, CAR, &slowing, vb, Free::Learned, std::slice::from_ref(&braking)).reaction.is_none());
        let cue = ReactionConfig::default();
        let Answer { y, reaction: r, .. } = drive(&cue, CAR, &slowing, vb, Free::Learned, &[braking]);
        assert!(r.is_some_and(|r| r.to == 5) && y[FUT_LEN] < slowing[FUT_LEN][1], "the brake lights are answered: {r:?}");
        let gentle = other(6, stopping(60.0 / M_PER_FT + DEFAULT_LENGTH_FT, 25.0 / M_PER_FT, 2.0 / M_PER_FT));
        assert!(drive(&cue, CAR, &slowing, vb, Free::Learned, std::slice::from_ref(&gentle)).reaction.is_none());
        // The same gentle braking by an answer shows brake lights where answers' lights are on.
        let gentle_answer = Other { is_answer: true, ..gentle.clone() };
        assert!(drive(&cue, CAR, &slowing, vb, Free::Learned, std::slice::from_ref(&gentle_answer)).reaction.is_none());
        let answer_cue = ReactionConfig { answer_cue_mps2: 0.5, ..Default::default() };
        assert!(drive(&answer_cue, CAR, &slowing, vb, Free::Learned, &[gentle]).reaction.is_none(), "not an answer");
        assert!(drive(&answer_cue, CAR, &slowing, vb, Free::Learned, &[gentle_answer]).reaction.is_some_and(|r| r.to == 6));
        // A vehicle in the next lane is nobody's leader.
        let beside = other(2, straight(20.0, 0.0).into_iter().map(|p| [p[0] + 12.0, p[1]]).collect());
        assert!(drive(&ReactionConfig::default(), CAR, &straight(0.0, v), v, Free::Learned, &[beside]).reaction.is_none());
    }

    #[test]
    fn a_vehicle_cutting_in_is_answered_once_it_is_about_to_enter() {
        let v = 25.0 / M_PER_FT;
        // A slower car 20 m ahead moves from the next lane into ours over steps 5..10.
        let cut: Vec<[f32; 2]> = (0..=FUT_LEN).map(|k| [moving_in(k, 5.0, 5.0), 20.0 / M_PER_FT + 20.0 / M_PER_FT * DT_S * k as f32]).collect();
        let Answer { y, reaction: r, .. } = drive(&ReactionConfig::default(), CAR, &straight(0.0, v), v, Free::Learned, &[other(7, cut.clone())]);
        let r = r.expect("it answers the cut-in");
        assert_eq!(r.to, 7);
        // It is in the lane from step 8 (t + 1.8 s; half a lane across), seen 2 s before:
        // answered from the start.
        assert_eq!(r.from_step, 0, "answered at step {}", r.from_step);
        // Without the anticipation it is answered only once it is in.
        let late = ReactionConfig { anticipation_s: 0.0, ..Default::default() };
        let Answer { reaction: r, .. } = drive(&late, CAR, &straight(0.0, v), v, Free::Learned, &[other(7, cut)]);
        assert!(r.unwrap().from_step >= 7);
        assert!(y[FUT_LEN] < straight(0.0, v)[FUT_LEN][1] - 5.0);
    }

    #[test]
    fn a_car_cutting_in_closer_than_the_desired_gap_is_answered_though_the_learned_path_keeps_clear() {
        let (v, slower) = (20.0 / M_PER_FT, 17.0 / M_PER_FT);
        // A car 3 m/s slower moves from the next lane into ours over steps 5..15, `gap_m`
        // ahead bumper to bumper: the learned path (our speed kept) closes on it by 15 m in the
        // 5 s and never comes under 2 m behind it.
        let ahead = |gap_m: f32, x: &dyn Fn(usize) -> f32| -> Vec<[f32; 2]> {
            (0..=FUT_LEN).map(|k| [x(k), gap_m / M_PER_FT + DEFAULT_LENGTH_FT + slower * DT_S * k as f32]).collect()
        };
        let cut = |gap_m: f32| ahead(gap_m, &|k| moving_in(k, 5.0, 10.0));
        let learned: Vec<[f32; 2]> = straight(0.0, v).into_iter().map(|p| [6.0, p[1]]).collect();
        let run = |config: &ReactionConfig, path: Vec<[f32; 2]>| drive(config, CAR, &learned, v, Free::Learned, &[other(7, path)]);
        let off = ReactionConfig { cut_in_gap_s: 0.0, ..Default::default() };
        let on = ReactionConfig { cut_in_gap_s: 1.0, ..Default::default() };
        assert!(run(&off, cut(20.0)).reaction.is_none(), "without the cut-in rule a path that keeps clear is kept");
        // 20 m, closing to 5 m, is under the desired gap (2 m + 1 s of 20 m/s): answered as IDM
        // answers it (its closing term brakes at about 4 m/s² at first), not at the tyres' limit.
        let Answer { y, reaction, .. } = run(&on, cut(20.0));
        let r = reaction.expect("the cut-in is answered");
        assert_eq!(r.to, 7);
        assert!(r.shift_m > 1.0 && r.max_decel_mps2 < 5.0, "eases off: {r:?}");
        assert!(y.iter().zip(&learned).all(|(a, b)| *a <= b[1]), "an answer only holds a path back");
        // 60 m ahead (45 m at 5 s) asks for nothing: the learned path is kept to the bit.
        let Answer { y, reaction, .. } = run(&on, cut(60.0));
        assert!(reaction.is_none() && y.iter().zip(&learned).all(|(a, b)| *a == b[1]));
        // The same car already in the lane is no cut-in: the learned following is the data's.
        assert!(run(&on, ahead(20.0, &|_| 6.0)).reaction.is_none());
    }

    #[test]
    fn a_plan_cutting_in_far_ahead_is_eased_off_for_as_idm_does_and_a_learned_one_is_not() {
        // 40 m ahead, at the same 15 m/s, a car moves in from the next lane over steps 2..8:
        // the learned path behind never comes near it.
        let v = 15.0 / M_PER_FT;
        let cut: Vec<[f32; 2]> = (0..=FUT_LEN).map(|k| [moving_in(k, 2.0, 6.0), 40.0 / M_PER_FT + DEFAULT_LENGTH_FT + v * DT_S * k as f32]).collect();
        let learned = straight(0.0, v);
        let shift_m = |config: ReactionConfig, o: &Other| {
            (learned[FUT_LEN][1] - drive(&config, CAR, &learned, v, Free::Learned, std::slice::from_ref(o)).y[FUT_LEN]) * M_PER_FT
        };
        let plan = Other { learned: false, planned: true, ..other(7, cut.clone()) };
        let when_unsafe = ReactionConfig { plan_cut_in: PlanCutIn::WhenUnsafe, ..Default::default() };
        assert_eq!(shift_m(when_unsafe, &plan), 0.0, "IDM+'s min form brakes only inside the desired gap");
        // IDM at the own time gap (none ahead: T = 1 s): s* = 2 + 15 * 1 = 17 m against 40 m,
        // so about 0.18 m/s^2 off at first, less as the gap opens: about 2 m in 5 s.
        let eased = shift_m(ReactionConfig::default(), &plan);
        assert!((1.5..2.5).contains(&eased), "eased off {eased} m");
        // A learned car cutting in the same way is the data's: its follower's path is kept.
        assert_eq!(shift_m(ReactionConfig::default(), &other(7, cut)), 0.0);
    }

    #[test]
    fn the_own_gap_is_measured_in_the_lane_and_a_plan_cutting_in_is_answered_at_the_trigger_gap() {
        let (v, slower) = (20.0 / M_PER_FT, 17.0 / M_PER_FT);
        // 8 m ahead, 3 m/s slower, a car moves in from the next lane over steps 2..8; with the
        // anticipation it is the vehicle ahead from now, at a time gap of 0.3 s (8 m less the
        // 2 m minimum gap, at 20 m/s).
        let cut: Vec<[f32; 2]> = (0..=FUT_LEN).map(|k| [moving_in(k, 2.0, 6.0), 8.0 / M_PER_FT + DEFAULT_LENGTH_FT + slower * DT_S * k as f32]).collect();
        let learned = straight(0.0, v);
        let shift = |config: ReactionConfig, o: &Other| {
            let a = drive(&config, CAR, &learned, v, Free::Learned, std::slice::from_ref(o));
            (a.reaction.map(|r| r.to), learned[FUT_LEN][1] - a.y[FUT_LEN])
        };
        let cut_in = other(7, cut);
        let (to, own) = shift(ReactionConfig::default(), &cut_in);
        assert_eq!(to, Some(7));
        // Measured to the vehicles in the lane now (the default), the own gap is not the
        // cut-in's 0.3 s: with no leader in the lane it is the textbook's, and the cut-in is
        // answered at it; measured to one about to enter too, it is 0.3 s.
        let (_, entering) = shift(ReactionConfig { own_gap_to: OwnGapTo::Entering, ..Default::default() }, &cut_in);
        let (_, textbook) = shift(ReactionConfig { own_time_gap: false, ..Default::default() }, &cut_in);
        assert!(own > entering + 1.0 && own == textbook, "own {own}, entering {entering}, textbook {textbook}");
        // A trigger gap of 2 s opens a wider gap to a plan that cuts in, not to a learned path
        // that does: the data's drivers accept short gaps after a cut-in. (Here the plan is
        // answered as any vehicle, in IDM+'s min form; easing off for it: the test above.)
        let base = ReactionConfig { plan_cut_in: PlanCutIn::WhenUnsafe, ..Default::default() };
        let trigger_gap = ReactionConfig { trigger_time_gap_s: 2.0, ..base };
        assert_eq!(shift(trigger_gap, &cut_in).1, own);
        let plan_cut_in = Other { learned: false, planned: true, ..cut_in.clone() };
        let (_, trigger) = shift(trigger_gap, &plan_cut_in);
        assert!(trigger > own + 1.0, "trigger {trigger} against {own}");
        // The default (1.25 s) holds a plan cutting in further back than the own gap does
        // (off), and less far than 2 s.
        let shipped = shift(base, &plan_cut_in).1;
        let off = shift(ReactionConfig { trigger_time_gap_s: 0.0, ..base }, &plan_cut_in).1;
        assert!(off < shipped && shipped < trigger, "off {off}, shipped {shipped}, 2 s {trigger}");
        // For answers to a plan only, the plan's own follower keeps its own gap.
        let answers_only = ReactionConfig { trigger_from: TriggerFrom::Answer, ..trigger_gap };
        assert_eq!(shift(answers_only, &plan_cut_in).1, own);
        // A leader 1 m ahead braking hard is answered at the driver's own gap, whatever the
        // trigger gap; at the trigger gap where its braking answers a plan.
        let hard = other(5, stopping(1.0 / M_PER_FT + DEFAULT_LENGTH_FT, v, 4.0 / M_PER_FT));
        let (to, own) = shift(ReactionConfig::default(), &hard);
        assert!(to == Some(5) && own > 0.0);
        assert_eq!(shift(trigger_gap, &hard).1, own);
        let answering = Other { is_answer: true, ..hard.clone() };
        assert_eq!(shift(trigger_gap, &answering).1, own);
        let answering_plan = Other { is_answer: true, answers_plan: true, ..hard };
        let a = drive(&trigger_gap, CAR, &learned, v, Free::Learned, std::slice::from_ref(&answering_plan));
        assert!(learned[FUT_LEN][1] - a.y[FUT_LEN] > own + 0.5);
        let b = drive(&answers_only, CAR, &learned, v, Free::Learned, std::slice::from_ref(&answering_plan));
        assert_eq!(a.y, b.y);
        // Its answer answers the plan in turn.
        assert!(a.reaction.is_some_and(|r| r.to_plan));
    }

    #[test]
    fn answering_only_the_askers_leaves_out_a_leader_the_learned_path_keeps_clear_of() {
        let v = 20.0 / M_PER_FT;
        // A car 8 m ahead at 19 m/s moves in from the next lane over steps 12..18 (in the
        // corridor from step 16, 4.8 m ahead: under the 22 m desired gap), and a leader in the
        // lane 13 m ahead at our speed, which the learned path never comes within 2 m of.
        let cut: Vec<[f32; 2]> =
            (0..=FUT_LEN).map(|k| [moving_in(k, 12.0, 6.0), 8.0 / M_PER_FT + DEFAULT_LENGTH_FT + 19.0 / M_PER_FT * DT_S * k as f32]).collect();
        let leader = other(8, straight(13.0 / M_PER_FT + DEFAULT_LENGTH_FT, v));
        let askers = ReactionConfig { answer_against: AnswerAgainst::Askers, own_time_gap: false, ..Default::default() };
        let ahead = ReactionConfig { own_time_gap: false, ..Default::default() };
        let run = |config: &ReactionConfig, o: &[Other]| drive(config, CAR, &straight(0.0, v), v, Free::Learned, o);
        let alone = run(&askers, &[other(7, cut.clone())]);
        assert!(alone.reaction.is_some_and(|r| r.to == 7), "the cut-in is answered: {:?}", alone.reaction);
        assert_eq!(run(&askers, &[other(7, cut.clone()), leader.clone()]).y, alone.y, "the leader asked for nothing");
        // Against every vehicle ahead the leader, under the textbook 1 s gap, holds it back too.
        let both = run(&ahead, &[other(7, cut), leader]).y[FUT_LEN];
        assert!(both < alone.y[FUT_LEN] - 1.0, "{both} against {}", alone.y[FUT_LEN]);
    }

    #[test]
    fn closing_on_a_vehicle_that_slows_for_what_is_ahead_of_it_is_answered_inside_the_gap_kept_now() {
        let v = 20.0 / M_PER_FT;
        // 15 m ahead (0.65 s at 20 m/s, less the 2 m minimum gap) a vehicle slows at 1 m/s²,
        // under the brake cue; the learned path keeps 20 m/s and closes to 2.5 m at 5 s.
        let gentle = other(6, stopping(15.0 / M_PER_FT + DEFAULT_LENGTH_FT, v, 1.0 / M_PER_FT));
        let learned = straight(0.0, v);
        let on = ReactionConfig { answer_gap_s: 1.0, ..Default::default() };
        let run = |config: &ReactionConfig, o: &Other| drive(config, CAR, &learned, v, Free::Learned, std::slice::from_ref(o));
        // Its learned path is the data's: kept, with the rule or without.
        assert!(run(&on, &gentle).reaction.is_none() && run(&ReactionConfig::default(), &gentle).reaction.is_none());
        // Slowing as an answer (a reactive step slowed it for what is ahead of it), it is
        // answered where the rule is on: the follower eases off as the gap closes.
        let answer = Other { is_answer: true, ..gentle };
        assert!(run(&ReactionConfig { answer_gap_s: 0.0, ..Default::default() }, &answer).reaction.is_none());
        let Answer { y, reaction, .. } = run(&on, &answer);
        let r = reaction.expect("answered");
        assert!(r.to == 6 && r.shift_m > 0.5 && r.max_decel_mps2 < 2.5, "{r:?}");
        assert!(y.iter().zip(&learned).all(|(a, b)| *a <= b[1]));
    }

    #[test]
    fn a_vehicle_two_back_keeps_room_for_the_one_between() {
        // The ego stops from 25 m/s 20 m ahead of its follower; the follower's lower-level
        // (learned) path drives on through it; the vehicle two back, 15 m behind the follower,
        // answers the ego through it.
        let v = 25.0 / M_PER_FT;
        let ego_y = 20.0 / M_PER_FT + DEFAULT_LENGTH_FT;
        let ego = other(1, stopping(ego_y, v, 6.0 / M_PER_FT));
        let follower_y = 0.0;
        let follower = other(2, straight(follower_y, v));
        let own = straight(follower_y - 15.0 / M_PER_FT - DEFAULT_LENGTH_FT, v);
        let others = [ego, follower];
        // The follower, answering the ego, stops at least the minimum gap behind it.
        let Answer { y: y1, .. } = drive(&ReactionConfig::default(), CAR, &straight(follower_y, v), v, Free::Learned, &others[..1]);
        let stop_1 = y1[FUT_LEN];
        assert!(stop_1 <= others[0].path[FUT_LEN][1] - DEFAULT_LENGTH_FT - 1.9 / M_PER_FT, "{stop_1}");
        let Answer { y: y2, reaction: r, .. } = drive(&ReactionConfig::default(), CAR, &own, v, Free::Learned, &others);
        assert!(r.is_some());
        // With multi-anticipation it stops behind where the follower stops: no overlap.
        assert!(!footprints_overlap([6.0, y2[FUT_LEN]], CAR, [6.0, stop_1], CAR), "{} against the follower's {stop_1}", y2[FUT_LEN]);
        assert!(y2[FUT_LEN] <= stop_1 - DEFAULT_LENGTH_FT - 1.9 / M_PER_FT);
        // Without it, it answers the ego's gap alone and stops where the follower stands.
        let single = ReactionConfig { multi_anticipation: MultiAnticipation::Off, ..Default::default() };
        let Answer { y: y0, .. } = drive(&single, CAR, &own, v, Free::Learned, &others);
        assert!(footprints_overlap([6.0, y0[FUT_LEN]], CAR, [6.0, stop_1], CAR), "{} against {stop_1}", y0[FUT_LEN]);
        // Behind steady traffic (no brake lights) only `Always` counts the queue: a learned
        // path closing in on a follower that keeps 1 m behind its steady leader.
        let steady = [other(3, straight(1.0 / M_PER_FT + DEFAULT_LENGTH_FT, v)), other(2, straight(0.0, v))];
        let closing = straight(-20.0 / M_PER_FT, v * 1.3);
        let with =
            |m: MultiAnticipation| drive(&ReactionConfig { multi_anticipation: m, ..Default::default() }, CAR, &closing, v * 1.3, Free::Learned, &steady).y;
        assert_eq!(with(MultiAnticipation::Braking), with(MultiAnticipation::Off));
        assert_ne!(with(MultiAnticipation::Always), with(MultiAnticipation::Off));
    }

    #[test]
    fn a_vehicle_two_back_answers_the_one_between_as_it_answers_a_cut_in() {
        // A planned ego at 22 m/s cuts in (within 1 s) 8 m ahead of a follower at 25 m/s,
        // whose lower-level (learned) path drives on; the vehicle two back, 5 m behind the
        // follower at its speed, stays 2.5 m clear of the ego and of that path.
        // One deep (two deep, the cutting car, when learned, would answer the follower's
        // learned path driving on past it: see the two-deep test).
        let one_deep = ReactionConfig { leaders_depth: 1, ..Default::default() };
        let (v, v_ego) = (25.0 / M_PER_FT, 22.0 / M_PER_FT);
        let ego_y = 8.0 / M_PER_FT + DEFAULT_LENGTH_FT;
        let cut: Vec<[f32; 2]> = (0..=FUT_LEN).map(|k| [moving_in(k, 0.0, 5.0), ego_y + v_ego * DT_S * k as f32]).collect();
        let ego = Other { learned: false, ..other(1, cut) };
        let others = vec![ego, other(2, straight(0.0, v))];
        let own = straight(-5.0 / M_PER_FT - DEFAULT_LENGTH_FT, v);
        let answered = leaders_answering(&one_deep, others.iter().collect(), CAR, &[&own], &Batch::of(&others));
        // The plan is taken as given; the follower's path is its own answer to the cut-in.
        assert_eq!(answered[0].path, others[0].path);
        let Answer { y: y1, reaction: r1, .. } = drive(&one_deep, CAR, &others[1].path, v, Free::Learned, &others[..1]);
        assert!(r1.is_some_and(|r| r.to == 1));
        assert!(answered[1].path.iter().zip(&y1).all(|(p, y)| p[1] == *y));
        let meets = |y: &[f32]| (0..=FUT_LEN).any(|k| footprints_overlap([6.0, y[k]], CAR, [6.0, y1[k]], CAR));
        // Answering that, it never meets the follower; against the follower's learned path it does.
        let Answer { y: y2, .. } = drive(&one_deep, CAR, &own, v, Free::Learned, &answered);
        assert!(!meets(&y2), "meets the follower's answer");
        let Answer { y: y0, .. } = drive(&one_deep, CAR, &own, v, Free::Learned, &others);
        assert!(meets(&y0), "the learned path alone was enough here: the test shows nothing");
        // `given` answers the plan as `all` does, `off` nothing; were the cutting car a
        // learned path, `given` would leave the follower's path as it is.
        fn with<'a>(l: LeadersAnswer, o: &'a [Other], own: &[[f32; 2]]) -> Vec<Cow<'a, Other>> {
            leaders_answering(&ReactionConfig { leaders_answer: l, leaders_depth: 1, ..Default::default() }, o.iter().collect(), CAR, &[own], &Batch::of(o))
        }
        assert_eq!(with(LeadersAnswer::Given, &others, &own)[1].path, answered[1].path);
        assert_eq!(with(LeadersAnswer::Off, &others, &own)[1].path, others[1].path);
        let learned_cut = vec![other(1, others[0].path.clone()), others[1].clone()];
        assert_eq!(with(LeadersAnswer::Given, &learned_cut, &own)[1].path, others[1].path);
        assert_eq!(with(LeadersAnswer::All, &learned_cut, &own)[1].path, answered[1].path);
        // A follower two lanes over shares no corridor with either: nobody answers on its behalf.
        let far: Vec<[f32; 2]> = own.iter().map(|p| [p[0] + 24.0, p[1]]).collect();
        let for_far = leaders_answering(&one_deep, others.iter().collect(), CAR, &[&far], &Batch::of(&others));
        assert!(for_far.iter().zip(&others).all(|(a, b)| a.path == b.path));
    }

    #[test]
    fn a_leaders_answer_is_shared_only_with_followers_that_see_what_it_read() {
        // A learned leader 10 m ahead of two followers; 30 m ahead of it a vehicle stops. One
        // follower sees that vehicle, the other (its window cut short) does not. In one batch,
        // in either order, each gets the leader's answer to what it sees, as driven alone.
        let v = 25.0 / M_PER_FT;
        let leader = other(1, straight(10.0 / M_PER_FT + DEFAULT_LENGTH_FT, v));
        let stopping_car = other(2, stopping(40.0 / M_PER_FT + 2.0 * DEFAULT_LENGTH_FT, v, 6.0 / M_PER_FT));
        let own = straight(0.0, v);
        let config = ReactionConfig::default();
        let alone = |rest: &[Other]| drive(&config, CAR, &leader.path, leader.speed0, Free::Learned, rest).y;
        let (braked, as_given) = (alone(std::slice::from_ref(&stopping_car)), alone(&[]));
        assert_ne!(braked, as_given, "the leader answers the stopping car");
        let pool = [leader.clone(), stopping_car.clone()];
        for sees_first in [true, false] {
            let batch = Batch::of(&pool);
            for sees in [sees_first, !sees_first] {
                let seen: Vec<&Other> = if sees { pool.iter().collect() } else { vec![&pool[0]] };
                let y: Vec<f32> = leaders_answering(&config, seen, CAR, &[&own], &batch)[0].path.iter().map(|p| p[1]).collect();
                assert_eq!(y, if sees { braked.clone() } else { as_given.clone() }, "sees the stopping car: {sees}, first: {sees_first}");
            }
        }
    }

    #[test]
    fn two_deep_the_vehicle_ahead_is_answered_as_it_answers_its_own_leaders() {
        // A planned ego slows gently (under the brake cue) 12 m ahead of a queue of three at
        // 25 m/s whose learned paths drive on, each a little further right (the third shares
        // a corridor with the second only). The third answers the second: one deep, as the
        // second answers the first's learned path; two deep, as the second answers the
        // first's answer, which is what the second itself predicts. Only two deep does the
        // third stay clear of it.
        let right = |p: Vec<[f32; 2]>, x: f32| -> Vec<[f32; 2]> { p.into_iter().map(|q| [q[0] + x, q[1]]).collect() };
        let v = 25.0 / M_PER_FT;
        let at = |gap_m: f32, n: f32| n * (gap_m / M_PER_FT + DEFAULT_LENGTH_FT);
        let ego = Other { learned: false, ..other(1, stopping(at(12.0, 3.0), v, 2.0 / M_PER_FT)) };
        let (first, second) = (other(2, straight(at(12.0, 2.0), v)), other(3, right(straight(at(12.0, 1.0), v), 4.0)));
        let own = right(straight(0.0, v), 8.0);
        let pool = [ego, first, second];
        for depth in [1, 2] {
            let config = ReactionConfig { leaders_depth: depth, ..Default::default() };
            let batch = Batch::of(&pool);
            let answered = leaders_answering(&config, pool.iter().collect(), CAR, &[&own], &batch);
            let third = drive(&config, CAR, &own, v, Free::Learned, &answered).y;
            // The second's own prediction: its reactive step as a follower of the ego and the first.
            let its_leaders = leaders_answering(&config, pool[..2].iter().collect(), CAR, &[&pool[2].path], &batch);
            let second_own = drive(&config, CAR, &pool[2].path, pool[2].speed0, Free::Learned, &its_leaders).y;
            let meets = (0..=FUT_LEN).any(|k| footprints_overlap([14.0, third[k]], CAR, [10.0, second_own[k]], CAR));
            let as_answered: Vec<f32> = answered[2].path.iter().map(|p| p[1]).collect();
            // Two deep, the second as answered is its own prediction but where the first's
            // answer reads the second itself (in the second's own view it is not there).
            let apart = (0..=FUT_LEN).map(|k| (as_answered[k] - second_own[k]).abs()).fold(0.0, f32::max) * M_PER_FT;
            assert!(if depth == 2 { apart < 0.2 } else { apart > 3.0 }, "depth {depth}: the second as answered is {apart} m from its own prediction");
            assert_eq!(meets, depth == 1, "depth {depth}: the third meets the second's own prediction");
        }
    }

    #[test]
    fn a_leader_whose_level_below_answered_re_drives_its_fresh_path_and_keeps_behind_that_answer() {
        // The planned ego stops at 6 m/s² 12 m ahead of a learned vehicle. Its path as read
        // (the level below's answer) brakes at 3 m/s² from now; its network path at this
        // level drives on. On a follower's behalf it answers the fresh path, as its own step
        // does, and at each step keeps behind the level below's answer: the harder of the two.
        // Across the road it is where its fresh path is (half a foot over here).
        let v = 25.0 / M_PER_FT;
        let at = |gap_m: f32| gap_m / M_PER_FT + DEFAULT_LENGTH_FT;
        let ego = Other { learned: false, planned: true, ..other(1, stopping(at(12.0), v, 6.0 / M_PER_FT)) };
        let below = stopping(0.0, v, 3.0 / M_PER_FT);
        let fresh: Vec<[f32; 2]> = straight(0.0, v).into_iter().map(|p| [p[0] + 0.5, p[1]]).collect();
        let config = ReactionConfig::default();
        let own_answer = drive(&config, CAR, &fresh, v, Free::Learned, &[&ego]).y;
        let follower = straight(-at(10.0), v);
        for with_fresh in [false, true] {
            let first = Other { is_answer: true, fresh_path: with_fresh.then(|| fresh.clone()), ..other(2, below.clone()) };
            let pool = [ego.clone(), first];
            let batch = Batch::of(&pool);
            let answered = leaders_answering(&config, pool.iter().collect(), CAR, &[&follower], &batch);
            let as_answered: Vec<f32> = answered[1].path.iter().map(|p| p[1]).collect();
            let expected: Vec<f32> = match with_fresh {
                true => below.iter().zip(&own_answer).map(|(b, &y)| b[1].min(y)).collect(),
                false => drive(&config, CAR, &below, v, Free::Learned, &[&ego]).y,
            };
            assert_eq!(as_answered, expected, "with the fresh path {with_fresh}");
            let across = if with_fresh { &fresh } else { &below };
            assert!(answered[1].path.iter().zip(across).all(|(p, q)| p[0] == q[0]), "across the road where it drives, with the fresh path {with_fresh}");
            assert!(answered[1].fresh_path.is_none(), "an answer is final");
        }
        // The fresh path's answer is the harder one here, later on.
        assert!((0..=FUT_LEN).any(|k| own_answer[k] < below[k][1] - 1.0), "the re-drive brakes harder than the level below somewhere");
    }

    #[test]
    fn the_config_is_checked() {
        assert!(ReactionConfig::default().check().is_ok());
        let e = ReactionConfig { max_decel_mps2: f32::NAN, ..Default::default() }.check().unwrap_err().to_string();
        assert!(e.contains("maxDecelMps2"), "{e}");
    }
}
