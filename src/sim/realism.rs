//! How a recording's traffic looks in a few figures, for any NGSIM recording the project's
//! reader reads (real or simulated), and a table that puts recordings side by side.
//!
//! Everything is computed from the tracks' positions (the reader keeps no speeds), so real
//! and simulated files are measured alike:
//! - speed: per Lane_ID, distance over time of every 0.1 s step spent in that lane;
//! - lane changes: changes of Lane_ID between consecutive frames, per vehicle-km driven;
//! - headways and density: per frame and main lane, each vehicle and the one ahead of it
//!   (front to front); time headway = gap / follower speed (followers slower than 1 m/s are
//!   left out, as a stopped follower has none), density = 1 / mean gap.
//!
//! Headways and density assume every vehicle on the stretch is recorded: true of NGSIM's
//! full files, the dense US-101 file and simulations, not of the sparse samples, whose
//! gaps span unrecorded vehicles.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::ngsim::reader::guess_location;
use crate::ngsim::{self, ReadOptions, Recording};

const FRAME_S: f64 = crate::units::FRAME_S as f64;
const M_PER_FT: f64 = crate::units::M_PER_FT_F64;
/// Followers slower than this have no meaningful time headway.
const MIN_FOLLOWER_MPS: f64 = 1.0;

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
/// The realism figures `mfrbp simulate --compare` prints for a recording.
pub struct Figures {
    /// Vehicles in the recording.
    pub vehicles: usize,
    /// Kilometres driven by all vehicles.
    pub vehicle_km: f64,
    /// (Lane_ID, mean speed in m/s), lanes in order.
    pub lane_speed_mps: Vec<(u8, f64)>,
    /// Mean speed, m/s.
    pub mean_speed_mps: f64,
    /// Median time headway to the vehicle ahead, seconds.
    pub headway_median_s: f64,
    /// Mean time headway, seconds.
    pub headway_mean_s: f64,
    /// Lane changes per vehicle-kilometre.
    pub lane_changes_per_veh_km: f64,
    /// Main lanes only (not ramps, not US-101's auxiliary lane).
    pub density_veh_per_km_lane: f64,
}

/// The lanes headways and density are measured on: not the ramps, nor US-101's auxiliary
/// lane (the reader merges them into lane 6).
fn main_lane(location: &str, lane: u8) -> bool {
    match location {
        "us-101" => lane <= 5,
        "i-80" => lane <= 6,
        _ => true,
    }
}

#[derive(Clone, Copy)]
struct Point {
    frame: u32,
    lane: u8,
    y_m: f32,
    speed: f32,
}

/// The figures of `recordings` together.
pub fn figures(recordings: &[Recording]) -> Figures {
    let mut lane_dist = [0f64; 256];
    let mut lane_steps = [0u64; 256];
    let mut lane_changes = 0u64;
    let mut headways: Vec<f32> = Vec::new();
    let (mut gap_sum, mut gaps) = (0f64, 0u64);
    for r in recordings {
        let mut points = Vec::with_capacity(r.rows as usize);
        for t in &r.tracks {
            let y = |i: usize| t.y[i] as f64 * M_PER_FT;
            for i in 0..t.len() {
                if i + 1 < t.len() {
                    lane_dist[t.lane[i] as usize] += y(i + 1) - y(i);
                    lane_steps[t.lane[i] as usize] += 1;
                    lane_changes += u64::from(t.lane[i + 1] != t.lane[i]);
                }
                if t.len() < 2 || !main_lane(&r.location, t.lane[i]) {
                    continue;
                }
                // Central difference inside the track, one-sided at its ends.
                let (a, b) = (i.saturating_sub(1), (i + 1).min(t.len() - 1));
                let speed = (y(b) - y(a)) / ((b - a) as f64 * FRAME_S);
                points.push(Point { frame: t.first_frame + i as u32, lane: t.lane[i], y_m: y(i) as f32, speed: speed as f32 });
            }
        }
        points.sort_unstable_by(|p, q| (p.frame, p.lane).cmp(&(q.frame, q.lane)).then(p.y_m.total_cmp(&q.y_m)));
        for w in points.windows(2) {
            let (follower, leader) = (w[0], w[1]);
            if (follower.frame, follower.lane) != (leader.frame, leader.lane) {
                continue;
            }
            let gap = (leader.y_m - follower.y_m) as f64;
            gap_sum += gap;
            gaps += 1;
            if follower.speed as f64 >= MIN_FOLLOWER_MPS {
                headways.push((gap / follower.speed as f64) as f32);
            }
        }
    }
    let dist: f64 = lane_dist.iter().sum();
    let steps: u64 = lane_steps.iter().sum();
    let lane_speed_mps = (0..256).filter(|&l| lane_steps[l] > 0).map(|l| (l as u8, lane_dist[l] / (lane_steps[l] as f64 * FRAME_S))).collect();
    headways.sort_unstable_by(f32::total_cmp);
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    Figures {
        vehicles: recordings.iter().map(|r| r.vehicles).sum(),
        vehicle_km: dist / 1000.0,
        lane_speed_mps,
        mean_speed_mps: ratio(dist, steps as f64 * FRAME_S),
        headway_median_s: headways.get(headways.len() / 2).map_or(f64::NAN, |&h| h as f64),
        headway_mean_s: ratio(headways.iter().map(|&h| h as f64).sum(), headways.len() as f64),
        lane_changes_per_veh_km: ratio(lane_changes as f64, dist / 1000.0),
        density_veh_per_km_lane: ratio(1000.0 * gaps as f64, gap_sum),
    }
}

