#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The others' answers to the ego's plan: a queue behind a braking ego (made in code), the
//! reactive step inside Algorithm 1, the reaction benchmark on it, and the incremental path.

mod common;

use common::cv_agent;
use mfrbp::api::Models;
use mfrbp::eval::reactions::{evaluate, ReactionOptions};
use mfrbp::ngsim::{Agent, Scene};
use mfrbp::policy::maneuver::{PlanSpec, Road};
use mfrbp::policy::nn::{Experiment, WeightSet};
use mfrbp::policy::reactive::{footprint_ft, footprints_overlap, LeadersAnswer, LeadersLevel, MultiAnticipation, PeripheryRead};
use mfrbp::policy::{Cv, Gaussian, Policy, Prediction, ReactionConfig, Reactive};
use mfrbp::scheduler::{Configuration, Policies};
use mfrbp::units::{FUT_LEN, M_PER_FT};

/// The ego (id 1, at y = 300 ft) and four followers in lane 2, 12 m bumper to bumper, all at
/// 20 m/s, with a car in each lane beside; the ego's recorded future holds its speed.
fn queue() -> Scene {
    let v = 20.0 / M_PER_FT * 0.2; // feet per 5 Hz step
    let spacing = 12.0 / M_PER_FT + 15.0;
    let mut agents: Vec<Agent> = (0..5).map(|k| cv_agent(1 + k, 2, [18.0, 300.0 - spacing * k as f32], [0.0, v])).collect();
    agents.push(cv_agent(10, 1, [6.0, 280.0], [0.0, v]));
    agents.push(cv_agent(11, 3, [30.0, 250.0], [0.0, v]));
    agents[0].fut = (1..=FUT_LEN).map(|k| [18.0, 300.0 + v * k as f32]).collect();
    Scene::new(0, agents).unwrap()
}

fn brake(scene: &Scene, mps2: f32) -> Vec<[f32; 2]> {
    PlanSpec::Brake { mps2 }.points(&scene.agents[0], &Road::of_lane_ids(1, 3)).unwrap()
}

