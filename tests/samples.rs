#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! What each sample row is labelled with: the maneuver (lateral and longitudinal windows),
//! the 3 x 13 neighbour grid, and the train / val / test split by vehicle id.
//!
//! Every expected value is computed by hand; the comments show the arithmetic.

mod common;

use std::collections::HashMap;

use common::{csv_of, recording_of, synthetic, Line};
use mfrbp::ngsim::samples::{maneuver, neighbour_grid, split_of, Grid, EMPTY, GRID_CELLS};
use mfrbp::ngsim::{prepare, Maneuver, Split, Track};

/// A track of vehicle 1 from frame 100 with the given lanes and longitudinal positions.
fn track(lanes: &[u8], ys: &[f32]) -> Track {
    assert_eq!(lanes.len(), ys.len());
    Track { vehicle_id: 1, first_frame: 100, x: vec![0.0; lanes.len()], y: ys.to_vec(), lane: lanes.to_vec(), length: 15.0, width: 6.0, class: 2 }
}

/// `n` lanes: `before` up to (not including) row `at`, `after` from it.
fn lanes_changing(n: usize, before: u8, after: u8, at: usize) -> Vec<u8> {
    (0..n).map(|k| if k < at { before } else { after }).collect()
}

/// `n` positions at `speed` ft per frame.
fn steady(n: usize, speed: f32) -> Vec<f32> {
    (0..n).map(|k| k as f32 * speed).collect()
}

/// Positions from per-frame steps: y[0] = 0, y[k + 1] = y[k] + step(k).
fn from_steps(n: usize, step: impl Fn(usize) -> f32) -> Vec<f32> {
    let mut y = vec![0.0f32; n];
    for k in 1..n {
        y[k] = y[k - 1] + step(k - 1);
    }
    y
}

fn lat(t: &Track, row: usize) -> u8 {
    maneuver(t, row).lat
}

fn lon(t: &Track, row: usize) -> u8 {
    maneuver(t, row).lon
}

/// The occupied cells of a grid as (cell, id of the neighbour), ids from `agents`.
fn occupied(grid: &Grid, agents: &[(u32, u8, f32)]) -> Vec<(usize, u32)> {
    grid.iter().enumerate().filter(|(_, &a)| a != EMPTY).map(|(c, &a)| (c, agents[a as usize].0)).collect()
}

// ---------------------------------------------------------------------------------------
// Maneuver labels
// ---------------------------------------------------------------------------------------

#[test]
fn maneuver_lane_keep() {
    let t = track(&[3; 101], &steady(101, 3.0));
    for row in [0, 1, 40, 50, 99, 100] {
        assert_eq!(maneuver(&t, row), Maneuver { lat: 0, lon: 0 }, "row {row}");
    }
}

#[test]
fn maneuver_left_change_within_4_s_ahead() {
    // Lane 3 -> 2 (leftwards) at row 60. Ahead window: lane[min(row + 40, 100)].
    let t = track(&lanes_changing(101, 3, 2, 60), &steady(101, 3.0));
    assert_eq!(lat(&t, 19), 0); // 19 + 40 = 59: still lane 3
    assert_eq!(lat(&t, 20), 1); // 20 + 40 = 60: lane 2 < 3
    assert_eq!(lat(&t, 59), 1);
    assert_eq!(lat(&t, 60), 1); // behind: lane[20] = 3 > lane[60] = 2
    assert_eq!(lat(&t, 99), 1); // 99 - 40 = 59: lane 3 behind
    assert_eq!(lat(&t, 100), 0); // 100 - 40 = 60: lane 2 behind, lane 2 ahead (clipped)
}

