#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! CV, CSP and FC-CSP: exact CV, shapes, batched = per-agent inference, weights round trip.

mod common;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use common::{cv_agent, traffic};
use mfrbp::ngsim::Scene;
use mfrbp::policy::{Csp, CspConfig, Cv, FcCsp, Modes, Policy, Prediction};
use mfrbp::units::FUT_LEN;

fn random_vars() -> (VarMap, Device) {
    (VarMap::new(), Device::Cpu)
}

fn csp(vm: &VarMap, dev: &Device, cfg: &CspConfig) -> Csp {
    Csp::new(cfg, VarBuilder::from_varmap(vm, DType::F32, dev)).unwrap()
}

fn fccsp(vm: &VarMap, dev: &Device, cfg: &CspConfig) -> FcCsp {
    FcCsp::new(cfg, VarBuilder::from_varmap(vm, DType::F32, dev)).unwrap()
}

fn param_count(vm: &VarMap) -> usize {
    vm.all_vars().iter().map(|v| v.elem_count()).sum()
}

#[test]
fn cv_extrapolates_an_exact_constant_velocity_track() {
    let a = cv_agent(1, 2, [18.0, 500.0], [0.25, 9.0]);
    let scene = Scene::new(0, vec![a]).unwrap();
    let p = &Cv::default().predict(&scene, &[0], &[None]).unwrap()[0];
    assert_eq!(p.steps.len(), FUT_LEN);
    for (k, g) in p.steps.iter().enumerate() {
        let t = (k + 1) as f32;
        assert!((g.mean[0] - (18.0 + 0.25 * t)).abs() < 1e-4, "step {k}: {:?}", g.mean);
        assert!((g.mean[1] - (500.0 + 9.0 * t)).abs() < 1e-3, "step {k}: {:?}", g.mean);
    }
    // The fitted Gaussian grows with the horizon.
    assert!(p.steps.windows(2).all(|w| w[1].sigma_y >= w[0].sigma_y && w[1].sigma_x >= w[0].sigma_x));
}

#[test]
fn cv_holding_its_lane_keeps_the_longitudinal_motion_and_its_own_gaussian() {
    let a = cv_agent(1, 2, [18.0, 500.0], [0.25, 9.0]);
    let scene = Scene::new(0, vec![a]).unwrap();
    let paper = &Cv::default().predict(&scene, &[0], &[None]).unwrap()[0];
    let held = &Cv::default().holding_lane().predict(&scene, &[0], &[None]).unwrap()[0];
    let held_sigma = mfrbp::policy::CvConfig::default().held_sigma;
    assert_eq!(held_sigma.len(), FUT_LEN, "weights/cv.json holds the held variant's fit");
    for (k, (p, h)) in paper.steps.iter().zip(&held.steps).enumerate() {
        assert_eq!(h.mean, [18.0, p.mean[1]], "step {k}: the lateral position held, the longitudinal as CV's");
        assert_eq!([h.sigma_x, h.sigma_y, h.rho], held_sigma[k], "step {k}: its own fit");
    }
    // Fitted to its own errors: narrower across the road than CV's (its drift is gone).
    assert!(held.steps[FUT_LEN - 1].sigma_x < paper.steps[FUT_LEN - 1].sigma_x);
    assert_eq!(Cv::default().holding_lane().name(), "CV");
}

#[test]
fn the_cv_fit_fits_each_variant_to_its_own_errors() {
    // Cars drifting right over their history whose futures keep their lane: the held
    // variant has no lateral error, CV's grows with its drift; neither has one along the road.
    let agents: Vec<_> = (0..4)
        .map(|i| {
            let mut a = cv_agent(i, 2, [18.0, 100.0 * i as f32], [0.5, 9.0]);
            a.fut = (1..=FUT_LEN).map(|k| [18.0, 100.0 * i as f32 + 9.0 * k as f32]).collect();
            a
        })
        .collect();
    let fit = mfrbp::policy::CvConfig::fit(&agents, "synthetic").unwrap();
    for k in 0..FUT_LEN {
        assert!((fit.sigma[k][0] - 0.5 * (k + 1) as f32).abs() < 1e-3, "step {k}: {:?}", fit.sigma[k]);
        assert!(fit.held_sigma[k][0] <= 1e-3 && fit.held_sigma[k][1] <= 1e-3 && fit.sigma[k][1] <= 1e-3, "step {k}: {:?}", fit.held_sigma[k]);
    }
}

