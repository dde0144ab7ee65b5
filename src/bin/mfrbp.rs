//! The `mfrbp` command line: data statistics, the CV fit, benchmarks.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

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
    /// Benchmarks that print figures
    #[command(subcommand)]
    Bench(Bench),
    /// Build nothing, serve the demo page (not built yet: see README)
    Serve,
}

#[derive(Subcommand)]
enum Bench {
    /// Sample preparation on synthetic input the size of the full NGSIM data (rows/s, samples/s, peak memory)
    Prepare {
        /// Rows in all (the six full NGSIM files hold about 11.8 M)
        #[arg(long, default_value_t = 11_800_000)]
        rows: u64,
        /// Number of files the rows are spread over
        #[arg(long, default_value_t = 6)]
        files: usize,
        /// Where the synthetic files are written (reused when already there)
        #[arg(long, default_value = "target/bench-ngsim")]
        dir: PathBuf,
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
        Command::Bench(Bench::Prepare { rows, files, dir }) => bench_prepare(rows, files, &dir),
        Command::Serve => {
            println!("The demo page is not built yet (see the README's roadmap); nothing to serve.");
            Ok(())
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
    let opts = ReadOptions { lenient: args.lenient, location: args.location.clone() };
    let loaded = ngsim::load_files(files, &opts, &|n| bar.inc(n));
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

fn bench_prepare(rows: u64, n_files: usize, dir: &Path) -> Result<()> {
    use mfrbp::synth::{write_csv, SynthConfig};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let per_file = rows.div_ceil(n_files.max(1) as u64);
    let mut files = Vec::new();
    let gen_bar = ProgressBar::new(n_files as u64).with_message("writing synthetic input");
    for i in 0..n_files {
        let path = dir.join(format!("synthetic-{i}-{per_file}.csv"));
        if !path.exists() {
            let tmp = path.with_extension("partial");
            let w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&tmp)?);
            let cfg = SynthConfig { rows: per_file, seed: i as u64 + 1, location: "us-101".into(), ..Default::default() };
            write_csv(w, &cfg)?;
            std::fs::rename(&tmp, &path)?;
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
    println!("prepare benchmark: {} files, {} rows, {:.0} MB of CSV, {} threads", n_files, total.rows, bytes as f64 / 1e6,
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    println!("  wall time        {secs:.2} s (read, tracks, samples, grids, labels, split)");
    println!("  rows/s           {:.2} M", total.rows as f64 / secs / 1e6);
    println!("  samples/s        {:.2} M ({} samples with a 3 s history, {} with a future)", all_samples as f64 / secs / 1e6, all_samples, total.total_samples());
    if let Some(mib) = peak_rss_mib() {
        println!("  peak memory      {mib:.0} MiB");
    }
    Ok(())
}
