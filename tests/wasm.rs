//! The WebAssembly API, run by `wasm-pack test --node`: predictions through JS values, and
//! every bad input a JS Error with a message.
#![cfg(target_arch = "wasm32")]

use mfrbp::synth::{csv_bytes, SynthConfig};
use mfrbp::wasm::{read_ngsim, Predictor};
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_test::wasm_bindgen_test;

fn js(text: &str) -> JsValue {
    js_sys::JSON::parse(text).expect("valid JSON")
}

/// `n` agents on 3 lanes at ~20 m/s, 16 points at 5 Hz, metres.
fn scene_json(n: usize) -> String {
    let agents: Vec<String> = (0..n)
        .map(|i| {
            let (lane, y0) = (i % 3 + 1, 15.0 * (i / 3) as f32);
            let x = 3.66 * lane as f32 - 1.83;
            let pts: Vec<String> = (0..16).map(|k| format!("[{x},{}]", y0 + 4.0 * (k as f32 - 15.0))).collect();
            format!(r#"{{"id":{},"history":[{}],"lane":{lane},"length":4.5,"width":1.8}}"#, i + 1, pts.join(","))
        })
        .collect();
    format!(r#"{{"agents":[{}]}}"#, agents.join(","))
}

/// A file's bytes as JS passes them to readNgsim.
fn uint8(bytes: &[u8]) -> JsValue {
    js_sys::Uint8Array::from(bytes).into()
}

fn message(e: wasm_bindgen::JsError) -> String {
    js_sys::Error::from(JsValue::from(e)).message().into()
}

fn prop(v: &JsValue, key: &str) -> JsValue {
    js_sys::Reflect::get(v, &key.into()).expect("property")
}

#[wasm_bindgen_test]
fn predicts_every_configuration() {
    let p = Predictor::new().expect("the embedded weights load");
    let scene = scene_json(12);
    for (opts, levels) in [
        (r#"{"configuration":"rbp"}"#, vec![1.0; 12]),
        (r#"{"configuration":"mfrbp","ego":5,"rangeM":60}"#, vec![]),
        (r#"{"configuration":"planning","ego":5,"rangeM":60,"plan":[[5.49,4],[5.49,8]]}"#, vec![]),
    ] {
        let out = p.predict(js(&scene), js(opts)).unwrap_or_else(|e| panic!("{opts}: {}", message(e)));
        let arr = js_sys::Array::from(&out);
        assert!(arr.length() > 0, "{opts}");
        for (i, a) in arr.iter().enumerate() {
            let mean = js_sys::Array::from(&prop(&a, "mean"));
            assert_eq!(mean.length(), 25);
            if !levels.is_empty() {
                assert_eq!(prop(&a, "level").as_f64(), Some(levels[i]));
                assert_eq!(prop(&a, "policy").as_string().as_deref(), Some("FC-CSP"));
            }
        }
    }
}

#[wasm_bindgen_test]
fn bad_inputs_are_js_errors_with_messages() {
    let p = Predictor::new().unwrap();
    let ok_scene = scene_json(4);
    let cases = [
        (r#"{"agents":[]}"#.to_string(), r#"{"configuration":"rbp"}"#, "no agents"),
        (ok_scene.clone(), r#"{"configuration":"mfrbp","ego":99,"rangeM":60}"#, "ego 99 is not in the scene"),
        (ok_scene.clone(), r#"{"configuration":"mfrbp","ego":1,"rangeM":-5}"#, "rangeM must be more than 0"),
        (ok_scene.clone(), r#"{"configuration":"mfrbp","ego":1}"#, "needs rangeM"),
        (ok_scene.clone(), r#"{"configuration":"fast"}"#, "unknown configuration"),
        (ok_scene.clone(), r#"{"configuration":"rbp","maxLevel":50}"#, "maxLevel must be at most 8, got 50"),
        (r#"{"agents":[{"id":1,"history":[[0,0],[0,1]]}]}"#.to_string(), r#"{"configuration":"rbp"}"#, "history has 2 points"),
        (r#"{"agents":[{"id":1}]}"#.to_string(), r#"{"configuration":"rbp"}"#, "history"),
        (r#"{"agents":[{"id":1,"history":[[0,0],[0,1]]},{"id":1,"history":[[0,0]]}]}"#.to_string(), r#"{"configuration":"rbp"}"#, "history has"),
        // serde reads a struct from an array too, field by field: agents first.
        ("[1,2]".to_string(), r#"{"configuration":"rbp"}"#, "scene[0]: invalid type"),
    ];
    for (scene, opts, want) in cases {
        let e = p.predict(js(&scene), js(opts)).expect_err(want);
        let msg = message(e);
        assert!(msg.contains(want), "{scene} {opts}: {msg}");
    }
    // Duplicate ids and NaN (JSON has no NaN: sent as a JS number).
    let dup = scene_json(2).replace(r#""id":2"#, r#""id":1"#);
    assert!(message(p.predict(js(&dup), js(r#"{"configuration":"rbp"}"#)).unwrap_err()).contains("appears twice"));
    // The instance still works after every error.
    assert!(p.predict(js(&ok_scene), js(r#"{"configuration":"rbp"}"#)).is_ok());
}

#[wasm_bindgen_test]
fn a_thousand_predictions_do_not_grow_wasm_memory() {
    let p = Predictor::new().unwrap();
    let scene = scene_json(4);
    let opts = r#"{"configuration":"mfrbp","ego":2,"rangeM":60}"#;
    let pages = || wasm_bindgen::memory().unchecked_into::<js_sys::WebAssembly::Memory>().buffer().unchecked_into::<js_sys::ArrayBuffer>().byte_length();
    for _ in 0..20 {
        p.predict(js(&scene), js(opts)).unwrap();
    }
    let before = pages();
    for _ in 0..1000 {
        p.predict(js(&scene), js(opts)).unwrap();
    }
    assert_eq!(pages(), before, "wasm memory grew over 1,000 predictions");
}

#[wasm_bindgen_test]
fn ngsim_bytes_become_replays_that_predict() {
    let bytes = csv_bytes(&SynthConfig { rows: 5_000, location: "us-101".into(), ..Default::default() });
    let replays = js_sys::Array::from(&read_ngsim(&uint8(&bytes), "synth.csv", None).unwrap_or_else(|e| panic!("{}", message(e))));
    assert_eq!(replays.length(), 1);
    let r = replays.get(0);
    assert_eq!(prop(&r, "location").as_string().as_deref(), Some("us-101"));
    assert_eq!(js_sys::Array::from(&prop(&r, "lanes")).length(), 6);
    // The first frame where a vehicle has 3 s of track: a scene the page would send.
    let vehicles = js_sys::Array::from(&prop(&r, "vehicles"));
    let v = vehicles.get(0);
    let (xs, ys) = (js_sys::Array::from(&prop(&v, "x")), js_sys::Array::from(&prop(&v, "y")));
    assert!(xs.length() > 30);
    let history: Vec<String> = (0..31).map(|k| format!("[{},{}]", xs.get(k).as_f64().unwrap(), ys.get(k).as_f64().unwrap())).collect();
    let scene = format!(r#"{{"agents":[{{"id":1,"history":[{}]}}]}}"#, history.join(","));
    let out = Predictor::new().unwrap().predict(js(&scene), js(r#"{"configuration":"rbp"}"#)).unwrap();
    assert_eq!(js_sys::Array::from(&out).length(), 1);
    // Errors name the file and line, and bad options are refused.
    let mut broken = bytes.clone();
    let third = broken.iter().enumerate().filter(|(_, &b)| b == b'\n').nth(1).unwrap().0 + 1;
    broken[third] = b'x';
    let e = message(read_ngsim(&uint8(&broken), "broken.csv", None).unwrap_err());
    assert!(e.starts_with("broken.csv:3:"), "{e}");
    let opts = js(r#"{"maxSeconds":-1}"#).unchecked_into();
    assert!(message(read_ngsim(&uint8(&bytes), "a.csv", Some(opts)).unwrap_err()).contains("maxSeconds"));
    assert!(message(read_ngsim(&uint8(b""), "empty.csv", None).unwrap_err()).contains("empty.csv"));
}

#[wasm_bindgen_test]
fn the_default_scene_loads_in_the_wasm_library() {
    let bytes = include_bytes!("../www/default-scene/us101-simulated-36s-seed1.csv.gz");
    let replays = js_sys::Array::from(&read_ngsim(&uint8(bytes), "us101-simulated-36s-seed1.csv.gz", None).unwrap_or_else(|e| panic!("{}", message(e))));
    assert_eq!(replays.length(), 1);
    let r = replays.get(0);
    assert_eq!(prop(&r, "simulated").as_bool(), Some(true));
    assert!(js_sys::Array::from(&prop(&r, "vehicles")).length() > 100);
}

/// The mean paths (per agent id) and every level's of a prediction.
fn paths(agents: &JsValue) -> Vec<(u32, Vec<f64>)> {
    let flat = |v: &JsValue| -> Vec<f64> {
        js_sys::Array::from(v).iter().flat_map(|p| js_sys::Array::from(&p).iter().map(|c| c.as_f64().unwrap()).collect::<Vec<_>>()).collect()
    };
    js_sys::Array::from(agents)
        .iter()
        .map(|a| {
            let mut all = flat(&prop(&a, "mean"));
            for l in js_sys::Array::from(&prop(&a, "levels")).iter() {
                all.extend(flat(&prop(&l, "mean")));
            }
            (prop(&a, "id").as_f64().unwrap() as u32, all)
        })
        .collect()
}

#[wasm_bindgen_test]
fn a_plan_update_equals_a_full_prediction_at_levels_1_to_3() {
    let p = Predictor::new().unwrap();
    let scene = scene_json(30);
    // Agent 14: lane 2, x = 5.49 m, y = 60 m, 20 m/s.
    let mut seed = 7u32;
    let mut uniform = move || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) as f64 / (1u32 << 24) as f64
    };
    let mut compared = 0;
    for max_level in 1..=3 {
        let options = |plan: &str| format!(r#"{{"configuration":"planning","ego":14,"rangeM":60,"maxLevel":{max_level},"allLevels":true,"plan":{plan}}}"#);
        let mut session = p.prepare(js(&scene), js(&options(r#"{"kind":"keepLane"}"#))).unwrap_or_else(|e| panic!("{}", message(e)));
        let mut plans = vec![r#"{"kind":"laneChange","direction":"left","durationS":3}"#.to_string(), r#"{"kind":"brake","accelMps2":4}"#.to_string()];
        for _ in 0..3 {
            plans.push(format!(
                r#"{{"kind":"drag","end":[{:.3},{:.3}],"mid":[{:.3},{:.3}]}}"#,
                1.0 + 9.0 * uniform(),
                130.0 + 40.0 * uniform(),
                2.0 + 6.0 * uniform(),
                105.0 + 10.0 * uniform()
            ));
        }
        for plan in &plans {
            let update = session.update_plan(js(plan)).unwrap_or_else(|e| panic!("{plan}: {}", message(e)));
            let full = p.predict(js(&scene), js(&options(plan))).unwrap();
            let (a, b) = (paths(&prop(&update, "agents")), paths(&full));
            assert_eq!(a.len(), b.len());
            for ((id, pa), (_, pb)) in a.iter().zip(&b) {
                assert_eq!(pa.len(), pb.len());
                let worst = pa.iter().zip(pb).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
                assert!(worst < 1e-5, "{plan} at max level {max_level}: agent {id} differs by {worst} m");
            }
            let recomputed = js_sys::Array::from(&prop(&update, "recomputed"));
            assert_eq!(recomputed.length() as usize, max_level + 1);
            assert_eq!(js_sys::Array::from(&recomputed.get(0)).get(0).as_f64(), Some(14.0));
            let level1 = js_sys::Array::from(&recomputed.get(1)).length();
            assert!(level1 > 0 && (level1 as usize) < a.len() - 1, "{level1} of {} recomputed at level 1", a.len());
            compared += 1;
        }
    }
    assert_eq!(compared, 15);
}

#[wasm_bindgen_test]
fn bad_plans_are_js_errors_and_the_session_goes_on() {
    let p = Predictor::new().unwrap();
    let scene = scene_json(12);
    let mut session = p.prepare(js(&scene), js(r#"{"configuration":"planning","ego":4,"rangeM":60,"plan":{"kind":"keepLane"}}"#)).unwrap();
    let before = js_sys::JSON::stringify(&session.predictions().unwrap()).unwrap();
    let nan = js_sys::Array::new();
    for k in 0..25 {
        let y = if k == 3 { f64::NAN } else { 4.0 * (k + 1) as f64 };
        nan.push(&js_sys::Array::of2(&5.49.into(), &y.into()));
    }
    let long = format!("[{}]", vec!["[5.49,4]"; 26].join(","));
    for (plan, want) in [
        // A JS NaN is read as JSON, where it stands as the string "NaN" (as in `predict`).
        (nan.into(), r#"plan[3][1]: plan (an array of [x, y] points): invalid type: string "NaN", expected f32"#),
        (js(&long), "more than 25 plan points: at most 25 are accepted"),
        (js("[[40,20]]"), "point 0 (t + 0.2 s) is off the road"),
        (js(r#"{"kind":"laneChange","direction":"left"}"#), "no lane to the left of lane 1"),
        (js(r#"{"kind":"fly"}"#), "unknown variant `fly`"),
        (js("7"), "plan"),
    ] {
        let e = message(session.update_plan(plan).expect_err(want));
        assert!(e.contains(want), "{want}: {e}");
    }
    assert_eq!(js_sys::JSON::stringify(&session.predictions().unwrap()).unwrap(), before, "the session is as it was");
    assert!(session.update_plan(js(r#"{"kind":"brake"}"#)).is_ok());
    let e = message(p.prepare(js(&scene), js(r#"{"configuration":"planning","ego":99,"rangeM":60,"plan":{"kind":"keepLane"}}"#)).err().unwrap());
    assert!(e.contains("ego 99"), "{e}");
    assert!(message(p.prepare(js(&scene), js(r#"{"configuration":"rbp"}"#)).err().unwrap()).contains("needs configuration \"planning\""));
}
