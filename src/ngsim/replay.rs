//! A recording as the web page replays it: every track at 10 Hz in metres, the lanes' extent
//! and one window of frames. The same type comes out of `mfrbp export-scenes` (native) and of
//! the wasm library's `readNgsim` (a file dropped on the page), so both paths show the same.

use serde::{Deserialize, Serialize};

use super::tracks::Recording;
use crate::error::{Error, Result};
use crate::units::{FRAME_S, M_PER_FT};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Replay {
    /// The recording's name (the file, plus location and period when it holds several).
    pub name: String,
    pub file: String,
    pub location: String,
    /// True for traffic made by `mfrbp simulate` (its files' names say "simulated"); the page
    /// labels it so.
    pub simulated: bool,
    /// Seconds per frame (NGSIM: 0.1).
    pub frame_s: f32,
    /// NGSIM Frame_ID of the replay's frame 0.
    pub first_frame: u32,
    pub frames: u32,
    /// Lanes seen in the whole recording, left to right.
    pub lanes: Vec<Lane>,
    /// One entry per contiguous track; a vehicle cut by a gap has several.
    pub vehicles: Vec<ReplayVehicle>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Lane {
    /// NGSIM Lane_ID (1 = leftmost).
    pub id: u8,
    /// Lateral extent and median position, metres.
    pub left: f32,
    pub center: f32,
    pub right: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ReplayVehicle {
    pub id: u32,
    /// Metres; 0 where unknown.
    pub length: f32,
    pub width: f32,
    /// Replay frame index of the first point.
    pub start: u32,
    /// Lateral and longitudinal position (metres) and lane, one per frame from `start`.
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub lane: Vec<u8>,
}

/// Centimetres are plenty for drawing and keep the JSON small.
fn cm(v: f32) -> f32 {
    (v * M_PER_FT * 100.0).round() / 100.0
}

/// The lanes' median positions and the midpoints between neighbours as their edges.
fn lanes_of(recording: &Recording) -> Vec<Lane> {
    let mut xs: Vec<Vec<f32>> = Vec::new();
    for t in &recording.tracks {
        for (&x, &l) in t.x.iter().zip(&t.lane) {
            let l = l as usize;
            if xs.len() <= l {
                xs.resize(l + 1, Vec::new());
            }
            xs[l].push(x);
        }
    }
    let centers: Vec<(u8, f32)> = xs
        .iter_mut()
        .enumerate()
        .filter(|(_, v)| !v.is_empty())
        .map(|(l, v)| {
            let mid = v.len() / 2;
            let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
            (l as u8, *m)
        })
        .collect();
    centers
        .iter()
        .enumerate()
        .map(|(i, &(id, c))| {
            // A lone lane is NGSIM's 12 ft wide.
            let gap_left = if i > 0 { c - centers[i - 1].1 } else { f32::NAN };
            let gap_right = centers.get(i + 1).map_or(f32::NAN, |n| n.1 - c);
            let half = |g: f32, other: f32| {
                if g.is_finite() {
                    g / 2.0
                } else if other.is_finite() {
                    other / 2.0
                } else {
                    6.0
                }
            };
            Lane { id, left: cm(c - half(gap_left, gap_right)), center: cm(c), right: cm(c + half(gap_right, gap_left)) }
        })
        .collect()
}

impl Replay {
    /// The recording's window of at most `max_frames` frames holding the most vehicle-frames
    /// (all of it when `None`).
    pub fn of(recording: &Recording, max_frames: Option<u32>) -> Result<Replay> {
        let (lo, hi) = recording.frame_range().ok_or_else(|| Error::invalid(format!("{}: the recording has no tracks", recording.name)))?;
        let total = hi - lo + 1;
        let len = match max_frames {
            Some(0) => return Err(Error::invalid("a replay needs at least one frame")),
            Some(n) => n.min(total),
            None => total,
        };
        // Vehicles per frame, then the best window by a running sum.
        let mut occupancy = vec![0i64; total as usize + 1];
        for t in &recording.tracks {
            occupancy[(t.first_frame - lo) as usize] += 1;
            occupancy[(t.last_frame() - lo + 1) as usize] -= 1;
        }
        let mut per_frame = Vec::with_capacity(total as usize);
        let mut n = 0i64;
        for d in &occupancy[..total as usize] {
            n += d;
            per_frame.push(n);
        }
        let mut window: i64 = per_frame[..len as usize].iter().sum();
        let (mut best, mut best_start) = (window, 0u32);
        for s in 1..=(total - len) {
            window = window + per_frame[(s + len - 1) as usize] - per_frame[(s - 1) as usize];
            if window > best {
                (best, best_start) = (window, s);
            }
        }
        let (first, last) = (lo + best_start, lo + best_start + len - 1);
        let vehicles = recording
            .tracks
            .iter()
            .filter(|t| t.first_frame <= last && t.last_frame() >= first)
            .map(|t| {
                let a = first.max(t.first_frame);
                let b = last.min(t.last_frame());
                let rows = (a - t.first_frame) as usize..=(b - t.first_frame) as usize;
                ReplayVehicle {
                    id: t.vehicle_id,
                    length: cm(t.length),
                    width: cm(t.width),
                    start: a - first,
                    x: t.x[rows.clone()].iter().map(|&v| cm(v)).collect(),
                    y: t.y[rows.clone()].iter().map(|&v| cm(v)).collect(),
                    lane: t.lane[rows].to_vec(),
                }
            })
            .collect();
        Ok(Replay {
            name: recording.name.clone(),
            file: recording.file.clone(),
            location: recording.location.clone(),
            simulated: recording.file.to_ascii_lowercase().contains("simulated"),
            frame_s: FRAME_S,
            first_frame: first,
            frames: len,
            lanes: lanes_of(recording),
            vehicles,
        })
    }

    /// Mean number of vehicles per frame: the page lists the busiest replays first.
    pub fn mean_vehicles(&self) -> f64 {
        let points: usize = self.vehicles.iter().map(|v| v.x.len()).sum();
        points as f64 / self.frames.max(1) as f64
    }
}

/// The replays of one NGSIM file's bytes (plain or gzip, CSV export or .txt), busiest first.
pub fn read_replays(bytes: &[u8], name: &str, opts: &super::ReadOptions, max_frames: Option<u32>) -> Result<Vec<Replay>> {
    read_replays_reported(bytes, name, opts, max_frames).map(|(replays, _)| replays)
}

/// [`read_replays`] with the reader's report (rows skipped, a stream that stopped early).
pub fn read_replays_reported(bytes: &[u8], name: &str, opts: &super::ReadOptions, max_frames: Option<u32>) -> Result<(Vec<Replay>, super::ReadReport)> {
    let (recordings, report) = super::read_recordings(bytes, name, opts)?;
    if recordings.is_empty() {
        return Err(Error::invalid(format!("{name}: no trajectory rows")));
    }
    let mut replays = recordings.iter().map(|r| Replay::of(r, max_frames)).collect::<Result<Vec<_>>>()?;
    replays.sort_by(|a, b| b.mean_vehicles().total_cmp(&a.mean_vehicles()));
    Ok((replays, report))
}
