//! Synthetic traffic in the NGSIM CSV format, made in code: input for the preparation
//! benchmark and fixtures for tests (no NGSIM rows are ever committed).
//!
//! Vehicles enter a straight multi-lane road at its start and drive to its end. Each lane
//! has a common speed that oscillates slowly (stop-and-go waves give braking labels), so
//! vehicles of one lane keep their spacing; some vehicles change lanes once, moving
//! sideways over 4 s. Not a traffic model: simple, deterministic, and fast to write.

use std::io::Write;

use crate::rng::Rng;
use crate::units::{CSV_HEADER, LANE_WIDTH_FT};

#[derive(Debug, Clone)]
/// What [`write_csv`] writes: road, traffic and size.
pub struct SynthConfig {
    /// Lanes of the road (NGSIM Lane_IDs 1..=lanes).
    pub lanes: u8,
    /// Length of the road, feet.
    pub road_ft: f32,
    /// Frames between two vehicles entering a lane.
    pub headway_frames: u32,
    /// Stop writing once this many rows are written (the last vehicle is completed).
    pub rows: u64,
    /// Share of vehicles (0 to 1) that change lanes once.
    pub lane_change_share: f32,
    /// Seed of the generator: the same seed writes the same file.
    pub seed: u64,
    /// The `Location` column's value.
    pub location: String,
    /// Epoch ms of frame 0.
    pub start_ms: i64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            lanes: 6,
            road_ft: 2000.0,
            headway_frames: 16,
            rows: 100_000,
            lane_change_share: 0.3,
            seed: 1,
            location: "synthetic".into(),
            start_ms: 1_118_846_979_000,
        }
    }
}

fn lane_speed(lane: u8, frame: u32) -> f32 {
    let base = 30.0 + 4.0 * lane as f32;
    base + 10.0 * (frame as f32 * std::f32::consts::TAU / 900.0 + lane as f32).sin()
}

/// Writes the header and rows (sorted by vehicle, then frame); returns the rows written.
pub fn write_csv(mut out: impl Write, cfg: &SynthConfig) -> std::io::Result<u64> {
    writeln!(out, "{CSV_HEADER}")?;
    let mut rng = Rng::new(cfg.seed);
    let mut rows = 0u64;
    let mut id = 0u32;
    let mut spawn = 0u32;
    let mut track: Vec<(f32, f32, u8, f32)> = Vec::new(); // x, y, lane, speed
    while rows < cfg.rows {
        for lane in 1..=cfg.lanes {
            id += 1;
            let f0 = spawn + (rng.uniform() * 4.0) as u32;
            let change_at = (rng.uniform() < cfg.lane_change_share).then(|| (rng.uniform() * 300.0) as u32 + 50);
            let to = if lane == 1 || (lane < cfg.lanes && rng.uniform() < 0.5) { lane + 1 } else { lane - 1 };
            let (length, width) = (14.0 + rng.uniform() * 4.0, 5.5 + rng.uniform());
            track.clear();
            let (mut y, mut f) = (0.0f32, f0);
            while y < cfg.road_ft {
                let k = f - f0;
                let (x_lane, cur_lane, speed_lane) = match change_at {
                    Some(c) if k >= c => {
                        let s = ((k - c) as f32 / 40.0).min(1.0); // 4 s sideways
                        let x = (lane as f32 - 0.5 + s * (to as f32 - lane as f32)) * LANE_WIDTH_FT;
                        (x, if s >= 0.5 { to } else { lane }, lane)
                    }
                    _ => ((lane as f32 - 0.5) * LANE_WIDTH_FT, lane, lane),
                };
                let v = lane_speed(speed_lane, f);
                track.push((x_lane, y, cur_lane, v));
                y += v * 0.1;
                f += 1;
            }
            let n = track.len();
            for (k, &(x, y, l, v)) in track.iter().enumerate() {
                let frame = f0 + k as u32;
                writeln!(
                    out,
                    "{id},{frame},{n},{},{x:.3},{y:.3},0,0,{length:.1},{width:.1},2,{v:.2},0.00,{l},,,,,,,0,0,0.00,0.00,{}",
                    cfg.start_ms + 100 * frame as i64,
                    cfg.location
                )?;
            }
            rows += n as u64;
        }
        spawn += cfg.headway_frames;
    }
    Ok(rows)
}

/// The synthetic recording as bytes (for tests).
pub fn csv_bytes(cfg: &SynthConfig) -> Vec<u8> {
    let mut v = Vec::new();
    write_csv(&mut v, cfg).expect("writing to memory cannot fail");
    v
}
