#![cfg(all(not(target_arch = "wasm32"), feature = "cli"))] // training is native and behind the cli feature
//! Training: losses against hand-computed values, a tiny overfit, resume = uninterrupted.

mod common;

use candle_core::{Device, Tensor};
use common::traffic;
use mfrbp::ngsim::{Scene, Split};
use mfrbp::policy::CspConfig;
use mfrbp::train::loss::{masked_mse, masked_nll, weighted_cross_entropy};
use mfrbp::train::{Experiment, Phase, TrainConfig, Trainer};

fn t3(v: Vec<f32>, b: usize, t: usize, c: usize) -> Tensor {
    Tensor::from_vec(v, (b, t, c), &Device::Cpu).unwrap()
}

fn scalar(t: Tensor) -> f32 {
    t.to_scalar::<f32>().unwrap()
}

#[test]
fn masked_mse_is_the_mean_squared_euclidean_error_over_valid_steps() {
    // One sample, two steps: errors (3, 4) -> 25 and (1, 1) -> 2; the second step masked out.
    let pred = t3(vec![0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0], 1, 2, 5);
    let fut = t3(vec![3.0, 4.0, 1.0, 1.0], 1, 2, 2);
    let mask = Tensor::from_vec(vec![1f32, 0.0], (1, 2), &Device::Cpu).unwrap();
    assert!((scalar(masked_mse(&pred, &fut, &mask).unwrap()) - 25.0).abs() < 1e-5);
    let mask = Tensor::from_vec(vec![1f32, 1.0], (1, 2), &Device::Cpu).unwrap();
    assert!((scalar(masked_mse(&pred, &fut, &mask).unwrap()) - 13.5).abs() < 1e-5);
}

#[test]
fn masked_nll_uses_reciprocal_sigmas() {
    // dx = 1, dy = 2, sx = 1/sigma_x = 2, sy = 0.5, rho = 0.5:
    // quad = 0.5 / 0.75 * (4*1 + 0.25*4 - 2*0.5*2*0.5*1*2) = (2/3) * 3 = 2
    // log term = log(2 * 0.5 / sqrt(0.75)) = -0.5 ln 0.75 = 0.143841
    // nll = 2 - 0.143841 + ln(2 pi) (1.837877) = 3.694036
    let pred = t3(vec![0.0, 0.0, 2.0, 0.5, 0.5], 1, 1, 5);
    let fut = t3(vec![1.0, 2.0], 1, 1, 2);
    let mask = Tensor::from_vec(vec![1f32], (1, 1), &Device::Cpu).unwrap();
    let nll = scalar(masked_nll(&pred, &fut, &mask).unwrap());
    assert!((nll - 3.694036).abs() < 1e-4, "{nll}");
    // A masked step does not count.
    let pred = t3(vec![0.0, 0.0, 2.0, 0.5, 0.5, 9.0, 9.0, 1.0, 1.0, 0.0], 1, 2, 5);
    let fut = t3(vec![1.0, 2.0, 0.0, 0.0], 1, 2, 2);
    let mask = Tensor::from_vec(vec![1f32, 0.0], (1, 2), &Device::Cpu).unwrap();
    assert!((scalar(masked_nll(&pred, &fut, &mask).unwrap()) - 3.694036).abs() < 1e-4);
}

#[test]
fn weighted_cross_entropy_counts_weighted_samples_only() {
    // logits (0, ln 3): p = (0.25, 0.75); class 1 -> -ln 0.75 = 0.287682; the second sample has weight 0.
    let logits = Tensor::from_vec(vec![0f32, 3f32.ln(), 5.0, -5.0], (2, 2), &Device::Cpu).unwrap();
    let classes = Tensor::from_vec(vec![1u32, 1], 2, &Device::Cpu).unwrap();
    let weight = Tensor::from_vec(vec![1f32, 0.0], 2, &Device::Cpu).unwrap();
    let ce = scalar(weighted_cross_entropy(&logits, &classes, &weight).unwrap());
    assert!((ce - 0.287682).abs() < 1e-5, "{ce}");
}

