#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The σ calibration the shipped weights carry: the library applies it wherever predictions
//! are made (the API, hence the page), and `uncalibrated` returns the networks' raw output.
//! The calibration scales σ and maps the Mahalanobis radius, so the API says per point which
//! ellipses hold 39.3 % and 86.5 % (`radii`).

use mfrbp::api::{AgentInput, Options, Predictor, SceneInput};
use mfrbp::policy::nn::{Experiment, WeightSet};

fn agent(id: u32, x_m: f32, speed: f32) -> AgentInput {
    AgentInput {
        id,
        history: (0..16).map(|k| [x_m, speed * 0.2 * (k as f32 - 15.0) + 8.0 * id as f32]).collect(),
        lane: None,
        length: Some(4.5),
        width: None,
        future: None,
    }
}

#[test]
fn the_api_applies_the_shipped_calibration_and_uncalibrated_does_not() {
    let scene = SceneInput { agents: (0..6).map(|i| agent(i + 1, 1.8 + 3.66 * (i % 3) as f32, 18.0 + i as f32)).collect(), ..Default::default() };
    let predictor = Predictor::embedded().unwrap();
    for configuration in ["rbp", "mfrbp"] {
        let experiment = if configuration == "rbp" { Experiment::Rbp } else { Experiment::Mfrbp };
        let calibration = WeightSet::embedded(experiment).unwrap().calibration.expect("the shipped weights carry a calibration");
        let fccsp = calibration.fccsp.expect("FC-CSP's");
        let (factors, powers) = (fccsp.sigma_scale, fccsp.radial_power.expect("the shipped calibration maps the radius"));
        assert!(factors.iter().flatten().any(|s| (s - 1.0).abs() > 0.01), "a calibration that changes nothing tests nothing");
        let ego = if configuration == "mfrbp" { r#","ego":3,"rangeM":60"# } else { "" };
        let options = |extra: &str| -> Options { serde_json::from_str(&format!(r#"{{"configuration":"{configuration}"{ego}{extra}}}"#)).unwrap() };
        let calibrated = predictor.predict(&scene, &options("")).unwrap();
        let raw = predictor.predict(&scene, &options(r#","uncalibrated":true"#)).unwrap();
        let mut level1 = 0;
        for (c, r) in calibrated.iter().zip(&raw) {
            assert_eq!((c.id, c.level, &c.mean), (r.id, r.level, &r.mean), "a calibration moves no mean");
            if c.policy != "FC-CSP" {
                continue;
            }
            level1 += 1;
            for (k, (sc, sr)) in c.sigma.iter().zip(&r.sigma).enumerate() {
                let [a, b] = factors[k];
                assert!(
                    (sc[0] / sr[0] - a).abs() < 1e-4 * a && (sc[1] / sr[1] - b).abs() < 1e-4 * b,
                    "{configuration} step {k}: {sc:?} vs {sr:?}, factors {a} {b}"
                );
                assert_eq!(sc[2], sr[2], "ρ stays");
                // The 39.3 % ellipse is the one the radius map gives, the 86.5 % one the 2σ.
                let inner = 2.0 * 0.5f32.powf(1.0 / powers[k]);
                assert!((c.radii[k][0] - inner).abs() < 1e-5 && c.radii[k][1] == 2.0, "{configuration} step {k}: radii {:?}", c.radii[k]);
                assert!(powers[k] < 1.0, "the errors are heavier-tailed than a Gaussian's");
                assert_eq!(r.radii[k], [1.0, 2.0], "uncalibrated: a Gaussian's ellipses");
            }
        }
        assert!(level1 > 0, "{configuration}: some agent gets FC-CSP");
    }
}
