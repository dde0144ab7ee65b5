#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! Imported PyTorch highwayNet checkpoints against the reference PyTorch code: the fixtures in
//! tests/fixtures/torch/ were made once by make_fixtures.py with torch (its version in
//! TORCH_VERSION) from the reference's model.py; these tests need no torch.
//!
//! The tiny checkpoints (random weights, both torch.save formats, the alias, a dict holding
//! the state dict, no maneuvers) are committed; the three real ones are read from
//! ../shared/reference/checkpoints (or MFRBP_CHECKPOINTS) and skipped when absent.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor, D};
use mfrbp::ngsim::Scene;
use mfrbp::policy::nn::batch::Inputs;
use mfrbp::policy::nn::torch_import::{self, highway_net, read_checkpoint, Format};
use mfrbp::policy::nn::{decode, Csp, NeighbourFrame, WeightSet};
use mfrbp::policy::Policy;
use mfrbp::units::{FUT_LEN, GRID_CELLS, GRID_ROWS};

/// Relative error bound of every output against torch's (f32), see `close`.
const TOL: f32 = 1e-4;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/torch")
}

fn checkpoints() -> Option<PathBuf> {
    let dir = std::env::var_os("MFRBP_CHECKPOINTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/checkpoints"));
    dir.is_dir().then_some(dir)
}

fn load(path: &Path) -> HashMap<String, Tensor> {
    candle_core::safetensors::load(path, &Device::Cpu).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The fixture batch as our inputs in the reference's convention: rows = the B targets, then
/// the N neighbours in the reference's grid order (sample, lane, row); the grid of each target
/// points at its neighbours' rows.
fn fixture_inputs() -> (Inputs, HashMap<String, Tensor>) {
    let t = load(&fixtures().join("inputs.safetensors"));
    let hist = t["hist"].transpose(0, 1).unwrap(); // (B, 16, 2)
    let nbrs = t["nbrs"].transpose(0, 1).unwrap(); // (N, 16, 2)
    let (b, n) = (hist.dim(0).unwrap(), nbrs.dim(0).unwrap());
    let mask: Vec<Vec<Vec<u8>>> = t["mask"].to_vec3().unwrap();
    let m = (b + n) as u32;
    let mut grid = vec![m; b * GRID_CELLS];
    let mut next = b as u32;
    for (s, lanes) in mask.iter().enumerate() {
        for (lane, rows) in lanes.iter().enumerate() {
            for (row, &set) in rows.iter().enumerate() {
                if set != 0 {
                    grid[s * GRID_CELLS + lane * GRID_ROWS + row] = next;
                    next += 1;
                }
            }
        }
    }
    assert_eq!(next, m, "the mask marks as many cells as there are neighbours");
    let inp = Inputs {
        hist: Tensor::cat(&[&hist, &nbrs], 0).unwrap().contiguous().unwrap(),
        grid: Tensor::from_vec(grid, b * GRID_CELLS, &Device::Cpu).unwrap(),
        targets: Tensor::arange(0u32, b as u32, &Device::Cpu).unwrap(),
        fut: None,
        rows: Vec::new(),
        origins: Vec::new(),
        target_agents: (0..b).map(|i| (0, i)).collect(),
        frame: NeighbourFrame::Target,
    };
    (inp, t)
}

/// Largest relative error of `ours` against `theirs` (same shape), element-wise, with values
/// under 1 in magnitude compared absolutely: |a - b| / max(|b|, 1).
fn rel_err(ours: &Tensor, theirs: &Tensor) -> f32 {
    assert_eq!(ours.dims(), theirs.dims());
    let a: Vec<f32> = ours.flatten_all().unwrap().to_vec1().unwrap();
    let b: Vec<f32> = theirs.flatten_all().unwrap().to_vec1().unwrap();
    a.iter().zip(&b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)).fold(0.0, f32::max)
}

fn close(what: &str, ours: &Tensor, theirs: &Tensor) {
    let e = rel_err(ours, theirs);
    println!("  {what}: max relative error {e:.2e}");
    assert!(e <= TOL, "{what}: relative error {e:e} above {TOL:e}");
}

