//! `mfrbp train`: joint CSP + FC-CSP training of one experiment, resumable.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use crate::data::{count_bar, load, selected_files, DataArgs};
use mfrbp::ngsim::{self, Split};
use mfrbp::train::{scenes_for, Experiment, Provenance, TrainConfig, Trainer};
use mfrbp::units::M_PER_FT;

#[derive(clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    data: DataArgs,
    /// What to train: csp (the baseline alone), rbp (L1-RBP), mfrbp (L1-MFRBP, ego-centric
    /// with CV at the periphery) or planning (planning-aware L1-MFRBP)
    #[arg(long, value_enum, default_value_t = Experiment::Rbp)]
    experiment: Experiment,
    /// Output directory [default: weights/EXPERIMENT]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only use files whose name contains this (repeatable), e.g. --only commonroad
    #[arg(long)]
    only: Vec<String>,
    /// Epochs of masked-MSE pretraining (upper bound; early stopping on validation) [default: 5]
    #[arg(long)]
    mse_epochs: Option<usize>,
    /// Epochs of NLL + maneuver cross-entropy (upper bound; with --resume, a run that
    /// reached its old cap still improving continues to this one) [default: 3]
    #[arg(long)]
    nll_epochs: Option<usize>,
    /// Epochs without a better validation loss before a phase stops [default: 3]
    #[arg(long)]
    patience: Option<usize>,
    #[arg(long, default_value_t = 128)]
    batch_size: usize,
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sensor range of the ego-centric experiments, metres
    #[arg(long, default_value_t = 60.0)]
    range_m: f32,
    /// Let FC-CSP's gradient flow into CSP through CSP's predictions
    #[arg(long)]
    no_detach: bool,
    /// Inputs divided by this, outputs multiplied (the reference: 1; with --init-from, the weights')
    #[arg(long, default_value_t = 1.0)]
    pos_scale: f32,
    /// Predict the offset from the constant-velocity extrapolation (with --init-from, as the weights do)
    #[arg(long)]
    cv_residual: bool,
    /// Augment: mirror half of the training scenes left-right
    #[arg(long)]
    mirror: bool,
    /// Regularise: decoupled weight decay of the weight matrices (AdamW), e.g. 0.01
    #[arg(long, default_value_t = 0.0)]
    weight_decay: f64,
    /// Regularise: dropout probability on the models' contexts while training, e.g. 0.1
    #[arg(long, default_value_t = 0.0)]
    dropout: f64,
    /// Threads: each batch is cut into this many shards, trained in parallel and summed
    /// (validation and sample preparation use them too) [default: every core]
    #[arg(long)]
    threads: Option<usize>,
    /// Continue from OUT/checkpoint
    #[arg(long)]
    resume: bool,
    /// Stop after this many epochs of this run (resume later with --resume)
    #[arg(long)]
    stop_after: Option<usize>,
    /// Start from these weights (a directory of `mfrbp train`, e.g. pretrained on
    /// `mfrbp simulate` traffic) instead of the seeded initialisation: fine-tuning
    #[arg(long, value_name = "DIR")]
    init_from: Option<PathBuf>,
    /// Train FC-CSP alone over CSP's weights as they are (from --init-from, e.g. imported
    /// reference weights): level 0 stays that model, the loss is FC-CSP's only
    #[arg(long)]
    freeze_csp: bool,
}

