//! `mfrbp simulate`: NGSIM-like traffic from Eclipse SUMO, in the NGSIM CSV format, with its
//! realism figures (against a real recording with --compare).

use std::path::PathBuf;

use anyhow::Result;

use mfrbp::sim::{self, realism, Site};

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Output .csv or .csv.gz [default: SITE-simulated-Mmin-seedS.csv.gz]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulated minutes recorded (after a 90 s warm-up)
    #[arg(long, default_value_t = 3.0)]
    minutes: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// us101 or i80
    #[arg(long, default_value = "us101", value_parser = |s: &str| Site::parse(s).map_err(|e| e.to_string()))]
    site: Site,
    /// Print realism figures real vs simulated against this NGSIM file or directory
    #[arg(long, value_name = "DIR_OR_FILE")]
    compare: Option<PathBuf>,
    /// Keep SUMO's inputs and FCD output here
    #[arg(long, value_name = "DIR")]
    sumo_dir: Option<PathBuf>,
}

pub fn simulate(args: SimulateArgs) -> Result<()> {
    let SimulateArgs { out, minutes, seed, site, compare, sumo_dir } = args;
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