#[test]
fn followers_stay_behind_a_braking_ego_the_queue_answers_at_level_1_and_without_it_each_level_carries_the_answer_one_vehicle_back() {
    let scene = queue();
    let m = Models::of(&WeightSet::embedded(Experiment::Planning).unwrap()).unwrap();
    let cv = Cv::default();
    let reactive = Reactive::new(&m.fccsp, ReactionConfig::default()).unwrap();
    let (learned, answered) = (
        Policies { cv: &cv, csp: &m.csp, fccsp: &m.fccsp, periphery: None },
        Policies { cv: &cv, csp: &m.csp, fccsp: &reactive as &dyn Policy, periphery: None },
    );
    let plan = brake(&scene, 6.0);
    let run = |plan: &[[f32; 2]], p: Policies| {
        Configuration::Planning { ego: 1, range_ft: 200.0 / M_PER_FT, max_level: 3, plan: plan.to_vec() }.predict(&scene, p).unwrap()
    };
    let (raw, out, recorded) = (run(&plan, learned), run(&plan, answered), run(&scene.agents[0].fut, answered));
    let size = footprint_ft(&scene.agents[0]);
    let meets = |path: Vec<[f32; 2]>, ahead: &[[f32; 2]]| path.iter().zip(ahead).any(|(p, q)| footprints_overlap(*p, size, *q, size));
    // FC-CSP alone drives the first follower through the stopped ego.
    assert!(meets(raw.agents[1].prediction().means().collect(), &plan), "the learned follower drives through: the test would not notice a fix");
    let level = |a: usize, k: usize| -> Vec<[f32; 2]> { out.agents[a].predictions[k.min(out.agents[a].level)].means().collect() };
    assert!(!meets(level(1, 1), &plan), "the first follower stays behind the ego from level 1");
    let r = out.agents[1].predictions[1].reaction.expect("it says whom it answered");
    assert_eq!(r.to, 1);
    assert!(r.max_decel_mps2 <= 8.0 + 1e-3 && r.shift_m > 5.0, "{r:?}");
    // Each follower's 5 s point, held back from where the recorded plan leaves it (m), per level.
    let response = |a: usize, k: usize| {
        (recorded.agents[a].predictions[k].steps[FUT_LEN - 1].mean[1] - out.agents[a].predictions[k].steps[FUT_LEN - 1].mean[1]) * M_PER_FT
    };
    assert!(response(1, 1) > 5.0, "the first follower answers at level 1: {} m", response(1, 1));
    // Behind the braking ego the queue keeps room for the cars between (multi-anticipation):
    // every follower answers at level 1 already, and none meets the one ahead at any level.
    for a in 2..=4 {
        assert!(response(a, 1) > 5.0, "follower {a} answers at level 1: {} m", response(a, 1));
    }
    for k in 1..=3 {
        for a in 1..=4 {
            assert!(!meets(level(a, k), &level(a - 1, k)), "level {k}: follower {a} stays behind the vehicle ahead's level-{k} path");
            if a <= k {
                assert!(!meets(level(a, k), &level(a - 1, k - 1)), "level {k}: follower {a} stays behind the vehicle ahead's level-{} path", k - 1);
            }
        }
    }
    // Without it and without leaders answering on a follower's behalf, level k carries the
    // answer k vehicles back: level 2 holds the second follower further back than level 1
    // (it answers the first's level-1 answer), level 3 the third further than level 2.
    let single = ReactionConfig { multi_anticipation: MultiAnticipation::Off, leaders_answer: LeadersAnswer::Off, ..ReactionConfig::default() };
    let reactive_single = Reactive::new(&m.fccsp, single).unwrap();
    let answered_single = Policies { cv: &cv, csp: &m.csp, fccsp: &reactive_single as &dyn Policy, periphery: None };
    let (out_s, recorded_s) = (run(&plan, answered_single), run(&scene.agents[0].fut, answered_single));
    let response_s = |a: usize, k: usize| {
        (recorded_s.agents[a].predictions[k].steps[FUT_LEN - 1].mean[1] - out_s.agents[a].predictions[k].steps[FUT_LEN - 1].mean[1]) * M_PER_FT
    };
    assert!(response_s(2, 2) > response_s(2, 1) + 0.5, "level 2 carries it to the second follower: {} then {} m", response_s(2, 1), response_s(2, 2));
    assert!(response_s(3, 3) > response_s(3, 2) + 0.5, "level 3 to the third: {} then {} m", response_s(3, 2), response_s(3, 3));
    // (There the second follower answers the ego over the whole gap at level 1 and meets the
    // first follower's level-1 answer: what multi-anticipation and leaders answering fix.)
    let path_s = |a: usize, k: usize| -> Vec<[f32; 2]> { out_s.agents[a].predictions[k.min(out_s.agents[a].level)].means().collect() };
    assert!((2..=4).any(|a| meets(path_s(a, 1), &path_s(a - 1, 1))), "off: at level 1 a follower meets the level-1 answer ahead");
    for k in 1..=3 {
        for a in 1..=k {
            assert!(!meets(path_s(a, k), &path_s(a - 1, k - 1)), "off, level {k}: follower {a} stays behind the vehicle ahead's level-{} path", k - 1);
        }
    }
    // The cars beside are nobody's followers: they do not answer.
    assert!(out.agents[5].prediction().reaction.is_none() && out.agents[6].prediction().reaction.is_none());
}

