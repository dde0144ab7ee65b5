#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The JS-facing API in plain Rust: units, 10 Hz downsampling, lanes, the embedded weights.

use mfrbp::api::{configuration_of, scene_of, AgentInput, ConfigurationKind, Options, Predictor, SceneInput};
use mfrbp::policy::nn::{Experiment, WeightSet};
use mfrbp::scheduler::{Configuration, EgoRole};
use mfrbp::units::M_PER_FT;

fn agent(id: u32, x_m: f32, hz: usize) -> AgentInput {
    let n = if hz == 10 { 31 } else { 16 };
    let dt = 1.0 / hz as f32;
    AgentInput { id, history: (0..n).map(|k| [x_m, 20.0 * dt * (k as f32 - (n - 1) as f32)]).collect(), lane: None, length: Some(4.5), width: None }
}

#[test]
fn ten_hz_histories_are_downsampled_and_units_converted() {
    let s = scene_of(&SceneInput { agents: vec![agent(1, 5.0, 10), agent(2, 5.0 + 3.66, 5)], frame: 0 }).unwrap();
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
    assert_eq!(configuration_of(&o(r#"{"configuration":"rbp"}"#)).unwrap(), Configuration::Rbp { max_level: 1 });
    let c = configuration_of(&o(r#"{"configuration":"mfrbp","ego":3,"rangeM":30.48}"#)).unwrap();
    assert_eq!(c, Configuration::Mfrbp { ego: 3, range_ft: 100.0, max_level: 1 });
    let e = configuration_of(&o(r#"{"configuration":"planning","ego":3,"rangeM":50}"#)).unwrap_err().to_string();
    assert!(e.contains("needs the ego's plan"), "{e}");
    assert!(serde_json::from_str::<Options>(r#"{"configuration":"rbp","rangeKm":5}"#).is_err(), "unknown fields are refused");
}

#[test]
fn the_embedded_weights_predict_in_metres() {
    let scene = SceneInput { agents: (0..6).map(|i| agent(i + 1, 1.8 + 3.66 * (i % 3) as f32, 5)).collect(), frame: 0 };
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
    let scene = SceneInput { agents: (0..6).map(|i| agent(i + 1, 1.8 + 3.66 * (i % 3) as f32, 5)).collect(), frame: 0 };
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
    SceneInput { agents, frame: 0 }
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