/// A few training agents with ground truth: the traffic scene, futures at constant velocity.
fn training_scene(n: usize) -> Scene {
    let s = traffic(n);
    let agents = s
        .agents
        .iter()
        .map(|a| {
            let mut a = a.clone();
            let v = mfrbp::policy::cv::velocity_per_step(&a.hist);
            let p = a.position();
            a.fut = (1..=25).map(|k| [p[0] + v[0] * k as f32, p[1] + v[1] * k as f32 * 1.02]).collect();
            a.split = Some(Split::Train);
            a.maneuver = Some(Default::default());
            a
        })
        .collect();
    Scene::new(0, agents).unwrap()
}

fn tiny() -> TrainConfig {
    TrainConfig {
        model: CspConfig {
            input_embedding: 8,
            encoder: 16,
            dyn_embedding: 8,
            soc_conv: 8,
            conv_3x1: 4,
            decoder: 16,
            pos_scale: 10.0,
            cv_residual: true,
            ..Default::default()
        },
        batch_size: 16,
        lr: 3e-3,
        mse_epochs: 2,
        nll_epochs: 1,
        patience: 5,
        ..Default::default()
    }
}

#[test]
fn a_tiny_model_overfits_a_few_samples() {
    let scenes = vec![training_scene(8)];
    let mut t = Trainer::new(tiny()).unwrap();
    let (first, n) = t.step(&scenes, Phase::Mse).unwrap();
    assert_eq!(n, 8);
    let mut last = first;
    for _ in 0..300 {
        last = t.step(&scenes, Phase::Mse).unwrap().0;
    }
    // Squared feet; the futures deviate from CV by up to ~2 % of 25 steps of ~10 ft.
    assert!(last < 0.05 * first && last < 1.0, "MSE went from {first} to {last}");
}

/// The same scenes one frame later, their agents in the validation split.
fn as_validation(train: &[Scene]) -> Vec<Scene> {
    train
        .iter()
        .map(|s| {
            Scene::new(
                1,
                s.agents
                    .iter()
                    .cloned()
                    .map(|mut a| {
                        a.split = Some(Split::Val);
                        a
                    })
                    .collect(),
            )
            .unwrap()
        })
        .collect()
}

/// The per-epoch figures that do not depend on timing.
fn losses(log: &[mfrbp::train::EpochLog]) -> Vec<(usize, Phase, f64, f64)> {
    log.iter().map(|l| (l.epoch, l.phase, l.train_loss, l.val_loss)).collect()
}

fn weights_of(dir: &std::path::Path) -> Vec<u8> {
    [std::fs::read(dir.join("csp.safetensors")).unwrap(), std::fs::read(dir.join("fccsp.safetensors")).unwrap()].concat()
}

/// A trainer of `cfg` on `threads` threads.
fn trainer(cfg: TrainConfig, threads: usize) -> Trainer {
    let mut t = Trainer::new(cfg).unwrap();
    t.set_threads(threads).unwrap();
    t
}

#[test]
fn resuming_equals_uninterrupted_training() {
    let train = vec![training_scene(12), training_scene(7)];
    let val = as_validation(&train);
    let regularised = TrainConfig { experiment: Experiment::Rbp, dropout: 0.3, weight_decay: 0.05, ..tiny() };
    let frozen = TrainConfig { experiment: Experiment::Rbp, freeze_csp: true, ..tiny() };
    let configs = [TrainConfig { experiment: Experiment::Rbp, ..tiny() }, TrainConfig { experiment: Experiment::Mfrbp, ..tiny() }, regularised, frozen];
    for (cfg, threads) in configs.into_iter().flat_map(|c| [(c.clone(), 1), (c, 2)]) {
        let experiment = cfg.experiment;
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let mut whole = trainer(cfg.clone(), threads);
        whole.fit(&train, &val, a.path(), None, &mut |_, _, _, _, _| {}).unwrap();
        let mut first = trainer(cfg, threads);
        first.fit(&train, &val, b.path(), Some(1), &mut |_, _, _, _, _| {}).unwrap();
        assert!(!first.state.finished);
        let mut rest = Trainer::resume(&b.path().join("checkpoint")).unwrap();
        rest.set_threads(threads).unwrap();
        rest.fit(&train, &val, b.path(), None, &mut |_, _, _, _, _| {}).unwrap();
        assert_eq!(whole.state.log.len(), 3, "2 MSE epochs and 1 NLL epoch");
        assert_eq!(losses(&whole.state.log), losses(&rest.state.log), "{experiment:?} on {threads} threads");
        assert_eq!(weights_of(a.path()), weights_of(b.path()), "{experiment:?} on {threads} threads: final weights differ");
        assert!(whole.state.log.iter().all(|l| l.threads == threads));
    }
}

