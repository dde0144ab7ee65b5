#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The JS-facing API in plain Rust: units, 10 Hz downsampling, lanes, the embedded weights.

use mfrbp::api::{configuration_of, scene_of, AgentInput, AgentOutput, ConfigurationKind, LaneInput, Options, PlanInput, Predictor, SceneInput};
use mfrbp::policy::nn::{Experiment, WeightSet};
use mfrbp::scheduler::{Configuration, EgoRole};
use mfrbp::units::M_PER_FT;

fn agent(id: u32, x_m: f32, hz: usize) -> AgentInput {
    let n = if hz == 10 { 31 } else { 16 };
    let dt = 1.0 / hz as f32;
    AgentInput {
        id,
        history: (0..n).map(|k| [x_m, 20.0 * dt * (k as f32 - (n - 1) as f32)]).collect(),
        lane: None,
        length: Some(4.5),
        width: None,
        future: None,
    }
}

#[test]
fn ten_hz_histories_are_downsampled_and_units_converted() {
    let s = scene_of(&SceneInput { agents: vec![agent(1, 5.0, 10), agent(2, 5.0 + 3.66, 5)], ..Default::default() }).unwrap();
    let a = &s.agents[0];
    // Every other 10 Hz point: 0.2 s apart, 4 m = 13.123 ft per step, the last at y = 0.
    assert!((a.hist[15][1]).abs() < 1e-4 && (a.hist[14][1] + 4.0 / M_PER_FT).abs() < 1e-3);
    assert!((a.length - 4.5 / M_PER_FT).abs() < 1e-4);
    // Lanes from x: 5 m = 16.4 ft -> lane 2 (12 ft lanes); 8.66 m = 28.4 ft -> lane 3.
    assert_eq!((s.agents[0].lane, s.agents[1].lane), (2, 3));
}

