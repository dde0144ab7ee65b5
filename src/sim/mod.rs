//! Simulated NGSIM traffic from Eclipse SUMO: `mfrbp simulate`.
//!
//! [`simulate`] builds a network shaped like the site ([`network`]) and its demand
//! ([`demand`]), runs `netconvert` and `sumo` ([`sumo`]) at NGSIM's 10 Hz with the sublane
//! lane-change model, reads the floating car data ([`fcd`]) and writes it as an NGSIM CSV
//! export ([`ngsim_writer`]) that the project's reader takes unchanged. [`realism`] measures
//! real and simulated recordings alike, to compare them.

pub mod demand;
pub mod fcd;
pub mod network;
pub mod ngsim_writer;
pub mod realism;
pub mod sumo;

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use demand::Demand;
pub use network::{Road, Site};
pub use realism::Figures;
pub use sumo::{Search, Sumo};

use crate::error::{Error, Result};
use fcd::FcdReader;
use ngsim_writer::NgsimWriter;

/// Seconds simulated before frame 1: vehicles need about 75 s from the entry to the end
/// of the study area, and the queue must have spilled back into it.
pub const WARMUP_S: f64 = 90.0;
/// SUMO's sublane width (m): lane changes move sideways in steps of this.
pub const LATERAL_RESOLUTION_M: f64 = 0.8;

#[derive(Debug, Clone)]
/// What `mfrbp simulate` runs: site, length, seed and output.
pub struct SimOptions {
    /// The site the network is shaped after.
    pub site: Site,
    /// Simulated minutes written (after the warm-up).
    pub minutes: f64,
    /// Seeds SUMO and the vehicle sizes: the same seed gives the same file.
    pub seed: u64,
    /// The NGSIM CSV to write (gzip when it ends in `.gz`).
    pub out: PathBuf,
    /// Simulated seconds before writing starts (the road fills up).
    pub warmup_s: f64,
    /// Keep SUMO's inputs and FCD here; None: a temporary directory, removed afterwards.
    pub work_dir: Option<PathBuf>,
}

impl SimOptions {
    /// Options for `minutes` of `site` with `seed` into `out`, the default warm-up, no work directory kept.
    pub fn new(site: Site, minutes: f64, seed: u64, out: impl Into<PathBuf>) -> Self {
        SimOptions { site, minutes, seed, out: out.into(), warmup_s: WARMUP_S, work_dir: None }
    }
}

/// `us101-simulated-3min-seed1.csv.gz`: names say "simulated", so that the replay labels
/// the traffic as such.
pub fn default_file_name(site: Site, minutes: f64, seed: u64) -> String {
    format!("{}-simulated-{minutes}min-seed{seed}.csv.gz", site.name())
}

#[derive(Debug, Clone, serde::Serialize)]
/// What a simulation run wrote and measured.
pub struct SimReport {
    /// The file written.
    pub out: PathBuf,
    /// `sumo --version`'s first line.
    pub sumo_version: String,
    /// Vehicles written.
    pub vehicles: usize,
    /// Rows written.
    pub rows: u64,
    /// Simulated seconds written (frames / 10).
    pub simulated_s: f64,
    /// Size of the written file, bytes.
    pub bytes: u64,
    /// Wall time of the whole run, and of `sumo` alone.
    pub wall_s: f64,
    /// Wall time of `sumo` alone, seconds.
    pub sumo_s: f64,
    /// The written file's figures, measured on what the project's reader reads back.
    pub figures: Figures,
}

/// A directory removed when dropped (unless it was given to keep).
struct WorkDir {
    path: PathBuf,
    remove: bool,
}

