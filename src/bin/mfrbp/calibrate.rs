//! `mfrbp calibrate`: fits each weight set's σ calibration on the validation split (the
//! library's `mfrbp::eval::calibration`) and records it in its config.json.

use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::data::{load, selected_files, DataArgs};
use mfrbp::eval::calibration::{fit_set, FitOptions, Method, NetworkReport};
use mfrbp::eval::table::COLUMNS;
use mfrbp::eval::uncertainty::regions;
use mfrbp::ngsim;
use mfrbp::policy::nn::WeightSet;
use mfrbp::units::M_PER_FT;

#[derive(clap::Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    data: DataArgs,
    /// Directory with csp/, rbp/, mfrbp/, planning/ (those present are calibrated)
    #[arg(long, default_value = "weights")]
    weights: PathBuf,
    /// Only use files whose name contains this (repeatable)
    #[arg(long)]
    only: Vec<String>,
    /// How each step's factor is chosen
    #[arg(long, value_enum, default_value_t = Method::Coverage)]
    method: Method,
    /// Passes of the ego-centric protocol (mfrbp, planning)
    #[arg(long, default_value_t = 3)]
    passes: usize,
    /// Sensor range of the ego-centric experiments, metres
    #[arg(long, default_value_t = 60.0)]
    range_m: f32,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the fit without writing it
    #[arg(long)]
    dry_run: bool,
    /// Remove the calibration from each set's config.json instead
    #[arg(long)]
    remove: bool,
    /// Copy each set's calibration from the same experiment's set under this directory instead of fitting (e.g. weights/embedded, 8-bit copies, from weights)
    #[arg(long, value_name = "DIR")]
    from: Option<PathBuf>,
}

pub fn calibrate(args: &CalibrateArgs) -> Result<()> {
    let sets: Vec<(PathBuf, WeightSet)> = COLUMNS
        .iter()
        .map(|(e, _)| args.weights.join(e.name()))
        .filter(|d| WeightSet::exists(d))
        .map(|d| Ok((d.clone(), WeightSet::load(&d).with_context(|| format!("reading {}", d.display()))?)))
        .collect::<Result<_>>()?;
    if sets.is_empty() {
        anyhow::bail!("no weight set under {}", args.weights.display());
    }
    if args.remove {
        for (dir, set) in &sets {
            set.with_calibration(None)?.save(dir)?;
            println!("{}: calibration removed", dir.display());
        }
        return Ok(());
    }
    if let Some(from) = &args.from {
        for (dir, set) in &sets {
            let source = from.join(set.experiment.name());
            let mut c = WeightSet::load(&source)?.calibration.with_context(|| format!("{} has no calibration", source.display()))?;
            c.fitted_on = format!("copied from {} (the same networks in another storage), there fitted on: {}", source.display(), c.fitted_on);
            set.with_calibration(Some(c))?.save(dir)?;
            println!("{}: calibration copied from {}", dir.display(), source.display());
        }
        return Ok(());
    }
    let files = selected_files(&args.data, &args.only)?;
    let loaded = load(&files, &args.data)?;
    let names: Vec<String> = files.iter().map(|f| f.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
    let scenes: Vec<ngsim::Scene> = loaded
        .iter()
        .flat_map(|f| f.recordings.iter())
        .flat_map(|p| (0..p.scenes.len()).map(move |k| p.scene(k)))
        .filter(|s| !mfrbp::eval::targets(s, Some(ngsim::Split::Val)).is_empty())
        .collect();
    let opts = FitOptions { passes: args.passes, range_ft: args.range_m / M_PER_FT, seed: args.seed };
    for (dir, set) in &sets {
        let (calibration, reports) = fit_set(set, &scenes, &names.join(", "), args.method, &opts)?;
        println!("{}: {}", dir.display(), calibration.fitted_on);
        reports.iter().for_each(|r| print!("{}", report_text(r)));
        if !args.dry_run {
            set.with_calibration(Some(calibration))?.save(dir)?;
            println!("(written to {}/config.json)", dir.display());
        }
    }
    Ok(())
}

/// One network's fit: per horizon the factor, the coverage raw -> calibrated, the radii
/// holding 39.3 % and 86.5 % (in raw σ) and the NLL raw -> calibrated.
fn report_text(r: &NetworkReport) -> String {
    let mut s = format!("  {} ({} samples at 5 s), coverage % raw -> calibrated:\n", r.network, r.samples_5s);
    // β: the confidence power; radial: the radius map's power (1: a Gaussian's radius); γ: the speed slope.
    s += &format!("  {:>3} {:>11} {:>6} {:>6} {:>7}", "h", "scale x/y", "β", "radial", "γ");
    for g in regions() {
        s += &format!(" {:>14}", format!("{} ({:.1})", g.name, 100.0 * g.nominal));
    }
    s += &format!(" {:>8} {:>8} {:>16}\n", "r(39.3%)", "r(86.5%)", "NLL");
    for h in &r.horizons {
        s += &format!(
            "  {:>2}s {:>11} {:>6.2} {:>6.3} {:>7.4}",
            h.horizon_s,
            format!("{:.3}/{:.3}", h.sigma_scale[0], h.sigma_scale[1]),
            h.confidence_power,
            h.radial_power,
            h.speed_slope
        );
        for (a, b) in h.raw.iter().zip(&h.calibrated) {
            s += &format!(" {:>14}", format!("{:.1} -> {:.1}", 100.0 * a, 100.0 * b));
        }
        s += &format!(" {:>8.3} {:>8.3} {:>16}\n", h.radius_1s, h.radius_2s, format!("{:.3} -> {:.3}", h.nll_raw, h.nll_calibrated));
    }
    s
}
