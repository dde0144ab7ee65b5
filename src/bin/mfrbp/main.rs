//! The `mfrbp` command line: data statistics, the CV fit, benchmarks.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

mod bench;
mod serve;

use mfrbp::ngsim::{self, LoadedFile, ReadOptions, Split, Stats};
use mfrbp::policy::CvConfig;

#[derive(Parser)]
#[command(
    name = "mfrbp",
    version,
    about = "Multi-Fidelity Recursive Behavior Prediction on NGSIM traffic",
    long_about = "Multi-Fidelity Recursive Behavior Prediction (MFRBP): level-k trajectory prediction \
with constant velocity (CV), convolutional social pooling (CSP) and future-conditional CSP (FC-CSP).\n\n\
Data: NGSIM trajectory files (the US DOT CSV export or the original whitespace .txt, plain or \
.gz) are read from --data DIR, else $NGSIM_DIR, else ../shared/ngsim when it exists."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone)]
struct DataArgs {
    /// Directory of NGSIM files (*.csv, *.txt, optionally .gz) [default: $NGSIM_DIR, else ../shared/ngsim]
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Skip malformed rows (and report how many) instead of stopping at the first
    #[arg(long)]
    lenient: bool,
    /// Location for files that carry none (the .txt format), e.g. us-101 or i-80 [default: guessed from the file name]
    #[arg(long)]
    location: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Per file: vehicles, frames, tracks after gap cuts, samples per split, lane changes, neighbours
    Stats {
        #[command(flatten)]
        data: DataArgs,
        /// Also write the figures as JSON to this file
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Fit CV's per-horizon Gaussian to its errors on the training split and write it
    FitCv {
        #[command(flatten)]
        data: DataArgs,
        #[arg(long, default_value = "weights/cv.json")]
        out: PathBuf,
    },
    /// Train CSP and FC-CSP jointly for one experiment (checkpoints every epoch; --resume continues)
    Train(TrainArgs),
    /// Print the paper's Table 1 (RMSE in metres at 1..5 s, NLL, counts) on a split
    Eval(EvalArgs),
    /// Predict a scene given as JSON (the JS API's types, metres) with the embedded weights; prints JSON
    Predict {
        /// Scene JSON file: { "agents": [{ "id", "history": [[x, y], ...], "lane"?, ... }] }
        #[arg(long)]
        scene: PathBuf,
        /// Options JSON: { "configuration": "rbp" | "mfrbp" | "planning", "ego"?, "rangeM"?, "plan"?, "maxLevel"?, "allModes"? }
        #[arg(long)]
        options: String,
    },
    /// Copy an experiment's weights in another storage: f32, f16 or q8 (8-bit per-row; see
    /// src/policy/weights.rs). Compare with `eval --weights` before shipping a copy
    Store {
        /// Experiment directory (csp.safetensors, fccsp.safetensors, config.json)
        #[arg(long = "in")]
        input: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// f32, f16 or q8
        #[arg(long = "as")]
        storage: mfrbp::policy::weights::Storage,
    },
    /// Benchmarks that print figures
    #[command(subcommand)]
    Bench(Bench),
    /// Write the web page's replays: per recording its busiest window, as JSON, plus index.json
    ExportScenes {
        #[command(flatten)]
        data: DataArgs,
        #[arg(long, default_value = "www/scenes")]
        out: PathBuf,
        /// Seconds kept per recording (the window with the most traffic)
        #[arg(long, default_value_t = 120.0)]
        max_seconds: f32,
    },
    /// The demo: build the wasm package for the web (www/pkg), export scenes from the data
    /// directory when there is one (www/scenes), and serve www/ on localhost
    Serve {
        #[command(flatten)]
        data: DataArgs,
        #[arg(long, default_value_t = 8000)]
        port: u16,
        /// Address to listen on (0.0.0.0 to reach it from other machines)
        #[arg(long, default_value = "127.0.0.1")]
        addr: String,
        /// Serve what www/pkg already holds instead of running wasm-pack
        #[arg(long)]
        no_build: bool,
        /// Keep www/scenes as it is instead of exporting from the data directory
        #[arg(long)]
        no_export: bool,
        /// Seconds kept per recording when exporting
        #[arg(long, default_value_t = 120.0)]
        max_seconds: f32,
        /// Where replays are exported to and served from (as /scenes/)
        #[arg(long, default_value = "www/scenes")]
        scenes: PathBuf,
    },
    /// Simulate NGSIM-like traffic with Eclipse SUMO (pip install eclipse-sumo); writes the NGSIM CSV format
    Simulate {
        /// Output .csv or .csv.gz [default: SITE-simulated-Mmin-seedS.csv.gz]
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulated minutes recorded (after a 90 s warm-up)
        #[arg(long, default_value_t = 3.0)]
        minutes: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// us101 or i80
        #[arg(long, default_value = "us101", value_parser = |s: &str| mfrbp::sim::Site::parse(s).map_err(|e| e.to_string()))]
        site: mfrbp::sim::Site,
        /// Print realism figures real vs simulated against this NGSIM file or directory
        #[arg(long, value_name = "DIR_OR_FILE")]
        compare: Option<PathBuf>,
        /// Keep SUMO's inputs and FCD output here
        #[arg(long, value_name = "DIR")]
        sumo_dir: Option<PathBuf>,
    },
    /// Write synthetic traffic in the NGSIM CSV format (made in code; test fixtures, not a traffic model)
    #[command(hide = true)]
    Synth {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 20_000)]
        rows: u64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "us-101")]
        location: String,
    },
}