/// The recordings of one NGSIM file, or of every NGSIM file in a directory, at `location`
/// (`us-101`, `i-80`) or everywhere.
pub fn load(path: &Path, location: Option<&str>) -> Result<Vec<Recording>> {
    let files = if path.is_dir() { ngsim::data_files(path)? } else { vec![path.to_path_buf()] };
    let mut out = Vec::new();
    for f in &files {
        let file = std::fs::File::open(f).map_err(|e| Error::io(f, e))?;
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let opts = ReadOptions { location: guess_location(&f.to_string_lossy()), ..Default::default() };
        let (recordings, _) = ngsim::read_recordings(file, &name, &opts)?;
        out.extend(recordings.into_iter().filter(|r| location.is_none_or(|l| r.location == l)));
    }
    if out.is_empty() {
        return Err(Error::invalid(format!("{}: no {} recordings", path.display(), location.unwrap_or("NGSIM"))));
    }
    Ok(out)
}

/// A plain-text table, one column per (label, figures).
pub fn table(columns: &[(&str, &Figures)]) -> String {
    let mut lanes: Vec<u8> = columns.iter().flat_map(|(_, f)| f.lane_speed_mps.iter().map(|&(l, _)| l)).collect();
    lanes.sort_unstable();
    lanes.dedup();
    let mut rows: Vec<(String, Vec<String>)> = Vec::new();
    let mut row = |name: String, value: &dyn Fn(&Figures) -> String| rows.push((name, columns.iter().map(|(_, f)| value(f)).collect()));
    let num = |v: f64, digits: usize| if v.is_finite() { format!("{v:.digits$}") } else { "-".into() };
    row("vehicles".into(), &|f| f.vehicles.to_string());
    row("vehicle-km".into(), &|f| num(f.vehicle_km, 1));
    row("mean speed (m/s)".into(), &|f| num(f.mean_speed_mps, 2));
    for &lane in &lanes {
        row(format!("  lane {lane} speed (m/s)"), &|f| f.lane_speed_mps.iter().find(|&&(l, _)| l == lane).map_or("-".into(), |&(_, v)| num(v, 2)));
    }
    row("time headway median (s)".into(), &|f| num(f.headway_median_s, 2));
    row("time headway mean (s)".into(), &|f| num(f.headway_mean_s, 2));
    row("lane changes per veh-km".into(), &|f| num(f.lane_changes_per_veh_km, 2));
    row("density (veh/km/lane)".into(), &|f| num(f.density_veh_per_km_lane, 1));

    let first = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    let widths: Vec<usize> =
        columns.iter().enumerate().map(|(k, (label, _))| rows.iter().map(|(_, v)| v[k].len()).chain([label.len()]).max().unwrap_or(0)).collect();
    let mut out = String::new();
    write!(out, "{:first$}", "").unwrap();
    for ((label, _), w) in columns.iter().zip(&widths) {
        write!(out, "  {label:>w$}").unwrap();
    }
    out.push('\n');
    for (name, values) in &rows {
        write!(out, "{name:first$}").unwrap();
        for (v, w) in values.iter().zip(&widths) {
            write!(out, "  {v:>w$}").unwrap();
        }
        out.push('\n');
    }
    out
}