#[test]
fn options_become_configurations_with_clear_errors() {
    let o = |json: &str| serde_json::from_str::<Options>(json).unwrap();
    let scene = spread_scene();
    assert_eq!(configuration_of(&o(r#"{"configuration":"rbp"}"#), &scene).unwrap(), Configuration::Rbp { max_level: 1 });
    let c = configuration_of(&o(r#"{"configuration":"mfrbp","ego":3,"rangeM":30.48}"#), &scene).unwrap();
    assert_eq!(c, Configuration::Mfrbp { ego: 3, range_ft: 100.0, max_level: 1 });
    let e = configuration_of(&o(r#"{"configuration":"planning","ego":3,"rangeM":50}"#), &scene).unwrap_err().to_string();
    assert!(e.contains("needs the ego's plan"), "{e}");
    assert!(serde_json::from_str::<Options>(r#"{"configuration":"rbp","rangeKm":5}"#).is_err(), "unknown fields are refused");
}

#[test]
fn the_embedded_weights_predict_in_metres() {
    let scene = SceneInput { agents: (0..6).map(|i| agent(i + 1, 1.8 + 3.66 * (i % 3) as f32, 5)).collect(), ..Default::default() };
    let opts: Options = serde_json::from_str(r#"{"configuration":"rbp","allModes":true}"#).unwrap();
    let out = Predictor::embedded().unwrap().predict(&scene, &opts).unwrap();
    assert_eq!(out.len(), 6);
    for a in &out {
        assert_eq!((a.level, a.policy.as_str()), (1, "FC-CSP"));
        assert_eq!(a.modes.as_ref().unwrap().len(), 6);
        // About 20 m/s ahead: the 5 s point is tens of metres down the road, not hundreds of feet.
        let y5 = a.mean[24][1];
        assert!(y5 > 50.0 && y5 < 150.0, "5 s ahead: {y5} m");
    }
}

#[test]
fn predictions_move_with_the_scene_along_the_road() {
    // The same scene 600 m further down the road predicts the same motion, to f32's
    // resolution near the origin: predict works from the scene's own origin.
    let p = Predictor::embedded().unwrap();
    let scene = SceneInput { agents: (0..6).map(|i| agent(i + 1, 1.8 + 3.66 * (i % 3) as f32, 5)).collect(), ..Default::default() };
    let mut far = scene.clone();
    far.agents.iter_mut().for_each(|a| a.history.iter_mut().for_each(|p| p[1] += 600.0));
    let opts: Options = serde_json::from_str(r#"{"configuration":"rbp"}"#).unwrap();
    let (near, far) = (p.predict(&scene, &opts).unwrap(), p.predict(&far, &opts).unwrap());
    let worst = near
        .iter()
        .zip(&far)
        .flat_map(|(a, b)| a.mean.iter().zip(&b.mean))
        .map(|(p, q)| (q[1] - p[1] - 600.0).abs().max((q[0] - p[0]).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-5, "600 m down the road the predictions differ by {worst} m");
}

/// 9 vehicles in 3 lanes, 25 m apart: with a 40 m range around the middle one, the nearest
/// get the full assignment and those whose grid reaches beyond the range CV.
fn spread_scene() -> SceneInput {
    let agents = (0..9u32)
        .map(|i| {
            let (lane, k) = (i % 3, i / 3);
            let mut a = agent(i + 1, 1.8 + 3.66 * lane as f32, 5);
            a.history.iter_mut().for_each(|p| p[1] += 25.0 * k as f32);
            a
        })
        .collect();
    SceneInput { agents, ..Default::default() }
}

#[test]
fn each_prediction_says_the_role_the_scheduler_gave_it() {
    let p = Predictor::embedded().unwrap();
    let o = |json: &str| serde_json::from_str::<Options>(json).unwrap();
    let rbp = p.predict(&spread_scene(), &o(r#"{"configuration":"rbp"}"#)).unwrap();
    assert!(rbp.iter().all(|a| a.role == EgoRole::Full && a.level == 1));
    let plan: Vec<[f32; 2]> = (1..=25).map(|k| [5.46, 25.0 + 4.0 * k as f32]).collect();
    let opts = o(&format!(r#"{{"configuration":"planning","ego":5,"rangeM":40,"plan":{}}}"#, serde_json::to_string(&plan).unwrap()));
    let out = p.predict(&spread_scene(), &opts).unwrap();
    for a in &out {
        let expected = match (a.id, a.policy.as_str()) {
            (5, _) => EgoRole::Plan,
            (_, "CV") => EgoRole::Periphery,
            _ => EgoRole::Full,
        };
        assert_eq!(a.role, expected, "agent {} ({}, level {})", a.id, a.policy, a.level);
    }
    assert!(
        out.iter().any(|a| a.role == EgoRole::Periphery) && out.iter().any(|a| a.role == EgoRole::Full),
        "{:?}",
        out.iter().map(|a| (a.id, a.role)).collect::<Vec<_>>()
    );
    // The JSON the JS API returns spells it in lower case.
    let json = serde_json::to_value(&out).unwrap();
    assert!(json.as_array().unwrap().iter().any(|a| a["role"] == "periphery"));
}

#[test]
fn the_periphery_holds_its_lane_with_the_reactive_step_and_drifts_as_the_papers_cv_without() {
    let p = Predictor::embedded().unwrap();
    // Every car drifts 0.2 m/s to the right over its history.
    let mut scene = spread_scene();
    for a in &mut scene.agents {
        let n = a.history.len();
        a.history.iter_mut().enumerate().for_each(|(k, q)| q[0] += 0.2 * 0.2 * (k as f32 - (n - 1) as f32));
    }
    let opts = |extra: &str| serde_json::from_str::<Options>(&format!(r#"{{"configuration":"mfrbp","ego":5,"rangeM":40{extra}}}"#)).unwrap();
    let periphery = |out: &[AgentOutput]| -> Vec<(u32, f64, f64)> {
        out.iter().filter(|a| a.role == EgoRole::Periphery).map(|a| (a.id, a.mean[0][0], a.mean[24][0])).collect()
    };
    let held = periphery(&p.predict(&scene, &opts("")).unwrap());
    let paper = periphery(&p.predict(&scene, &opts(r#","reactive":false"#)).unwrap());
    assert!(!held.is_empty() && held.len() == paper.len(), "{held:?} {paper:?}");
    for (&(id, x0, x5), &(_, p0, p5)) in held.iter().zip(&paper) {
        let now = scene.agents.iter().find(|a| a.id == id).unwrap().history.last().unwrap()[0] as f64;
        assert!((x0 - now).abs() < 1e-4 && (x5 - now).abs() < 1e-4, "agent {id}: held at {now}: {x0} .. {x5}");
        assert!((p5 - p0 - 0.2 * 4.8).abs() < 0.02, "agent {id}: the paper's CV drifts 0.2 m/s: {p0} .. {p5}");
    }
}

#[test]
fn the_periphery_answers_a_braking_queue_with_the_reactive_step_and_is_the_papers_level_0_without() {
    let p = Predictor::embedded().unwrap();
    // One lane at 20 m/s: the ego (1) at 0, its follower (2) 15 m behind, and a car (3) 35 m
    // behind, beyond the full-fidelity region of a 60 m range (its grid reaches past it).
    let mut agents: Vec<AgentInput> = [(1, 0.0), (2, -15.0), (3, -35.0)]
        .into_iter()
        .map(|(id, y0)| {
            let mut a = agent(id, 5.49, 5);
            a.history.iter_mut().for_each(|q| q[1] += y0);
            a.lane = Some(2);
            a
        })
        .collect();
    agents.iter_mut().for_each(|a| a.width = Some(1.8));
    let lanes = (0..3).map(|l| LaneInput { id: l + 1, left: 3.66 * l as f32, center: 1.83 + 3.66 * l as f32, right: 3.66 * (l + 1) as f32 }).collect();
    let scene = SceneInput { agents, frame: 0, lanes: Some(lanes) };
    let brake = r#"{"kind":"brake","accelMps2":8}"#;
    let of = |out: &[AgentOutput], id: u32| out.iter().find(|a| a.id == id).unwrap().clone();
    let answered = p.predict(&scene, &planning(1, brake, "")).unwrap();
    let (follower, last) = (of(&answered, 2), of(&answered, 3));
    assert_eq!((follower.role, last.role), (EgoRole::Full, EgoRole::Periphery));
    assert_eq!((last.level, last.policy.as_str()), (1, "CV"));
    assert!(follower.reaction.is_some() && follower.overlaps.is_empty(), "{:?} {:?}", follower.reaction, follower.overlaps);
    let r = last.reaction.as_ref().expect("the periphery's car answers the braking queue");
    assert!(r.shift_m > 10.0 && r.max_decel_mps2 <= 9.0 + 1e-3, "{r:?}");
    assert!(last.overlaps.is_empty(), "the periphery stays behind its leader: {:?}", last.overlaps);
    // Bumper to bumper at every step: its front behind the follower's rear (4.5 m long).
    assert!(last.mean.iter().zip(&follower.mean).all(|(b, f)| b[1] < f[1] - 4.5), "{:?} {:?}", last.mean[24], follower.mean[24]);
    // The paper's periphery (no reactive step): level 0, CV, through the braking queue.
    let paper = p.predict(&scene, &planning(1, brake, r#","reactive":false"#)).unwrap();
    let last = of(&paper, 3);
    assert_eq!((last.level, last.reaction.is_none()), (0, true));
    assert!((last.mean[24][1] - (-35.0 + 100.0)).abs() < 0.5, "CV at 20 m/s: {:?}", last.mean[24]);
}

#[test]
fn options_refuse_an_unknown_configuration_by_name() {
    let e = serde_json::from_str::<Options>(r#"{"configuration":"l2-rbp"}"#).unwrap_err().to_string();
    assert!(e.contains("unknown configuration \"l2-rbp\"") && e.contains("\"planning\""), "{e}");
    assert!(serde_json::from_str::<Options>(r#"{"configuration":"csp"}"#).is_err(), "the baseline alone is not a configuration");
    let o: Options = serde_json::from_str(r#"{"configuration":"planning"}"#).unwrap();
    assert_eq!((o.configuration, o.configuration.experiment()), (ConfigurationKind::Planning, Experiment::Planning));
}

#[test]
fn one_weight_set_serves_every_configuration() {
    let set = WeightSet::embedded(Experiment::Mfrbp).unwrap();
    let p = Predictor::with_weights(&set).unwrap();
    let embedded = Predictor::embedded().unwrap();
    let o = |json: &str| serde_json::from_str::<Options>(json).unwrap();
    let mfrbp = o(r#"{"configuration":"mfrbp","ego":5,"rangeM":60}"#);
    // mfrbp's weights under both; rbp under the set's weights differs from rbp's own.
    assert_eq!(p.predict(&spread_scene(), &mfrbp).unwrap()[0].mean, embedded.predict(&spread_scene(), &mfrbp).unwrap()[0].mean);
    let rbp = o(r#"{"configuration":"rbp"}"#);
    assert_ne!(p.predict(&spread_scene(), &rbp).unwrap()[0].mean, embedded.predict(&spread_scene(), &rbp).unwrap()[0].mean);
}

/// 24 vehicles in 4 lanes (3.66 m, the lanes given as a replay gives them), 12 m apart, 25 m/s.
fn road_scene() -> SceneInput {
    let agents = (0..24u32)
        .map(|i| {
            let (lane, k) = (i % 4, i / 4);
            let mut a = agent(i + 1, 1.83 + 3.66 * lane as f32, 5);
            a.history.iter_mut().enumerate().for_each(|(t, p)| p[1] = 12.0 * k as f32 + 6.0 * (lane % 2) as f32 - 25.0 * 0.2 * (15 - t) as f32);
            a.lane = Some(lane as u8 + 1);
            a
        })
        .collect();
    let lanes = (0..4).map(|l| LaneInput { id: l + 1, left: 3.66 * l as f32, center: 1.83 + 3.66 * l as f32, right: 3.66 * (l + 1) as f32 }).collect();
    SceneInput { agents, frame: 0, lanes: Some(lanes) }
}

fn planning(ego: u32, plan: &str, extra: &str) -> Options {
    serde_json::from_str(&format!(r#"{{"configuration":"planning","ego":{ego},"rangeM":60,"plan":{plan}{extra}}}"#)).unwrap()
}

fn ego_plan(out: &[AgentOutput], ego: u32) -> &AgentOutput {
    out.iter().find(|a| a.id == ego).unwrap()
}

#[test]
fn maneuvers_plan_from_the_egos_state_on_the_scenes_lanes() {
    let p = Predictor::embedded().unwrap();
    let scene = road_scene();
    // Agent 10: lane 2 (x = 5.49 m), at y = 24 + 6 = 30 m, 25 m/s.
    let plan = |json: &str| -> Result<AgentOutput, String> {
        let options: Options =
            serde_json::from_str(&format!(r#"{{"configuration":"planning","ego":10,"rangeM":60,"plan":{json}}}"#)).map_err(|e| e.to_string())?;
        p.predict(&scene, &options).map(|out| ego_plan(&out, 10).clone()).map_err(|e| e.to_string())
    };
    let left = plan(r#"{"kind":"laneChange","direction":"left","durationS":4}"#).unwrap();
    assert_eq!((left.role, left.policy.as_str()), (EgoRole::Plan, "plan"));
    assert!((left.mean[0][0] - 5.49).abs() < 0.05 && (left.mean[19][0] - 1.83).abs() < 1e-3 && (left.mean[24][0] - 1.83).abs() < 1e-3, "{:?}", left.mean);
    assert!(left.mean.windows(2).all(|w| w[1][0] <= w[0][0] + 1e-6), "the lateral move is monotonic");
    assert!((left.mean[24][1] - (30.0 + 125.0)).abs() < 0.1, "the speed is held: {}", left.mean[24][1]);
    assert_eq!(left.extrapolated.as_deref(), Some(&[false; 25][..]));
    let right = plan(r#"{"kind":"laneChange","direction":"right"}"#).unwrap();
    assert!((right.mean[24][0] - 9.15).abs() < 1e-3);
    // Agent 9 is in lane 1 and agent 12 in lane 4: no lane beyond them.
    let e = p.predict(&scene, &planning(9, r#"{"kind":"laneChange","direction":"left"}"#, "")).unwrap_err().to_string();
    assert!(e.contains("no lane to the left of lane 1 (lanes 1, 2, 3, 4)"), "{e}");
    let e = p.predict(&scene, &planning(12, r#"{"kind":"laneChange","direction":"right"}"#, "")).unwrap_err().to_string();
    assert!(e.contains("no lane to the right of lane 4"), "{e}");
    // Braking at 3 m/s^2 covers 125 - 37.5 m in 5 s; speeding up at 1.5 m/s^2, 125 + 18.75 m.
    let brake = plan(r#"{"kind":"brake"}"#).unwrap();
    assert!((brake.mean[24][1] - 30.0 - 87.5).abs() < 0.1, "{}", brake.mean[24][1]);
    let fast = plan(r#"{"kind":"speedUp","accelMps2":1.5}"#).unwrap();
    assert!((fast.mean[24][1] - 30.0 - 143.75).abs() < 0.1, "{}", fast.mean[24][1]);
    let stop = plan(r#"{"kind":"brake","accelMps2":8}"#).unwrap();
    assert!((stop.mean[24][1] - stop.mean[20][1]).abs() < 1e-6, "stopped, not reversing");
    for (json, what) in [
        (r#"{"kind":"brake","accelMps2":12}"#, "braking deceleration 12 m/s^2 is outside 0.5 to 8"),
        (r#"{"kind":"speedUp","accelMps2":5}"#, "acceleration 5 m/s^2 is outside 0.5 to 3"),
        (r#"{"kind":"laneChange","direction":"left","durationS":0.2}"#, "duration 0.2 s is outside 1 to 10"),
        (r#"{"kind":"drag","end":[20.0,150.0]}"#, "the dragged end is off the road: x = 20.00 m, the road spans 0.00 to 14.64 m"),
        (r#"{"kind":"drag","end":[8.0,150.0],"mid":[-5.0,90.0]}"#, "the dragged midpoint is off the road"),
        (r#"{"kind":"drag","end":[5.0,0.0]}"#, "goes backwards"),
        (r#"{"kind":"teleport"}"#, "unknown variant `teleport`"),
        (r#"{"kind":"brake","accel":3}"#, "unknown field `accel`"),
        (r#"{"kind":"recorded"}"#, "agent 10 has no recorded future"),
    ] {
        let e = plan(json).unwrap_err();
        assert!(e.contains(what), "{json}: {e}");
    }
}

#[test]
fn a_dragged_plan_is_smooth_and_meets_its_handles() {
    let p = Predictor::embedded().unwrap();
    let scene = road_scene();
    let out = p.predict(&scene, &planning(10, r#"{"kind":"drag","end":[3.0,160.0],"mid":[4.5,95.0]}"#, "")).unwrap();
    let m = &ego_plan(&out, 10).mean;
    assert!((m[24][0] - 3.0).abs() < 1e-3 && (m[24][1] - 160.0).abs() < 1e-3, "{:?}", m[24]);
    assert!((m[12][0] - 4.5).abs() < 1e-3 && (m[12][1] - 95.0).abs() < 1e-3, "{:?}", m[12]);
    // Smooth: the steps change gradually (no kink of more than 0.3 m per step between steps).
    let steps: Vec<[f64; 2]> = m.windows(2).map(|w| [w[1][0] - w[0][0], w[1][1] - w[0][1]]).collect();
    assert!(steps.windows(2).all(|s| (s[1][0] - s[0][0]).abs() < 0.3 && (s[1][1] - s[0][1]).abs() < 0.3), "{steps:?}");
}

#[test]
fn a_short_recorded_plan_is_extended_and_flagged() {
    let p = Predictor::embedded().unwrap();
    let mut scene = road_scene();
    scene.agents[9].future = Some((1..=10).map(|k| [5.49, 30.0 + 5.0 * k as f32]).collect());
    for plan in [r#"{"kind":"recorded"}"#.to_string(), serde_json::to_string(scene.agents[9].future.as_ref().unwrap()).unwrap()] {
        let out = p.predict(&scene, &planning(10, &plan, "")).unwrap();
        let ego = ego_plan(&out, 10);
        let flags = ego.extrapolated.as_ref().unwrap();
        assert_eq!(flags.iter().filter(|&&f| !f).count(), 10, "{plan}");
        assert!(flags[..10].iter().all(|f| !f) && flags[10..].iter().all(|&f| f), "{plan}: {flags:?}");
        assert!((ego.mean[24][1] - (30.0 + 125.0)).abs() < 1e-3, "extended at 5 m per step");
    }
    assert!(out_has_no_flags(&p.predict(&scene, &planning(10, r#"{"kind":"recorded"}"#, "")).unwrap()));
}

/// Only the planning ego has `extrapolated`.
fn out_has_no_flags(out: &[AgentOutput]) -> bool {
    out.iter().all(|a| (a.role == EgoRole::Plan) == a.extrapolated.is_some())
}

#[test]
fn bad_plans_are_errors_naming_the_problem_and_the_predictor_goes_on() {
    let p = Predictor::embedded().unwrap();
    let scene = road_scene();
    let good = planning(10, r#"{"kind":"keepLane"}"#, "");
    let before = p.predict(&scene, &good).unwrap();
    let mut nan: Vec<[f32; 2]> = (1..=25).map(|k| [5.49, 30.0 + 5.0 * k as f32]).collect();
    let long: Vec<[f32; 2]> = (1..=26).map(|k| [5.49, 30.0 + 5.0 * k as f32]).collect();
    let mut off = nan.clone();
    off[7][0] = -8.0;
    nan[3][1] = f32::NAN;
    let nan = serde_json::to_string(&nan).unwrap().replace("null", "NaN");
    let cases = [(serde_json::to_string(&off).unwrap(), "point 7 (t + 1.6 s) is off the road: x = -8.00 m"), ("[]".to_string(), "plan of agent 10: 0 points")];
    for (plan, what) in &cases {
        let e = p.predict(&scene, &planning(10, plan, "")).unwrap_err().to_string();
        assert!(e.contains(what), "{plan}: {e}");
    }
    // Too many points are refused as they are read (api::limits); a plan built in Rust is checked when predicted.
    let e = serde_json::from_str::<Options>(&format!(r#"{{"configuration":"planning","plan":{}}}"#, serde_json::to_string(&long).unwrap()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than 25 plan points: at most 25 are accepted"), "{e}");
    let o = Options { plan: Some(PlanInput::Points { points: long }), ..planning(10, r#"{"kind":"keepLane"}"#, "") };
    assert!(p.predict(&scene, &o).unwrap_err().to_string().contains("plan of agent 10: 26 points; expected 1 to 25"));
    let e = serde_json::from_str::<Options>(r#"{"configuration":"planning","plan":{"kind":"points","points":[[1.0]]}}"#).unwrap_err().to_string();
    assert!(e.contains("plan (a plan object): invalid length 1, expected an array of length 2"), "{e}");
    // NaN is not JSON; from JS it arrives as a number: the library's check names the point.
    assert!(serde_json::from_str::<Options>(&format!(r#"{{"configuration":"planning","plan":{nan}}}"#)).is_err());
    let mut points: Vec<[f32; 2]> = (1..=25).map(|k| [5.49, 30.0 + 5.0 * k as f32]).collect();
    points[3][1] = f32::NAN;
    let o = Options { plan: Some(PlanInput::Points { points }), ..planning(10, r#"{"kind":"keepLane"}"#, "") };
    assert!(p.predict(&scene, &o).unwrap_err().to_string().contains("plan of agent 10: point 3 is not finite"));
    let e = p.predict(&scene, &planning(99, r#"{"kind":"keepLane"}"#, "")).unwrap_err().to_string();
    assert!(e.contains("ego 99 is not in the scene"), "{e}");
    let after = p.predict(&scene, &good).unwrap();
    assert_eq!(serde_json::to_value(&before).unwrap(), serde_json::to_value(&after).unwrap(), "the predictor works on after the errors");
}

#[test]
fn a_plan_update_equals_a_full_prediction_and_recomputes_the_egos_neighbours() {
    let p = Predictor::embedded().unwrap();
    let scene = road_scene();
    let mut rng = mfrbp::rng::Rng::new(5);
    for (max_level, reactive) in [(1, true), (2, true), (3, true), (1, false), (2, false)] {
        let extra = format!(r#","maxLevel":{max_level},"allLevels":true,"reactive":{reactive}"#);
        let mut session = p.prepare(&scene, &planning(10, r#"{"kind":"keepLane"}"#, &extra)).unwrap();
        let first = session.predictions();
        assert_eq!(
            serde_json::to_value(&first).unwrap(),
            serde_json::to_value(p.predict(&scene, &planning(10, r#"{"kind":"keepLane"}"#, &extra)).unwrap()).unwrap()
        );
        for _ in 0..4 {
            let plan = format!(
                r#"{{"kind":"drag","end":[{:.3},{:.3}],"mid":[{:.3},{:.3}]}}"#,
                1.0 + 12.0 * rng.uniform(),
                120.0 + 50.0 * rng.uniform(),
                2.0 + 8.0 * rng.uniform(),
                80.0 + 10.0 * rng.uniform()
            );
            let update = session.update_plan(&PlanInput::from_json(serde_json::from_str(&plan).unwrap()).unwrap()).unwrap();
            let full = p.predict(&scene, &planning(10, &plan, &extra)).unwrap();
            assert_eq!(update.agents.len(), full.len());
            for (a, b) in update.agents.iter().zip(&full) {
                let worst = a.mean.iter().zip(&b.mean).map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1])).fold(0.0, f64::max);
                assert!(worst < 1e-5, "max level {max_level}, agent {}: {worst} m", a.id);
                for (la, lb) in a.levels.as_ref().unwrap().iter().zip(b.levels.as_ref().unwrap()) {
                    assert!(la.mean.iter().zip(&lb.mean).all(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-5), "agent {} level {}", a.id, la.level);
                }
            }
            assert_eq!(update.recomputed.len(), max_level + 1);
            assert_eq!(update.recomputed[0], [10]);
            // Level 1: exactly the agents with the ego in their grid (its lane and the lanes beside,
            // |dy| < 90 ft) and, with the reactive step, those the ego could lead (within two
            // lanes and a car's width across, 30 m behind to 150 m ahead of them) or that could
            // be led by one with the ego in its grid (whose learned path at this level they answer).
            let ego = scene.agents.iter().find(|a| a.id == 10).unwrap();
            let in_grid = |a: &AgentInput| a.id != 10 && (a.lane.unwrap() as i32 - 2).abs() <= 1 && (a.history[15][1] - 30.0).abs() < 90.0 * M_PER_FT;
            // (Agents exactly 30 m ahead of the ego are on the boundary, which rounding in feet decides: left out.)
            let leads = |l: &AgentInput, a: &AgentInput| {
                l.id != a.id
                    && (a.history[15][0] - l.history[15][0]).abs() <= 30.0 * M_PER_FT
                    && (-29.99..=150.0).contains(&(l.history[15][1] - a.history[15][1]))
            };
            let answers = |a: &AgentInput| leads(ego, a) || scene.agents.iter().any(|l| in_grid(l) && leads(l, a));
            let mut near: Vec<u32> = scene
                .agents
                .iter()
                .filter(|a| a.id != 10 && (in_grid(a) || (reactive && answers(a))))
                .map(|a| a.id)
                // With the reactive step the periphery answers too (CV with the step, the same reads).
                .filter(|id| full.iter().any(|o| o.id == *id && (o.role == EgoRole::Full || (reactive && o.role == EgoRole::Periphery))))
                .collect();
            near.sort_unstable();
            let mut got = update.recomputed[1].clone();
            got.sort_unstable();
            assert_eq!(got, near, "max level {max_level}, reactive {reactive}");
            // (With the reactive step this 72 m scene is all within reach of the ego's leaders.)
            assert!(reactive || update.recomputed[1].len() < full.len() - 1, "not everyone");
        }
        // A bad plan leaves the session as it was.
        let kept = serde_json::to_value(session.predictions()).unwrap();
        let bad = PlanInput::from_json(serde_json::from_str(r#"{"kind":"drag","end":[40.0,150.0]}"#).unwrap()).unwrap();
        assert!(session.update_plan(&bad).unwrap_err().to_string().contains("off the road"));
        assert_eq!(serde_json::to_value(session.predictions()).unwrap(), kept);
    }
    let e = p.prepare(&scene, &serde_json::from_str(r#"{"configuration":"mfrbp","ego":10,"rangeM":60}"#).unwrap()).unwrap_err().to_string();
    assert!(e.contains("a plan session needs configuration \"planning\""), "{e}");
}

#[test]
fn every_level_can_be_returned_with_its_shift_from_the_level_below() {
    let p = Predictor::embedded().unwrap();
    let scene = road_scene();
    let out = p.predict(&scene, &planning(10, r#"{"kind":"laneChange","direction":"left"}"#, r#","maxLevel":3,"allLevels":true"#)).unwrap();
    let mut moved_above_1 = 0;
    for a in &out {
        let levels = a.levels.as_ref().unwrap();
        assert_eq!(levels.len(), a.level + 1);
        assert_eq!(levels.last().unwrap().mean, a.mean);
        let policies: Vec<&str> = levels.iter().map(|l| l.policy.as_str()).collect();
        match a.role {
            EgoRole::Full => assert_eq!(policies, ["CSP", "FC-CSP", "FC-CSP", "FC-CSP"]),
            EgoRole::Plan => assert_eq!(policies, ["plan"]),
            // CV, and CV with the reactive step above (it keeps its name; `reaction` says where it answered).
            EgoRole::Periphery => assert_eq!(policies, ["CV", "CV", "CV", "CV"]),
        }
        assert_eq!(levels[0].shift_m, None);
        for w in levels.windows(2) {
            let (p, q) = (w[1].mean[24], w[0].mean[24]);
            assert!((w[1].shift_m.unwrap() - (p[0] - q[0]).hypot(p[1] - q[1])).abs() < 1e-4);
        }
        assert_eq!(a.shift_m, levels.last().unwrap().shift_m);
        if a.level >= 2 && levels[2].shift_m.unwrap() > 1e-3 {
            moved_above_1 += 1;
        }
    }
    assert!(moved_above_1 > 0, "level 2 differs from level 1 for some agent");
    // Without the option: no levels, the shift still there.
    let plain = p.predict(&scene, &planning(10, r#"{"kind":"keepLane"}"#, r#","maxLevel":2"#)).unwrap();
    assert!(plain.iter().all(|a| a.levels.is_none() && a.shift_m.is_some() == (a.level > 0)));
}