#[derive(clap::Args)]
struct TrainArgs {
    #[command(flatten)]
    data: DataArgs,
    /// rbp (L1-RBP), mfrbp (L1-MFRBP, ego-centric with CV at the periphery) or planning
    #[arg(long, default_value = "rbp")]
    experiment: String,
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
    /// Inputs divided by this, outputs multiplied (the reference: 1)
    #[arg(long, default_value_t = 1.0)]
    pos_scale: f32,
    /// Predict the offset from the constant-velocity extrapolation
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
}

#[derive(clap::Args)]
struct EvalArgs {
    #[command(flatten)]
    data: DataArgs,
    /// test, val, train, or all (every sample of the files given, for hold-out files)
    #[arg(long, default_value = "test")]
    split: String,
    /// Directory with csp/, rbp/, mfrbp/, planning/ (each csp.safetensors, fccsp.safetensors, config.json)
    #[arg(long, default_value = "weights")]
    weights: PathBuf,
    /// Only use files whose name contains this (repeatable)
    #[arg(long)]
    only: Vec<String>,
    /// Passes of the ego-centric protocol
    #[arg(long, default_value_t = 10)]
    passes: usize,
    /// Sensor range of the ego-centric experiments, metres
    #[arg(long, default_value_t = 60.0)]
    range_m: f32,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Resamples of the paired bootstrap over vehicles that gives each goal's RMSE ratio a 95% interval (0: none)
    #[arg(long, default_value_t = 2000)]
    bootstrap: usize,
    /// Also evaluate the weights in this directory (same layout) and print each of its columns' RMSE over this one's, with intervals
    #[arg(long, value_name = "DIR")]
    against: Option<PathBuf>,
    /// Also write every figure with its counts, the weights' hashes and the data files to this JSON file
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Bench {
    /// Training samples/s of CSP and of CSP + FC-CSP (L1-RBP), fused LSTM vs plain candle ops, on 1 and 2 threads
    Train {
        /// Loss targets per batch
        #[arg(long, default_value_t = 128)]
        batch: usize,
        /// Timed steps per measurement (after one warm-up step)
        #[arg(long, default_value_t = 5)]
        steps: usize,
        /// Run one measurement in this process with this many threads (used by the benchmark itself)
        #[arg(long, hide = true)]
        threads: Option<usize>,
    },
    /// Sample preparation on input the size of the full NGSIM data, synthetic or simulated by SUMO (rows/s, samples/s, peak memory)
    Prepare {
        /// Rows in all (the six full NGSIM files hold about 11.8 M)
        #[arg(long, default_value_t = 11_800_000)]
        rows: u64,
        /// Number of files the rows are spread over
        #[arg(long, default_value_t = 6)]
        files: usize,
        /// Where the input files are written (reused when already there)
        #[arg(long, default_value = "target/bench-ngsim")]
        dir: PathBuf,
        /// synth (made in code, seconds) or sumo (`mfrbp simulate`'s US-101 traffic, minutes)
        #[arg(long, default_value = "synth")]
        source: String,
    },
    /// Latency of one prediction (median, p90) of a dense scene under L1-RBP and L1-MFRBP, native;
    /// tests/bench/predict.sh times the same scene in WebAssembly (Node)
    Predict {
        #[arg(long, default_value_t = 40)]
        agents: usize,
        #[arg(long, default_value_t = 50)]
        runs: usize,
        /// Sensor range of L1-MFRBP, metres
        #[arg(long, default_value_t = 60.0)]
        range_m: f32,
        /// Also write the scene (the JS API's JSON) to this file
        #[arg(long, value_name = "FILE")]
        scene_out: Option<PathBuf>,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Stats { data, json } => stats(&data, json.as_deref()),
        Command::FitCv { data, out } => fit_cv(&data, &out),
        Command::Train(args) => train(&args),
        Command::Eval(args) => eval(&args),
        Command::Store { input, out, storage } => store_weights(&input, &out, storage),
        Command::Predict { scene, options } => predict_json(&scene, &options),
        Command::Bench(Bench::Train { batch, steps, threads }) => bench_train(batch, steps, threads),
        Command::Bench(Bench::Prepare { rows, files, dir, source }) => bench_prepare(rows, files, &dir, &source),
        Command::Bench(Bench::Predict { agents, runs, range_m, scene_out }) => bench::bench_predict(agents, runs, range_m, scene_out.as_deref()),
        Command::ExportScenes { data, out, max_seconds } => {
            let files = ngsim::data_files(&data_dir(&data)?)?;
            let n = serve::export_scenes(&files, &read_options(&data), &out, max_seconds)?;
            println!("wrote {n} replays and index.json to {}", out.display());
            Ok(())
        }
        Command::Simulate { out, minutes, seed, site, compare, sumo_dir } => {
            use mfrbp::sim::{self, realism};
            let out = out.unwrap_or_else(|| sim::default_file_name(site, minutes, seed).into());
            let mut opts = sim::SimOptions::new(site, minutes, seed, &out);
            opts.work_dir = sumo_dir;
            let r = sim::simulate(&opts, &|m| eprintln!("{m}"))?;
            println!(
                "{}: {} vehicles, {} rows, {:.0} s simulated, {} bytes, {:.1} s ({:.1} s in sumo)",
                r.out.display(),
                r.vehicles,
                r.rows,
                r.simulated_s,
                r.bytes,
                r.wall_s,
                r.sumo_s
            );
            match compare {
                Some(p) => {
                    let real = realism::figures(&realism::load(&p, Some(site.location()))?);
                    print!("{}", realism::table(&[("real", &real), ("simulated", &r.figures)]));
                }
                None => print!("{}", realism::table(&[("simulated", &r.figures)])),
            }
            Ok(())
        }
        Command::Synth { out, rows, seed, location } => {
            let cfg = mfrbp::synth::SynthConfig { rows, seed, location, ..Default::default() };
            std::fs::write(&out, mfrbp::synth::csv_bytes(&cfg)).with_context(|| format!("writing {}", out.display()))?;
            Ok(())
        }
        Command::Serve { data, port, addr, no_build, no_export, max_seconds, scenes } => {
            let root = Path::new(env!("CARGO_MANIFEST_DIR"));
            let www = root.join("www");
            if !no_build {
                serve::build_web_package(root)?;
            }
            if !no_export {
                let mut files = match data.data.clone().or_else(ngsim::default_data_dir) {
                    Some(_) => ngsim::data_files(&data_dir(&data)?)?,
                    None => {
                        println!("no NGSIM data (give --data DIR or NGSIM_DIR): the page replays the simulated default scene");
                        Vec::new()
                    }
                };
                files.extend(serve::default_scenes(root));
                let _ = std::fs::remove_dir_all(&scenes);
                let n = serve::export_scenes(&files, &read_options(&data), &scenes, max_seconds)?;
                println!("exported {n} replays of {} files to {}", files.len(), scenes.display());
            } else {
                println!("replays: {} as it is", scenes.display());
            }
            serve::serve_dir(&www, &scenes, &format!("{addr}:{port}"))
        }
    }
}

fn data_dir(args: &DataArgs) -> Result<PathBuf> {
    match args.data.clone().or_else(ngsim::default_data_dir) {
        Some(d) if d.is_dir() => Ok(d),
        Some(d) => bail!("{}: no such directory (give NGSIM data with --data DIR or NGSIM_DIR)", d.display()),
        None => bail!("no NGSIM data: give --data DIR or set NGSIM_DIR (see the README's Data section)"),
    }
}

fn read_options(args: &DataArgs) -> ReadOptions {
    ReadOptions { lenient: args.lenient, location: args.location.clone() }
}

fn bytes_bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Reads and prepares every file of `files`, with a progress bar over their bytes.
fn load(files: &[PathBuf], args: &DataArgs) -> Result<Vec<LoadedFile>> {
    let total = files.iter().map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0)).sum();
    let bar = bytes_bar(total, "reading");
    let loaded = ngsim::load_files(files, &read_options(args), &|n| bar.inc(n));
    bar.finish_and_clear();
    let loaded = loaded?;
    for f in &loaded {
        if f.report.skipped > 0 {
            eprintln!("{}: skipped {} malformed rows, e.g.:", f.path.display(), f.report.skipped);
            for e in &f.report.first_errors {
                eprintln!("  {e}");
            }
        }
    }
    Ok(loaded)
}

