#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! Dataset statistics: `Stats` by hand and on a synthetic recording, and `mfrbp stats` on
//! the shared NGSIM files (when ../shared/ngsim is there), on malformed, .txt, missing and
//! empty inputs.
//!
//! Every expected value is computed by hand; the comments show the arithmetic.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{csv_file, csv_of, recording_of, strict, synthetic, txt_of, with_field, Line};
use mfrbp::ngsim::samples::{FUT_LEN, HIST_FRAMES};
use mfrbp::ngsim::{prepare, Stats};

fn crate_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `mfrbp` binary in the crate root, without `NGSIM_DIR`.
fn mfrbp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mfrbp")).args(args).current_dir(crate_root()).env_remove("NGSIM_DIR").output().expect("the mfrbp binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// (rows, vehicles) of the `stats` line of `name`, if printed.
fn stats_row(out: &str, name: &str) -> Option<(u64, usize)> {
    out.lines().find(|l| l.split_whitespace().next() == Some(name)).map(|l| {
        let f: Vec<&str> = l.split_whitespace().collect();
        (f[1].parse().unwrap(), f[2].parse().unwrap())
    })
}

// ---------------------------------------------------------------------------------------
// Stats
// ---------------------------------------------------------------------------------------

#[test]
fn stats_by_hand() {
    // Vehicle 1, frames 1..=40, lane 2 -> 3 at frame 36.
    let lines: Vec<Line> = (1..=40).map(|f| Line::new(1, f, 1.0, 3.0 * f as f32, if f < 36 { 2 } else { 3 })).collect();
    let s = Stats::of(&prepare(recording_of(&csv_of(&lines))));
    // Rows 30..=39 have a history; rows 38, 39 have no 5 Hz future point: 8 samples, none
    // with 25 points; vehicle 1 of max 1 is test.
    // At a constant speed every one of its 40 - 20 one-second windows brakes at 0.
    let mut decel_1s = vec![0; 151];
    decel_1s[0] = 20;
    assert_eq!(
        s,
        Stats {
            rows: 40,
            duplicate_rows: 0,
            vehicles: 1,
            frames: 40,
            tracks: 1,
            samples: [0, 0, 8],
            full_future: [0, 0, 0],
            lane_changes: 1,
            neighbours: 0,
            decel_1s
        }
    );
    assert_eq!(s.decel_quantile_mps2(0.99), Some(0.1));
}

#[test]
fn stats_of_the_synthetic_recording_add_up() {
    let p = synthetic();
    let s = Stats::of(&p);
    let with_future: Vec<usize> = (0..p.samples.len()).filter(|&i| p.samples[i].fut_len > 0).collect();
    assert_eq!(s.total_samples(), with_future.len());
    assert_eq!(s.neighbours, with_future.iter().map(|&i| p.neighbours(i).len() as u64).sum::<u64>());
    assert_eq!(s.full_future.iter().sum::<usize>(), p.samples.iter().filter(|s| s.fut_len as usize == FUT_LEN).count());
    let mut twice = s.clone();
    twice.add(&s);
    assert_eq!((twice.rows, twice.samples[0]), (2 * s.rows, 2 * s.samples[0]));
}

// ---------------------------------------------------------------------------------------
// `mfrbp stats`
// ---------------------------------------------------------------------------------------

/// The shared NGSIM directory, relative to the crate root, if it is there.
fn shared_ngsim() -> Option<PathBuf> {
    let rel = "../shared/ngsim";
    if crate_root().join(rel).is_dir() {
        Some(PathBuf::from(rel))
    } else {
        println!("skipped: {rel} not found");
        None
    }
}

