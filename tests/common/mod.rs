//! What the tests share: scenes made in code, and NGSIM files written from hand-made rows
//! (the fixtures of reader.rs, reader_errors.rs, tracks.rs, samples.rs, scenes.rs, stats.rs).
#![allow(dead_code)]

use std::io::Write;

use mfrbp::ngsim::{prepare, read_recordings, read_rows, Agent, Prepared, ReadOptions, ReadReport, Recording, Row, Scene};
use mfrbp::synth::{csv_bytes, SynthConfig};
use mfrbp::units::CSV_HEADER;
use mfrbp::units::HIST_LEN;

/// An agent driving at a constant velocity (feet per 5 Hz step), at `pos` now.
pub fn cv_agent(id: u32, lane: u8, pos: [f32; 2], v: [f32; 2]) -> Agent {
    let back = |k: usize| (HIST_LEN - 1 - k) as f32;
    Agent {
        id,
        lane,
        length: 15.0,
        width: 6.0,
        hist: std::array::from_fn(|k| [pos[0] - v[0] * back(k), pos[1] - v[1] * back(k)]),
        fut: Vec::new(),
        maneuver: None,
        split: None,
    }
}

/// A small deterministic pseudo-random number in [0, 1).
pub fn noise(seed: u32) -> f32 {
    let x = seed.wrapping_mul(2_654_435_761).rotate_left(13) ^ 0x9e37_79b9;
    (x % 10_000) as f32 / 10_000.0
}

/// `n` agents on 5 lanes, spaced so that most have several neighbours, with a little
/// curvature in their histories so that the encoders see more than straight lines.
pub fn traffic(n: usize) -> Scene {
    let agents = (0..n)
        .map(|i| {
            let lane = (i % 5) as u8 + 1;
            let y = 40.0 * (i / 5) as f32 + 13.0 * noise(i as u32);
            let x = 12.0 * lane as f32 - 6.0 + 2.0 * noise(i as u32 + 99);
            let mut a = cv_agent(100 + i as u32, lane, [x, y], [0.3 * (noise(i as u32 + 7) - 0.5), 8.0 + 4.0 * noise(i as u32 + 3)]);
            for (k, p) in a.hist.iter_mut().enumerate() {
                p[0] += 0.02 * (k as f32 - 15.0).powi(2) * (noise(i as u32 + 11) - 0.5);
            }
            a
        })
        .collect();
    Scene::new(0, agents).expect("a valid scene")
}

// ---------------------------------------------------------------------------------------
// NGSIM files from hand-made rows
// ---------------------------------------------------------------------------------------

/// Epoch ms of frame 0 of a period starting 07:50:00 PDT (14:50 UTC) on 2005-06-15:
/// 18_647_450 min * 60_000 = 1_118_847_000_000, and (18_647_450 - 7 * 60) mod 1440 = 470 = 07:50.
pub const T0: i64 = 1_118_847_000_000;

/// One NGSIM row to be written as a CSV-export or .txt line.
#[derive(Debug, Clone)]
pub struct Line {
    id: u32,
    frame: u32,
    /// Epoch ms of frame 0 (Global_Time = epoch + 100 ms * frame).
    epoch: i64,
    x: f32,
    y: f32,
    lane: u8,
    location: &'static str,
}

impl Line {
    pub fn new(id: u32, frame: u32, x: f32, y: f32, lane: u8) -> Line {
        Line { id, frame, epoch: T0, x, y, lane, location: "us-101" }
    }
    pub fn at(self, location: &'static str) -> Line {
        Line { location, ..self }
    }
    pub fn epoch(self, epoch: i64) -> Line {
        Line { epoch, ..self }
    }
    pub fn global_time(&self) -> i64 {
        self.epoch + 100 * self.frame as i64
    }
    /// The 25 columns of the CSV export (length 15.5, width 6.25, class 2, speed 30.5).
    pub fn csv(&self) -> String {
        format!(
            "{},{},10,{},{},{},0,0,15.5,6.25,2,30.5,0.00,{},,,,,,,0,0,0.00,0.00,{}",
            self.id,
            self.frame,
            self.global_time(),
            self.x,
            self.y,
            self.lane,
            self.location
        )
    }
    /// The 18 whitespace-separated columns of the .txt files (runs of spaces, as theirs).
    pub fn txt(&self) -> String {
        format!(
            "{:>5} {:>6}   10 {}  {} {}  0 0  15.5 6.25 2  30.5 0.00  {}  0 0 0.00 0.00",
            self.id,
            self.frame,
            self.global_time(),
            self.x,
            self.y,
            self.lane
        )
    }
}

/// A CSV export: the header and the given lines.
pub fn csv_file<S: AsRef<str>>(lines: &[S]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for l in lines {
        s.push_str(l.as_ref());
        s.push('\n');
    }
    s
}

pub fn csv_of(lines: &[Line]) -> String {
    csv_file(&lines.iter().map(Line::csv).collect::<Vec<_>>())
}

pub fn txt_of(lines: &[Line]) -> String {
    lines.iter().map(|l| l.txt() + "\n").collect()
}

/// A CSV line with field `col` (0-based) replaced by `value`.
pub fn with_field(line: &str, col: usize, value: &str) -> String {
    let mut f: Vec<&str> = line.split(',').collect();
    f[col] = value;
    f.join(",")
}

pub fn strict() -> ReadOptions {
    ReadOptions::default()
}

/// Every (location, row) that `read_rows` hands out.
pub fn rows_of(bytes: &[u8], name: &str, opts: &ReadOptions) -> mfrbp::Result<(Vec<(String, Row)>, ReadReport)> {
    let mut out = Vec::new();
    let report = read_rows(bytes, name, opts, |l, r| out.push((l.to_string(), r)))?;
    Ok((out, report))
}

/// The error message of reading `bytes`, which must fail.
pub fn error_of(bytes: &[u8], name: &str, opts: &ReadOptions) -> String {
    match rows_of(bytes, name, opts) {
        Ok((rows, _)) => panic!("{name}: expected an error, read {} rows", rows.len()),
        Err(e) => e.to_string(),
    }
}

/// The recordings of a CSV text named `t.csv`.
pub fn recordings_of(text: &str) -> Vec<Recording> {
    read_recordings(text.as_bytes(), "t.csv", &strict()).expect("valid input").0
}

/// The one recording of a CSV text.
pub fn recording_of(text: &str) -> Recording {
    let mut recs = recordings_of(text);
    assert_eq!(recs.len(), 1, "one recording expected");
    recs.remove(0)
}

pub fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

/// A small synthetic recording: 3 lanes, a 500 ft road (about 140 frames a vehicle).
pub fn synthetic() -> Prepared {
    let cfg = SynthConfig { lanes: 3, road_ft: 500.0, rows: 20_000, location: "us-101".into(), ..Default::default() };
    let (mut recs, report) = read_recordings(&csv_bytes(&cfg)[..], "synth.csv", &strict()).unwrap();
    assert_eq!(recs.len(), 1);
    assert!(report.rows >= 20_000);
    prepare(recs.remove(0))
}
