#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! Rows into tracks: a frame gap cuts a track, unsorted rows are sorted, duplicates are
//! dropped and counted, US-101 lanes above 5 are merged, and each (location, 15-minute
//! period) of a file is its own recording.
//!
//! Every expected value is computed by hand; the comments show the arithmetic.

mod common;

use common::{csv_of, recording_of, recordings_of, strict, txt_of, Line, T0};
use mfrbp::ngsim::{prepare, read_recordings, Recording};

/// 15 minutes in ms.
const QUARTER_MS: i64 = 15 * 60_000;

/// (vehicle, first frame, length) of every track.
fn track_spans(rec: &Recording) -> Vec<(u32, u32, usize)> {
    rec.tracks.iter().map(|t| (t.vehicle_id, t.first_frame, t.len())).collect()
}

#[test]
fn a_frame_gap_cuts_the_track_and_nothing_is_interpolated() {
    let lines: Vec<Line> = (1..=5).chain(8..=12).map(|f| Line::new(4, f, 0.5 * f as f32, 10.0 * f as f32, 2)).collect();
    let rec = recording_of(&csv_of(&lines));
    assert_eq!(track_spans(&rec), vec![(4, 1, 5), (4, 8, 5)]);
    assert_eq!(rec.tracks[0].y, vec![10.0, 20.0, 30.0, 40.0, 50.0]);
    assert_eq!(rec.tracks[1].y, vec![80.0, 90.0, 100.0, 110.0, 120.0]);
    assert_eq!(rec.tracks[1].x, vec![4.0, 4.5, 5.0, 5.5, 6.0]);
    assert_eq!((rec.rows, rec.vehicles, rec.max_vehicle_id), (10, 1, 4));
    assert_eq!(rec.frame_count(), 10); // frames 6 and 7 are missing
    assert_eq!(rec.frame_range(), Some((1, 12)));
    assert_eq!(rec.tracks[1].row_of(10), Some(2));
    assert_eq!(rec.tracks[0].row_of(6), None);
    // Sizes and class come from the row.
    assert_eq!((rec.tracks[0].length, rec.tracks[0].width, rec.tracks[0].class), (15.5, 6.25, 2));
}

#[test]
fn unsorted_rows_are_grouped_and_sorted() {
    let row = |id, f: u32| Line::new(id, f, id as f32, f as f32 * 3.0, 1);
    let lines = vec![row(7, 3), row(2, 2), row(7, 1), row(2, 1), row(7, 2), row(2, 3)];
    let rec = recording_of(&csv_of(&lines));
    assert_eq!(track_spans(&rec), vec![(2, 1, 3), (7, 1, 3)]);
    assert_eq!(rec.tracks[1].y, vec![3.0, 6.0, 9.0]); // frames 1, 2, 3 at 3 ft a frame
    assert_eq!(rec.tracks[1].x, vec![7.0; 3]);
    assert_eq!((rec.vehicles, rec.max_vehicle_id), (2, 7));
}

#[test]
fn duplicate_rows_are_dropped_and_counted() {
    let lines = vec![
        Line::new(1, 1, 1.0, 10.0, 1),
        Line::new(1, 2, 1.0, 20.0, 1),
        Line::new(1, 2, 1.0, 20.0, 1), // same row again
        Line::new(1, 3, 1.0, 30.0, 1),
        Line::new(1, 3, 9.0, 99.0, 1), // conflicting: the first (y 30) is kept
        Line::new(1, 2, 1.0, 20.0, 1), // again, out of order
        Line::new(1, 4, 1.0, 40.0, 1),
    ];
    let rec = recording_of(&csv_of(&lines));
    assert_eq!(track_spans(&rec), vec![(1, 1, 4)]);
    assert_eq!(rec.tracks[0].y, vec![10.0, 20.0, 30.0, 40.0]);
    assert_eq!(rec.tracks[0].x, vec![1.0; 4]);
    assert_eq!((rec.rows, rec.duplicate_rows, rec.conflicting_duplicates), (7, 3, 1));
}

#[test]
fn duplicates_keep_the_first_row_in_file_order_even_unsorted() {
    // Frames 1..=60 in a scrambled order (k * 37 mod 60 visits every k once), then each
    // frame again with a conflicting position: every first copy (x 1) is kept.
    let frames: Vec<u32> = (0..60).map(|k| (k * 37 % 60) + 1).collect();
    let mut lines: Vec<Line> = frames.iter().map(|&f| Line::new(1, f, 1.0, f as f32, 1)).collect();
    lines.extend(frames.iter().rev().map(|&f| Line::new(1, f, 9.0, -(f as f32), 1)));
    let rec = recording_of(&csv_of(&lines));
    assert_eq!(track_spans(&rec), vec![(1, 1, 60)]);
    assert_eq!(rec.tracks[0].x, vec![1.0; 60]);
    assert_eq!(rec.tracks[0].y, (1..=60).map(|f| f as f32).collect::<Vec<_>>());
    assert_eq!((rec.rows, rec.duplicate_rows, rec.conflicting_duplicates), (120, 60, 60));
}