#[test]
fn the_benchmark_on_the_queue_counts_the_learned_collisions_and_none_of_the_reactive_ones() {
    let scene = queue();
    let m = Models::of(&WeightSet::embedded(Experiment::Planning).unwrap()).unwrap();
    let cv = Cv::default();
    let opts = ReactionOptions { stride: 1, bootstrap: 50, ..ReactionOptions::default() };
    let report =
        evaluate(&[scene], None, Policies { cv: &cv, csp: &m.csp, fccsp: &m.fccsp, periphery: None }, &cv.clone().holding_lane(), &opts, &|| {}).unwrap();
    assert_eq!(report.egos, 1, "only the ego has a recorded future");
    let cell = |iv: &str, column: &str| report.cells[iv]["0-27 m"].iter().find(|c| c.column == column).unwrap().clone();
    for iv in ["brake 3 m/s^2", "brake 6 m/s^2"] {
        assert_eq!(cell(iv, "L1 learned").collision.value, 1.0, "{iv}");
        assert_eq!(cell(iv, "CSP (level 0)").collision.value, 1.0, "{iv}");
        for k in 1..=3 {
            let c = cell(iv, &format!("L{k} reactive"));
            assert_eq!((c.collision.value, c.recorded_collision), (0.0, 0.0), "{iv} L{k}");
            assert!(c.response_m[1] > 5.0 && c.max_decel_median_mps2 <= 8.0 + 1e-3, "{iv} L{k}: {c:?}");
        }
        let (reactive, idm) = (cell(iv, "L1 reactive").response_m[1], cell(iv, "IDM reference").response_m[1]);
        assert!(reactive > idm / 2.0 && reactive < 2.0 * idm, "{iv}: within a factor 2 of IDM's: {reactive} vs {idm}");
        assert!(cell(iv, "L2 reactive").second_response_m.unwrap() > 0.5, "{iv}: propagation at level 2");
    }
}

