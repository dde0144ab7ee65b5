#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! Evaluation: the RMSE definition on a hand-computed case; CV's column needs no weights.

mod common;

use common::cv_agent;
use mfrbp::eval::{bootstrap_ratio, eval_policy, Errors, HORIZON_STEPS};
use mfrbp::ngsim::{Scene, Split};
use mfrbp::policy::{Cv, Gaussian, Prediction};
use mfrbp::rng::Rng;

fn constant_prediction(mean: [f32; 2]) -> Prediction {
    let g = Gaussian { mean, sigma_x: 1.0, sigma_y: 2.0, rho: 0.0 };
    Prediction::of_steps(vec![g; 25])
}

#[test]
fn rmse_is_the_root_of_the_mean_squared_euclidean_error_in_metres() {
    // Agent a: truth (3, 4) ft from the prediction at every step -> squared error 25 ft^2.
    // Agent b: truth 1 ft off, and its future ends after 10 steps (2 s).
    let mut a = cv_agent(1, 1, [0.0, 0.0], [0.0, 0.0]);
    a.fut = vec![[3.0, 4.0]; 25];
    let mut b = cv_agent(2, 1, [0.0, 0.0], [0.0, 0.0]);
    b.fut = vec![[1.0, 0.0]; 10];
    let mut e = Errors::default();
    e.add(&a, &constant_prediction([0.0, 0.0]));
    e.add(&b, &constant_prediction([0.0, 0.0]));
    // 1 s and 2 s (steps 4, 9): sqrt((25 + 1) / 2) ft = 3.605551 ft = 1.098972 m.
    for k in [HORIZON_STEPS[0], HORIZON_STEPS[1]] {
        assert_eq!(e.count[k], 2);
        assert!((e.rmse_m(k) - 1.098972).abs() < 1e-5, "{}", e.rmse_m(k));
    }
    // 3 s on (step 14 ...): only a counts: 5 ft = 1.524 m.
    assert_eq!(e.count[HORIZON_STEPS[2]], 1);
    assert!((e.rmse_m(HORIZON_STEPS[4]) - 1.524).abs() < 1e-5);
    // NLL in metres of a's step: dx = 0.9144 m over sigma 0.3048 m (z = 3), dy = 1.2192 m over 0.6096 m (z = 2):
    // 0.5 (9 + 4) + ln(0.3048 * 0.6096) + ln(2 pi) = 6.5 - 1.683040 + 1.837877 = 6.654837.
    assert!((e.mean_nll(HORIZON_STEPS[4]) - 6.654837).abs() < 1e-4, "{}", e.mean_nll(24));
}

#[test]
fn cv_figures_need_no_weights_and_count_only_the_split() {
    let mut agents: Vec<_> = (0..4).map(|i| cv_agent(i + 1, 2, [18.0, 100.0 * i as f32], [0.0, 9.0])).collect();
    for (i, a) in agents.iter_mut().enumerate() {
        let p = a.position();
        // Exactly constant velocity for 0 and 1; agent 2 brakes; agent 3 is in another split.
        let dv = if i == 2 { -0.2 } else { 0.0 };
        a.fut = (1..=25).map(|k| [p[0], p[1] + (9.0 + dv * k as f32) * k as f32]).collect();
        a.split = Some(if i == 3 { Split::Val } else { Split::Test });
    }
    let scene = Scene::new(0, agents).unwrap();
    let e = eval_policy(&[scene], Some(Split::Test), &Cv::default(), &|| {}).unwrap();
    assert_eq!(e.count[24], 3);
    // Only agent 2 errs: dv * k^2 = 0.2 * 625 = 125 ft at 5 s -> sqrt(125^2 / 3) ft.
    let want = (125.0f64 * 125.0 / 3.0).sqrt() * 0.3048;
    assert!((e.rmse_m(24) - want).abs() < 1e-3, "{} vs {want}", e.rmse_m(24));
}

/// Errors of vehicles 1..=n, vehicle i off by `off(i)` ft at every step, `per` samples each.
fn errors_of(n: u32, per: usize, off: impl Fn(u32) -> f32) -> Errors {
    let mut e = Errors::default();
    for i in 1..=n {
        let mut a = cv_agent(i, 1, [0.0, 0.0], [0.0, 0.0]);
        a.fut = vec![[off(i), 0.0]; 25];
        (0..per).for_each(|_| e.add(&a, &constant_prediction([0.0, 0.0])));
    }
    e
}

#[test]
fn the_bootstrap_interval_is_a_point_for_a_uniform_ratio_and_wide_for_one_outlier() {
    let mut rng = Rng::new(1);
    // Every vehicle's error halved: the ratio is 0.5 whichever vehicles are drawn.
    let (a, b) = (errors_of(20, 3, |i| i as f32), errors_of(20, 3, |i| 2.0 * i as f32));
    let r = bootstrap_ratio(&a, &b, 24, 500, &mut rng).unwrap();
    assert_eq!(r.clusters, 20);
    assert!((r.value - 0.5).abs() < 1e-9 && (r.low - 0.5).abs() < 1e-9 && (r.high - 0.5).abs() < 1e-9, "{r:?}");
    // Equal but for one vehicle of 20 with a 10x error: the ratio is far from 1, yet the
    // interval reaches 1 (the draws without that vehicle).
    let c = errors_of(20, 3, |i| if i == 7 { 10.0 } else { 1.0 });
    let d = errors_of(20, 3, |_| 1.0);
    let r = bootstrap_ratio(&c, &d, 24, 2000, &mut rng).unwrap();
    assert!(r.value > 2.0 && r.low <= 1.0 + 1e-9 && r.high > r.value, "{r:?}");
    // A vehicle counts as one cluster however many samples it brings; merge keeps them apart.
    let mut m = errors_of(2, 5, |_| 1.0);
    m.merge(&errors_of(3, 1, |_| 1.0));
    assert_eq!((m.by_vehicle.len(), m.by_vehicle[&1].count[24]), (3, 6));
    assert!(bootstrap_ratio(&a, &Errors::default(), 24, 10, &mut rng).is_none(), "no errors in the denominator");
}