#[test]
fn maneuver_right_change_in_the_past_4_s() {
    // Lane 2 -> 3 (rightwards) at row 30.
    let t = track(&lanes_changing(101, 2, 3, 30), &steady(101, 3.0));
    assert_eq!(lat(&t, 0), 2); // ahead 0 + 40 = 40: lane 3 > 2 (window clipped behind)
    assert_eq!(lat(&t, 69), 2); // behind 69 - 40 = 29: lane 2 < lane[69] = 3
    assert_eq!(lat(&t, 70), 0); // behind 70 - 40 = 30: lane 3 already
                                // A change out and back (2 -> 3 at 30, 3 -> 2 at 50): at row 45 lane 3 is above both
                                // lane[5] = 2 (right, behind) and lane[85] = 2 (left, ahead); right is tested first.
    let lanes: Vec<u8> = (0..101).map(|k| if (30..50).contains(&k) { 3 } else { 2 }).collect();
    assert_eq!(lat(&track(&lanes, &steady(101, 3.0)), 45), 2);
}

#[test]
fn maneuver_braking() {
    // 10 ft/frame for rows 0..=50, then 5 ft/frame: y = 10 k, then 500 + 5 (k - 50).
    let ys: Vec<f32> = (0..101).map(|k| if k <= 50 { 10.0 * k as f32 } else { 500.0 + 5.0 * (k - 50) as f32 }).collect();
    let t = track(&[2; 101], &ys);
    // row 20: vHist = (200 - 0) / 20 = 10, vFut = (y70 - y20) / 50 = (600 - 200) / 50 = 8: 0.8, not < 0.8
    assert_eq!(lon(&t, 20), 0);
    // row 21: vHist = 210 / 21 = 10, vFut = (605 - 210) / 50 = 7.9: 0.79 < 0.8
    assert_eq!(lon(&t, 21), 1);
    // row 50: vHist = (500 - 200) / 30 = 10, vFut = (750 - 500) / 50 = 5: 0.5
    assert_eq!(lon(&t, 50), 1);
    // row 80: vHist = (650 - 500) / 30 = 5, vFut = (750 - 650) / 20 = 5 (window clipped): 1.0
    assert_eq!(lon(&t, 80), 0);
    // Speeding up is not braking: the same track backwards in speed.
    let ys: Vec<f32> = (0..101).map(|k| if k <= 50 { 5.0 * k as f32 } else { 250.0 + 10.0 * (k - 50) as f32 }).collect();
    assert_eq!(lon(&track(&[2; 101], &ys), 50), 0); // 10 / 5 = 2
}

#[test]
fn maneuver_longitudinal_windows_are_50_ahead_and_30_back() {
    // 10 ft/frame, 4.9 from step 60 on. Row 30: vHist = (y30 - y0) / 30 = 10;
    // 50 ahead: (30 * 10 + 20 * 4.9) / 50 = 398 / 50 = 7.96: 0.796, braking;
    // 49 ahead would be (300 + 19 * 4.9) / 49 = 393.1 / 49 = 8.02: normal.
    let ahead = track(&[2; 121], &from_steps(121, |k| if k < 60 { 10.0 } else { 4.9 }));
    assert_eq!(lon(&ahead, 30), 1);
    // 20 ft/frame up to step 30, 10 for steps 31..59, 8.1 from step 60. Row 60:
    // 30 back: (20 + 29 * 10) / 30 = 310 / 30 = 10.33; 50 ahead: 8.1: 0.784, braking;
    // 29 back would be 290 / 29 = 10: 0.81, normal.
    let back = track(
        &[2; 111],
        &from_steps(111, |k| {
            if k <= 30 {
                20.0
            } else if k < 60 {
                10.0
            } else {
                8.1
            }
        }),
    );
    assert_eq!(lon(&back, 60), 1);
    // Standing until row 30, then 10 ft/frame, 7.9 from step 60. Row 60: 30 back:
    // 300 / 30 = 10; 7.9 / 10 = 0.79, braking; 31 back would be 300 / 31 = 9.68: 0.816.
    let start = track(
        &[2; 111],
        &from_steps(111, |k| {
            if k < 30 {
                0.0
            } else if k < 60 {
                10.0
            } else {
                7.9
            }
        }),
    );
    assert_eq!(lon(&start, 60), 1);
}