#[test]
fn us101_lanes_above_5_are_merged_into_6_but_not_elsewhere() {
    let lanes = [1u8, 5, 6, 7, 8, 9];
    let lines = |loc| -> Vec<Line> { lanes.iter().enumerate().map(|(k, &l)| Line::new(1, k as u32 + 1, 1.0, k as f32, l).at(loc)).collect() };
    assert_eq!(recording_of(&csv_of(&lines("US-101"))).tracks[0].lane, vec![1, 5, 6, 6, 6, 6]);
    assert_eq!(recording_of(&csv_of(&lines("I-80"))).tracks[0].lane, vec![1, 5, 6, 7, 8, 9]);
    // A .txt file of US-101 (location from the name) is merged too.
    let txt = txt_of(&lines("us-101"));
    let (recs, _) = read_recordings(txt.as_bytes(), "trajectories-0805am-0820am.txt", &strict()).unwrap();
    assert_eq!((recs[0].location.as_str(), recs[0].is_us101()), ("us-101", true));
    assert_eq!(recs[0].tracks[0].lane, vec![1, 5, 6, 6, 6, 6]);
}

#[test]
fn two_periods_in_one_file_are_two_recordings() {
    let period = |epoch: i64, id: u32, y: f32| -> Vec<Line> { (10..13).map(|f| Line::new(id, f, 1.0, y + f as f32, 1).epoch(epoch)).collect() };
    let mut lines = period(T0 + QUARTER_MS, 1, 500.0); // 08:05; the same id as in 07:50
    lines.extend(period(T0, 1, 0.0)); // 07:50
    lines.extend(period(T0 + 120_000, 2, 0.0)); // 07:52: Global_Time jitter < 3 min, still 07:50
    let recs = recordings_of(&csv_of(&lines));
    assert_eq!(recs.len(), 2);
    let names: Vec<&str> = recs.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["t.csv [us-101 07:50]", "t.csv [us-101 08:05]"]);
    assert_eq!(track_spans(&recs[0]), vec![(1, 10, 3), (2, 10, 3)]);
    assert_eq!(track_spans(&recs[1]), vec![(1, 10, 3)]);
    assert_eq!(recs[1].tracks[0].y, vec![510.0, 511.0, 512.0]);
    assert_eq!((recs[0].start_ms, recs[1].start_ms), (T0, T0 + QUARTER_MS));
    assert_eq!((recs[0].rows, recs[1].rows), (6, 3));
    assert!(recs.iter().all(|r| r.file == "t.csv" && r.location == "us-101"));
}

#[test]
fn global_time_jitter_across_a_minute_boundary_keeps_one_track() {
    // Frame 0 at 07:50:29.950 (minute 0.499 -> 07:50); every other row 100 ms late
    // (minute 0.501 -> 07:51): one period, so one vehicle with one 10-frame track.
    let lines: Vec<Line> = (1..=10).map(|f| Line::new(1, f, 1.0, f as f32, 1).epoch(T0 + 29_950 + 100 * (f as i64 % 2))).collect();
    let rec = recording_of(&csv_of(&lines));
    assert_eq!(track_spans(&rec), vec![(1, 1, 10)]);
    assert_eq!((rec.name.as_str(), rec.vehicles, rec.rows), ("t.csv", 1, 10));
    let p = prepare(rec);
    assert!(p.scenes.iter().all(|s| s.len == 1));
}

#[test]
fn one_period_keeps_the_file_name_and_locations_split_recordings() {
    let rec = recording_of(&csv_of(&[Line::new(1, 1, 1.0, 1.0, 1)]));
    assert_eq!((rec.name.as_str(), rec.start_ms), ("t.csv", T0));
    // Two locations at the same time: two recordings.
    let recs = recordings_of(&csv_of(&[Line::new(1, 1, 1.0, 1.0, 1), Line::new(1, 1, 1.0, 1.0, 1).at("I-80")]));
    let names: Vec<&str> = recs.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["t.csv [us-101 07:50]", "t.csv [i-80 07:50]"]);
}
