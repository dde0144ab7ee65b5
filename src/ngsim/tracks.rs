//! Rows -> recordings of tracks.
//!
//! Rules (documented in the README, tested in tests/tracks.rs):
//! - A recording is one (file, location, recording period). The period is found from
//!   `Global_Time - 100 ms * Frame_ID` (the epoch of frame 0), so an export that mixes the
//!   three 15-minute periods of a location in one file splits into three recordings; files
//!   without Global_Time are one period.
//! - Rows are grouped per (recording, Vehicle_ID) in any order and sorted by frame.
//! - Duplicate (vehicle, frame) rows: the first is kept, the rest are dropped and counted
//!   (`duplicate_rows`; `conflicting_duplicates` counts those whose position differs).
//! - A track is cut at every frame gap; nothing is interpolated. Rows skipped as malformed
//!   in lenient mode therefore also cut their track.
//! - US-101: every Lane_ID >= 6 becomes 6 (auxiliary lane and ramps merged, as the reference).

use std::collections::HashMap;

use super::reader::Row;

/// A contiguous 10 Hz track segment of one vehicle (no frame gaps).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// NGSIM Vehicle_ID.
    pub vehicle_id: u32,
    /// NGSIM Frame_ID of the first point (10 Hz).
    pub first_frame: u32,
    /// Lateral (ft), longitudinal (ft) and lane per frame.
    pub x: Vec<f32>,
    /// Longitudinal position per frame, feet.
    pub y: Vec<f32>,
    /// NGSIM Lane_ID per frame (1 = leftmost).
    pub lane: Vec<u8>,
    /// From the vehicle's first row; 0 where unknown.
    pub length: f32,
    /// Feet; 0 where unknown.
    pub width: f32,
    /// NGSIM v_Class (1 motorcycle, 2 car, 3 truck).
    pub class: u8,
}

impl Track {
    /// Frames in the track.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether the track has no frames.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// NGSIM Frame_ID of the last point.
    pub fn last_frame(&self) -> u32 {
        self.first_frame + self.len() as u32 - 1
    }
    /// Row index of `frame`, if the track covers it.
    pub fn row_of(&self, frame: u32) -> Option<usize> {
        (frame >= self.first_frame && frame <= self.last_frame()).then(|| (frame - self.first_frame) as usize)
    }
}

#[derive(Debug, Clone, Default)]
/// One (file, location, period) of NGSIM data: its tracks and what reading it counted.
pub struct Recording {
    /// Human-readable: the file name, plus location and period when the file holds several.
    pub name: String,
    /// The file it was read from.
    pub file: String,
    /// NGSIM location ("us-101", "i-80", ...).
    pub location: String,
    /// Epoch ms of frame 0 (0 when the file has no Global_Time).
    pub start_ms: i64,
    /// Sorted by (vehicle_id, first_frame).
    pub tracks: Vec<Track>,
    /// Distinct vehicles.
    pub vehicles: usize,
    /// The largest Vehicle_ID (the split's reference, [`super::samples::split_of`]).
    pub max_vehicle_id: u32,
    /// Rows read.
    pub rows: u64,
    /// Rows dropped as a repeat of a (vehicle, frame) already read (the first is kept).
    pub duplicate_rows: u64,
    /// Of those, the ones whose position differs from the kept row's.
    pub conflicting_duplicates: u64,
}

impl Recording {
    /// Whether it is US-101 (whose lanes >= 6 are merged into lane 6).
    pub fn is_us101(&self) -> bool {
        self.location == "us-101"
    }
    /// Distinct frames covered by at least one track.
    pub fn frame_count(&self) -> usize {
        let (lo, hi) = match self.frame_range() {
            Some(r) => r,
            None => return 0,
        };
        let mut seen = vec![false; (hi - lo + 1) as usize];
        for t in &self.tracks {
            seen[(t.first_frame - lo) as usize..=(t.last_frame() - lo) as usize].fill(true);
        }
        seen.iter().filter(|&&s| s).count()
    }
    /// The first and last frame of any track; None without tracks.
    pub fn frame_range(&self) -> Option<(u32, u32)> {
        let lo = self.tracks.iter().map(|t| t.first_frame).min()?;
        let hi = self.tracks.iter().map(|t| t.last_frame()).max()?;
        Some((lo, hi))
    }
}

/// Frame 0's epoch, in minutes; recordings are told apart by it.
fn period_minute(row: &Row) -> i64 {
    if row.global_time_ms == 0 {
        return 0;
    }
    (row.global_time_ms.saturating_sub(100 * row.frame as i64) as f64 / 60_000.0).round() as i64
}

#[derive(Clone, Copy)]
struct Point {
    frame: u32,
    x: f32,
    y: f32,
    lane: u8,
}

struct Group {
    location: u32,
    period: i64,
    vehicle_id: u32,
    length: f32,
    width: f32,
    class: u8,
    start_ms: i64,
    points: Vec<Point>,
}

/// Collects the rows of one file; [`RecordingBuilder::finish`] makes its recordings.
pub struct RecordingBuilder {
    file: String,
    locations: Vec<String>,
    /// Index of each location in `locations`: a file may name as many as it has rows.
    location_index: HashMap<String, u32>,
    index: HashMap<(u32, i64, u32), usize>,
    groups: Vec<Group>,
    last: Option<((u32, i64, u32), usize)>,
}

impl RecordingBuilder {
    /// A builder for the rows of the file named `file`.
    pub fn new(file: impl Into<String>) -> Self {
        RecordingBuilder { file: file.into(), locations: Vec::new(), location_index: HashMap::new(), index: HashMap::new(), groups: Vec::new(), last: None }
    }

