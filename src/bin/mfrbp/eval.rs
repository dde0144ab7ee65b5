//! `mfrbp eval`: the paper's Table 1 on a split (assembled by `mfrbp::eval::table`), the
//! goals' ratios with bootstrap intervals, and a second weights directory against the first.

use std::path::PathBuf;

use anyhow::Result;
use indicatif::ProgressBar;

use crate::data::{count_bar, load, selected_files, DataArgs};
use mfrbp::eval::table::{coverage_intervals_text, ratios_text, Progress, Table, TableOptions, COLUMNS};
use mfrbp::ngsim::{self, Split};
use mfrbp::units::M_PER_FT;

/// A split, or all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    Test,
    Val,
    Train,
    All,
}

impl SplitArg {
    pub fn split(self) -> Option<Split> {
        match self {
            SplitArg::Test => Some(Split::Test),
            SplitArg::Val => Some(Split::Val),
            SplitArg::Train => Some(Split::Train),
            SplitArg::All => None,
        }
    }
    pub fn name(self) -> &'static str {
        self.split().map_or("all", Split::name)
    }
}

#[derive(clap::Args)]
pub struct EvalArgs {
    #[command(flatten)]
    data: DataArgs,
    /// The split evaluated: all is every sample of the files given (for hold-out files)
    #[arg(long, value_enum, default_value_t = SplitArg::Test)]
    split: SplitArg,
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
    /// Highest level of the RBP and MFRBP columns (the weights as trained, FC-CSP at every level above 0): every level 1..=K gets a column, with each level's RMSE over the level below's
    #[arg(long, default_value_t = 1)]
    max_level: usize,
    /// Run the reactive step at the levels above 0, as the library does by default (without it: FC-CSP as learned, the paper's Table 1)
    #[arg(long)]
    reactive: bool,
    /// The reactive step's parameters as JSON over the defaults (see `mfrbp eval-reactions --help`)
    #[arg(long, value_name = "JSON", requires = "reactive")]
    reaction: Option<String>,
    /// With --reactive: also evaluate the same weights as learned (no reactive step) on the same
    /// vehicles and print each column's RMSE reactive / learned with paired-bootstrap intervals
    #[arg(long, requires = "reactive")]
    against_learned: bool,
    /// Also write every figure with its counts, the weights' hashes and the data files to this JSON file
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// The networks' raw Gaussians: leave out the calibration the weights' config.json holds
    #[arg(long)]
    raw: bool,
    /// Write SVG figures into this directory: rmse.svg (RMSE against horizon with bootstrap intervals) and reliability.svg (observed against nominal coverage)
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// A progress bar over each column's scenes.
struct Bar(ProgressBar);

impl Progress for Bar {
    fn pass(&self, column: &str, pass: usize, passes: usize, scenes: usize) {
        self.0.set_length(scenes as u64);
        self.0.set_position(0);
        self.0.set_message(format!("{column} pass {}/{passes}", pass + 1));
    }
    fn scene(&self) {
        self.0.inc(1);
    }
}

/// The files selected by `only` and every scene of theirs with a target on `split`.
pub fn split_scenes(data: &DataArgs, only: &[String], split: Option<Split>) -> Result<(Vec<PathBuf>, Vec<ngsim::Scene>)> {
    let files = selected_files(data, only)?;
    let loaded = load(&files, data)?;
    let scenes = loaded
        .iter()
        .flat_map(|f| f.recordings.iter())
        .flat_map(|p| (0..p.scenes.len()).map(move |k| p.scene(k)))
        .filter(|s| !mfrbp::eval::targets(s, split).is_empty())
        .collect();
    Ok((files, scenes))
}

pub fn eval(args: &EvalArgs) -> Result<()> {
    let split = args.split.split();
    let (files, scenes) = split_scenes(&args.data, &args.only, split)?;
    if args.max_level == 0 || args.max_level > mfrbp::scheduler::MAX_LEVEL {
        anyhow::bail!("--max-level {} must be 1 to {}", args.max_level, mfrbp::scheduler::MAX_LEVEL);
    }
    let reaction = if args.reactive { Some(crate::reactions::reaction_config(args.reaction.as_deref())?) } else { None };
    let opts = TableOptions {
        passes: args.passes,
        range_ft: args.range_m / M_PER_FT,
        seed: args.seed,
        bootstrap: args.bootstrap,
        max_level: args.max_level,
        reaction,
        raw: args.raw,
    };
    let evaluate_with = |weights: &std::path::Path, with_cv: bool, opts: &TableOptions| -> Result<Table> {
        let bar = Bar(count_bar(0, "{msg} [{bar:30}] {pos}/{len} scenes eta {eta}"));
        let table = Table::evaluate(weights, &scenes, split, opts, with_cv, &bar)?;
        bar.0.finish_and_clear();
        Ok(table)
    };
    let evaluate = |weights: &std::path::Path, with_cv: bool| evaluate_with(weights, with_cv, &opts);
    let table = evaluate(&args.weights, true)?;
    let names: Vec<String> = files.iter().map(|f| f.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
    println!(
        "RMSE (m) on the {} split of {} ({} scenes); ego-centric columns: mean +- std over {} passes, range {} m",
        args.split.name(),
        names.join(", "),
        scenes.len(),
        args.passes,
        args.range_m
    );
    print!("{}", table.text());
    print!("{}", table.uncertainty_text());
    let coverage = if args.bootstrap > 0 { table.coverage_intervals(args.bootstrap, args.seed) } else { Vec::new() };
    print!("{}", coverage_intervals_text(&coverage, args.bootstrap));
    println!(
        "(the networks' Gaussians {})",
        if args.raw { "raw (--raw)" } else { "as calibrated by each weight set's config.json, where it has a calibration" }
    );
    // The goals' ratios with intervals: is a difference more than which vehicles the split drew?
    let (mut ratios, mut levels, mut against) = (Vec::new(), Vec::new(), Vec::new());
    if args.bootstrap > 0 {
        ratios = table.goal_ratios(args.bootstrap, args.seed);
        print!("{}", ratios_text("RMSE ratios", &ratios, args.bootstrap));
        levels = table.level_ratios(args.bootstrap, args.seed);
        print!("{}", ratios_text("RMSE of each level over the level below", &levels, args.bootstrap));
    }
    if let Some(other) = &args.against {
        // Each column of the other weights against the same column here, on the same vehicles.
        let theirs = evaluate(other, false)?;
        against = table.ratios_against(&theirs, args.bootstrap, args.seed);
        if against.is_empty() {
            println!("(--against {}: no column in common with {})", other.display(), args.weights.display());
        } else {
            print!("{}", ratios_text(&format!("RMSE of {} / RMSE of {}", other.display(), args.weights.display()), &against, args.bootstrap));
        }
    }
    let mut against_learned = Vec::new();
    if args.against_learned {
        // The same weights and vehicles without the reactive step: what the step costs or gains.
        let learned = evaluate_with(&args.weights, false, &TableOptions { reaction: None, ..opts.clone() })?;
        against_learned = learned.ratios_against(&table, args.bootstrap, args.seed);
        print!("{}", ratios_text("RMSE reactive / RMSE learned (the same weights without the reactive step)", &against_learned, args.bootstrap));
    }
    for dir in std::iter::once(&args.weights).chain(&args.against) {
        for (exp, note) in weight_notes(dir) {
            println!("(note on the {} weights in {}: {note})", exp.name(), dir.display());
        }
    }
    for (exp, column) in COLUMNS.iter().filter(|(e, _)| table.missing.contains(e)) {
        println!("({column} left out: no trained weights in {}/{}; run mfrbp train --experiment {})", args.weights.display(), exp.name(), exp.name());
    }
    if let Some(dir) = &args.plot {
        let caption = format!("{} split ({} scenes{})", args.split.name(), scenes.len(), if args.raw { ", raw" } else { "" });
        for path in crate::plot::write_plots(&table, dir, &caption, args.bootstrap.max(1), args.seed)? {
            println!("(wrote {})", path.display());
        }
    }
    if let Some(path) = &args.json {
        let coverage_5s: serde_json::Map<String, serde_json::Value> = coverage
            .iter()
            .map(|(name, intervals)| {
                let by_region = mfrbp::eval::uncertainty::regions().iter().zip(intervals).map(|(r, i)| (r.name.to_string(), serde_json::json!(i))).collect();
                (name.clone(), serde_json::Value::Object(by_region))
            })
            .collect();
        let notes: Vec<_> = std::iter::once(&args.weights)
            .chain(&args.against)
            .flat_map(|d| weight_notes(d).into_iter().map(move |(e, n)| serde_json::json!({"weights": d.join(e.name()), "note": n})))
            .collect();
        let doc = serde_json::json!({"reaction": opts.reaction, "split": args.split.name(), "files": names, "weights": table.hashes, "passes": args.passes, "range_m": args.range_m, "table": table.rows_json(), "bootstrap_resamples": args.bootstrap, "ratios": ratios, "max_level": args.max_level, "level_ratios": levels, "against_weights": args.against, "against": against, "against_learned": against_learned, "notes": notes, "raw": args.raw, "coverage_5s": coverage_5s, "calibrations": calibrations(&args.weights)});
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)?;
    }
    Ok(())
}

/// Per weight set evaluated, the calibration its config.json holds (what it was fitted on and its factors).
fn calibrations(dir: &std::path::Path) -> serde_json::Value {
    COLUMNS
        .iter()
        .filter_map(|&(exp, _)| {
            let set = mfrbp::policy::nn::WeightSet::load(&dir.join(exp.name())).ok()?;
            let c = set.calibration?;
            Some((exp.name().to_string(), serde_json::json!({"fitted_on": c.fitted_on, "csp": c.csp, "fccsp": c.fccsp})))
        })
        .collect::<serde_json::Map<_, _>>()
        .into()
}

/// The caveats weight sets record in their config.json (`note`, as imported weights do).
fn weight_notes(dir: &std::path::Path) -> Vec<(mfrbp::policy::nn::Experiment, String)> {
    #[derive(serde::Deserialize)]
    struct Note {
        note: Option<String>,
    }
    COLUMNS
        .iter()
        .filter_map(|&(exp, _)| {
            let set = mfrbp::policy::nn::WeightSet::load(&dir.join(exp.name())).ok()?;
            Some((exp, set.config::<Note>().ok()?.note?))
        })
        .collect()
}