#[test]
fn stats_on_the_shared_ngsim_files() {
    let Some(dir) = shared_ngsim() else { return };
    let out = mfrbp(&["stats"]); // the default: ../shared/ngsim
    let text = stdout(&out);
    assert!(out.status.success(), "{}\n{}", text, stderr(&out));
    assert!(text.starts_with(&format!("NGSIM data in {}\n", dir.display())), "{text}");
    // The figures of ../shared/ngsim/README.md.
    for (file, rows, vehicles) in [
        ("i80-1600-1615-pairs-sparse.csv.gz", 68_339, 142),
        ("us101-0750-0805-commonroad.csv.gz", 43_476, 316),
        ("us101-0750-0805-sparse.csv.gz", 128_861, 231),
        ("us101-0805-0820-sparse.csv.gz", 47_852, 67),
        ("us101-0820-0835-sparse.csv.gz", 10_811, 13),
    ] {
        assert_eq!(stats_row(&text, file), Some((rows, vehicles)), "{file}\n{text}");
    }
    // 68339 + 43476 + 128861 + 47852 + 10811 = 299339 rows; 142 + 316 + 231 + 67 + 13 = 769.
    assert_eq!(stats_row(&text, "all"), Some((299_339, 769)));
    // The braking figure the library's plan note quotes is this data's.
    let p99 = format!("99th percentile {:.1} m/s^2", mfrbp::policy::maneuver::DATA_DECEL_P99_MPS2);
    assert!(text.contains(&p99), "DATA_DECEL_P99_MPS2 is not what stats prints ({p99}):\n{text}");
}

#[test]
fn the_dense_file_matches_its_readme() {
    let Some(dir) = shared_ngsim() else { return };
    let path = crate_root().join(dir).join("us101-0750-0805-commonroad.csv.gz");
    let f = mfrbp::ngsim::load_file(&path, &strict(), &|_| {}).unwrap();
    assert_eq!(f.recordings.len(), 1);
    let p = &f.recordings[0];
    assert_eq!(p.recording.location, "us-101");
    assert!(p.recording.tracks.iter().all(|t| t.lane.iter().all(|&l| (1..=6).contains(&l))));
    // "With at least 3 s of history there are 26,416 sample rows; 7,227 of them have the
    // full 5 s future." The README counts as the reference does: rows with 30 frames before
    // and at least one frame after. `samples` also holds each track's last row (a scene
    // agent without a future), and `Stats` counts only rows with a 5 Hz future point.
    let with_next_frame = p.samples.iter().filter(|s| (s.row as usize) + 1 < p.track_of(s).len()).count();
    assert_eq!(with_next_frame, 26_416);
    let tracks_with_samples = p.recording.tracks.iter().filter(|t| t.len() > HIST_FRAMES).count();
    assert_eq!(p.samples.len(), 26_416 + tracks_with_samples);
    assert_eq!(Stats::of(p).full_future.iter().sum::<usize>(), 7_227);
}

/// A temporary data directory with one file, `name`, holding `text`.
fn data_dir_with(name: &str, text: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(name), text).unwrap();
    dir
}

#[test]
fn stats_stops_at_a_malformed_file_unless_lenient() {
    let good = Line::new(1, 1, 1.0, 1.0, 1).csv();
    let text = csv_file(&[good.clone(), with_field(&good, 4, "abc"), Line::new(1, 2, 1.0, 2.0, 1).csv()]);
    let dir = data_dir_with("bad.csv", &text);
    let data = dir.path().to_str().unwrap();
    let msg = "bad.csv:3: column 5 (Local_X): expected a number, found \"abc\"";

    let out = mfrbp(&["stats", "--data", data]);
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains(&format!("error: {msg}")), "{}", stderr(&out));

    let out = mfrbp(&["stats", "--data", data, "--lenient"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("skipped 1 malformed rows"), "{}", stderr(&out));
    assert!(stderr(&out).contains(msg), "{}", stderr(&out));
    assert_eq!(stats_row(&stdout(&out), "bad.csv"), Some((2, 1))); // 2 good rows, vehicle 1
}