/// The largest difference between two sets of named tensors, relative to the largest value.
fn relative_difference(a: &[(String, Tensor)], b: &[(String, Tensor)]) -> f32 {
    assert_eq!(a.iter().map(|x| &x.0).collect::<Vec<_>>(), b.iter().map(|x| &x.0).collect::<Vec<_>>());
    let (mut diff, mut scale) = (0f32, 0f32);
    for ((_, x), (_, y)) in a.iter().zip(b) {
        diff = diff.max(max_abs((x - y).unwrap()));
        scale = scale.max(max_abs(x.clone()));
    }
    diff / scale
}

#[test]
fn data_parallel_steps_follow_one_thread_within_f32_error() {
    // Scenes of several sizes, so that the shards cut through a scene and the neighbours
    // of one shard's targets are another's.
    let train = vec![training_scene(9), training_scene(4), training_scene(12)];
    let configs = [
        TrainConfig { experiment: Experiment::Csp, ..tiny() },
        TrainConfig { experiment: Experiment::Rbp, dropout: 0.3, ..tiny() },
        TrainConfig { experiment: Experiment::Mfrbp, ..tiny() },
        TrainConfig { experiment: Experiment::Rbp, detach_futures: false, ..tiny() },
    ];
    for cfg in configs {
        for phase in [Phase::Mse, Phase::Nll] {
            let what = format!("{:?}, detach {}, dropout {}, {phase:?}", cfg.experiment, cfg.detach_futures, cfg.dropout);
            let (mut one, mut two, mut three) = (trainer(cfg.clone(), 1), trainer(cfg.clone(), 2), trainer(cfg.clone(), 3));
            let g1 = one.gradients(&train, phase).unwrap();
            let g2 = two.gradients(&train, phase).unwrap();
            let g3 = three.gradients(&train, phase).unwrap();
            assert!(g1.len() > 10, "{what}: {} gradients", g1.len());
            for (g, n) in [(&g2, 2), (&g3, 3)] {
                let d = relative_difference(&g1, g);
                assert!(d < 1e-4, "{what}: gradients on {n} threads differ from one thread's by {d} (relative)");
            }
            // The first steps' losses, one thread against two.
            for step in 0..3 {
                let (l1, n1) = one.step(&train, phase).unwrap();
                let (l2, n2) = two.step(&train, phase).unwrap();
                assert_eq!(n1, n2);
                assert!((l1 - l2).abs() <= 1e-4 * l1.abs().max(1.0), "{what}: step {step}: loss {l1} on one thread, {l2} on two");
            }
        }
    }
}

#[test]
fn a_run_on_two_threads_repeats_itself() {
    let train = vec![training_scene(9), training_scene(4)];
    let val = as_validation(&train);
    let cfg = TrainConfig { experiment: Experiment::Rbp, dropout: 0.2, mirror: true, ..tiny() };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    trainer(cfg.clone(), 2).fit(&train, &val, a.path(), None, &mut |_, _, _, _, _| {}).unwrap();
    trainer(cfg, 2).fit(&train, &val, b.path(), None, &mut |_, _, _, _, _| {}).unwrap();
    assert_eq!(weights_of(a.path()), weights_of(b.path()));
}

#[test]
fn a_trainer_refuses_zero_threads() {
    let mut t = Trainer::new(tiny()).unwrap();
    assert!(t.set_threads(0).unwrap_err().to_string().contains("at least 1 thread"));
    assert_eq!(t.threads(), 1);
}