/// Our forward of an imported checkpoint against torch's outputs on the fixture batch.
fn check_against_torch(name: &str, bytes: &[u8], outputs: &Path) {
    println!("{name}:");
    let (set, config) = torch_import::import_highway_net(bytes, name, None, None).unwrap();
    assert_eq!(config.model.neighbour_frame, NeighbourFrame::Target);
    let csp = set.csp(&Device::Cpu).unwrap();
    let (inp, _) = fixture_inputs();
    let want = load(outputs);
    // (K, 25, B, 5) -> ours (K, B, 25, 5).
    let fut_pred = &want["fut_pred"];
    if !config.model.maneuvers {
        let ours = csp.forward(&inp, Some(&decode::onehot(&vec![0; inp.n_targets()], &Device::Cpu).unwrap())).unwrap();
        close("trajectory (no maneuvers)", &ours.traj.get(0).unwrap(), &fut_pred.transpose(0, 1).unwrap());
        return;
    }
    let ours = csp.forward(&inp, None).unwrap();
    close("6-mode means, 1/sigma, rho", &ours.traj, &fut_pred.transpose(1, 2).unwrap());
    for (k, what) in [(0, "means"), (2, "1/sigma"), (4, "rho")] {
        let len = if k == 4 { 1 } else { 2 };
        close(
            &format!("  of which {what}"),
            &ours.traj.narrow(D::Minus1, k, len).unwrap(),
            &fut_pred.transpose(1, 2).unwrap().narrow(D::Minus1, k, len).unwrap(),
        );
    }
    let softmax = |t: &Tensor| candle_nn::ops::softmax(t, D::Minus1).unwrap();
    close("lateral maneuver probabilities", &softmax(&ours.lat_logits), &want["lat_pred"]);
    close("longitudinal maneuver probabilities", &softmax(&ours.lon_logits), &want["lon_pred"]);
    let theirs_best = decode::most_likely(&want["lat_pred"], &want["lon_pred"]).unwrap();
    assert_eq!(decode::most_likely(&ours.lat_logits, &ours.lon_logits).unwrap(), theirs_best, "the same most likely mode for every target");
    // Train mode: the given maneuvers decoded.
    let t = load(&fixtures().join("inputs.safetensors"));
    let given = Tensor::cat(&[&t["lat_enc"], &t["lon_enc"]], 1).unwrap();
    let ours = csp.forward(&inp, Some(&given)).unwrap();
    close("decoded given maneuvers (train mode)", &ours.traj.get(0).unwrap(), &want["fut_train"].transpose(0, 1).unwrap());
}