#[test]
fn stats_reads_a_txt_file_with_a_location() {
    let lines: Vec<Line> = (1..=3).map(|f| Line::new(1, f, 1.0, f as f32, 7)).collect();
    let dir = data_dir_with("trajectories.txt", &txt_of(&lines));
    let json_path = dir.path().join("stats.json"); // not a data file: .json
    let (data, json_arg) = (dir.path().to_str().unwrap(), json_path.to_str().unwrap());
    let out = mfrbp(&["stats", "--data", data, "--location", "US-101", "--json", json_arg]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(stats_row(&stdout(&out), "trajectories.txt"), Some((3, 1)));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(json["recordings"][0]["location"], "us-101");
    assert_eq!(json["total"]["rows"], 3);
}

#[test]
fn stats_on_a_missing_or_empty_directory_fails() {
    let dir = tempfile::tempdir().unwrap();
    let out = mfrbp(&["stats", "--data", dir.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no NGSIM files (*.csv, *.txt, optionally .gz) in this directory"), "{}", stderr(&out));
    let missing = dir.path().join("nope");
    let out = mfrbp(&["stats", "--data", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("nope: no such file or directory"), "{}", stderr(&out));
}

#[test]
fn stats_takes_one_file_as_well_as_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("synthetic-us101.csv");
    std::fs::write(&file, mfrbp::synth::csv_bytes(&mfrbp::synth::SynthConfig { rows: 3000, ..Default::default() })).unwrap();
    std::fs::write(dir.path().join("other-us101.csv"), mfrbp::synth::csv_bytes(&mfrbp::synth::SynthConfig { rows: 3000, seed: 2, ..Default::default() }))
        .unwrap();
    let (one, all) = (mfrbp(&["stats", "--data", file.to_str().unwrap()]), mfrbp(&["stats", "--data", dir.path().to_str().unwrap()]));
    assert_eq!((one.status.code(), all.status.code()), (Some(0), Some(0)), "{}", stderr(&one));
    let recordings = |o: &Output| stdout(o).lines().filter(|l| l.starts_with("synthetic-") || l.starts_with("other-")).count();
    assert_eq!((recordings(&one), recordings(&all)), (1, 2), "{}\n{}", stdout(&one), stdout(&all));
    assert!(stdout(&one).contains(&format!("NGSIM data in {}", file.display())), "{}", stdout(&one));
}

/// A truncated gzip: `stats` names it once and stops; with --lenient it keeps the rows read
/// and warns; `export-scenes` skips the unreadable file (with a warning) and exports the rest.
#[test]
fn a_truncated_gzip_stops_stats_unless_lenient_and_export_skips_it() {
    let dir = tempfile::tempdir().unwrap();
    let gz = common::gzip(&mfrbp::synth::csv_bytes(&mfrbp::synth::SynthConfig { rows: 20_000, ..Default::default() }));
    std::fs::write(dir.path().join("cut-us101.csv.gz"), &gz[..gz.len() / 2]).unwrap();
    std::fs::write(dir.path().join("whole-us101.csv"), mfrbp::synth::csv_bytes(&mfrbp::synth::SynthConfig { rows: 3000, seed: 2, ..Default::default() }))
        .unwrap();
    let cut = dir.path().join("cut-us101.csv.gz");
    let out = mfrbp(&["stats", "--data", cut.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(stderr(&out).matches("incomplete deflate stream").count(), 1, "{}", stderr(&out));
    let out = mfrbp(&["stats", "--data", cut.to_str().unwrap(), "--lenient"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("warning: kept the ") && stderr(&out).contains("rows read before the break"), "{}", stderr(&out));
    let (rows, _) = stats_row(&stdout(&out), "cut-us101.csv.gz").expect("a row for the cut file");
    assert!(rows > 1000 && rows < 20_000, "{rows} rows");

    let scenes = dir.path().join("scenes");
    let out = mfrbp(&["export-scenes", "--data", dir.path().to_str().unwrap(), "--out", scenes.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("warning: skipped ") && stderr(&out).contains("cut-us101.csv.gz"), "{}", stderr(&out));
    let index: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(scenes.join("index.json")).unwrap()).unwrap();
    assert_eq!(index.as_array().map(|a| a.len()), Some(1), "{index}");
}