#[test]
fn csp_has_the_reference_parameter_count() {
    let (vm, dev) = random_vars();
    let _ = csp(&vm, &dev, &CspConfig::default());
    assert_eq!(param_count(&vm), 194_954);
}

#[test]
fn fccsp_adds_an_identical_future_block() {
    let (vm, dev) = random_vars();
    let _ = fccsp(&vm, &dev, &CspConfig::default());
    // CSP + future encoder (2*32+32 + 4*64*(32+64) + 2*4*64) + future pooling (64*64*9+64 + 16*64*3+16)
    // + the decoder's 80 extra context inputs (80*4*128 + 80*3 + 80*2).
    let extra = (2 * 32 + 32 + 4 * 64 * (32 + 64) + 2 * 4 * 64) + (64 * 64 * 9 + 64 + 16 * 64 * 3 + 16) + 80 * (4 * 128 + 3 + 2);
    assert_eq!(param_count(&vm), 194_954 + extra);
}

fn check_prediction(p: &Prediction) {
    assert_eq!(p.steps.len(), FUT_LEN);
    assert_eq!(p.modes.len(), 6);
    let total: f32 = p.modes.iter().map(|m| m.probability).sum();
    assert!((total - 1.0).abs() < 1e-4, "mode probabilities sum to {total}");
    let best = p.modes.iter().max_by(|a, b| a.probability.total_cmp(&b.probability)).unwrap();
    assert_eq!(p.steps, best.steps, "the prediction is the most likely mode");
    for m in &p.modes {
        assert_eq!(m.steps.len(), FUT_LEN);
        assert!(m.steps.iter().all(|g| g.sigma_x > 0.0 && g.sigma_y > 0.0 && g.rho.abs() < 1.0));
        assert!(m.steps.iter().all(|g| g.mean[0].is_finite() && g.mean[1].is_finite()));
    }
    let lat: f32 = p.lat_probs.unwrap().iter().sum();
    assert!((lat - 1.0).abs() < 1e-4);
}

fn cv_context(scene: &Scene) -> Vec<Prediction> {
    let all: Vec<usize> = (0..scene.len()).collect();
    Cv::default().predict(scene, &all, &vec![None; scene.len()]).unwrap()
}

/// The most-likely-only decode (the default) is the best mode of the all-modes decode.
fn check_most_likely(one: &[Prediction], all: &[Prediction]) {
    assert_eq!(one.len(), all.len());
    for (p, q) in one.iter().zip(all) {
        assert_eq!(p.modes.len(), 1);
        let best = q.modes.iter().max_by(|a, b| a.probability.total_cmp(&b.probability)).unwrap();
        assert_eq!((p.modes[0].lat, p.modes[0].lon), (best.lat, best.lon));
        assert!((p.modes[0].probability - best.probability).abs() < 1e-5);
        assert_eq!((p.lat_probs.is_some(), p.lon_probs.is_some()), (true, true));
        for (g, h) in p.steps.iter().zip(&q.steps) {
            let pairs = [(g.mean[0], h.mean[0]), (g.mean[1], h.mean[1]), (g.sigma_x, h.sigma_x), (g.sigma_y, h.sigma_y), (g.rho, h.rho)];
            assert!(pairs.iter().all(|(x, y)| (x - y).abs() <= 1e-4 * x.abs().max(1.0)), "{g:?} vs {h:?}");
        }
    }
}

#[test]
fn csp_and_fccsp_output_shapes() {
    let scene = traffic(30);
    let (vm, dev) = random_vars();
    let cfg = CspConfig::default();
    let all: Vec<usize> = (0..scene.len()).collect();
    let model = csp(&vm, &dev, &cfg);
    let out = model.clone().with_modes(Modes::All).predict(&scene, &all, &vec![None; scene.len()]).unwrap();
    assert_eq!(out.len(), scene.len());
    out.iter().for_each(check_prediction);
    check_most_likely(&model.predict(&scene, &all, &vec![None; scene.len()]).unwrap(), &out);

    let (vm, dev) = random_vars();
    let ctx = cv_context(&scene);
    let others: Vec<Option<&Prediction>> = ctx.iter().map(Some).collect();
    let model = fccsp(&vm, &dev, &cfg);
    let out = model.clone().with_modes(Modes::All).predict(&scene, &all, &others).unwrap();
    assert_eq!(out.len(), scene.len());
    out.iter().for_each(check_prediction);
    check_most_likely(&model.predict(&scene, &all, &others).unwrap(), &out);
}

