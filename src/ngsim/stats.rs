//! Counts of a prepared file, as `mfrbp stats` prints them.

use serde::Serialize;

use super::samples::{Prepared, Split, FUT_LEN};

#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Stats {
    pub rows: u64,
    pub duplicate_rows: u64,
    pub vehicles: usize,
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
}

impl Stats {
    pub fn of(p: &Prepared) -> Stats {
        let r = &p.recording;
        let mut s = Stats {
            rows: r.rows,
            duplicate_rows: r.duplicate_rows,
            vehicles: r.vehicles,
            frames: r.frame_count(),
            tracks: r.tracks.len(),
            lane_changes: r.tracks.iter().map(|t| t.lane.windows(2).filter(|w| w[0] != w[1]).count()).sum(),
            ..Default::default()
        };
        for (i, sample) in p.samples.iter().enumerate().filter(|(_, s)| s.fut_len > 0) {
            let k = Split::ALL.iter().position(|&x| x == sample.split).unwrap_or(0);
            s.samples[k] += 1;
            s.full_future[k] += usize::from(sample.fut_len as usize == FUT_LEN);
            s.neighbours += p.neighbours(i).len() as u64;
        }
        s
    }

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
    }

    pub fn total_samples(&self) -> usize {
        self.samples.iter().sum()
    }

    pub fn mean_neighbours(&self) -> f64 {
        self.neighbours as f64 / self.total_samples().max(1) as f64
    }
}