#[test]
fn mirroring_swaps_left_and_right_and_is_an_involution() {
    use mfrbp::ngsim::samples::{EMPTY, GRID_ROWS};
    let mut s = training_scene(10);
    s = Scene::new(
        0,
        s.agents
            .into_iter()
            .map(|mut a| {
                a.maneuver = Some(mfrbp::ngsim::Maneuver { lat: 1, lon: 0 });
                a
            })
            .collect(),
    )
    .unwrap();
    let m = mfrbp::train::mirror(&s).unwrap();
    assert_eq!(mfrbp::train::mirror(&m).unwrap(), s);
    for i in 0..s.len() {
        assert_eq!(m.agents[i].maneuver.unwrap().lat, 2, "a left change becomes a right change");
        assert_eq!(m.agents[i].position()[0], -s.agents[i].position()[0]);
        // A neighbour in the left lane (cells 0..13) is in the right lane (26..39) once mirrored.
        for c in 0..GRID_ROWS {
            assert_eq!(s.grid(i)[c], m.grid(i)[2 * GRID_ROWS + c]);
            assert_eq!(s.grid(i)[GRID_ROWS + c], m.grid(i)[GRID_ROWS + c]);
        }
    }
    assert!((0..s.len()).any(|i| s.grid(i)[..GRID_ROWS].iter().any(|&n| n != EMPTY)), "the scene has left neighbours");
}

#[test]
fn nll_stays_finite_when_rho_saturates_and_masked_steps_overflow() {
    // rho = 1 exactly (tanh saturates in f32) and a masked step with infinite 1/sigma.
    let pred = t3(vec![0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, f32::INFINITY, 1.0, 0.0], 1, 2, 5);
    let fut = t3(vec![0.1, 0.1, 5.0, 5.0], 1, 2, 2);
    let mask = Tensor::from_vec(vec![1f32, 0.0], (1, 2), &Device::Cpu).unwrap();
    let nll = scalar(masked_nll(&pred, &fut, &mask).unwrap());
    assert!(nll.is_finite(), "{nll}");
}

#[test]
fn a_finished_run_continues_to_a_higher_nll_cap() {
    let train = vec![training_scene(12)];
    let val = as_validation(&train);
    let dir = tempfile::tempdir().unwrap();
    let mut t = Trainer::new(TrainConfig { experiment: Experiment::Csp, ..tiny() }).unwrap();
    t.fit(&train, &val, dir.path(), None, &mut |_, _, _, _, _| {}).unwrap();
    assert!(t.state.finished && t.state.log.len() == 3);
    let mut more = Trainer::resume(&dir.path().join("checkpoint")).unwrap();
    more.extend(None, Some(1), None);
    assert!(more.state.finished, "the same cap: nothing to continue");
    more.extend(None, Some(3), None);
    assert!(!more.state.finished);
    more.fit(&train, &val, dir.path(), None, &mut |_, _, _, _, _| {}).unwrap();
    let nll = more.state.log.iter().filter(|l| l.phase == Phase::Nll).count();
    assert_eq!((more.state.log.len(), nll, more.state.finished), (5, 3, true));
}

fn tensors_of(dir: &std::path::Path) -> std::collections::HashMap<String, Tensor> {
    candle_core::safetensors::load(dir.join("csp.safetensors"), &Device::Cpu).unwrap()
}

fn max_abs(t: Tensor) -> f32 {
    t.abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
}