/// Largest difference of two predictions, relative above magnitude 1: positions are
/// hundreds of feet and the sigmas of untrained models too, where f32 resolves ~1e-5 ft.
fn max_diff(a: &Prediction, b: &Prediction) -> f32 {
    a.modes
        .iter()
        .zip(&b.modes)
        .flat_map(|(m, n)| {
            let p = (m.probability - n.probability).abs();
            m.steps.iter().zip(&n.steps).map(move |(g, h)| {
                let pairs = [(g.mean[0], h.mean[0]), (g.mean[1], h.mean[1]), (g.sigma_x, h.sigma_x), (g.sigma_y, h.sigma_y), (g.rho, h.rho)];
                pairs.iter().fold(p, |acc, (x, y)| acc.max((x - y).abs() / x.abs().max(1.0)))
            })
        })
        .fold(0.0, f32::max)
}

#[test]
fn batched_scene_inference_equals_per_agent_inference() {
    let scene = traffic(40);
    let all: Vec<usize> = (0..scene.len()).collect();
    let ctx = cv_context(&scene);
    let others: Vec<Option<&Prediction>> = ctx.iter().map(Some).collect();
    // cv_residual and pos_scale exercise the non-reference output path too.
    for cfg in [CspConfig::default(), CspConfig { pos_scale: 10.0, cv_residual: true, ..CspConfig::default() }] {
        let (vm, dev) = random_vars();
        let (c, f) = (csp(&vm, &dev, &cfg), fccsp(&VarMap::new(), &dev, &cfg));
        let policies: Vec<Box<dyn Policy>> =
            vec![Box::new(c.clone()), Box::new(c.with_modes(Modes::All)), Box::new(f.clone()), Box::new(f.with_modes(Modes::All))];
        for policy in &policies {
            let batched = policy.predict(&scene, &all, &others).unwrap();
            for &i in &all {
                let single = policy.predict(&scene, &[i], &others).unwrap();
                let d = max_diff(&batched[i], &single[0]);
                assert!(d < 1e-5, "{}: agent {i} differs by {d}", policy.name());
            }
        }
    }
}

#[test]
fn fccsp_depends_on_the_neighbours_predicted_futures() {
    let scene = traffic(20);
    let (vm, dev) = random_vars();
    let model = fccsp(&vm, &dev, &CspConfig::default());
    let ctx = cv_context(&scene);
    let mut moved = ctx.clone();
    for p in &mut moved {
        for g in &mut p.steps {
            g.mean[0] += 12.0; // every neighbour "changes lane" in the future
        }
    }
    let all: Vec<usize> = (0..scene.len()).collect();
    let a = model.predict(&scene, &all, &ctx.iter().map(Some).collect::<Vec<_>>()).unwrap();
    let b = model.predict(&scene, &all, &moved.iter().map(Some).collect::<Vec<_>>()).unwrap();
    let with_nbrs = (0..scene.len()).find(|&i| scene.grid(i).iter().any(|&n| n != mfrbp::ngsim::samples::EMPTY)).unwrap();
    assert!(max_diff(&a[with_nbrs], &b[with_nbrs]) > 1e-4);
    // FC-CSP without lower-level predictions is an error, not a panic.
    let err = model.predict(&scene, &all, &vec![None; scene.len()]).unwrap_err().to_string();
    assert!(err.contains("lower-level prediction"), "{err}");
}

#[test]
fn weights_round_trip_through_safetensors_bytes() {
    let scene = traffic(12);
    let all: Vec<usize> = (0..scene.len()).collect();
    let (vm, dev) = random_vars();
    let cfg = CspConfig::default();
    let model = csp(&vm, &dev, &cfg);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("csp.safetensors");
    vm.save(&path).unwrap();
    let loaded = Csp::from_safetensors(&cfg, &std::fs::read(&path).unwrap(), &dev).unwrap();
    let none = vec![None; scene.len()];
    let a = model.predict(&scene, &all, &none).unwrap();
    let b = loaded.predict(&scene, &all, &none).unwrap();
    assert_eq!(a, b);
    // Bytes of the wrong model are a clear error.
    let err = FcCsp::from_safetensors(&cfg, &std::fs::read(&path).unwrap(), &dev).unwrap_err().to_string();
    assert!(err.contains("fut_enc") || err.contains("shape"), "{err}");
}

