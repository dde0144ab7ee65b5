//! The `mfrbp` command line: clap definitions and dispatch. The work lives in the library;
//! each command family has a file here: data (stats, fit-cv, export-scenes, synth), train,
//! eval (and its plots), calibrate, predict, weights (store), import (import-torch), bench,
//! serve, simulate.

mod bench;
mod calibrate;
mod data;
mod eval;
mod import;
mod plot;
mod predict;
mod reactions;
mod serve;
mod simulate;
mod train;
mod weights;

use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, Subcommand};

use data::DataArgs;

#[derive(Parser)]
#[command(
    name = "mfrbp",
    version,
    about = "Multi-Fidelity Recursive Behavior Prediction on NGSIM traffic",
    long_about = "Multi-Fidelity Recursive Behavior Prediction (MFRBP): level-k trajectory prediction \
with constant velocity (CV), convolutional social pooling (CSP) and future-conditional CSP (FC-CSP).\n\n\
Data: NGSIM trajectory files (the US DOT CSV export or the original whitespace .txt, plain or \
.gz) are read from --data DIR (or one file), else $NGSIM_DIR, else ../shared/ngsim when it exists."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
    Train(train::TrainArgs),
    /// Print the paper's Table 1 (RMSE in metres at 1..5 s, NLL, counts) on a split
    Eval(eval::EvalArgs),
    /// The reaction benchmark: the others' predicted answers to scripted plans of the ego
    /// (brake, lane change, speed up): collisions, responses, decelerations, propagation by level
    EvalReactions(reactions::ReactionArgs),
    /// Fit each weight set's σ calibration on the validation split and record it in its config.json
    Calibrate(calibrate::CalibrateArgs),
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
    /// src/policy/nn/weights.rs). Compare with `eval --weights` before shipping a copy
    Store {
        /// Experiment directory (csp.safetensors, fccsp.safetensors, config.json)
        #[arg(long = "in")]
        input: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// f32, f16 or q8
        #[arg(long = "as")]
        storage: mfrbp::policy::nn::weights::Storage,
    },
    /// Import a PyTorch checkpoint of the reference CS-LSTM (highwayNet state dict) as a weights directory (DIR/csp/)
    ImportTorch(import::ImportArgs),
    /// Benchmarks that print figures
    #[command(subcommand)]
    Bench(bench::Bench),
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
    Serve(serve::ServeArgs),
    /// Simulate NGSIM-like traffic with Eclipse SUMO (pip install eclipse-sumo); writes the NGSIM CSV format
    Simulate(simulate::SimulateArgs),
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

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Stats { data, json } => data::stats(&data, json.as_deref()),
        Command::FitCv { data, out } => data::fit_cv(&data, &out),
        Command::Train(args) => train::train(&args),
        Command::Eval(args) => eval::eval(&args),
        Command::EvalReactions(args) => reactions::eval_reactions(&args),
        Command::Calibrate(args) => calibrate::calibrate(&args),
        Command::Store { input, out, storage } => weights::store(&input, &out, storage),
        Command::Predict { scene, options } => predict::predict(&scene, &options),
        Command::ImportTorch(args) => import::import_torch(&args),
        Command::Bench(b) => bench::run(b),
        Command::ExportScenes { data, out, max_seconds } => data::export_scenes(&data, &out, max_seconds),
        Command::Serve(args) => serve::serve(args),
        Command::Simulate(args) => simulate::simulate(args),
        Command::Synth { out, rows, seed, location } => data::synth(&out, rows, seed, location),
    }
}