    /// Adds one row of location `location`, in any order.
    pub fn push(&mut self, location: &str, row: Row) {
        let loc = match self.location_index.get(location) {
            Some(&i) => i,
            None => {
                let i = self.locations.len() as u32;
                self.locations.push(location.to_string());
                self.location_index.insert(location.to_string(), i);
                i
            }
        };
        let key = (loc, period_minute(&row), row.vehicle_id);
        // Rows of one vehicle usually come together: skip the hash lookup then.
        let g = match self.last {
            Some((k, g)) if k == key => g,
            _ => {
                let next = self.groups.len();
                let g = *self.index.entry(key).or_insert(next);
                if g == next {
                    self.groups.push(Group {
                        location: loc,
                        period: key.1,
                        vehicle_id: row.vehicle_id,
                        length: row.length,
                        width: row.width,
                        class: row.class,
                        start_ms: row.global_time_ms.saturating_sub(100 * row.frame as i64),
                        points: Vec::new(),
                    });
                }
                self.last = Some((key, g));
                g
            }
        };
        self.groups[g].points.push(Point { frame: row.frame, x: row.x, y: row.y, lane: row.lane });
    }

    /// The recordings, tracks sorted and cut at frame gaps, duplicates dropped and counted.
    pub fn finish(self) -> Vec<Recording> {
        let RecordingBuilder { file, locations, mut groups, .. } = self;
        // Periods of one location closer than 3 minutes are the same recording (Global_Time jitter).
        let mut periods: Vec<(u32, i64)> = groups.iter().map(|g| (g.location, g.period)).collect();
        periods.sort_unstable();
        periods.dedup();
        let mut cluster_of: HashMap<(u32, i64), usize> = HashMap::new();
        let mut clusters: Vec<(u32, i64)> = Vec::new();
        for &(loc, p) in &periods {
            match clusters.last() {
                Some(&(l, q)) if l == loc && p - q <= 3 => {}
                _ => clusters.push((loc, p)),
            }
            cluster_of.insert((loc, p), clusters.len() - 1);
        }
        let several = clusters.len() > 1;
        let mut recordings: Vec<Recording> = clusters
            .iter()
            .map(|&(loc, minute)| {
                let location = locations[loc as usize].clone();
                let name = if several { format!("{file} [{location} {}]", period_label(minute, &location)) } else { file.clone() };
                Recording { name, file: file.clone(), location, ..Default::default() }
            })
            .collect();
        // One vehicle's rows may fall in two periods of one recording (jitter across a minute
        // boundary): merge its groups, so that it is one vehicle with uncut tracks.
        let cluster = |g: &Group| cluster_of[&(g.location, g.period)];
        groups.sort_by_key(|g| (g.vehicle_id, cluster(g))); // stable: first-seen group first
        let mut merged: Vec<Group> = Vec::with_capacity(groups.len());
        for g in groups {
            match merged.last_mut() {
                Some(m) if m.vehicle_id == g.vehicle_id && cluster(m) == cluster(&g) => m.points.extend(g.points),
                _ => merged.push(g),
            }
        }
        for g in merged.iter_mut() {
            let rec = &mut recordings[cluster(g)];
            let us101 = rec.is_us101();
            rec.rows += g.points.len() as u64;
            if rec.start_ms == 0 {
                rec.start_ms = g.start_ms;
            }
            if !g.points.is_sorted_by_key(|p| p.frame) {
                g.points.sort_by_key(|p| p.frame); // stable: the first of duplicates stays first
            }
            rec.vehicles += 1;
            rec.max_vehicle_id = rec.max_vehicle_id.max(g.vehicle_id);
            let mut current: Option<Track> = None;
            let mut last_frame = None::<u32>;
            let mut last_xy = (0.0f32, 0.0f32);
            for p in &g.points {
                if last_frame == Some(p.frame) {
                    rec.duplicate_rows += 1;
                    if (p.x - last_xy.0).abs() > 1e-3 || (p.y - last_xy.1).abs() > 1e-3 {
                        rec.conflicting_duplicates += 1;
                    }
                    continue;
                }
                let contiguous = last_frame.is_some_and(|f| p.frame == f + 1);
                if !contiguous {
                    if let Some(t) = current.take() {
                        rec.tracks.push(t);
                    }
                    current = Some(Track {
                        vehicle_id: g.vehicle_id,
                        first_frame: p.frame,
                        x: Vec::new(),
                        y: Vec::new(),
                        lane: Vec::new(),
                        length: g.length,
                        width: g.width,
                        class: g.class,
                    });
                }
                let t = current.as_mut().expect("a track is open");
                t.x.push(p.x);
                t.y.push(p.y);
                t.lane.push(if us101 { p.lane.min(6) } else { p.lane });
                last_frame = Some(p.frame);
                last_xy = (p.x, p.y);
            }
            if let Some(t) = current.take() {
                rec.tracks.push(t);
            }
            g.points = Vec::new(); // free as we go
        }
        recordings
    }
}

/// "07:50" for a period starting at that local time (NGSIM's sites are on Pacific daylight time).
fn period_label(minute: i64, location: &str) -> String {
    if minute == 0 {
        return "no time".into();
    }
    let offset = if location == "us-101" || location == "i-80" { -7 * 60 } else { 0 };
    let m = (minute + offset).rem_euclid(24 * 60);
    let zone = if offset == 0 { " UTC" } else { "" };
    format!("{:02}:{:02}{zone}", m / 60, m % 60)
}
