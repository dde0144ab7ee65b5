//! Reading NGSIM data for every command (--data, --lenient, --location; progress bars) and
//! the data commands: `stats`, `fit-cv`, `export-scenes`, `synth`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use mfrbp::ngsim::{self, LoadedFile, ReadOptions, ReadReport, Split, Stats};
use mfrbp::policy::CvConfig;
use mfrbp::units::{DT_S, M_PER_FT};

#[derive(clap::Args, Clone)]
pub struct DataArgs {
    /// Directory of NGSIM files (*.csv, *.txt, optionally .gz), or one such file [default: $NGSIM_DIR, else ../shared/ngsim]
    #[arg(long, value_name = "DIR_OR_FILE")]
    pub data: Option<PathBuf>,
    /// Skip malformed rows (and report how many) instead of stopping at the first
    #[arg(long)]
    pub lenient: bool,
    /// Location for files that carry none (the .txt format), e.g. us-101 or i-80 [default: guessed from the file name]
    #[arg(long)]
    pub location: Option<String>,
}

/// The data given (a directory or one file) and its NGSIM files.
pub fn data_files(args: &DataArgs) -> Result<(PathBuf, Vec<PathBuf>)> {
    match args.data.clone().or_else(ngsim::default_data_dir) {
        Some(d) if d.is_dir() => {
            let files = ngsim::data_files(&d)?;
            Ok((d, files))
        }
        Some(f) if f.is_file() => Ok((f.clone(), vec![f])),
        Some(d) => bail!("{}: no such file or directory (give NGSIM data with --data DIR_OR_FILE or NGSIM_DIR)", d.display()),
        None => bail!("no NGSIM data: give --data DIR_OR_FILE or set NGSIM_DIR (see the README's Data section)"),
    }
}

pub fn read_options(args: &DataArgs) -> ReadOptions {
    ReadOptions { lenient: args.lenient, location: args.location.clone(), ..Default::default() }
}

pub fn selected_files(args: &DataArgs, only: &[String]) -> Result<Vec<PathBuf>> {
    let (dir, files) = data_files(args)?;
    let files: Vec<PathBuf> =
        files.into_iter().filter(|f| only.is_empty() || only.iter().any(|o| f.file_name().is_some_and(|n| n.to_string_lossy().contains(o.as_str())))).collect();
    if files.is_empty() {
        bail!("no file in {} matches --only {}", dir.display(), only.join(", "));
    }
    Ok(files)
}

pub fn bytes_bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}").expect("valid template").progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

pub fn count_bar(total: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(ProgressStyle::with_template(template).expect("valid template").progress_chars("=> "));
    bar
}

/// Reads and prepares every file of `files`, with a progress bar over their bytes.
pub fn load(files: &[PathBuf], args: &DataArgs) -> Result<Vec<LoadedFile>> {
    let total = files.iter().map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0)).sum();
    let bar = bytes_bar(total, "reading");
    let loaded = ngsim::load_files(files, &read_options(args), &|n| bar.inc(n));
    bar.finish_and_clear();
    let loaded = loaded.into_iter().collect::<mfrbp::Result<Vec<_>>>()?;
    for f in &loaded {
        warn_of_report(&f.path, &f.report);
    }
    Ok(loaded)
}

/// What lenient reading passed over in one file: skipped rows, a stream that stopped early.
pub fn warn_of_report(path: &Path, report: &ReadReport) {
    if report.skipped > 0 {
        eprintln!("{}: skipped {} malformed rows, e.g.:", path.display(), report.skipped);
        for e in &report.first_errors {
            eprintln!("  {e}");
        }
    }
    if let Some(why) = &report.stopped_early {
        eprintln!("warning: kept the {} rows read before the break: {why}", report.rows);
    }
}

pub fn stats(args: &DataArgs, json: Option<&Path>) -> Result<()> {
    let (dir, files) = data_files(args)?;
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
    if let (Some(p99), Some(p999)) = (total.decel_quantile_mps2(0.99), total.decel_quantile_mps2(0.999)) {
        println!(
            "braking, averaged over 1 s ({} windows, every frame of every track): 99th percentile {p99:.1} m/s^2, 99.9th {p999:.1} m/s^2 (0.1 m/s^2 bins)",
            total.decel_windows()
        );
    }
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
pub fn fit_cv(args: &DataArgs, out: &Path) -> Result<()> {
    let (_, files) = data_files(args)?;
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
    println!("{:>6} {:>10} {:>10} {:>6}   holding its lane: {:>10} {:>10} {:>6}", "t (s)", "sigma_x m", "sigma_y m", "rho", "sigma_x m", "sigma_y m", "rho");
    for (k, (s, h)) in cfg.sigma.iter().zip(&cfg.held_sigma).enumerate().filter(|(k, _)| (k + 1) % 5 == 0) {
        let t = (k + 1) as f32 * DT_S;
        println!(
            "{t:>6.1} {:>10.3} {:>10.3} {:>6.2}   {:>28.3} {:>10.3} {:>6.2}",
            s[0] * M_PER_FT,
            s[1] * M_PER_FT,
            s[2],
            h[0] * M_PER_FT,
            h[1] * M_PER_FT,
            h[2]
        );
    }
    std::fs::write(out, serde_json::to_string_pretty(&cfg)? + "\n").with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// `export-scenes`: the page's replays of every file of the data directory.
pub fn export_scenes(data: &DataArgs, out: &Path, max_seconds: f32) -> Result<()> {
    let (_, files) = data_files(data)?;
    let n = crate::serve::export_scenes(&files, &read_options(data), out, max_seconds)?;
    println!("wrote {n} replays and index.json to {}", out.display());
    Ok(())
}

/// `synth`: synthetic NGSIM-format traffic (test fixtures).
pub fn synth(out: &Path, rows: u64, seed: u64, location: String) -> Result<()> {
    let cfg = mfrbp::synth::SynthConfig { rows, seed, location, ..Default::default() };
    std::fs::write(out, mfrbp::synth::csv_bytes(&cfg)).with_context(|| format!("writing {}", out.display()))
}