fn stats(args: &DataArgs, json: Option<&Path>) -> Result<()> {
    let dir = data_dir(args)?;
    let files = ngsim::data_files(&dir)?;
    let loaded = load(&files, args)?;
    println!("NGSIM data in {}", dir.display());
    println!(
        "{:<44} {:>8} {:>8} {:>6} {:>6} {:>15} {:>13} {:>13} {:>6} {:>6}",
        "recording", "rows", "vehicles", "frames", "tracks", "train (full)", "val (full)", "test (full)", "lane", "nbrs"
    );
    println!("{:<44} {:>8} {:>8} {:>6} {:>6} {:>15} {:>13} {:>13} {:>6} {:>6}", "", "", "", "", "", "", "", "", "chg", "mean");
    let mut total = Stats::default();
    let mut out = Vec::new();
    for f in &loaded {
        for p in &f.recordings {
            let s = Stats::of(p);
            print_stats(&p.recording.name, &s);
            total.add(&s);
            out.push(serde_json::json!({ "recording": p.recording.name, "location": p.recording.location, "stats": s }));
        }
    }
    print_stats("all", &total);
    let dups: u64 = total.duplicate_rows;
    if dups > 0 {
        println!("duplicate (vehicle, frame) rows dropped: {dups}");
    }
    println!("samples: a full 3 s history and at least one future point; full = the whole 5 s future");
    if let Some(path) = json {
        std::fs::write(path, serde_json::to_string_pretty(&serde_json::json!({ "recordings": out, "total": total }))?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn print_stats(name: &str, s: &Stats) {
    let split = |k: usize| format!("{} ({})", s.samples[k], s.full_future[k]);
    let shown: String = if name.chars().count() > 44 { name.chars().take(43).collect::<String>() + "~" } else { name.into() };
    println!(
        "{:<44} {:>8} {:>8} {:>6} {:>6} {:>15} {:>13} {:>13} {:>6} {:>6.2}",
        shown,
        s.rows,
        s.vehicles,
        s.frames,
        s.tracks,
        split(0),
        split(1),
        split(2),
        s.lane_changes,
        s.mean_neighbours()
    );
}

fn fit_cv(args: &DataArgs, out: &Path) -> Result<()> {
    let dir = data_dir(args)?;
    let files = ngsim::data_files(&dir)?;
    let loaded = load(&files, args)?;
    let mut agents = Vec::new();
    let mut names = Vec::new();
    for f in &loaded {
        names.push(f.path.file_name().unwrap_or_default().to_string_lossy().into_owned());
        for p in &f.recordings {
            for k in 0..p.scenes.len() {
                agents.extend(p.scene(k).agents.into_iter().filter(|a| a.split == Some(Split::Train) && !a.fut.is_empty()));
            }
        }
    }
    let cfg = CvConfig::fit(&agents, format!("training split of {} ({} samples)", names.join(", "), agents.len()))?;
    println!("CV Gaussian fitted on {} training samples:", agents.len());
    println!("{:>6} {:>10} {:>10} {:>6}", "t (s)", "sigma_x m", "sigma_y m", "rho");
    for (k, s) in cfg.sigma.iter().enumerate().filter(|(k, _)| (k + 1) % 5 == 0) {
        println!("{:>6.1} {:>10.3} {:>10.3} {:>6.2}", (k + 1) as f32 * 0.2, s[0] * ngsim::M_PER_FT, s[1] * ngsim::M_PER_FT, s[2]);
    }
    std::fs::write(out, serde_json::to_string_pretty(&cfg)? + "\n").with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// Peak resident memory of this process (Linux), in MiB.
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Rows per simulated minute of `mfrbp simulate --site us101` (measured: 214 k rows in 3 min).
const SIM_ROWS_PER_MINUTE: f64 = 71_000.0;

fn bench_prepare(rows: u64, n_files: usize, dir: &Path, source: &str) -> Result<()> {
    use mfrbp::synth::{write_csv, SynthConfig};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let per_file = rows.div_ceil(n_files.max(1) as u64);
    let mut files = Vec::new();
    let gen_bar = ProgressBar::new(n_files as u64).with_message(format!("writing {source} input"));
    for i in 0..n_files {
        let path = match source {
            "synth" => dir.join(format!("synthetic-{i}-{per_file}.csv")),
            "sumo" => dir.join(format!("us101-simulated-{i}-{per_file}.csv")),
            _ => bail!("--source must be synth or sumo, got {source:?}"),
        };
        if !path.exists() {
            if source == "sumo" {
                // SUMO writes a .partial of its own and renames it at the end.
                let minutes = per_file as f64 / SIM_ROWS_PER_MINUTE;
                mfrbp::sim::simulate(&mfrbp::sim::SimOptions::new(mfrbp::sim::Site::Us101, minutes, i as u64 + 1, &path), &|_| {})?;
            } else {
                let tmp = path.with_extension("partial");
                let w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&tmp)?);
                let cfg = SynthConfig { rows: per_file, seed: i as u64 + 1, location: "us-101".into(), ..Default::default() };
                write_csv(w, &cfg)?;
                std::fs::rename(&tmp, &path)?;
            }
        }
        gen_bar.inc(1);
        files.push(path);
    }
    gen_bar.finish_and_clear();
    let args = DataArgs { data: None, lenient: false, location: None };
    let start = Instant::now();
    let loaded = load(&files, &args)?;
    let secs = start.elapsed().as_secs_f64();
    let mut total = Stats::default();
    let mut all_samples = 0usize;
    for f in &loaded {
        for p in &f.recordings {
            total.add(&Stats::of(p));
            all_samples += p.samples.len();
        }
    }
    let bytes: u64 = files.iter().map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0)).sum();
    println!("prepare benchmark ({source} input): {} files, {} rows, {:.0} MB of CSV, {} threads", n_files, total.rows, bytes as f64 / 1e6,
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    println!("  wall time        {secs:.2} s (read, tracks, samples, grids, labels, split)");
    println!("  rows/s           {:.2} M", total.rows as f64 / secs / 1e6);
    println!("  samples/s        {:.2} M ({} samples with a 3 s history, {} with a future)", all_samples as f64 / secs / 1e6, all_samples, total.total_samples());
    if let Some(mib) = peak_rss_mib() {
        println!("  peak memory      {mib:.0} MiB");
    }
    Ok(())
}

fn selected_files(args: &DataArgs, only: &[String]) -> Result<Vec<PathBuf>> {
    let dir = data_dir(args)?;
    let files: Vec<PathBuf> = ngsim::data_files(&dir)?
        .into_iter()
        .filter(|f| only.is_empty() || only.iter().any(|o| f.file_name().is_some_and(|n| n.to_string_lossy().contains(o.as_str()))))
        .collect();
    if files.is_empty() {
        bail!("no file in {} matches --only {}", dir.display(), only.join(", "));
    }
    Ok(files)
}

fn count_bar(total: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(ProgressStyle::with_template(template).expect("valid template").progress_chars("=> "));
    bar
}

fn train(args: &TrainArgs) -> Result<()> {
    use mfrbp::train::{scenes_for, Experiment, TrainConfig, Trainer};
    let experiment: Experiment = args.experiment.parse()?;
    if !(0.0..1.0).contains(&args.dropout) {
        bail!("--dropout {} is not a probability below 1", args.dropout);
    }
    if !(args.weight_decay >= 0.0 && args.weight_decay * args.lr < 1.0) {
        bail!("--weight-decay {} must be at least 0 and below 1 / lr ({})", args.weight_decay, 1.0 / args.lr);
    }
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
        let mut cfg = TrainConfig {
            experiment,
            batch_size: args.batch_size,
            lr: args.lr,
            mse_epochs: args.mse_epochs.unwrap_or(5),
            nll_epochs: args.nll_epochs.unwrap_or(3),
            patience: args.patience.unwrap_or(3),
            seed: args.seed,
            range_ft: args.range_m / ngsim::M_PER_FT,
            detach_futures: !args.no_detach,
            mirror: args.mirror,
            weight_decay: args.weight_decay,
            dropout: args.dropout,
            ..Default::default()
        };
        cfg.model.pos_scale = args.pos_scale;
        cfg.model.cv_residual = args.cv_residual;
        let mut t = Trainer::new(cfg)?;
        if let Some(dir) = &args.init_from {
            t.load_weights(dir).with_context(|| format!("--init-from {}: weights of the same experiment and model sizes", dir.display()))?;
            println!("starting from the weights in {}", dir.display());
        }
        t
    };
    let files_used: Vec<String> = files.iter().map(|f| f.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
    println!("training {:?} on {}: {} training scenes, {} validation scenes -> {}", experiment, files_used.join(", "), train_scenes.len(), val_scenes.len(), out.display());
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

/// The models of one experiment directory, if trained (FC-CSP: not for the csp experiment).
fn load_models(dir: &Path) -> Result<Option<(mfrbp::policy::Csp, Option<mfrbp::policy::FcCsp>, String)>> {
    use mfrbp::policy::{Csp, FcCsp};
    let cfg_path = dir.join("config.json");
    if !cfg_path.exists() {
        return Ok(None);
    }
    let cfg: mfrbp::train::TrainConfig = serde_json::from_str(&std::fs::read_to_string(&cfg_path)?).with_context(|| format!("reading {}", cfg_path.display()))?;
    let dev = candle_core::Device::Cpu;
    let read = |name: &str| std::fs::read(dir.join(name)).with_context(|| format!("reading {}/{name}", dir.display()));
    let csp_bytes = read("csp.safetensors")?;
    let mut hash = format!("csp {:016x}", fnv1a(&csp_bytes));
    let fc = if cfg.experiment == mfrbp::train::Experiment::Csp {
        None
    } else {
        let fc_bytes = read("fccsp.safetensors")?;
        hash += &format!(", fccsp {:016x}", fnv1a(&fc_bytes));
        Some(FcCsp::from_safetensors(&cfg.model, &fc_bytes, &dev)?)
    };
    Ok(Some((Csp::from_safetensors(&cfg.model, &csp_bytes, &dev)?, fc, hash)))
}

/// FNV-1a 64 of a file's bytes: enough to trace which weights gave a figure.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

type Columns = Vec<(String, Vec<mfrbp::eval::Errors>)>;

/// The table's columns (each a list of passes) for the weights under `weights`, and the
/// weights' hashes; CV only with `with_cv`.
fn eval_columns(args: &EvalArgs, weights: &Path, scenes: &[ngsim::Scene], split: Option<Split>, with_cv: bool) -> Result<(Columns, serde_json::Map<String, serde_json::Value>)> {
    use mfrbp::eval::{eval_ego_pass, eval_policy, eval_rbp, Errors};
    use mfrbp::policy::Cv;
    use mfrbp::scheduler::Policies;
    let range_ft = args.range_m / ngsim::M_PER_FT;
    let cv = Cv::default();
    let mut columns: Columns = Vec::new();
    let mut hashes = serde_json::Map::new();
    let bar = count_bar(0, "{msg} [{bar:30}] {pos}/{len} scenes eta {eta}");
    let tick = || bar.inc(1);
    let mut run = |name: &str, passes: usize, f: &mut dyn FnMut(usize) -> Result<Errors>| -> Result<()> {
        let mut v = Vec::new();
        for p in 0..passes {
            bar.set_length(scenes.len() as u64);
            bar.set_position(0);
            bar.set_message(format!("{name} pass {}/{passes}", p + 1));
            v.push(f(p)?);
        }
        columns.push((name.to_string(), v));
        Ok(())
    };
    if with_cv {
        run("CV", 1, &mut |_| Ok(eval_policy(scenes, split, &cv, &tick)?))?;
    }
    // The CSP baseline: CSP trained alone (weights/csp), as the paper's CSP*.
    if let Some((csp, _, hash)) = load_models(&weights.join("csp"))? {
        hashes.insert("csp".into(), hash.into());
        run("CSP", 1, &mut |_| Ok(eval_policy(scenes, split, &csp, &tick)?))?;
    }
    if let Some((csp, Some(fc), hash)) = load_models(&weights.join("rbp"))? {
        hashes.insert("rbp".into(), hash.into());
        let p = Policies { cv: &cv, csp: &csp, fccsp: &fc };
        run("L1-RBP", 1, &mut |_| Ok(eval_rbp(scenes, split, p, 1, &tick)?))?;
    }
    for (name, exp, planning) in [("L1-MFRBP", "mfrbp", false), ("L1-MFRBP (planning)", "planning", true)] {
        if let Some((csp, Some(fc), hash)) = load_models(&weights.join(exp))? {
            hashes.insert(exp.into(), hash.into());
            let p = Policies { cv: &cv, csp: &csp, fccsp: &fc };
            run(name, args.passes, &mut |pass| {
                let mut rng = mfrbp::rng::Rng::new(args.seed + pass as u64);
                Ok(eval_ego_pass(scenes, split, p, range_ft, planning, &mut rng, &tick)?.errors)
            })?;
        }
    }
    bar.finish_and_clear();
    Ok((columns, hashes))
}

/// A column's passes as one set of errors (the bootstrap resamples vehicles of all passes).
fn pooled(columns: &Columns, name: &str) -> Option<mfrbp::eval::Errors> {
    columns.iter().find(|(n, _)| n == name).map(|(_, passes)| {
        let mut e = mfrbp::eval::Errors::default();
        passes.iter().for_each(|p| e.merge(p));
        e
    })
}

/// Prints rows of RMSE ratios a / b (named by their columns) with their bootstrap intervals
/// under `title`; returns them as JSON.
fn print_ratios(args: &EvalArgs, title: &str, pairs: &[(&str, &str, mfrbp::eval::Errors, mfrbp::eval::Errors)]) -> Vec<serde_json::Value> {
    use mfrbp::eval::{bootstrap_ratio, HORIZON_STEPS};
    let mut out = Vec::new();
    for (i, (num, den, a, b)) in pairs.iter().enumerate() {
        let mut rng = mfrbp::rng::Rng::new(args.seed);
        let row: Vec<_> = HORIZON_STEPS.iter().map(|&k| bootstrap_ratio(a, b, k, args.bootstrap, &mut rng)).collect();
        if i == 0 {
            let n = row.iter().flatten().map(|i| i.clusters).max().unwrap_or(0);
            println!("{title} with 95% intervals (paired bootstrap over the {n} vehicles, {} resamples; passes pooled):", args.bootstrap);
            print!("{:>30}", "ratio");
            (1..=HORIZON_STEPS.len()).for_each(|h| print!("  {:>21}", format!("{h}s")));
            println!();
        }
        let label = if num == den { num.to_string() } else { format!("{num} / {den}") };
        print!("{label:>30}");
        for i in &row {
            match i {
                Some(i) => print!("  {:.3} [{:.3}, {:.3}]", i.value, i.low, i.high),
                None => print!("  {:>21}", "-"),
            }
        }
        println!();
        out.push(serde_json::json!({"numerator": num, "denominator": den, "by_horizon": row}));
    }
    out
}

fn eval(args: &EvalArgs) -> Result<()> {
    use mfrbp::eval::{mean_std, HORIZON_STEPS};
    let split = match args.split.as_str() {
        "all" => None,
        s => Some(*Split::ALL.iter().find(|x| x.name() == s).with_context(|| format!("unknown split {s:?}: expected test, val, train or all"))?),
    };
    let files = selected_files(&args.data, &args.only)?;
    let loaded = load(&files, &args.data)?;
    let scenes: Vec<ngsim::Scene> = loaded
        .iter()
        .flat_map(|f| f.recordings.iter())
        .flat_map(|p| (0..p.scenes.len()).map(move |k| p.scene(k)))
        .filter(|s| !mfrbp::eval::targets(s, split).is_empty())
        .collect();
    let (columns, hashes) = eval_columns(args, &args.weights, &scenes, split, true)?;
    let names: Vec<String> = files.iter().map(|f| f.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
    println!("RMSE (m) on the {} split of {} ({} scenes); ego-centric columns: mean +- std over {} passes, range {} m", args.split, names.join(", "), scenes.len(), args.passes, args.range_m);
    print!("{:>8}", "horizon");
    for (n, _) in &columns {
        print!(" {n:>20}");
    }
    println!(" {:>8}", "samples");
    let mut table = Vec::new();
    for (h, &k) in HORIZON_STEPS.iter().enumerate() {
        print!("{:>7}s", h + 1);
        let mut row = serde_json::Map::new();
        for (n, passes) in &columns {
            let rmse: Vec<f64> = passes.iter().map(|e| e.rmse_m(k)).collect();
            let nll: Vec<f64> = passes.iter().map(|e| e.mean_nll(k)).collect();
            let (m, sd) = mean_std(&rmse);
            if passes.len() > 1 { print!(" {:>13.3} +- {sd:.3}", m) } else { print!(" {m:>20.3}") }
            row.insert(n.clone(), serde_json::json!({"rmse_m": m, "rmse_std": sd, "nll": mean_std(&nll).0, "count": passes[0].count[k]}));
        }
        println!(" {:>8}", columns[0].1[0].count[k]);
        table.push(serde_json::json!({"horizon_s": h + 1, "columns": row}));
    }
    print!("{:>8}", "NLL 5s");
    for (_, passes) in &columns {
        let (m, _) = mean_std(&passes.iter().map(|e| e.mean_nll(24)).collect::<Vec<_>>());
        print!(" {m:>20.3}");
    }
    println!();
    // The goals' ratios with intervals: is a difference more than which vehicles the split drew?
    let (mut ratios, mut against) = (Vec::new(), Vec::new());
    if args.bootstrap > 0 {
        let goals: Vec<_> = [("CSP", "CV"), ("L1-RBP", "CSP"), ("L1-MFRBP", "CSP"), ("L1-MFRBP (planning)", "L1-MFRBP")]
            .iter()
            .filter_map(|&(a, b)| Some((a, b, pooled(&columns, a)?, pooled(&columns, b)?)))
            .collect();
        ratios = print_ratios(args, "RMSE ratios", &goals);
    }
    if let Some(other) = &args.against {
        // Each column of the other weights against the same column here, on the same vehicles.
        let (theirs, _) = eval_columns(args, other, &scenes, split, false)?;
        let pairs: Vec<_> = theirs
            .iter()
            .filter_map(|(n, _)| Some((n.as_str(), n.as_str(), pooled(&theirs, n)?, pooled(&columns, n)?)))
            .collect();
        if pairs.is_empty() {
            println!("(--against {}: no column in common with {})", other.display(), args.weights.display());
        } else {
            against = print_ratios(args, &format!("RMSE of {} / RMSE of {}", other.display(), args.weights.display()), &pairs);
        }
    }
    for (exp, column) in [("csp", "CSP"), ("rbp", "L1-RBP"), ("mfrbp", "L1-MFRBP"), ("planning", "L1-MFRBP (planning)")] {
        if !args.weights.join(exp).join("config.json").exists() {
            println!("({column} left out: no trained weights in {}/{exp}; run mfrbp train --experiment {exp})", args.weights.display());
        }
    }
    if let Some(path) = &args.json {
        let doc = serde_json::json!({"split": args.split, "files": names, "weights": hashes, "passes": args.passes, "range_m": args.range_m, "table": table, "bootstrap_resamples": args.bootstrap, "ratios": ratios, "against_weights": args.against, "against": against});
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)?;
    }
    Ok(())
}

/// A synthetic scene of `n` training agents with futures (about 10 neighbours each).
fn bench_scenes(n: usize) -> Result<Vec<ngsim::Scene>> {
    use mfrbp::synth::{csv_bytes, SynthConfig};
    let bytes = csv_bytes(&SynthConfig { rows: 200_000, headway_frames: 10, ..Default::default() });
    let (recs, _) = ngsim::read_recordings(&bytes[..], "synthetic.csv", &ReadOptions::default())?;
    let p = ngsim::prepare(recs.into_iter().next().context("synthetic recording")?);
    let k = (0..p.scenes.len()).max_by_key(|&k| p.scenes[k].len).context("a scene")?;
    let scene = p.scene(k);
    let mut agents: Vec<ngsim::Agent> = scene.agents.into_iter().filter(|a| a.fut.len() == ngsim::samples::FUT_LEN).collect();
    agents.truncate(n);
    for a in &mut agents {
        a.split = Some(Split::Train);
    }
    Ok(vec![ngsim::Scene::new(scene.frame, agents)?])
}

fn bench_train(batch: usize, steps: usize, threads: Option<usize>) -> Result<()> {
    use mfrbp::train::{Experiment, Phase, TrainConfig, Trainer};
    let Some(threads) = threads else {
        println!("training benchmark: batch {batch}, {steps} timed steps, NLL phase (the costlier), samples/s");
        for t in [1, 2] {
            let out = std::process::Command::new(std::env::current_exe()?)
                .args(["bench", "train", "--batch", &batch.to_string(), "--steps", &steps.to_string(), "--threads", &t.to_string()])
                .env("RAYON_NUM_THREADS", t.to_string())
                .output()?;
            if !out.status.success() {
                bail!("benchmark run with {t} threads failed: {}", String::from_utf8_lossy(&out.stderr));
            }
            print!("{}", String::from_utf8_lossy(&out.stdout));
        }
        return Ok(());
    };
    let scenes = bench_scenes(batch)?;
    let nbrs: usize = (0..scenes[0].len()).map(|i| scenes[0].grid(i).iter().filter(|&&n| n != ngsim::samples::EMPTY).count()).sum();
    let mean_nbrs = nbrs as f64 / scenes[0].len() as f64;
    for (name, experiment) in [("CSP", Experiment::Csp), ("CSP + FC-CSP (L1-RBP)", Experiment::Rbp)] {
        let mut row = format!("  {threads} thread(s)  {name:<22}");
        for fused in [true, false] {
            mfrbp::policy::lstm::use_fused_recurrence(fused);
            let mut t = Trainer::new(TrainConfig { experiment, batch_size: batch, ..Default::default() })?;
            t.step(&scenes, Phase::Nll)?; // warm-up
            let start = Instant::now();
            let mut n = 0;
            for _ in 0..steps {
                n += t.step(&scenes, Phase::Nll)?.1;
            }
            let sps = n as f64 / start.elapsed().as_secs_f64();
            row += &format!("  {}: {sps:>6.0}", if fused { "fused LSTM" } else { "plain candle LSTM" });
        }
        println!("{row}   ({} targets, {mean_nbrs:.1} neighbours each)", scenes[0].len());
    }
    Ok(())
}

fn store_weights(input: &Path, out: &Path, storage: mfrbp::policy::weights::Storage) -> Result<()> {
    std::fs::create_dir_all(out)?;
    for name in ["csp.safetensors", "fccsp.safetensors"] {
        if !input.join(name).exists() && name == "fccsp.safetensors" {
            continue; // the csp experiment has no FC-CSP
        }
        let bytes = std::fs::read(input.join(name)).with_context(|| format!("reading {}", input.join(name).display()))?;
        let tensors = mfrbp::policy::weights::load(candle_core::safetensors::load_buffer(&bytes, &candle_core::Device::Cpu)?)?;
        candle_core::safetensors::save(&mfrbp::policy::weights::store(&tensors, storage)?, out.join(name))?;
        println!("{}: {} bytes", out.join(name).display(), std::fs::metadata(out.join(name))?.len());
    }
    std::fs::copy(input.join("config.json"), out.join("config.json"))?;
    Ok(())
}

fn predict_json(scene: &Path, options: &str) -> Result<()> {
    use mfrbp::api::{embedded_models, predict, Options, SceneInput};
    let text = std::fs::read_to_string(scene).with_context(|| format!("reading {}", scene.display()))?;
    let scene: SceneInput = serde_json::from_str(&text).with_context(|| format!("{}: not a scene", scene.display()))?;
    let options: Options = serde_json::from_str(options).context("--options: not valid options")?;
    let models = embedded_models()?;
    let (_, m) = models.iter().find(|(n, _)| *n == options.configuration).with_context(|| format!("unknown configuration {:?}", options.configuration))?;
    println!("{}", serde_json::to_string(&predict(&mfrbp::policy::Cv::default(), m, &scene, &options)?)?);
    Ok(())
}
