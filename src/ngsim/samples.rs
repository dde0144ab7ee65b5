//! Samples as the reference CS-LSTM prepares them (preprocess_data.m / utils.py):
//! 16-point 5 Hz history, up to 25 future points, the 13 x 3 neighbour grid, maneuver labels
//! and the train / validation / test split.

use serde::{Deserialize, Serialize};

use super::tracks::{Recording, Track};

// The sample's shape lives in `crate::units`; re-exported where samples are built.
pub use crate::units::{CELL_FT, FUT_LEN, GRID_CELLS, GRID_LANES, GRID_REACH_FT, GRID_ROWS, HIST_FRAMES, HIST_LEN, STEP};

/// Marks an empty grid cell.
pub const EMPTY: u16 = u16::MAX;

/// A neighbour grid: per cell (lane-major, [`GRID_CELLS`] of them), a neighbour's index in its scene or [`EMPTY`].
pub type Grid = [u16; GRID_CELLS];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
/// The paper's split of the vehicles ([`split_of`]).
pub enum Split {
    /// Training: ids up to 0.65 of the recording's largest.
    Train,
    /// Validation: ids above 0.65 and up to 0.75 of the largest.
    Val,
    /// Test: ids above 0.75 of the largest.
    Test,
}

impl Split {
    /// The three splits, training first.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];
    /// "train", "val" or "test".
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

/// The paper's split, per recording period by Vehicle_ID: the top quarter of the id range
/// (id > 0.75 max) is test, the 10 % below it (0.65 max < id <= 0.75 max) validation, the
/// rest training. Depends on nothing but the id and the period's largest id.
pub fn split_of(vehicle_id: u32, max_vehicle_id: u32) -> Split {
    let f = vehicle_id as f64 / max_vehicle_id.max(1) as f64;
    if f > 0.75 {
        Split::Test
    } else if f > 0.65 {
        Split::Val
    } else {
        Split::Train
    }
}

/// Lateral maneuver: 0 keep lane, 1 left change, 2 right change (reference 1, 2, 3).
/// Longitudinal: 0 normal, 1 braking (reference 1, 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Maneuver {
    /// Lateral: 0 keep lane, 1 left, 2 right.
    pub lat: u8,
    /// Longitudinal: 0 normal, 1 braking.
    pub lon: u8,
}

/// Maneuver labels of `track` at `row`, exactly as preprocess_data.m, windows clipped to
/// the track segment: lateral over +-40 frames, longitudinal vFut/vHist < 0.8 over 50
/// frames ahead and 30 behind.
pub fn maneuver(track: &Track, row: usize) -> Maneuver {
    let last = track.len() - 1;
    let lane = &track.lane;
    let (ub, lb) = ((row + 40).min(last), row.saturating_sub(40));
    let lat = if lane[ub] > lane[row] || lane[row] > lane[lb] {
        2
    } else if lane[ub] < lane[row] || lane[row] < lane[lb] {
        1
    } else {
        0
    };
    let (ub, lb) = ((row + 50).min(last), row.saturating_sub(30));
    let lon = if ub == row || lb == row {
        0
    } else {
        let v_hist = (track.y[row] - track.y[lb]) / (row - lb) as f32;
        let v_fut = (track.y[ub] - track.y[row]) / (ub - row) as f32;
        u8::from(v_fut / v_hist < 0.8)
    };
    Maneuver { lat, lon }
}

/// The neighbour grid of every agent, given (vehicle id, lane, longitudinal position).
///
/// As the reference: a neighbour is in lane-1, lane or lane+1 with |dy| < 90 ft (own lane:
/// dy != 0); cell = round((dy + 90) / 15); index = lane offset * 13 + cell. Where two
/// vehicles fall in one cell the one with the larger id wins (the reference: the later
/// row of the frame, rows sorted by id). Values are indices into `agents`.
pub fn neighbour_grid(agents: &[(u32, u8, f32)]) -> Vec<Grid> {
    let mut order: Vec<usize> = (0..agents.len()).collect();
    order.sort_unstable_by(|&a, &b| {
        let (a, b) = (&agents[a], &agents[b]);
        (a.1, a.2).partial_cmp(&(b.1, b.2)).unwrap_or(std::cmp::Ordering::Equal)
    });
    let lane_at = |k: usize| agents[order[k]].1;
    let mut grids = vec![[EMPTY; GRID_CELLS]; agents.len()];
    for (i, &(_, lane, y)) in agents.iter().enumerate() {
        for off in 0..GRID_LANES {
            let l = lane as i32 + off as i32 - 1;
            if !(1..=255).contains(&l) {
                continue;
            }
            let l = l as u8;
            // Range of `order` in lane l with y - 90 < y_j < y + 90.
            let lo = order.partition_point(|&j| (agents[j].1, agents[j].2) <= (l, y - GRID_REACH_FT));
            let mut k = lo;
            while k < order.len() && lane_at(k) == l && agents[order[k]].2 < y + GRID_REACH_FT {
                let j = order[k];
                k += 1;
                let dy = agents[j].2 - y;
                if off == 1 && dy == 0.0 {
                    continue; // the target itself (and anything exactly beside it)
                }
                let cell = off * GRID_ROWS + ((dy + GRID_REACH_FT) / CELL_FT).round() as usize;
                let slot = &mut grids[i][cell];
                if *slot == EMPTY || agents[*slot as usize].0 < agents[j].0 {
                    *slot = j as u16;
                }
            }
        }
    }
    grids
}

