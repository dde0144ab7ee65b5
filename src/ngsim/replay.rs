//! A recording as the web page replays it: every track at 10 Hz in metres, the lanes' extent
//! and one window of frames. The same type comes out of `mfrbp export-scenes` (native) and of
//! the wasm library's `readNgsim` (a file dropped on the page), so both paths show the same.

use serde::{Deserialize, Serialize};

use super::tracks::Recording;
use crate::error::{Error, Result};
use crate::units::{FRAME_S, M_PER_FT};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
/// A recording as the page replays it: every track at 10 Hz, metres.
pub struct Replay {
    /// The recording's name (the file, plus location and period when it holds several).
    pub name: String,
    /// The file it was read from.
    pub file: String,
    /// NGSIM location ("us-101", "i-80", ...).
    pub location: String,
    /// True for traffic made by `mfrbp simulate` (its files' names say "simulated"); the page
    /// labels it so.
    pub simulated: bool,
    /// Seconds per frame (NGSIM: 0.1).
    pub frame_s: f32,
    /// NGSIM Frame_ID of the replay's frame 0.
    pub first_frame: u32,
    /// Number of frames.
    pub frames: u32,
    /// Lanes seen in the whole recording, left to right.
    pub lanes: Vec<Lane>,
    /// One entry per contiguous track; a vehicle cut by a gap has several.
    pub vehicles: Vec<ReplayVehicle>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
/// One lane as the page draws it.
pub struct Lane {
    /// NGSIM Lane_ID (1 = leftmost).
    pub id: u8,
    /// Lateral extent and median position, metres.
    pub left: f32,
    /// Median lateral position, metres.
    pub center: f32,
    /// Right edge, metres.
    pub right: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
/// One contiguous track of a replay.
pub struct ReplayVehicle {
    /// NGSIM Vehicle_ID.
    pub id: u32,
    /// Metres; 0 where unknown.
    pub length: f32,
    /// Metres; 0 where unknown.
    pub width: f32,
    /// Replay frame index of the first point.
    pub start: u32,
    /// Lateral and longitudinal position (metres) and lane, one per frame from `start`.
    pub x: Vec<f32>,
    /// Longitudinal position per frame, metres.
    pub y: Vec<f32>,
    /// NGSIM Lane_ID per frame.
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
        let spans: Vec<(i64, i64)> = recording.tracks.iter().map(|t| (i64::from(t.first_frame - lo), i64::from(t.last_frame() - lo))).collect();
        let best_start = busiest_window(&spans, i64::from(total), i64::from(len)) as u32;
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

/// The start of the window of `len` frames (within `0..total`) holding the most vehicle-frames,
/// the earliest of equals, for tracks covering the frames `spans` (inclusive). Computed from
/// the tracks' ends alone: a frame-by-frame count would cost time and memory with the span
/// of frames, and a small file of far-apart Frame_IDs spans ten million.
fn busiest_window(spans: &[(i64, i64)], total: i64, len: i64) -> i64 {
    let last_start = total - len;
    // W(s), the vehicle-frames of the window at s; W(s + 1) - W(s) gains a frame s + len
    // and loses frame s: +1 for s in [a - len, b - len], -1 for s in [a, b] per track.
    let mut w: i64 = spans.iter().map(|&(a, b)| (b.min(len - 1) - a.max(0) + 1).max(0)).sum();
    let mut steps: Vec<(i64, i64)> = spans.iter().flat_map(|&(a, b)| [(a - len, 1), (b - len + 1, -1), (a, -1), (b + 1, 1)]).collect();
    steps.sort_unstable();
    let (mut slope, mut at) = (0i64, 0i64);
    let (mut best, mut best_at) = (w, 0i64);
    for (s, change) in steps {
        // W is linear between steps: its largest value is at one of them (or the last start).
        let s = s.clamp(0, last_start);
        w += slope * (s - at);
        at = s;
        if w > best {
            (best, best_at) = (w, at);
        }
        slope += change;
    }
    w += slope * (last_start - at);
    if w > best {
        best_at = last_start;
    }
    best_at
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

#[cfg(test)]
mod tests {
    use super::busiest_window;
    use crate::rng::Rng;

    /// The frame-by-frame count `busiest_window` replaces.
    fn by_frames(spans: &[(i64, i64)], total: i64, len: i64) -> i64 {
        let per_frame: Vec<i64> = (0..total).map(|f| spans.iter().filter(|&&(a, b)| a <= f && f <= b).count() as i64).collect();
        let window = |s: i64| per_frame[s as usize..(s + len) as usize].iter().sum::<i64>();
        (0..=total - len).fold(0, |best, s| if window(s) > window(best) { s } else { best })
    }

    #[test]
    fn the_busiest_window_is_the_one_a_frame_count_finds() {
        let mut rng = Rng::new(3);
        for _ in 0..2000 {
            let total = 1 + rng.below(60) as i64;
            let spans: Vec<(i64, i64)> = (0..1 + rng.below(6))
                .map(|_| {
                    let a = rng.below(total as usize) as i64;
                    (a, a + rng.below((total - a) as usize) as i64)
                })
                .collect();
            let len = 1 + rng.below(total as usize) as i64;
            assert_eq!(busiest_window(&spans, total, len), by_frames(&spans, total, len), "{spans:?} total {total} len {len}");
        }
    }
}