/// Whether two sets of named tensors hold exactly the same values.
fn same_values(a: &HashMap<String, Tensor>, b: &HashMap<String, Tensor>) -> bool {
    let values = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    a.len() == b.len() && a.iter().all(|(k, t)| b.get(k).is_some_and(|u| values(t) == values(u)))
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn tiny_checkpoints_match_torch() {
    for name in ["tiny-zip", "tiny-legacy-dict", "tiny-nomaneuver-legacy"] {
        check_against_torch(name, &read(&fixtures().join(format!("{name}.pt"))), &fixtures().join(format!("{name}.outputs.safetensors")));
    }
}

#[test]
fn real_checkpoints_match_torch() {
    let Some(dir) = checkpoints() else {
        eprintln!("real_checkpoints_match_torch: skipped, no ../shared/reference/checkpoints (set MFRBP_CHECKPOINTS)");
        return;
    };
    for name in ["cslstm-m-ngsim-full.tar", "cslstm-m-ngsim-legacy-dict.pth.tar", "cslstm-nomaneuver-legacy.tar"] {
        check_against_torch(name, &read(&dir.join(name)), &fixtures().join(format!("{name}.outputs.safetensors")));
    }
}

#[test]
fn formats_containers_aliases_and_variants_are_recognised() {
    let zip = read_checkpoint(&read(&fixtures().join("tiny-zip.pt"))).unwrap();
    assert_eq!((zip.format, zip.state_dict_key.as_deref()), (Format::Zip, None));
    let legacy = read_checkpoint(&read(&fixtures().join("tiny-legacy-dict.pt"))).unwrap();
    assert_eq!((legacy.format, legacy.state_dict_key.as_deref()), (Format::Legacy, Some("state_dict")));
    assert!(legacy.tensors.iter().any(|(n, _)| n == "soc_conv_3x1.weight"));
    let (cfg, tensors, notes) = highway_net(&legacy.tensors).unwrap();
    assert_eq!(notes.aliases.len(), 2);
    assert!(tensors.contains_key("soc.conv_3x1.weight") && cfg.maneuvers);
    assert_eq!((cfg.input_embedding, cfg.encoder, cfg.dyn_embedding, cfg.soc_conv, cfg.conv_3x1, cfg.decoder), (7, 8, 5, 6, 4, 12));
    assert_eq!((cfg.pos_scale, cfg.cv_residual, cfg.neighbour_frame), (1.0, false, NeighbourFrame::Target));
    let bare = read_checkpoint(&read(&fixtures().join("tiny-nomaneuver-legacy.pt"))).unwrap();
    let (cfg, tensors, notes) = highway_net(&bare.tensors).unwrap();
    assert!(!cfg.maneuvers && !tensors.contains_key("dec.op_lat.weight"));
    assert_eq!(notes.dropped.len(), 4, "the unused maneuver heads are dropped and said so");
}

/// The error of importing the tiny checkpoint's tensors changed by `edit`.
fn import_error(edit: impl FnOnce(&mut Vec<(String, Tensor)>)) -> String {
    let mut t = read_checkpoint(&read(&fixtures().join("tiny-zip.pt"))).unwrap().tensors;
    edit(&mut t);
    highway_net(&t).map(|_| ()).expect_err("the import fails").to_string()
}

#[test]
fn mismatches_are_errors_naming_the_tensor() {
    let e = import_error(|t| t.retain(|(n, _)| n != "dyn_emb.bias"));
    assert!(e.contains("missing tensor dyn_emb.bias"), "{e}");
    let e = import_error(|t| t.push(("enc_lstm.weight_ih_l1".into(), Tensor::zeros((32, 8), DType::F32, &Device::Cpu).unwrap())));
    assert!(e.contains("unexpected tensor enc_lstm.weight_ih_l1") && e.contains("another architecture"), "{e}");
    let e = import_error(|t| t.iter_mut().filter(|(n, _)| n == "op.bias").for_each(|(_, v)| *v = Tensor::zeros(4, DType::F32, &Device::Cpu).unwrap()));
    assert!(e.contains("tensor op.bias has shape [4]; expected [5]"), "{e}");
    let e = import_error(|t| {
        t.iter_mut().filter(|(n, _)| n == "dec_lstm.weight_ih_l0").for_each(|(_, v)| *v = Tensor::zeros((48, 29), DType::F32, &Device::Cpu).unwrap())
    });
    assert!(e.contains("dec_lstm.weight_ih_l0 has input width 29"), "{e}");
    let e = import_error(|t| t.retain(|(n, _)| n.starts_with("ip_emb") || n.starts_with("enc_lstm")));
    assert!(e.contains("missing tensor"), "{e}");
}

#[test]
fn unreadable_files_say_why() {
    let err = |b: &[u8]| read_checkpoint(b).map(|_| ()).expect_err("not read").to_string();
    assert!(err(b"hello").contains("not a PyTorch checkpoint"));
    let legacy = read(&fixtures().join("tiny-nomaneuver-legacy.pt"));
    let e = err(&legacy[..legacy.len() - 10]);
    assert!(e.contains("the file ends first"), "{e}");
    let mut longer = legacy.clone();
    longer.extend_from_slice(b"xx");
    assert!(err(&longer).contains("2 bytes after the last storage"));
    let zip = read(&fixtures().join("tiny-zip.pt"));
    assert!(err(&zip[..zip.len() / 2]).contains("torch zip archive"));
}

/// The reference convention's inputs: each target's neighbours encoded for it, relative to
/// the target's current position (utils.py getHistory(vehId, t, refVehId)).
#[test]
fn target_frame_inputs_are_the_references() {
    let scene: Scene = common::traffic(12);
    let targets: Vec<usize> = (0..scene.len()).collect();
    let parts = [mfrbp::policy::nn::batch::Part { scene: &scene, targets: &targets }];
    let own = Inputs::new(&parts, &Device::Cpu).unwrap();
    let theirs = Inputs::in_frame(&parts, NeighbourFrame::Target, &Device::Cpu).unwrap();
    let pairs: usize = targets.iter().map(|&t| scene.grid(t).iter().filter(|&&n| n != mfrbp::ngsim::samples::EMPTY).count()).sum();
    assert!(pairs > scene.len(), "the scene has neighbours to share");
    assert_eq!((own.rows.len(), theirs.rows.len()), (scene.len(), scene.len() + pairs));
    let hist: Vec<Vec<Vec<f32>>> = theirs.hist.to_vec3().unwrap();
    let grid: Vec<u32> = theirs.grid.to_vec1().unwrap();
    for (b, &t) in targets.iter().enumerate() {
        let o = scene.agents[t].position();
        for (cell, &n) in scene.grid(t).iter().enumerate() {
            let row = grid[b * GRID_CELLS + cell] as usize;
            if n == mfrbp::ngsim::samples::EMPTY {
                assert_eq!(row, theirs.rows.len());
                continue;
            }
            let nb = &scene.agents[n as usize];
            let want: Vec<Vec<f32>> = nb.hist.iter().map(|q| vec![q[0] - o[0], q[1] - o[1]]).collect();
            assert_eq!(hist[row], want);
        }
    }
    // A model of one convention refuses inputs of the other.
    let (set, _) = torch_import::import_highway_net(&read(&fixtures().join("tiny-zip.pt")), "tiny-zip.pt", None, None).unwrap();
    let csp = set.csp(&Device::Cpu).unwrap();
    let e = csp.forward(&own, None).map(|_| ()).expect_err("refused").to_string();
    assert!(e.contains("neighbour frame"), "{e}");
    let preds = csp.predict(&scene, &targets, &[]).unwrap();
    assert_eq!(preds.len(), targets.len());
    assert!(preds.iter().all(|p| p.steps.len() == FUT_LEN && p.lat_probs.is_some()));
}

#[cfg(feature = "cli")] // the mfrbp binary
#[test]
fn import_torch_writes_a_weight_set_the_library_loads() {
    let out = tempfile::tempdir().unwrap();
    let src = fixtures().join("tiny-legacy-dict.pt");
    let licence = out.path().join("LICENSE-x");
    std::fs::write(&licence, "MIT License\n").unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(["import-torch", src.to_str().unwrap(), "--out", out.path().to_str().unwrap(), "--license", licence.to_str().unwrap(), "--note", "synthetic"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("alias: soc_conv_3x1.weight -> conv_3x1.weight"), "{stdout}");
    let dir = out.path().join("csp");
    let set = WeightSet::load(&dir).unwrap();
    let config: torch_import::ImportedConfig = set.config().unwrap();
    assert_eq!(config.imported_from.sha256, torch_import::sha256_hex(&read(&src)));
    assert_eq!((config.note.as_deref(), config.license.as_deref()), (Some("synthetic"), Some("LICENSE")));
    assert_eq!(std::fs::read_to_string(dir.join("LICENSE")).unwrap(), "MIT License\n");
    let csp: Csp = set.csp(&Device::Cpu).unwrap();
    let scene = common::traffic(8);
    assert_eq!(csp.predict(&scene, &[0, 3], &[]).unwrap().len(), 2);
    // A legacy file cut short is refused with its reason and how to re-save it.
    let cut = out.path().join("cut.pt");
    let bytes = read(&src);
    std::fs::write(&cut, &bytes[..200]).unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(["import-torch", cut.to_str().unwrap(), "--out", out.path().to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && stderr.contains("_use_new_zipfile_serialization=True"), "{stderr}");
}

/// `mfrbp train --init-from` an imported set with `--freeze-csp`: CSP stays the imported one,
/// and the trained set keeps the source, the caveat (less "untrained") and the licence.
#[cfg(feature = "cli")]
#[test]
fn fccsp_trained_over_imported_weights_keeps_their_provenance() {
    let out = tempfile::tempdir().unwrap();
    let p = |x: &std::path::Path| x.to_str().unwrap().to_string();
    let mfrbp = |args: &[String]| {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_mfrbp")).args(args).output().unwrap();
        assert!(run.status.success(), "mfrbp {}: {}", args.join(" "), String::from_utf8_lossy(&run.stderr));
    };
    let licence = out.path().join("LICENSE-x");
    std::fs::write(&licence, "MIT License\n").unwrap();
    let imported = out.path().join("imported");
    let src = fixtures().join("tiny-zip.pt");
    let s = |x: &str| x.to_string();
    mfrbp(&[s("import-torch"), p(&src), s("--out"), p(&imported), s("--with-fccsp"), s("--license"), p(&licence), s("--note"), s("synthetic")]);
    let data = out.path().join("data");
    std::fs::create_dir(&data).unwrap();
    mfrbp(&[s("synth"), s("--out"), p(&data.join("synthetic-us101.csv")), s("--rows"), s("8000"), s("--seed"), s("3")]);
    let alone = std::process::Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(["train", "--data", &p(&data), "--experiment", "rbp", "--freeze-csp", "--out", &p(&out.path().join("alone"))])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&alone.stderr);
    assert!(!alone.status.success() && stderr.contains("give them with --init-from"), "a frozen CSP needs weights: {stderr}");
    let trained = out.path().join("trained").join("rbp");
    mfrbp(&[
        s("train"),
        s("--data"),
        p(&data),
        s("--experiment"),
        s("rbp"),
        s("--init-from"),
        p(&imported.join("rbp")),
        s("--freeze-csp"),
        s("--mse-epochs"),
        s("0"),
        s("--nll-epochs"),
        s("1"),
        s("--out"),
        p(&trained),
    ]);
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(trained.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["imported_from"]["sha256"].as_str(), Some(torch_import::sha256_hex(&read(&src)).as_str()), "{config}");
    assert_eq!(config["model"]["neighbour_frame"], "target");
    let note = config["note"].as_str().unwrap();
    assert!(note.starts_with("synthetic; FC-CSP then trained by mfrbp train (experiment rbp) over this CSP, frozen") && !note.contains("untrained"), "{note}");
    assert_eq!(std::fs::read_to_string(trained.join("LICENSE")).unwrap(), "MIT License\n");
    let (before, after) = (WeightSet::load(&imported.join("rbp")).unwrap(), WeightSet::load(&trained).unwrap());
    let ((csp0, fc0), (csp1, fc1)) = (before.tensors().unwrap(), after.tensors().unwrap());
    assert!(same_values(&csp0, &csp1), "CSP is frozen");
    let (fc0, fc1) = (fc0.unwrap(), fc1.unwrap());
    assert!(!same_values(&fc0, &fc1), "FC-CSP was trained");
}

/// The FC-CSP built over an imported CSP predicts as the CSP does until trained (its future
/// branch's weights in the decoder are zero), whatever the neighbours' futures.
#[test]
fn fccsp_over_an_imported_csp_starts_equal_to_it() {
    let (set, config) = torch_import::import_highway_net_rbp(&read(&fixtures().join("tiny-zip.pt")), "tiny-zip.pt", None, None).unwrap();
    assert_eq!(config.experiment, mfrbp::policy::nn::Experiment::Rbp);
    let dev = Device::Cpu;
    let (csp, fccsp) = (set.csp(&dev).unwrap(), set.fccsp(&dev).unwrap().expect("an FC-CSP"));
    let scene = common::traffic(15);
    let all: Vec<usize> = (0..scene.len()).collect();
    let level0 = csp.predict(&scene, &all, &[]).unwrap();
    // Futures far from level 0's: they must not matter.
    let mut moved = level0.clone();
    moved.iter_mut().for_each(|p| p.steps.iter_mut().for_each(|g| g.mean[0] += 7.0));
    let others: Vec<Option<&mfrbp::policy::Prediction>> = moved.iter().map(Some).collect();
    let level1 = fccsp.predict(&scene, &all, &others).unwrap();
    for (a, b) in level0.iter().zip(&level1) {
        for (x, y) in a.steps.iter().zip(&b.steps) {
            assert!((x.mean[0] - y.mean[0]).abs() < 1e-4 && (x.mean[1] - y.mean[1]).abs() < 1e-4 && (x.sigma_x - y.sigma_x).abs() < 1e-4);
        }
    }
    // And the future branch is wired: with non-zero decoder weights for it, it matters.
    let (_, fc_t) = set.tensors().unwrap();
    let mut fc_t = fc_t.unwrap();
    let w = fc_t["dec.lstm.weight_ih_l0"].clone();
    fc_t.insert("dec.lstm.weight_ih_l0".into(), (w + 0.05).unwrap());
    let changed = mfrbp::policy::nn::FcCsp::new(&config.model, candle_nn::VarBuilder::from_tensors(fc_t, DType::F32, &dev)).unwrap();
    let other = changed.predict(&scene, &all, &others).unwrap();
    assert!(other.iter().zip(&level0).any(|(a, b)| (a.steps[24].mean[1] - b.steps[24].mean[1]).abs() > 1e-3));
}

/// The shipped imported set (weights/imported-cslstm/rbp) runs through the JS-facing API in
/// every configuration, as the npm package's `Predictor.fromSafetensors` would run it.
#[test]
fn the_imported_set_predicts_through_the_api() {
    use mfrbp::api::{AgentInput, Options, Predictor, SceneInput};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/imported-cslstm/rbp");
    let set = WeightSet::load(&dir).unwrap();
    let config: torch_import::ImportedConfig = set.config().unwrap();
    assert!(config.note.as_deref().unwrap_or_default().contains("NOT held out"));
    assert_eq!(config.model.neighbour_frame, NeighbourFrame::Target);
    let predictor = Predictor::with_weights(&set).unwrap();
    let agents = (0..12u32)
        .map(|i| {
            let (x, y0, v) = (1.8 + 3.66 * (i % 3) as f32, 12.0 * (i / 3) as f32, 25.0 + i as f32 * 0.3);
            AgentInput {
                id: i + 1,
                history: (0..16).map(|k| [x, y0 - v * 0.2 * (15 - k) as f32]).collect(),
                lane: None,
                length: Some(4.5),
                width: None,
                future: None,
            }
        })
        .collect();
    let scene = SceneInput { agents, frame: 0, lanes: None };
    for options in [r#"{"configuration":"rbp"}"#, r#"{"configuration":"mfrbp","ego":5,"rangeM":60}"#, r#"{"configuration":"rbp","maxLevel":0}"#] {
        let out = predictor.predict(&scene, &serde_json::from_str::<Options>(options).unwrap()).unwrap();
        assert!(!out.is_empty(), "{options}");
        // About 25 m/s for 5 s: the last mean roughly 125 m ahead of the last point.
        for a in &out {
            let last = a.mean.last().unwrap()[1];
            assert!((80.0..170.0).contains(&last), "{options}: agent {} ends at y {last}", a.id);
        }
    }
}

/// Training keeps the reference convention, for CSP (fine-tuning imported weights) and for
/// FC-CSP over it; with `freeze_csp` a step changes FC-CSP's weights and not CSP's.
#[cfg(feature = "cli")] // training is behind the cli feature
#[test]
fn training_runs_in_the_target_frame_and_can_freeze_csp() {
    use mfrbp::train::{Experiment, Phase, TrainConfig, Trainer};
    let model = mfrbp::policy::nn::CspConfig { neighbour_frame: NeighbourFrame::Target, ..Default::default() };
    let p = common::synthetic();
    let scenes: Vec<Scene> = (0..p.scenes.len()).map(|k| p.scene(k)).filter(|s| s.len() > 3).take(30).collect();
    let weights = |t: &Trainer| t.weight_set().unwrap().tensors().unwrap();
    for (experiment, freeze_csp) in [(Experiment::Csp, false), (Experiment::Rbp, false), (Experiment::Rbp, true)] {
        let cfg = TrainConfig { experiment, model: model.clone(), batch_size: 64, freeze_csp, ..Default::default() };
        let mut t = Trainer::new(cfg).unwrap();
        let (csp0, fc0) = weights(&t);
        let (loss, n) = t.step(&scenes, Phase::Nll).unwrap();
        assert!(loss.is_finite() && n > 0, "{experiment:?}: a training step in the target frame: loss {loss}, {n} targets");
        let (csp1, fc1) = weights(&t);
        assert_eq!(same_values(&csp0, &csp1), freeze_csp, "{experiment:?}, freeze_csp {freeze_csp}: CSP's weights");
        if let (Some(fc0), Some(fc1)) = (fc0, fc1) {
            assert!(!same_values(&fc0, &fc1), "{experiment:?}: FC-CSP's weights did not change");
        }
    }
    let e = TrainConfig { experiment: Experiment::Csp, freeze_csp: true, ..Default::default() }.validate().map(|_| ()).expect_err("refused").to_string();
    assert!(e.contains("leaves nothing to train"), "{e}");
}

/// A model without maneuvers predicts one trajectory, with no maneuver probabilities or modes
/// (as CV), in either decoding mode.
#[test]
fn a_model_without_maneuvers_predicts_one_trajectory() {
    let (set, config) = torch_import::import_highway_net(&read(&fixtures().join("tiny-nomaneuver-legacy.pt")), "tiny", None, None).unwrap();
    assert!(!config.model.maneuvers);
    let scene = common::traffic(10);
    for modes in [mfrbp::policy::nn::Modes::MostLikely, mfrbp::policy::nn::Modes::All] {
        let csp = set.csp(&Device::Cpu).unwrap().with_modes(modes);
        let preds = csp.predict(&scene, &[0, 4, 7], &[]).unwrap();
        assert_eq!(preds.len(), 3);
        assert!(preds.iter().all(|p| p.steps.len() == FUT_LEN && p.lat_probs.is_none() && p.lon_probs.is_none() && p.modes.is_empty()));
        assert!(preds[0].steps.iter().all(|g| g.mean[1].is_finite() && g.sigma_x > 0.0));
    }
}
