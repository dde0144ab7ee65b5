//! Counts of a prepared file, as `mfrbp stats` prints them.

use serde::Serialize;

use super::samples::{Prepared, Split, FUT_LEN};
use crate::units::{FRAME_S, M_PER_FT};

#[derive(Debug, Clone, Default, Serialize, PartialEq)]
/// Per recording (or summed over recordings): what `mfrbp stats` prints.
pub struct Stats {
    /// Rows read.
    pub rows: u64,
    /// Repeated (vehicle, frame) rows dropped.
    pub duplicate_rows: u64,
    /// Distinct vehicles.
    pub vehicles: usize,
    /// Distinct frames with at least one track.
    pub frames: usize,
    /// Track segments after cutting at frame gaps.
    pub tracks: usize,
    /// Samples (a full 3 s history and at least one future point) per split: train, val, test.
    pub samples: [usize; 3],
    /// Of those, samples with the full 5 s future.
    pub full_future: [usize; 3],
    /// Lane changes (a change of Lane_ID between consecutive frames of a track).
    pub lane_changes: usize,
    /// Sum of neighbours over samples (see `mean_neighbours`).
    pub neighbours: u64,
    /// How hard the recorded vehicles brake: per 0.1 m/s^2 bin from 0, the 1 s windows (every
    /// frame of every track) whose deceleration averaged over the window falls in it; the last
    /// bin holds everything above. See [`Stats::decel_quantile_mps2`].
    pub decel_1s: Vec<u64>,
}

/// Bins of [`Stats::decel_1s`]: 0.1 m/s^2 wide, up to 15 m/s^2.
const DECEL_BINS: usize = 150;
const DECEL_BIN_MPS2: f64 = 0.1;

/// The decelerations (m/s^2, positive when braking) averaged over 1 s of a path of positions
/// along the road (feet) sampled `per_s` times a second: the mean speed of one second against
/// the next, at every sample. Stats measure the data with it, plan notes a plan.
pub fn decelerations_1s(y_ft: &[f32], per_s: usize) -> impl Iterator<Item = f64> + '_ {
    (0..y_ft.len().saturating_sub(2 * per_s)).map(move |i| {
        let (a, b, c) = (f64::from(y_ft[i]), f64::from(y_ft[i + per_s]), f64::from(y_ft[i + 2 * per_s]));
        ((b - a) - (c - b)) * f64::from(M_PER_FT)
    })
}

impl Stats {
    /// The statistics of a prepared recording.
    pub fn of(p: &Prepared) -> Stats {
        let r = &p.recording;
        let mut s = Stats {
            rows: r.rows,
            duplicate_rows: r.duplicate_rows,
            vehicles: r.vehicles,
            frames: r.frame_count(),
            tracks: r.tracks.len(),
            lane_changes: r.tracks.iter().map(|t| t.lane.windows(2).filter(|w| w[0] != w[1]).count()).sum(),
            decel_1s: vec![0; DECEL_BINS + 1],
            ..Default::default()
        };
        for d in r.tracks.iter().flat_map(|t| decelerations_1s(&t.y, (1.0 / FRAME_S).round() as usize)) {
            s.decel_1s[((d.max(0.0) / DECEL_BIN_MPS2) as usize).min(DECEL_BINS)] += 1;
        }
        for (i, sample) in p.samples.iter().enumerate().filter(|(_, s)| s.fut_len > 0) {
            let k = Split::ALL.iter().position(|&x| x == sample.split).unwrap_or(0);
            s.samples[k] += 1;
            s.full_future[k] += usize::from(sample.fut_len as usize == FUT_LEN);
            s.neighbours += p.neighbours(i).len() as u64;
        }
        s
    }

    /// Adds another recording's counts to these.
    pub fn add(&mut self, o: &Stats) {
        self.rows += o.rows;
        self.duplicate_rows += o.duplicate_rows;
        self.vehicles += o.vehicles;
        self.frames += o.frames;
        self.tracks += o.tracks;
        for k in 0..3 {
            self.samples[k] += o.samples[k];
            self.full_future[k] += o.full_future[k];
        }
        self.lane_changes += o.lane_changes;
        self.neighbours += o.neighbours;
        self.decel_1s.resize(self.decel_1s.len().max(o.decel_1s.len()), 0);
        self.decel_1s.iter_mut().zip(&o.decel_1s).for_each(|(a, b)| *a += b);
    }

    /// The q-quantile (0..1) of the 1 s decelerations (m/s^2, the upper edge of its bin; braking
    /// only, so below the share of braking windows it is 0). None without windows.
    pub fn decel_quantile_mps2(&self, q: f64) -> Option<f64> {
        let total: u64 = self.decel_1s.iter().sum();
        let want = (q * total as f64).ceil() as u64;
        let mut seen = 0;
        self.decel_1s
            .iter()
            .position(|&c| {
                seen += c;
                seen >= want.max(1)
            })
            .filter(|_| total > 0)
            .map(|k| (k + 1) as f64 * DECEL_BIN_MPS2)
    }

    /// How many 1 s windows there are.
    pub fn decel_windows(&self) -> u64 {
        self.decel_1s.iter().sum()
    }

    /// Samples over all splits.
    pub fn total_samples(&self) -> usize {
        self.samples.iter().sum()
    }

    /// Mean number of neighbours per sample.
    pub fn mean_neighbours(&self) -> f64 {
        self.neighbours as f64 / self.total_samples().max(1) as f64
    }
}