/// One sample: a track row with a full 3 s history. Futures shorter than 5 s are masked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Index of its track in the recording's `tracks`.
    pub track: u32,
    /// Row (frame index) within the track.
    pub row: u32,
    /// Its maneuver labels.
    pub maneuver: Maneuver,
    /// Number of 5 Hz future points the track has (0..=25).
    pub fut_len: u8,
    /// The split of its vehicle.
    pub split: Split,
}

/// The agents of one frame: `samples[start..start + len]`, in Vehicle_ID order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneRef {
    /// NGSIM Frame_ID of the scene.
    pub frame: u32,
    /// Index of its first sample in `Prepared::samples`.
    pub start: u32,
    /// Number of its samples.
    pub len: u32,
}

/// A recording with its samples grouped into scenes and each sample's neighbours.
#[derive(Debug, Clone, Default)]
pub struct Prepared {
    /// The recording the samples come from.
    pub recording: Recording,
    /// Every sample, grouped by frame (scene) and in Vehicle_ID order within one.
    pub samples: Vec<Sample>,
    /// The scenes, in frame order.
    pub scenes: Vec<SceneRef>,
    /// Neighbours of sample s: `nbrs[nbr_offsets[s]..nbr_offsets[s + 1]]`, as (grid cell,
    /// index of the neighbour within its scene).
    pub nbr_offsets: Vec<u32>,
    /// The neighbours of every sample, concatenated (see `nbr_offsets`).
    pub nbrs: Vec<(u8, u16)>,
}

/// Every sample of a recording, grouped by frame.
pub fn prepare(recording: Recording) -> Prepared {
    let (lo, hi) = match recording.frame_range() {
        Some(r) => r,
        None => return Prepared { recording, nbr_offsets: vec![0], ..Default::default() },
    };
    // Counting sort of (track, row) by frame; tracks are in id order, so each frame is too.
    let n_frames = (hi - lo + 1) as usize;
    let mut counts = vec![0u32; n_frames + 1];
    for t in &recording.tracks {
        if t.len() > HIST_FRAMES {
            for f in t.first_frame + HIST_FRAMES as u32..=t.last_frame() {
                counts[(f - lo) as usize + 1] += 1;
            }
        }
    }
    for i in 1..counts.len() {
        counts[i] += counts[i - 1];
    }
    let total = counts[n_frames] as usize;
    let mut samples = vec![Sample { track: 0, row: 0, maneuver: Maneuver::default(), fut_len: 0, split: Split::Train }; total];
    let mut fill = counts.clone();
    let max_id = recording.max_vehicle_id;
    for (ti, t) in recording.tracks.iter().enumerate() {
        if t.len() <= HIST_FRAMES {
            continue;
        }
        let split = split_of(t.vehicle_id, max_id);
        for row in HIST_FRAMES..t.len() {
            let f = (t.first_frame as usize + row) - lo as usize;
            let s = &mut samples[fill[f] as usize];
            fill[f] += 1;
            *s = Sample { track: ti as u32, row: row as u32, maneuver: maneuver(t, row), fut_len: ((t.len() - 1 - row) / STEP).min(FUT_LEN) as u8, split };
        }
    }
    let mut scenes = Vec::new();
    let mut nbr_offsets = Vec::with_capacity(total + 1);
    let mut nbrs = Vec::new();
    nbr_offsets.push(0);
    let mut agents = Vec::new();
    for f in 0..n_frames {
        let (start, end) = (counts[f] as usize, counts[f + 1] as usize);
        if start == end {
            continue;
        }
        scenes.push(SceneRef { frame: lo + f as u32, start: start as u32, len: (end - start) as u32 });
        agents.clear();
        agents.extend(samples[start..end].iter().map(|s| {
            let t = &recording.tracks[s.track as usize];
            (t.vehicle_id, t.lane[s.row as usize], t.y[s.row as usize])
        }));
        for grid in neighbour_grid(&agents) {
            nbrs.extend(grid.iter().enumerate().filter(|(_, &a)| a != EMPTY).map(|(c, &a)| (c as u8, a)));
            nbr_offsets.push(nbrs.len() as u32);
        }
    }
    Prepared { recording, samples, scenes, nbr_offsets, nbrs }
}

impl Prepared {
    /// The neighbours of sample `sample`: (grid cell, index within its scene).
    pub fn neighbours(&self, sample: usize) -> &[(u8, u16)] {
        &self.nbrs[self.nbr_offsets[sample] as usize..self.nbr_offsets[sample + 1] as usize]
    }
    /// The track a sample belongs to.
    pub fn track_of(&self, s: &Sample) -> &Track {
        &self.recording.tracks[s.track as usize]
    }
}