pub fn train(args: &TrainArgs) -> Result<()> {
    let experiment = args.experiment;
    let out = args.out.clone().unwrap_or_else(|| mfrbp::train::default_out(experiment));
    let files = selected_files(&args.data, &args.only)?;
    let loaded = load(&files, &args.data)?;
    let prepared: Vec<&ngsim::Prepared> = loaded.iter().flat_map(|f| f.recordings.iter()).collect();
    let train_scenes = scenes_for(&prepared, Split::Train);
    let val_scenes = scenes_for(&prepared, Split::Val);
    let mut trainer = if args.resume {
        let mut t = Trainer::resume(&out.join("checkpoint")).with_context(|| format!("resuming from {}/checkpoint", out.display()))?;
        t.extend(args.mse_epochs, args.nll_epochs, args.patience);
        if t.state.finished {
            println!("the run in {} is finished; more --nll-epochs continue one that stopped at its cap", out.display());
            return Ok(());
        }
        println!("resuming after epoch {} ({:?} phase)", t.state.epochs_done, t.state.phase);
        t
    } else {
        if args.freeze_csp && args.init_from.is_none() {
            anyhow::bail!(
                "--freeze-csp keeps CSP's weights as they are: give them with --init-from DIR (e.g. weights imported by mfrbp import-torch --with-fccsp)"
            );
        }
        let mut cfg = TrainConfig {
            experiment,
            batch_size: args.batch_size,
            lr: args.lr,
            mse_epochs: args.mse_epochs.unwrap_or(5),
            nll_epochs: args.nll_epochs.unwrap_or(3),
            patience: args.patience.unwrap_or(3),
            seed: args.seed,
            range_ft: args.range_m / M_PER_FT,
            detach_futures: !args.no_detach,
            mirror: args.mirror,
            weight_decay: args.weight_decay,
            dropout: args.dropout,
            freeze_csp: args.freeze_csp,
            ..Default::default()
        };
        cfg.model.pos_scale = args.pos_scale;
        cfg.model.cv_residual = args.cv_residual;
        if let Some(dir) = &args.init_from {
            let init = mfrbp::policy::nn::WeightSet::load(dir).with_context(|| format!("--init-from {}", dir.display()))?;
            // The model (sizes, convention, scale, residual) is the one the weights were made for.
            cfg.model = init.model.clone();
            let trained = if args.freeze_csp {
                format!("FC-CSP then trained by mfrbp train (experiment {}) over this CSP, frozen", experiment.name())
            } else {
                format!("then trained further by mfrbp train (experiment {})", experiment.name())
            };
            cfg.provenance = Provenance::carried(&dir.display().to_string(), &init.config::<serde_json::Value>()?, &trained);
        }
        cfg.validate().context("the training options")?;
        let mut t = Trainer::new(cfg)?;
        if let Some(dir) = &args.init_from {
            t.load_weights(dir).with_context(|| format!("--init-from {}: weights of the same experiment and model sizes", dir.display()))?;
            println!("starting from the weights in {}", dir.display());
        }
        t
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (threads, note) = mfrbp::train::thread_count(args.threads.unwrap_or(cores))?;
    if let Some(note) = note {
        println!("{note}");
    }
    trainer.set_threads(threads)?;
    // Candle's own operations on one thread each: the shards are the parallelism (at 2
    // threads, 20-30 % faster than candle's threads inside each shard: `mfrbp bench train`
    // sets the same). Candle reads the variable at each matrix product; the data are loaded.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    if let (Some(licence), Some(dir)) = (&trainer.cfg.provenance.license, &trainer.cfg.provenance.started_from) {
        // Weights trained from licensed ones are derived from them: the notice goes along.
        let (from, to) = (std::path::Path::new(dir).join(licence), out.join(licence));
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        std::fs::copy(&from, &to).with_context(|| format!("copying the licence of the starting weights, {}, to {}", from.display(), to.display()))?;
    }
    let files_used: Vec<String> = files.iter().map(|f| f.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
    println!(
        "training {:?} on {}: {} training scenes, {} validation scenes, {threads} thread(s) -> {}",
        experiment,
        files_used.join(", "),
        train_scenes.len(),
        val_scenes.len(),
        out.display()
    );
    let bar = count_bar(0, "{msg} [{bar:30}] {pos}/{len} batches eta {eta}");
    let start = Instant::now();
    trainer.fit(&train_scenes, &val_scenes, &out, args.stop_after, &mut |state, done, total, loss, sps| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        let last_val = state.log.last().map(|l| format!("{:.3}", l.val_loss)).unwrap_or_else(|| "-".into());
        bar.set_message(format!("epoch {} {:?} loss {loss:.3} val {last_val} {sps:.0} samples/s", state.epochs_done + 1, state.phase));
        if done == total {
            // Shown also when the output is not a terminal (the bar is hidden there).
            eprintln!("epoch {} {:?}: train loss {loss:.4}, {sps:.0} samples/s", state.epochs_done + 1, state.phase);
        }
    })?;
    bar.finish_and_clear();
    for l in &trainer.state.log {
        println!("epoch {:>3} {:?}: train {:.4} val {:.4} ({:.0} samples/s, {:.0} s)", l.epoch, l.phase, l.train_loss, l.val_loss, l.samples_per_s, l.seconds);
    }
    println!("done in {:.0} s; best weights in {}", start.elapsed().as_secs_f64(), out.display());
    Ok(())
}