#[test]
fn maneuver_first_and_last_rows_are_normal() {
    // Braking everywhere: 10 ft/frame, then 2 ft/frame from row 1 on.
    let ys: Vec<f32> = (0..61).map(|k| if k == 0 { 0.0 } else { 10.0 + 2.0 * (k - 1) as f32 }).collect();
    let t = track(&[2; 61], &ys);
    // row 1: vHist = 10 / 1 = 10, vFut = (y51 - y1) / 50 = 100 / 50 = 2: braking
    assert_eq!(lon(&t, 1), 1);
    assert_eq!(lon(&t, 0), 0); // first row: no history, forced normal
    assert_eq!(lon(&t, 60), 0); // last row: no future, forced normal
                                // A one-row track is both.
    assert_eq!(maneuver(&track(&[1], &[5.0]), 0), Maneuver { lat: 0, lon: 0 });
}

// ---------------------------------------------------------------------------------------
// Neighbour grid
// ---------------------------------------------------------------------------------------

/// Grid of the target (id 50, lane 2, y 500) among hand-placed neighbours.
/// Cell = lane offset * 13 + round((dy + 90) / 15); offset 0 = left (lane 1), 1 = own, 2 = right.
fn target_grid(neighbours: &[(u32, u8, f32)]) -> Vec<(usize, u32)> {
    let mut agents = vec![(50u32, 2u8, 500.0f32)];
    agents.extend_from_slice(neighbours);
    occupied(&neighbour_grid(&agents)[0], &agents)
}

#[test]
fn grid_cells_by_hand() {
    let neighbours = [
        (1, 2, 410.5),  // dy -89.5: (0.5 / 15).round() = 0 -> 13
        (2, 2, 410.0),  // dy -90: not < 90, out
        (3, 2, 492.5),  // dy -7.5: 82.5 / 15 = 5.5 -> 6 (half away from zero) -> 19, the centre
        (4, 2, 507.5),  // dy +7.5: 97.5 / 15 = 6.5 -> 7 -> 20
        (5, 2, 500.0),  // dy 0 in the own lane: out
        (6, 2, 589.0),  // dy +89: 179 / 15 = 11.93 -> 12 -> 25
        (7, 2, 590.0),  // dy +90: out
        (8, 1, 470.0),  // left, dy -30: 60 / 15 = 4 -> 4
        (9, 1, 500.0),  // left, dy 0 (beside): 90 / 15 = 6 -> 6
        (10, 3, 544.0), // right, dy +44: 134 / 15 = 8.93 -> 9 -> 26 + 9 = 35
        (11, 3, 600.0), // right, dy +100: out
        (12, 3, 400.5), // right, dy -99.5: out
        (13, 4, 510.0), // two lanes right: out
        (14, 0, 510.0), // lane 0 (two lanes left): out
    ];
    let want = vec![(4, 8), (6, 9), (13, 1), (19, 3), (20, 4), (25, 6), (35, 10)];
    assert_eq!(target_grid(&neighbours), want);
    // The input order does not matter.
    let mut reversed = neighbours.to_vec();
    reversed.reverse();
    assert_eq!(target_grid(&reversed), want);
}

#[test]
fn grid_rounding_boundaries() {
    // dy -82.5: 7.5 / 15 = 0.5 -> 1; dy -82.6: 7.4 / 15 = 0.49 -> 0; dy +82.5: 172.5 / 15 = 11.5 -> 12.
    assert_eq!(target_grid(&[(1, 2, 417.5)]), vec![(14, 1)]);
    assert_eq!(target_grid(&[(1, 2, 417.4)]), vec![(13, 1)]);
    assert_eq!(target_grid(&[(1, 2, 582.5)]), vec![(25, 1)]);
}

#[test]
fn grid_two_vehicles_in_one_cell_the_larger_id_wins() {
    // Right lane, dy +14: 104 / 15 = 6.93 -> 7; dy +16: 106 / 15 = 7.07 -> 7; cell 26 + 7 = 33.
    for pair in [[(30, 3, 514.0), (20, 3, 516.0)], [(20, 3, 516.0), (30, 3, 514.0)], [(20, 3, 514.0), (30, 3, 516.0)]] {
        assert_eq!(target_grid(&pair), vec![(33, 30)], "{pair:?}");
    }
    // Own lane, dy -7.5 (cell 6) and dy -10 (-80 / 15 = 5.33 -> 5) stay apart.
    assert_eq!(target_grid(&[(30, 2, 492.5), (20, 2, 490.0)]), vec![(18, 20), (19, 30)]);
}