#[test]
fn a_plan_session_with_the_reactive_step_equals_a_full_prediction_and_reaches_past_the_grid() {
    use mfrbp::api::{AgentInput, Options, PlanInput, Predictor, SceneInput};
    let scene = queue();
    // The queue as the JS API's scene (metres).
    let input = SceneInput {
        agents: scene
            .agents
            .iter()
            .map(|a| AgentInput {
                id: a.id,
                history: a.hist.iter().map(|p| [p[0] * M_PER_FT, p[1] * M_PER_FT]).collect(),
                lane: Some(a.lane),
                length: Some(a.length * M_PER_FT),
                width: Some(a.width * M_PER_FT),
                future: (!a.fut.is_empty()).then(|| a.fut.iter().map(|p| [p[0] * M_PER_FT, p[1] * M_PER_FT]).collect()),
            })
            .collect(),
        frame: 0,
        lanes: None,
    };
    let p = Predictor::embedded().unwrap();
    let options = |plan: &str| -> Options {
        serde_json::from_str(&format!(r#"{{"configuration":"planning","ego":1,"rangeM":200,"maxLevel":2,"allLevels":true,"plan":{plan}}}"#)).unwrap()
    };
    let mut session = p.prepare(&input, &options(r#"{"kind":"recorded"}"#)).unwrap();
    let plan = r#"{"kind":"brake","accelMps2":6}"#;
    let update = session.update_plan(&PlanInput::from_json(serde_json::from_str(plan).unwrap()).unwrap()).unwrap();
    let full = p.predict(&input, &options(plan)).unwrap();
    assert_eq!(serde_json::to_value(&update.agents).unwrap(), serde_json::to_value(&full).unwrap(), "the incremental path is exact");
    // Followers 3 and 4 (39 and 66 m back) are outside the ego's grid (+-27 m) but answer it.
    let mut level1 = update.recomputed[1].clone();
    level1.sort_unstable();
    assert!([2, 3, 4].iter().all(|id| level1.contains(id)), "{level1:?}");
    // At level 2 the first two followers are consistent with what they answer.
    for id in [1, 2, 3] {
        let a = full.iter().find(|a| a.id == id).unwrap();
        assert!(a.overlaps.iter().all(|o| o.with > 3), "agent {id}: {:?}", a.overlaps);
    }
    // Without the reactive step the follower drives into the ego, and the overlap is reported.
    let learned: Options = serde_json::from_str(&format!(r#"{{"configuration":"planning","ego":1,"rangeM":200,"reactive":false,"plan":{plan}}}"#)).unwrap();
    let raw = p.predict(&input, &learned).unwrap();
    let follower = raw.iter().find(|a| a.id == 2).unwrap();
    assert!(follower.overlaps.iter().any(|o| o.with == 1 && o.t_s > 0.0 && o.t_s <= 5.0), "{:?}", follower.overlaps);
}

/// A network stand-in for the reactive step's own tests: each agent's learned path is given
/// (feet, 25 points), with maneuver probabilities so the step takes it for a network's.
struct Scripted(Vec<Vec<[f32; 2]>>);

/// A prediction with no maneuvers of these means (25 points), each with σ `sigma` (feet).
fn given_path(path: &[[f32; 2]], sigma: f32) -> Prediction {
    Prediction::of_steps(path.iter().map(|&mean| Gaussian { mean, sigma_x: sigma, sigma_y: sigma, rho: 0.0 }).collect())
}

fn learned_prediction(path: &[[f32; 2]]) -> Prediction {
    let mut p = given_path(path, 1.0);
    (p.lat_probs, p.lon_probs) = (Some([1.0, 0.0, 0.0]), Some([1.0, 0.0]));
    p
}

impl Policy for Scripted {
    fn name(&self) -> &str {
        "scripted"
    }
    fn predict(&self, _: &Scene, targets: &[usize], _: &[Option<&Prediction>]) -> mfrbp::Result<Vec<Prediction>> {
        Ok(targets.iter().map(|&i| learned_prediction(&self.0[i])).collect())
    }
}

/// From `y0` (feet) at `v` ft/s, braking at `decel` ft/s^2 from step `from` down to a stop.
fn slowing(x: f32, y0: f32, v: f32, decel: f32, from: usize) -> Vec<[f32; 2]> {
    let (mut y, mut speed) = (y0, v);
    (1..=FUT_LEN)
        .map(|k| {
            if k > from {
                speed = (speed - decel * 0.2).max(0.0);
            }
            y += speed * 0.2;
            [x, y]
        })
        .collect()
}

#[test]
fn a_follower_answers_what_its_leader_does_at_the_same_level_and_a_leader_ignores_the_raw_path_of_one_queued_behind() {
    // Leader (index 0) and follower (index 1, 20 m back bumper to bumper) in lane 2 at 20 m/s.
    let v = 20.0 / M_PER_FT;
    let (y_lead, y_follow) = (300.0, 300.0 - 15.0 - 20.0 / M_PER_FT);
    let scene = Scene::new(0, vec![cv_agent(1, 2, [18.0, y_lead], [0.0, v * 0.2]), cv_agent(2, 2, [18.0, y_follow], [0.0, v * 0.2])]).unwrap();
    // The level below predicts both driving on; at this level the network has the leader
    // braking hard (as if it answered something the follower cannot see) and the follower
    // driving on.
    let below = [learned_prediction(&slowing(18.0, y_lead, v, 0.0, 0)), learned_prediction(&slowing(18.0, y_follow, v, 0.0, 0))];
    let net = Scripted(vec![slowing(18.0, y_lead, v, 6.0 / M_PER_FT, 0), slowing(18.0, y_follow, v, 0.0, 0)]);
    let size = footprint_ft(&scene.agents[0]);
    let meets = |a: &Prediction, b: &Prediction| a.means().zip(b.means()).any(|(p, q)| footprints_overlap(p, size, q, size));
    let run = |level: LeadersLevel, below: &[Prediction]| {
        let reactive = Reactive::new(&net, ReactionConfig { leaders_level: level, ..ReactionConfig::default() }).unwrap();
        reactive.predict(&scene, &[0, 1], &below.iter().map(Some).collect::<Vec<_>>()).unwrap()
    };
    // Level-k reasoning as it is: the follower answers the leader's level-(k-1) path, which
    // drives on, and meets what the leader does at this level.
    let strict = run(LeadersLevel::Below, &below);
    assert!(strict[1].reaction.is_none() && meets(&strict[1], &strict[0]), "the test would not notice a fix");
    // Answering the leader's own learned path at this level, the follower stays behind it.
    for level in [LeadersLevel::Same, LeadersLevel::Fresh] {
        let out = run(level, &below);
        assert_eq!(out[0].means().collect::<Vec<_>>(), net.0[0], "{level:?}: the leader keeps its learned path");
        assert!(out[1].reaction.is_some_and(|r| r.to == 1) && !meets(&out[1], &out[0]), "{level:?}: {:?}", out[1].reaction);
    }
    // `fresh` keeps a level-below prediction that is an answer (a reactive step changed it).
    let mut answered = below.clone();
    answered[0].reaction = Some(mfrbp::policy::Reaction { to: 9, from_step: 0, max_decel_mps2: 1.0, shift_m: 1.0, to_plan: false });
    assert!(run(LeadersLevel::Fresh, &answered)[1].reaction.is_none(), "fresh: the leader's answer below is what the follower answers");
    assert!(run(LeadersLevel::Same, &answered)[1].reaction.is_some(), "same: the leader's learned path at this level");
    // A leader does not answer the raw path of a vehicle queued behind it that drives through
    // it (a lower level's follower that does not answer): it keeps its own learned path.
    let through = [learned_prediction(&slowing(18.0, y_lead, v, 0.0, 0)), learned_prediction(&slowing(18.0, y_follow, 2.0 * v, 0.0, 0))];
    let keeps = Scripted(vec![slowing(18.0, y_lead, v, 0.0, 0), slowing(18.0, y_follow, v, 0.0, 0)]);
    let reactive = Reactive::new(&keeps, ReactionConfig::default()).unwrap();
    let out = reactive.predict(&scene, &[0, 1], &through.iter().map(Some).collect::<Vec<_>>()).unwrap();
    assert!(meets(&through[1], &through[0]), "the follower's raw path drives through the leader");
    assert!(out[0].reaction.is_none(), "the leader does not brake for the car behind it: {:?}", out[0].reaction);
}

#[test]
fn a_cv_vehicle_drifting_into_the_lane_is_answered_only_as_its_path_has_it_and_a_plan_always() {
    // A learned follower (index 0) in lane 2 at 20 m/s; 15 m ahead of it bumper to bumper,
    // in lane 1, a slower vehicle (index 1, 10 m/s) whose path drifts into lane 2 by 2 s.
    let (v, slow) = (20.0 / M_PER_FT, 10.0 / M_PER_FT);
    let (y_follow, y_other) = (300.0, 300.0 + 15.0 + 15.0 / M_PER_FT);
    let follower = cv_agent(1, 2, [18.0, y_follow], [0.0, v * 0.2]);
    let drifting = Scene::new(0, vec![follower.clone(), cv_agent(2, 1, [6.0, y_other], [0.0, slow * 0.2])]).unwrap();
    let in_lane = Scene::new(0, vec![follower, cv_agent(2, 2, [18.0, y_other], [0.0, slow * 0.2])]).unwrap();
    let own = slowing(18.0, y_follow, v, 0.0, 0);
    // The other's path, at CV's σ or a plan's (nominal), from where it is now.
    let given = |scene: &Scene, sigma: f32| {
        let x0 = scene.agents[1].position()[0];
        given_path(&(1..=FUT_LEN).map(|k| [(x0 + 1.2 * k as f32).min(18.0), y_other + slow * 0.2 * k as f32]).collect::<Vec<_>>(), sigma)
    };
    let reaction = |scene: &Scene, periphery: PeripheryRead, sigma: f32| {
        let net = Scripted(vec![own.clone(), Vec::new()]);
        let reactive = Reactive::new(&net, ReactionConfig { periphery, ..ReactionConfig::default() }).unwrap();
        let below = [learned_prediction(&own), given(scene, sigma)];
        reactive.predict(scene, &[0], &below.iter().map(Some).collect::<Vec<_>>()).unwrap()[0].reaction
    };
    let answered = |scene: &Scene, periphery: PeripheryRead, sigma: f32| reaction(scene, periphery, sigma).map(|r| r.to);
    let (cv, plan) = (2.0, mfrbp::policy::plan::PLAN_SIGMA_FT);
    assert_eq!(answered(&drifting, PeripheryRead::Path, cv), Some(2), "its CV path cuts in: answered");
    assert_eq!(answered(&drifting, PeripheryRead::Lane, cv), None, "held in lane 1, it leads nobody in lane 2");
    assert_eq!(answered(&drifting, PeripheryRead::Entered, cv), Some(2), "answered once its CV path is in lane 2");
    let from = |periphery| reaction(&drifting, periphery, cv).unwrap().from_step;
    assert!(
        from(PeripheryRead::Entered) > from(PeripheryRead::Path),
        "not in the 2 s before it enters: {} {}",
        from(PeripheryRead::Entered),
        from(PeripheryRead::Path)
    );
    assert_eq!(answered(&drifting, PeripheryRead::Off, cv), None);
    for periphery in [PeripheryRead::Path, PeripheryRead::Lane, PeripheryRead::Entered, PeripheryRead::Off] {
        assert_eq!(answered(&drifting, periphery, plan), Some(2), "{periphery:?}: a plan is answered as planned");
    }
    // Already in the follower's lane, a CV vehicle is answered there, unless `off`.
    let in_lane_answers = [PeripheryRead::Path, PeripheryRead::Lane, PeripheryRead::Entered, PeripheryRead::Off].map(|p| answered(&in_lane, p, cv));
    assert_eq!(in_lane_answers, [Some(2), Some(2), Some(2), None]);
}

#[test]
fn of_two_cars_touching_across_the_lane_line_only_the_one_behind_holds_clear_so_no_level_draws_them_meeting() {
    // A car (1) in lane 1 and one (2) passing it in lane 2, 50 ft behind now and 5 m/s faster,
    // 0.55 ft apart across the line and drifting toward it: by CV their footprints touch, less
    // than half a metre deep, while one passes the other (steps 11-19). A pass, not a cut-in.
    let v = |mps: f32| mps / M_PER_FT * 0.2;
    let scene = Scene::new(0, vec![cv_agent(1, 1, [8.95, 100.0], [0.0, v(20.0)]), cv_agent(2, 2, [15.5, 50.0], [-0.05, v(25.0)])]).unwrap();
    let cv = Cv::default();
    let reactive = Reactive::new(&cv, ReactionConfig::default()).unwrap();
    let out = Configuration::Rbp { max_level: 3 }.predict(&scene, Policies { cv: &cv, csp: &cv, fccsp: &reactive, periphery: None }).unwrap();
    let (a, b) = (&out.agents[0], &out.agents[1]);
    let size = footprint_ft(&scene.agents[0]);
    let touching =
        |pa: &[Gaussian], pb: &[Gaussian]| -> Vec<usize> { (0..FUT_LEN).filter(|&s| footprints_overlap(pa[s].mean, size, pb[s].mean, size)).collect() };
    assert!(!touching(&a.predictions[0].steps, &b.predictions[0].steps).is_empty(), "the level-0 paths touch");
    for k in 1..=3 {
        let (pa, pb) = (&a.predictions[k].steps, &b.predictions[k].steps);
        assert!(pa.iter().all(|g| g.mean[0] == 8.95), "level {k}: the car ahead keeps its path");
        assert!(pb.iter().zip(&b.predictions[0].steps).any(|(g, raw)| g.mean[0] > raw.mean[0]), "level {k}: the car behind holds to its own side");
        assert!(touching(pa, pb).is_empty(), "level {k}: they meet at steps {:?}", touching(pa, pb));
        assert!(a.predictions[k].reaction.is_none() && b.predictions[k].reaction.is_none(), "level {k}: nobody brakes for a pass");
    }
}