#[test]
fn weight_decay_shrinks_weight_matrices_only() {
    // The first Adam step is the same with and without decay (same seed, same gradients),
    // so the difference is exactly lr * decay * the initial weights, and 0 for biases and
    // for what got no gradient (the maneuver heads in the MSE phase), as PyTorch's AdamW.
    let scenes = vec![training_scene(6)];
    let (init, plain, decayed) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let cfg = TrainConfig { experiment: Experiment::Csp, ..tiny() };
    let mut a = Trainer::new(cfg.clone()).unwrap();
    a.save_weights(init.path()).unwrap();
    a.step(&scenes, Phase::Mse).unwrap();
    a.save_weights(plain.path()).unwrap();
    let mut b = Trainer::new(TrainConfig { weight_decay: 0.5, ..cfg.clone() }).unwrap();
    b.step(&scenes, Phase::Mse).unwrap();
    b.save_weights(decayed.path()).unwrap();
    let (w0, wa, wb) = (tensors_of(init.path()), tensors_of(plain.path()), tensors_of(decayed.path()));
    let (mut decayed_n, mut kept_n) = (0, 0);
    for (name, w) in &w0 {
        let moved = max_abs((&wa[name] - w).unwrap()) > 0.0;
        let want = if name.ends_with(".bias") || !moved {
            kept_n += 1;
            w.zeros_like().unwrap()
        } else {
            decayed_n += 1;
            (w * (cfg.lr * 0.5)).unwrap()
        };
        let err = max_abs(((&wa[name] - &wb[name]).unwrap() - want).unwrap());
        assert!(err < 1e-6, "{name}: off by {err}");
    }
    assert!(decayed_n > 5 && kept_n > 5, "{decayed_n} decayed, {kept_n} kept");
}

#[test]
fn dropout_acts_in_training_only() {
    let train = vec![training_scene(10)];
    let val = as_validation(&train);
    let cfg = TrainConfig { experiment: Experiment::Rbp, ..tiny() };
    let (mut plain, mut dropped) = (Trainer::new(cfg.clone()).unwrap(), Trainer::new(TrainConfig { dropout: 0.5, ..cfg }).unwrap());
    // Same initial weights: the same validation loss, dropout being off there.
    let (va, vb) = (plain.evaluate_loss(&val, Split::Val, Phase::Mse).unwrap(), dropped.evaluate_loss(&val, Split::Val, Phase::Mse).unwrap());
    assert_eq!(va, vb);
    let (la, lb) = (plain.step(&train, Phase::Mse).unwrap().0, dropped.step(&train, Phase::Mse).unwrap().0);
    assert!((la - lb).abs() > 1e-3 * la.abs(), "dropout did not change the training loss: {la} vs {lb}");
}

#[test]
fn planning_keeps_an_ego_alone_in_range_without_a_plan() {
    // One vehicle (as in the single-vehicle NGSIM files): with the ego planned nobody would
    // be left to learn from; the scene is used as in MFRBP instead.
    let mut t = Trainer::new(TrainConfig { experiment: Experiment::Planning, ..tiny() }).unwrap();
    let (loss, n) = t.step(&[training_scene(1)], Phase::Mse).unwrap();
    assert_eq!(n, 1);
    assert!(loss.is_finite() && loss > 0.0, "{loss}");
    // With neighbours the ego is planned and not a target.
    let (_, n) = t.step(&[training_scene(8)], Phase::Mse).unwrap();
    assert_eq!(n, 7);
}

#[test]
fn weights_load_from_every_storage() {
    // --init-from and --resume read f16 and 8-bit stores (`mfrbp store`) as well as f32.
    use mfrbp::policy::nn::weights::Storage;
    use mfrbp::policy::nn::WeightSet;
    let cfg = TrainConfig { experiment: Experiment::Rbp, ..tiny() };
    let mut a = Trainer::new(cfg.clone()).unwrap();
    a.step(&[training_scene(6)], Phase::Mse).unwrap();
    let f32_dir = tempfile::tempdir().unwrap();
    a.save_weights(f32_dir.path()).unwrap();
    for (storage, tol) in [(Storage::F32, 0.0), (Storage::F16, 1e-3), (Storage::Q8, 2e-2)] {
        let dir = tempfile::tempdir().unwrap();
        let stored = WeightSet::load(f32_dir.path()).unwrap().stored_as(storage).unwrap();
        assert_eq!(stored.storage().unwrap(), storage);
        stored.save(dir.path()).unwrap();
        let mut b = Trainer::new(TrainConfig { seed: 7, ..cfg.clone() }).unwrap();
        b.load_weights(dir.path()).unwrap();
        let copy = tempfile::tempdir().unwrap();
        b.save_weights(copy.path()).unwrap();
        let (want, got) = (tensors_of(f32_dir.path()), tensors_of(copy.path()));
        for (name, w) in &want {
            let err = max_abs((w - &got[name]).unwrap());
            assert!(err <= tol, "{storage:?} {name}: off by {err}");
        }
    }
}