#[test]
fn the_eval_command_prints_and_writes_the_table_and_the_ratios() {
    use mfrbp::synth::{csv_bytes, SynthConfig};
    let dir = tempfile::tempdir().unwrap();
    let cfg = SynthConfig { lanes: 3, road_ft: 300.0, rows: 4_000, location: "us-101".into(), ..Default::default() };
    std::fs::write(dir.path().join("synth.csv"), csv_bytes(&cfg)).unwrap();
    let json = dir.path().join("eval.json");
    // The shipped weights, all samples, 1 pass, and against themselves.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(["eval", "--split", "all", "--passes", "1", "--bootstrap", "200", "--against", "weights", "--data"])
        .arg(dir.path())
        .arg("--json")
        .arg(&json)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("paired bootstrap over the") && text.contains("L1-RBP / CSP"), "{text}");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(doc["table"].as_array().unwrap().len(), 5);
    let ratios = doc["ratios"].as_array().unwrap();
    let pairs: Vec<String> = ratios.iter().map(|r| format!("{} / {}", r["numerator"].as_str().unwrap(), r["denominator"].as_str().unwrap())).collect();
    assert_eq!(pairs, ["CSP / CV", "L1-RBP / CSP", "L1-MFRBP / CSP", "L1-MFRBP (planning) / L1-MFRBP"]);
    for r in ratios {
        for h in r["by_horizon"].as_array().unwrap() {
            let (v, lo, hi) = (h["value"].as_f64().unwrap(), h["low"].as_f64().unwrap(), h["high"].as_f64().unwrap());
            assert!(lo <= v + 1e-9 && v <= hi + 1e-9 && lo > 0.0, "{r}");
        }
    }
    // The same weights on the same vehicles and egos: every ratio is exactly 1.
    let against = doc["against"].as_array().unwrap();
    assert_eq!(against.len(), 4, "CSP, L1-RBP, L1-MFRBP and planning");
    for r in against {
        for h in r["by_horizon"].as_array().unwrap() {
            assert!(["value", "low", "high"].iter().all(|f| h[*f].as_f64() == Some(1.0)), "{r}");
        }
    }
}

#[test]
fn eval_prints_the_uncertainty_block_and_plots_parse_as_svg() {
    use mfrbp::synth::{csv_bytes, SynthConfig};
    let dir = tempfile::tempdir().unwrap();
    let cfg = SynthConfig { lanes: 3, road_ft: 300.0, rows: 4_000, location: "us-101".into(), ..Default::default() };
    std::fs::write(dir.path().join("synth.csv"), csv_bytes(&cfg)).unwrap();
    let (json, plots) = (dir.path().join("eval.json"), dir.path().join("plots"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(["eval", "--split", "all", "--passes", "1", "--bootstrap", "50", "--data"])
        .arg(dir.path().join("synth.csv"))
        .arg("--json")
        .arg(&json)
        .arg("--plot")
        .arg(&plots)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("1σ (39.3)") && text.contains("2σ (86.5)") && text.contains("Coverage at 5 s (%) with 95% intervals"), "{text}");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let csp_5s = &doc["table"][4]["columns"]["CSP"];
    assert!((csp_5s["coverage"]["2σ"]["nominal"].as_f64().unwrap() - 0.8647).abs() < 1e-4, "{csp_5s}");
    for key in ["ade_m", "fde_m", "min_ade_m", "min_fde_m", "miss_rate", "nll_mixture"] {
        assert!(csp_5s[key].as_f64().is_some(), "{key}: {csp_5s}");
    }
    assert!(csp_5s["min_fde_m"].as_f64() <= csp_5s["fde_m"].as_f64(), "the best of 6 modes is at least as close as the most likely");
    assert!(doc["coverage_5s"]["L1-RBP"]["1σ"]["low"].as_f64().is_some(), "{}", doc["coverage_5s"]);
    assert!(doc["calibrations"]["rbp"]["fitted_on"].as_str().unwrap().contains("validation split"), "the shipped weights are calibrated");
    for (name, needle) in [("rmse.svg", "RMSE (m)"), ("reliability.svg", "nominal")] {
        let svg = std::fs::read_to_string(plots.join(name)).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let texts: String = doc.descendants().filter(|n| n.is_text()).filter_map(|n| n.text()).collect();
        assert!(texts.contains(needle) && texts.contains("L1-MFRBP (planning)"), "{name}: {texts}");
        assert!(doc.descendants().filter(|n| n.has_tag_name("polyline")).count() >= 5, "{name}: a line per column or horizon");
    }
}