#[test]
fn grid_is_seen_from_every_agent() {
    let agents = [(50u32, 2u8, 500.0f32), (8, 1, 470.0), (10, 3, 544.0)];
    let grids = neighbour_grid(&agents);
    // Vehicle 8 (lane 1, no lane left of it): the target is in its right lane at dy +30:
    // 120 / 15 = 8 -> 26 + 8 = 34; vehicle 10 is two lanes away.
    assert_eq!(occupied(&grids[1], &agents), vec![(34, 50)]);
    // Vehicle 10 (lane 3): the target is in its left lane at dy -44: 46 / 15 = 3.07 -> 3.
    assert_eq!(occupied(&grids[2], &agents), vec![(3, 50)]);
    assert_eq!(grids.len(), 3);
    assert_eq!(neighbour_grid(&[(1, 1, 0.0)]), vec![[EMPTY; GRID_CELLS]]);
}

// ---------------------------------------------------------------------------------------
// Split
// ---------------------------------------------------------------------------------------

#[test]
fn split_boundaries() {
    // max 100: 65 / 100 = 0.65 is train, 75 / 100 = 0.75 validation, 76 / 100 test.
    let cases = [(0, Split::Train), (1, Split::Train), (65, Split::Train), (66, Split::Val), (75, Split::Val), (76, Split::Test), (100, Split::Test)];
    for (id, want) in cases {
        assert_eq!(split_of(id, 100), want, "id {id} of 100");
    }
    // max 20: 13 / 20 = 0.65 train, 14 / 20 = 0.7 and 15 / 20 = 0.75 validation, 16 / 20 test.
    let got: Vec<Split> = (12..=16).map(|id| split_of(id, 20)).collect();
    assert_eq!(got, [Split::Train, Split::Train, Split::Val, Split::Val, Split::Test]);
    // A recording of one vehicle: 1 / 1 = 1 > 0.75; a max of 0 is treated as 1.
    assert_eq!((split_of(1, 1), split_of(0, 0)), (Split::Test, Split::Train));
    // Deterministic: a pure function of the two ids.
    assert!((0..=1000).all(|id| split_of(id, 1000) == split_of(id, 1000)));
    assert_eq!((Split::Train.name(), Split::Val.name(), Split::Test.name()), ("train", "val", "test"));
}

#[test]
fn prepare_puts_every_vehicle_in_one_split() {
    let p = synthetic();
    let max = p.recording.max_vehicle_id;
    assert_eq!(max, p.recording.tracks.iter().map(|t| t.vehicle_id).max().unwrap());
    let mut seen: HashMap<u32, Split> = HashMap::new();
    for s in &p.samples {
        let id = p.track_of(s).vehicle_id;
        assert_eq!(s.split, split_of(id, max));
        assert_eq!(*seen.entry(id).or_insert(s.split), s.split, "vehicle {id} in two splits");
    }
    for split in Split::ALL {
        assert!(seen.values().any(|&s| s == split), "no {split:?} vehicle");
    }
    // Both tracks of a vehicle cut by a gap share its split: vehicle 3 of max 4 is 0.75, val.
    let mut lines: Vec<Line> = (1..=40).chain(50..=90).map(|f| Line::new(3, f, 1.0, f as f32, 1)).collect();
    lines.push(Line::new(4, 1, 1.0, 1.0, 1));
    let p = prepare(recording_of(&csv_of(&lines)));
    assert_eq!(p.recording.tracks.len(), 3);
    // Samples: track 1-40 rows 30..40 (10), track 50-90 rows 30..41 (11).
    assert_eq!(p.samples.len(), 21);
    assert!(p.samples.iter().all(|s| s.split == Split::Val));
    // Deterministic: preparing again gives the same samples.
    assert_eq!(prepare(p.recording.clone()).samples, p.samples);
}