impl WorkDir {
    fn new(keep: Option<&Path>) -> Result<WorkDir> {
        let (path, remove) = match keep {
            Some(p) => (p.to_path_buf(), false),
            None => {
                let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
                (std::env::temp_dir().join(format!("mfrbp-sumo-{}-{nanos}", std::process::id())), true)
            }
        };
        std::fs::create_dir_all(&path).map_err(|e| Error::io(&path, e))?;
        Ok(WorkDir { path, remove })
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        if self.remove {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Writes `text` to `dir/name`; returns the name.
fn write_input(dir: &Path, name: &'static str, text: &str) -> Result<&'static str> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Ok(name)
}

/// Writes the network and routes into `dir` and runs netconvert; returns the SUMO
/// arguments that load them.
fn prepare_inputs(sumo: &Sumo, dir: &Path, road: &Road, demand: &Demand, end_s: f64) -> Result<Vec<String>> {
    let nodes = write_input(dir, "road.nod.xml", &road.nodes_xml())?;
    let edges = write_input(dir, "road.edg.xml", &road.edges_xml())?;
    let connections = write_input(dir, "road.con.xml", &road.connections_xml())?;
    let routes = write_input(dir, "demand.rou.xml", &demand.routes_xml(end_s))?;
    let net = "road.net.xml";
    sumo.netconvert(
        dir,
        &[
            "--node-files",
            nodes,
            "--edge-files",
            edges,
            "--connection-files",
            connections,
            "--output-file",
            net,
            // Keep our coordinates (Local_Y = x, Local_X = -y) and let vehicles pass from
            // edge to edge with no junction lanes in between.
            "--offset.disable-normalization",
            "true",
            "--no-internal-links",
            "true",
            "--no-turnarounds",
            "true",
        ],
    )?;
    Ok(["--net-file", net, "--route-files", routes].map(String::from).to_vec())
}

/// The sumo command line after the inputs: 0.1 s steps, sublane lane changes, US rules,
/// FCD of the study area only.
fn sumo_args(seed: u64, end_s: f64, fcd: &str, study_edges: &str) -> Vec<String> {
    let args = [
        "--step-length",
        "0.1",
        "--lateral-resolution",
        &LATERAL_RESOLUTION_M.to_string(),
        "--lanechange.overtake-right",
        "true",
        "--seed",
        &seed.to_string(),
        "--begin",
        "0",
        "--end",
        &format!("{end_s:.1}"),
        "--fcd-output",
        fcd,
        "--fcd-output.acceleration",
        "true",
        "--fcd-output.attributes",
        "x,y,speed,lane,type,acceleration",
        "--fcd-output.filter-edges.input-file",
        study_edges,
        "--precision",
        "3",
        // A vehicle stuck in the queue waits, as a real one would.
        "--time-to-teleport",
        "-1",
        // Demand above what the road takes waits at the entry; drop it after a while so
        // that the backlog stays small.
        "--max-depart-delay",
        "10",
        "--no-step-log",
        "true",
        "--no-warnings",
        "true",
    ];
    args.map(String::from).to_vec()
}

/// Runs SUMO for `opts` and writes the NGSIM CSV; `progress` hears what it is doing.
pub fn simulate(opts: &SimOptions, progress: &dyn Fn(&str)) -> Result<SimReport> {
    if !(opts.minutes.is_finite() && opts.minutes > 0.0 && opts.minutes <= 24.0 * 60.0) {
        return Err(Error::invalid(format!("the simulated minutes must be in (0, 1440], found {}", opts.minutes)));
    }
    if !(opts.warmup_s.is_finite() && opts.warmup_s >= 0.0) {
        return Err(Error::invalid(format!("the warm-up must be at least 0 s, found {}", opts.warmup_s)));
    }
    let started = Instant::now();
    let sumo = Sumo::find(&Search::from_env())?;
    let sumo_version = sumo.version()?;
    progress(&format!("{sumo_version} ({})", sumo.sumo.display()));

    let work = WorkDir::new(opts.work_dir.as_deref())?;
    let road = opts.site.road();
    let demand = Demand::of(opts.site, opts.seed);
    let end_s = opts.warmup_s + opts.minutes * 60.0;
    progress(&format!("netconvert: the {} network in {}", opts.site.name(), work.path.display()));
    let mut args = prepare_inputs(&sumo, &work.path, &road, &demand, end_s)?;
    let study = write_input(&work.path, "study.edges.txt", &road.study_edges())?;
    let fcd_name = "fcd.xml";
    args.extend(sumo_args(opts.seed, end_s, fcd_name, study));
    progress(&format!("sumo: {:.0} s warm-up + {:.0} s at 0.1 s steps, seed {}", opts.warmup_s, opts.minutes * 60.0, opts.seed));
    let sumo_started = Instant::now();
    sumo.sumo(&work.path, &args)?;
    let sumo_s = sumo_started.elapsed().as_secs_f64();

    progress(&format!("writing {}", opts.out.display()));
    let fcd_path = work.path.join(fcd_name);
    let fcd = File::open(&fcd_path).map_err(|e| Error::io(&fcd_path, e))?;
    let mut reader = FcdReader::new(BufReader::with_capacity(1 << 16, fcd), &fcd_path.display().to_string());
    let mut writer = NgsimWriter::new(&road, &demand.types, opts.warmup_s);
    while let Some(step) = reader.next_step()? {
        writer.push(&step)?;
    }
    if writer.rows() == 0 {
        return Err(Error::invalid(format!("{}: SUMO put no vehicle in the study area", fcd_path.display())));
    }
    let rows = write_csv(&opts.out, &writer)?;
    drop(work);

    progress("reading it back with the NGSIM reader");
    let figures = realism::figures(&realism::load(&opts.out, Some(opts.site.location()))?);
    let bytes = std::fs::metadata(&opts.out).map_err(|e| Error::io(&opts.out, e))?.len();
    Ok(SimReport {
        out: opts.out.clone(),
        sumo_version,
        vehicles: writer.vehicles(),
        rows,
        simulated_s: writer.frames() as f64 / 10.0,
        bytes,
        wall_s: started.elapsed().as_secs_f64(),
        sumo_s,
        figures,
    })
}

/// Writes the CSV (gzip for `.gz`) next to `out` first, so that a failed run leaves no
/// half-written file under the real name.
fn write_csv(out: &Path, writer: &NgsimWriter) -> Result<u64> {
    let partial = out.with_extension("partial");
    let fail = |e| Error::io(&partial, e);
    let file = BufWriter::with_capacity(1 << 16, File::create(&partial).map_err(fail)?);
    let gz = out.extension().is_some_and(|e| e.eq_ignore_ascii_case("gz"));
    let rows = if gz {
        let mut enc = flate2::write::GzEncoder::new(file, flate2::Compression::default());
        let rows = writer.write_csv(&mut enc).map_err(fail)?;
        enc.finish().map_err(fail)?.flush().map_err(fail)?;
        rows
    } else {
        let mut file = file;
        let rows = writer.write_csv(&mut file).map_err(fail)?;
        file.flush().map_err(fail)?;
        rows
    };
    std::fs::rename(&partial, out).map_err(|e| Error::io(out, e))?;
    Ok(rows)
}