/// The reference formulation: scatter into (B, 64, 13, 3), Conv2d, Conv2d(3x1), MaxPool2d((2,1), pad (1,0)).
#[test]
fn social_pooling_equals_the_reference_convolutions() {
    use mfrbp::policy::nn::social::SocialPooling;
    let (vm, dev) = random_vars();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let pool = SocialPooling::new(64, 64, 16, 0.1, vb.pp("s")).unwrap();
    let (m, b) = (30usize, 4usize);
    let enc = Tensor::randn(0f32, 1.0, (m, 64), &dev).unwrap();
    // A grid with some empty cells (index m) and repeated neighbours.
    let grid: Vec<u32> = (0..b * 39).map(|k| if k % 3 == 0 { m as u32 } else { ((k * 7) % m) as u32 }).collect();
    let grid_t = Tensor::from_vec(grid.clone(), b * 39, &dev).unwrap();
    let ours = pool.forward(&enc, &grid_t).unwrap();

    let vars = vm.data().lock().unwrap();
    let w = |n: &str| vars[n].as_tensor().clone();
    let table = Tensor::cat(&[&enc, &Tensor::zeros((1, 64), DType::F32, &dev).unwrap()], 0).unwrap();
    let social = table.index_select(&grid_t, 0).unwrap().reshape((b, 3, 13, 64)).unwrap().permute((0, 3, 2, 1)).unwrap().contiguous().unwrap();
    let leaky = |x: Tensor| candle_nn::ops::leaky_relu(&x, 0.1).unwrap();
    let x = leaky(social.conv2d(&w("s.conv.weight"), 0, 1, 1, 1).unwrap().broadcast_add(&w("s.conv.bias").reshape((1, 64, 1, 1)).unwrap()).unwrap());
    let x = leaky(x.conv2d(&w("s.conv_3x1.weight"), 0, 1, 1, 1).unwrap().broadcast_add(&w("s.conv_3x1.bias").reshape((1, 16, 1, 1)).unwrap()).unwrap());
    // Pad one row of -inf on top, then pool pairs: rows (pad, 0), (1, 2), ..., (7, 8).
    let pad = Tensor::full(f32::NEG_INFINITY, (b, 16, 1, 1), &dev).unwrap();
    let x = Tensor::cat(&[&pad, &x], 2).unwrap().max_pool2d_with_stride((2, 1), (2, 1)).unwrap();
    let reference = x.reshape((b, 80)).unwrap();
    let d = (&ours - reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    assert!(d < 1e-4, "social pooling differs from the reference convolutions by {d}");
    // The same weights as constants (inference: the kernels laid out once) give the same bits.
    let constants: std::collections::HashMap<String, Tensor> = vars.iter().map(|(k, v)| (k.clone(), v.as_tensor().copy().unwrap())).collect();
    let loaded = SocialPooling::new(64, 64, 16, 0.1, VarBuilder::from_tensors(constants, DType::F32, &dev).pp("s")).unwrap();
    let bits = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap().into_iter().map(f32::to_bits).collect::<Vec<_>>();
    assert_eq!(bits(&ours), bits(&loaded.forward(&enc, &grid_t).unwrap()));
}

#[test]
fn stored_weights_load_back_within_their_precision() {
    use mfrbp::policy::nn::weights::{load, store, Storage};
    let dev = Device::Cpu;
    let mut tensors = std::collections::HashMap::new();
    tensors.insert("w".to_string(), Tensor::randn(0f32, 0.3, (16, 3, 5), &dev).unwrap());
    tensors.insert("b".to_string(), Tensor::randn(0f32, 0.3, 16, &dev).unwrap());
    tensors.insert("zero".to_string(), Tensor::zeros((4, 4), DType::F32, &dev).unwrap());
    let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for storage in [Storage::F32, Storage::F16, Storage::Q8] {
        let back = load(store(&tensors, storage).unwrap()).unwrap();
        assert_eq!(back.len(), 3, "{storage:?}: scales are not weights");
        for (name, t) in &tensors {
            let (a, b) = (flat(t), flat(&back[name]));
            assert_eq!(back[name].dims(), t.dims());
            // q8: half a step of the row's scale (max |w| / 127); biases stay f32.
            let rows = t.dim(0).unwrap();
            for (r, (ra, rb)) in a.chunks(a.len() / rows).zip(b.chunks(b.len() / rows)).enumerate() {
                let max = ra.iter().fold(0f32, |m, v| m.max(v.abs()));
                let tol = match storage {
                    Storage::F32 => 0.0,
                    Storage::F16 => max * 1e-3,
                    Storage::Q8 if t.rank() == 1 => 0.0,
                    Storage::Q8 => max / 127.0 / 2.0 + 1e-7,
                };
                let err = ra.iter().zip(rb).fold(0f32, |m, (x, y)| m.max((x - y).abs()));
                assert!(err <= tol, "{storage:?} {name} row {r}: error {err} > {tol}");
            }
        }
    }
    // An 8-bit tensor without its scales is refused with its name.
    let mut q = store(&tensors, Storage::Q8).unwrap();
    q.remove("w.q8_scale");
    let e = load(q).unwrap_err().to_string();
    assert!(e.contains("w.q8_scale"), "{e}");
}

#[test]
fn a_weight_set_saves_loads_and_converts_its_storage() {
    use mfrbp::policy::nn::weights::Storage;
    use mfrbp::policy::nn::{Experiment, WeightSet};
    let set = WeightSet::embedded(Experiment::Rbp).unwrap();
    assert_eq!((set.experiment, set.storage().unwrap()), (Experiment::Rbp, Storage::Q8));
    let dir = tempfile::tempdir().unwrap();
    set.save(dir.path()).unwrap();
    assert!(WeightSet::exists(dir.path()));
    let back = WeightSet::load(dir.path()).unwrap();
    assert_eq!(back.hash(), set.hash(), "the files are stored as they were");
    assert_eq!(back.model, set.model);
    // In f32 the same networks predict the same (q8 values are exact in f32).
    let f32_set = set.stored_as(Storage::F32).unwrap();
    assert_eq!(f32_set.storage().unwrap(), Storage::F32);
    assert_ne!(f32_set.hash(), set.hash());
    let scene = traffic(8);
    let all: Vec<usize> = (0..scene.len()).collect();
    let none = vec![None; scene.len()];
    let dev = Device::Cpu;
    let (a, b) = (set.csp(&dev).unwrap().predict(&scene, &all, &none).unwrap(), f32_set.csp(&dev).unwrap().predict(&scene, &all, &none).unwrap());
    for (p, q) in a.iter().zip(&b) {
        for (g, h) in p.steps.iter().zip(&q.steps) {
            assert!((g.mean[0] - h.mean[0]).abs() < 1e-4 && (g.mean[1] - h.mean[1]).abs() < 1e-4);
        }
    }
    assert!(set.fccsp(&dev).unwrap().is_some());
}

#[test]
fn a_weight_set_refuses_parts_that_do_not_belong_together() {
    use mfrbp::policy::nn::WeightSet;
    let csp_bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/weights/embedded/rbp/csp.safetensors")).unwrap();
    let config = |exp: &str| format!(r#"{{"experiment":"{exp}","model":{}}}"#, serde_json::to_string(&CspConfig::default()).unwrap());
    let e = WeightSet::from_bytes(&config("rbp"), csp_bytes.clone(), None).unwrap_err().to_string();
    assert!(e.contains("experiment rbp need fccsp.safetensors"), "{e}");
    let e = WeightSet::from_bytes(&config("csp"), csp_bytes.clone(), Some(csp_bytes.clone())).unwrap_err().to_string();
    assert!(e.contains("csp have no fccsp.safetensors"), "{e}");
    let no_experiment = format!(r#"{{"model":{}}}"#, serde_json::to_string(&CspConfig::default()).unwrap());
    let e = WeightSet::from_bytes(&no_experiment, csp_bytes.clone(), None).unwrap_err().to_string();
    assert!(e.contains("config.json") && e.contains("experiment"), "{e}");
    let e = WeightSet::from_bytes(&config("l3"), csp_bytes, None).unwrap_err().to_string();
    assert!(e.contains("l3"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let e = WeightSet::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("config.json"), "{e}");
}
