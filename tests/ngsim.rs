#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! Integration tests of the NGSIM data pipeline: reader (both formats, gzip, every error
//! path, lenient mode) -> tracks (gap cuts, sorting, duplicates, US-101 lane merge, periods)
//! -> samples (maneuver labels, neighbour grid, split) -> prepare / scenes -> `mfrbp stats`.
//!
//! Every expected value is computed by hand; the comments show the arithmetic.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mfrbp::ngsim::reader::{guess_location, normalise_location, TXT_COLUMNS};
use mfrbp::ngsim::samples::{
    maneuver, neighbour_grid, split_of, Grid, EMPTY, FUT_LEN, GRID_CELLS, HIST_FRAMES, HIST_LEN, STEP,
};
use mfrbp::ngsim::{
    prepare, read_recordings, read_rows, Agent, Format, Maneuver, Prepared, ReadOptions, ReadReport, Recording, Row,
    Scene, Split, Stats, Track,
};
use mfrbp::synth::{csv_bytes, SynthConfig, CSV_HEADER};

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

/// Epoch ms of frame 0 of a period starting 07:50:00 PDT (14:50 UTC) on 2005-06-15:
/// 18_647_450 min * 60_000 = 1_118_847_000_000, and (18_647_450 - 7 * 60) mod 1440 = 470 = 07:50.
const T0: i64 = 1_118_847_000_000;
/// 15 minutes in ms.
const QUARTER_MS: i64 = 15 * 60_000;

/// One NGSIM row to be written as a CSV-export or .txt line.
#[derive(Debug, Clone)]
struct Line {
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
    fn new(id: u32, frame: u32, x: f32, y: f32, lane: u8) -> Line {
        Line { id, frame, epoch: T0, x, y, lane, location: "us-101" }
    }
    fn at(self, location: &'static str) -> Line {
        Line { location, ..self }
    }
    fn epoch(self, epoch: i64) -> Line {
        Line { epoch, ..self }
    }
    fn global_time(&self) -> i64 {
        self.epoch + 100 * self.frame as i64
    }
    /// The 25 columns of the CSV export (length 15.5, width 6.25, class 2, speed 30.5).
    fn csv(&self) -> String {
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
    fn txt(&self) -> String {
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
fn csv_file<S: AsRef<str>>(lines: &[S]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for l in lines {
        s.push_str(l.as_ref());
        s.push('\n');
    }
    s
}

fn csv_of(lines: &[Line]) -> String {
    csv_file(&lines.iter().map(Line::csv).collect::<Vec<_>>())
}

fn txt_of(lines: &[Line]) -> String {
    lines.iter().map(|l| l.txt() + "\n").collect()
}

/// A CSV line with field `col` (0-based) replaced by `value`.
fn with_field(line: &str, col: usize, value: &str) -> String {
    let mut f: Vec<&str> = line.split(',').collect();
    f[col] = value;
    f.join(",")
}

fn strict() -> ReadOptions {
    ReadOptions::default()
}

fn lenient() -> ReadOptions {
    ReadOptions { lenient: true, ..Default::default() }
}

fn at_location(loc: &str) -> ReadOptions {
    ReadOptions { location: Some(loc.into()), ..Default::default() }
}

/// Every (location, row) that `read_rows` hands out.
fn rows_of(bytes: &[u8], name: &str, opts: &ReadOptions) -> mfrbp::Result<(Vec<(String, Row)>, ReadReport)> {
    let mut out = Vec::new();
    let report = read_rows(bytes, name, opts, |l, r| out.push((l.to_string(), r)))?;
    Ok((out, report))
}

/// The error message of reading `bytes`, which must fail.
fn error_of(bytes: &[u8], name: &str, opts: &ReadOptions) -> String {
    match rows_of(bytes, name, opts) {
        Ok((rows, _)) => panic!("{name}: expected an error, read {} rows", rows.len()),
        Err(e) => e.to_string(),
    }
}

/// The recordings of a CSV text named `t.csv`.
fn recordings_of(text: &str) -> Vec<Recording> {
    read_recordings(text.as_bytes(), "t.csv", &strict()).expect("valid input").0
}

/// The one recording of a CSV text.
fn recording_of(text: &str) -> Recording {
    let mut recs = recordings_of(text);
    assert_eq!(recs.len(), 1, "one recording expected");
    recs.remove(0)
}

/// (vehicle, first frame, length) of every track.
fn track_spans(rec: &Recording) -> Vec<(u32, u32, usize)> {
    rec.tracks.iter().map(|t| (t.vehicle_id, t.first_frame, t.len())).collect()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

/// A track of vehicle 1 from frame 100 with the given lanes and longitudinal positions.
fn track(lanes: &[u8], ys: &[f32]) -> Track {
    assert_eq!(lanes.len(), ys.len());
    Track {
        vehicle_id: 1,
        first_frame: 100,
        x: vec![0.0; lanes.len()],
        y: ys.to_vec(),
        lane: lanes.to_vec(),
        length: 15.0,
        width: 6.0,
        class: 2,
    }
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

/// An agent standing at (x, y) for its whole history, with no future.
fn agent(id: u32, lane: u8, y: f32) -> Agent {
    Agent {
        id,
        lane,
        length: 15.0,
        width: 6.0,
        hist: [[6.0, y]; HIST_LEN],
        fut: Vec::new(),
        maneuver: None,
        split: None,
    }
}

fn scene_error(agents: Vec<Agent>) -> String {
    Scene::new(7, agents).expect_err("invalid scene").to_string()
}

/// A small synthetic recording: 3 lanes, a 500 ft road (about 140 frames a vehicle).
fn synthetic() -> Prepared {
    let cfg = SynthConfig { lanes: 3, road_ft: 500.0, rows: 20_000, location: "us-101".into(), ..Default::default() };
    let (mut recs, report) = read_recordings(&csv_bytes(&cfg)[..], "synth.csv", &strict()).unwrap();
    assert_eq!(recs.len(), 1);
    assert!(report.rows >= 20_000);
    prepare(recs.remove(0))
}

fn crate_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `mfrbp` binary in the crate root, without `NGSIM_DIR`.
fn mfrbp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mfrbp"))
        .args(args)
        .current_dir(crate_root())
        .env_remove("NGSIM_DIR")
        .output()
        .expect("the mfrbp binary runs")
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
// 1. Reader: the CSV export
// ---------------------------------------------------------------------------------------

#[test]
fn csv_export_rows_and_fields() {
    let text = csv_file(&[
        Line::new(3, 214, 11.25, 879.5, 2).at("US-101").csv(),
        Line::new(3, 215, 11.5, 884.75, 2).at("US-101").csv(),
        Line::new(9, 215, 40.0, 12.0, 4).at("I-80").csv(),
    ]);
    let (rows, report) = rows_of(text.as_bytes(), "t.csv", &strict()).unwrap();
    assert_eq!(report.format, Some(Format::Csv));
    assert_eq!((report.rows, report.skipped), (3, 0));
    assert!(report.first_errors.is_empty());
    assert_eq!(rows.len(), 3);
    let (loc, r) = &rows[0];
    assert_eq!(loc, "us-101"); // "US-101" normalised
    assert_eq!(
        *r,
        Row {
            vehicle_id: 3,
            frame: 214,
            global_time_ms: T0 + 21_400, // 100 ms * 214
            x: 11.25,
            y: 879.5,
            length: 15.5,
            width: 6.25,
            class: 2,
            speed: 30.5,
            lane: 2,
        }
    );
    assert_eq!((rows[1].1.frame, rows[1].1.y), (215, 884.75));
    assert_eq!(rows[2].0, "i-80"); // "I-80" normalised
    assert_eq!((rows[2].1.vehicle_id, rows[2].1.x, rows[2].1.lane), (9, 40.0, 4));
}

#[test]
fn csv_export_crlf_case_insensitive_header_and_blank_lines() {
    let header = CSV_HEADER.to_ascii_uppercase();
    let line = Line::new(5, 7, 1.5, 2.5, 3).csv();
    let text = format!("{header}\r\n{line}\r\n\r\n{line}\r\n");
    let (rows, report) = rows_of(text.as_bytes(), "t.csv", &strict()).unwrap();
    assert_eq!(report.rows, 2);
    assert_eq!(rows[0].0, "us-101"); // the location column without its "\r"
    assert_eq!((rows[1].1.vehicle_id, rows[1].1.frame, rows[1].1.lane), (5, 7, 3));
}

#[test]
fn csv_empty_optional_fields_default_and_empty_location_falls_back() {
    // Global_Time, sizes, class, speed and Location left empty.
    let line = [3, 8, 9, 10, 11, 24].iter().fold(Line::new(1, 2, 3.0, 4.0, 1).csv(), |l, &c| with_field(&l, c, ""));
    let text = csv_file(&[line]);
    let (rows, _) = rows_of(text.as_bytes(), "t.csv", &at_location("I 80")).unwrap();
    assert_eq!(rows[0].0, "i-80"); // from ReadOptions, normalised
    let r = rows[0].1;
    assert_eq!((r.global_time_ms, r.length, r.width, r.class, r.speed), (0, 0.0, 0.0, 0, 0.0));
    let (rows, _) = rows_of(text.as_bytes(), "t.csv", &strict()).unwrap();
    assert_eq!(rows[0].0, "unknown"); // no column value, no option, nothing in the name
}

#[test]
fn location_names_are_normalised() {
    for (raw, want) in [
        ("US-101", "us-101"),
        ("us_101", "us-101"),
        (" US 101 ", "us-101"),
        ("I-80", "i-80"),
        ("i80", "i-80"),
        ("Lankershim", "lankershim"),
    ] {
        assert_eq!(normalise_location(raw), want, "{raw:?}");
    }
}

// ---------------------------------------------------------------------------------------
// 2. Reader: the original whitespace .txt format
// ---------------------------------------------------------------------------------------

#[test]
fn txt_format_columns_in_file_order() {
    assert_eq!(TXT_COLUMNS.len(), 18);
    assert_eq!((TXT_COLUMNS[4], TXT_COLUMNS[5], TXT_COLUMNS[13]), ("Local_X", "Local_Y", "Lane_ID"));
    let text = txt_of(&[Line::new(12, 30, 16.5, 35.25, 2), Line::new(12, 31, 16.75, 39.5, 3)]);
    let (rows, report) = rows_of(text.as_bytes(), "data.txt", &at_location("I-80")).unwrap();
    assert_eq!(report.format, Some(Format::Txt));
    assert_eq!(report.rows, 2);
    assert_eq!(rows[0].0, "i-80");
    assert_eq!(
        rows[0].1,
        Row {
            vehicle_id: 12,
            frame: 30,
            global_time_ms: T0 + 3_000, // 100 ms * 30
            x: 16.5,
            y: 35.25,
            length: 15.5,
            width: 6.25,
            class: 2,
            speed: 30.5,
            lane: 2,
        }
    );
    assert_eq!((rows[1].1.y, rows[1].1.lane), (39.5, 3));
}

#[test]
fn txt_location_from_the_file_name_or_options() {
    let text = txt_of(&[Line::new(1, 1, 1.0, 1.0, 1)]);
    let location = |name: &str, opts: &ReadOptions| rows_of(text.as_bytes(), name, opts).unwrap().0[0].0.clone();
    assert_eq!(location("trajectories-0750am-0805am.txt", &strict()), "us-101");
    assert_eq!(location("trajectories-0820am-0835am.txt.gz", &strict()), "us-101");
    assert_eq!(location("trajectories-0400-0415.txt", &strict()), "i-80");
    assert_eq!(location("trajectories-0515-0530.txt", &strict()), "i-80");
    assert_eq!(location("data.txt", &strict()), "unknown");
    // The option wins over the name.
    assert_eq!(location("trajectories-0750am-0805am.txt", &at_location("I-80")), "i-80");
    assert_eq!(guess_location("/data/us-101-vehicle-trajectory-data/trajectories.txt").as_deref(), Some("us-101"));
    assert_eq!(guess_location("/data/i80_trajectories.txt").as_deref(), Some("i-80"));
}

// ---------------------------------------------------------------------------------------
// 3. gzip input
// ---------------------------------------------------------------------------------------

#[test]
fn gzip_reads_the_same_as_plain() {
    let lines: Vec<Line> = (1..=40).map(|f| Line::new(f % 3 + 1, f, f as f32 * 0.5, f as f32 * 4.25, 2)).collect();
    for (text, name) in [(csv_of(&lines), "t.csv"), (txt_of(&lines), "trajectories-0750am-0805am.txt")] {
        let plain = rows_of(text.as_bytes(), name, &strict()).unwrap();
        let gz = rows_of(&gzip(text.as_bytes()), name, &strict()).unwrap();
        assert_eq!(gz.0, plain.0);
        assert_eq!((gz.1.rows, gz.1.format), (40, plain.1.format));
    }
}

#[test]
fn gzip_of_several_members_reads_them_all() {
    // `cat a.gz b.gz > c.gz` is a valid gzip file of both texts.
    let first = csv_of(&[Line::new(1, 1, 1.0, 1.0, 1)]);
    let second = Line::new(2, 1, 2.0, 2.0, 2).csv() + "\n";
    let mut bytes = gzip(first.as_bytes());
    bytes.extend(gzip(second.as_bytes()));
    let (rows, report) = rows_of(&bytes, "t.csv.gz", &strict()).unwrap();
    assert_eq!(report.rows, 2);
    assert_eq!(rows[1].1.vehicle_id, 2);
}

#[test]
fn gzip_errors_name_the_same_line() {
    let good = Line::new(1, 1, 1.0, 1.0, 1).csv();
    let text = csv_file(&[good.clone(), with_field(&good, 4, "abc")]);
    let want = "t.csv.gz:3: column 5 (Local_X): expected a number, found \"abc\"";
    assert_eq!(error_of(text.as_bytes(), "t.csv.gz", &strict()), want);
    assert_eq!(error_of(&gzip(text.as_bytes()), "t.csv.gz", &strict()), want);
    // A truncated gzip stream is an I/O error naming the file.
    let gz = gzip(text.as_bytes());
    let msg = error_of(&gz[..gz.len() / 2], "t.csv.gz", &strict());
    assert!(msg.starts_with("t.csv.gz: "), "{msg}");
}

// ---------------------------------------------------------------------------------------
// 4. Reader errors and lenient mode
// ---------------------------------------------------------------------------------------

/// A CSV file of a good row (line 2) and `bad` (line 3).
fn csv_with_bad_line(bad: &str) -> String {
    csv_file(&[Line::new(1, 1, 1.0, 1.0, 1).csv(), bad.to_string()])
}

/// `bad` made from a good CSV line of vehicle 1 at frame 2.
fn bad_csv_line(col: usize, value: &str) -> String {
    with_field(&Line::new(1, 2, 1.0, 1.0, 1).csv(), col, value)
}

/// (bad line 3, message) of every malformed-row case of the CSV export. Columns are
/// 1-based in messages: Vehicle_ID is 1, Local_X 5, Local_Y 6, Lane_ID 14.
fn bad_row_cases() -> Vec<(String, String)> {
    let case = |col: usize, value: &str, what: &str, name: &str| {
        // An empty offending text is not shown (no `found ""`).
        let found = if value.is_empty() { String::new() } else { format!(", found {value:?}") };
        (bad_csv_line(col, value), format!("t.csv:3: column {} ({name}): {what}{found}", col + 1))
    };
    let whole = "expected a whole number in 0..=4294967295";
    vec![
        ("1,2,3".to_string(), "t.csv:3: expected 25 fields, found 3, found \"1,2,3\"".to_string()),
        case(4, "abc", "expected a number", "Local_X"),
        case(5, "12.5.1", "expected a number", "Local_Y"),
        case(4, "nan", "non-finite value", "Local_X"),
        case(5, "inf", "non-finite value", "Local_Y"),
        case(5, "-Infinity", "non-finite value", "Local_Y"),
        case(13, "0", "Lane_ID must be at least 1", "Lane_ID"),
        case(13, "256", "expected a whole number in 0..=255", "Lane_ID"),
        case(13, "2.5", "expected a whole number in 0..=255", "Lane_ID"),
        case(0, "-3", whole, "Vehicle_ID"),
        case(0, "2.5", whole, "Vehicle_ID"),
        case(1, "-1", "expected a whole number in 0..=10000000", "Frame_ID"),
        // Frame ids are bounded (mfrbp::ngsim::reader::MAX_FRAME) so that a stray value cannot
        // make sample preparation allocate a table per frame of a huge span.
        case(1, "4000000000", "expected a whole number in 0..=10000000", "Frame_ID"),
        case(0, "", "expected a number", "Vehicle_ID"), // required: empty is not 0
        case(11, "fast", "expected a number", "v_Vel"),
        // The header spells it "v_length"; the message uses the file's own name.
        case(8, "x", "expected a number", "v_length"),
    ]
}

#[test]
fn every_malformed_row_names_file_line_column_and_text() {
    for (bad, want) in bad_row_cases() {
        let text = csv_with_bad_line(&bad);
        assert_eq!(error_of(text.as_bytes(), "t.csv", &strict()), want, "line {bad:?}");
    }
}

#[test]
fn too_many_fields_are_reported_too() {
    let text = csv_with_bad_line(&(Line::new(1, 2, 1.0, 1.0, 1).csv() + ","));
    let msg = error_of(text.as_bytes(), "t.csv", &strict());
    assert!(msg.starts_with("t.csv:3: expected 25 fields, found 26, found \"1,2,10,"), "{msg}");
}

#[test]
fn txt_errors_name_the_txt_columns() {
    let name = "trajectories-0750am-0805am.txt";
    let good = Line::new(1, 1, 1.0, 1.0, 1).txt();
    let abc = good.replacen(" 1 1  0 0 ", " abc 1  0 0 ", 1); // Local_X, the 5th field
    assert_eq!(abc.split_whitespace().nth(4), Some("abc"));
    let text = format!("{good}\n{abc}\n");
    assert_eq!(
        error_of(text.as_bytes(), name, &strict()),
        format!("{name}:2: column 5 (Local_X): expected a number, found \"abc\"")
    );
    let short: String = good.split_whitespace().take(17).collect::<Vec<_>>().join(" ");
    let text = format!("{good}\n{short}\n");
    assert!(error_of(text.as_bytes(), name, &strict())
        .starts_with(&format!("{name}:2: expected 18 fields, found 17, found ")));
}

#[test]
fn header_missing_a_required_column() {
    for missing in ["Vehicle_ID", "Frame_ID", "Local_X", "Local_Y", "Lane_ID"] {
        let header: Vec<&str> = CSV_HEADER.split(',').filter(|c| *c != missing).collect();
        let header = header.join(",");
        let text = format!("{header}\n");
        let msg = error_of(text.as_bytes(), "t.csv", &lenient()); // not skippable
        let shown: String = header.chars().take(80).collect();
        if missing == "Vehicle_ID" {
            assert!(msg.starts_with("t.csv:1: a comma-separated file must start with the NGSIM header"), "{msg}");
        } else {
            assert_eq!(msg, format!("t.csv:1: the header has no {missing} column, found {shown:?}"));
        }
    }
}

#[test]
fn a_header_with_more_than_32_columns_is_an_error_not_a_panic() {
    // 8 extra columns in front: Lane_ID becomes the 22nd field, Location the 33rd.
    let extra = "a,b,c,d,e,f,g,h,";
    let text = format!("{extra}{CSV_HEADER}\n{extra}{}\n", Line::new(1, 1, 1.0, 1.0, 1).csv());
    let msg = error_of(text.as_bytes(), "t.csv", &strict());
    assert!(msg.starts_with("t.csv:1: the header has 33 columns; at most 32 are supported"), "{msg}");
}

#[test]
fn unrecognised_first_line() {
    let msg = error_of(b"hello world\n1 2 3\n", "t.txt", &strict());
    assert_eq!(
        msg,
        "t.txt:1: not an NGSIM file: expected a CSV header or 18 whitespace-separated columns, found 2 fields, found \"hello world\""
    );
    let msg = error_of(b"id,frame,x,y\n1,2,3,4\n", "t.csv", &lenient());
    assert_eq!(
        msg,
        "t.csv:1: a comma-separated file must start with the NGSIM header (Vehicle_ID,Frame_ID,...), found \"id,frame,x,y\""
    );
    // Blank lines before it do not count as the first line, but do count as lines.
    let msg = error_of(b"\n\nhello\n", "t.txt", &strict());
    assert!(msg.starts_with("t.txt:3: not an NGSIM file"), "{msg}");
}

#[test]
fn empty_file() {
    assert_eq!(error_of(b"", "t.csv", &strict()), "t.csv:1: the file holds no rows");
    assert_eq!(error_of(b"\n  \n\n", "t.csv", &lenient()), "t.csv:3: the file holds no rows");
    assert_eq!(error_of(&gzip(b""), "t.csv.gz", &strict()), "t.csv.gz:1: the file holds no rows");
}

#[test]
fn non_utf8_bytes() {
    let want = |line: u64| format!("t.csv:{line}: the file is not UTF-8 text (is it an NGSIM trajectory file?)");
    let mut bytes = csv_of(&[Line::new(1, 1, 1.0, 1.0, 1)]).into_bytes();
    bytes.extend(b"1,2,\xff\xfe\n");
    assert_eq!(error_of(&bytes, "t.csv", &strict()), want(3));
    assert_eq!(error_of(&bytes, "t.csv", &lenient()), want(3)); // a whole-file problem
    assert_eq!(error_of(&gzip(&bytes), "t.csv", &strict()), want(3));
    assert_eq!(error_of(b"\x89PNG\r\n\x1a\n\0\0", "t.csv", &strict()), want(1));
}

#[test]
fn lenient_skips_and_counts_bad_rows() {
    let cases = bad_row_cases();
    // Good rows at frames 1, 3, 5, ... with one bad row between each two.
    let mut lines = Vec::new();
    for (k, (bad, _)) in cases.iter().enumerate() {
        lines.push(Line::new(1, 2 * k as u32 + 1, 1.0, k as f32, 1).csv());
        lines.push(bad.clone());
    }
    let text = csv_file(&lines);
    let (recs, report) = read_recordings(text.as_bytes(), "t.csv", &lenient()).unwrap();
    assert_eq!(report.rows, cases.len() as u64);
    assert_eq!(report.skipped, cases.len() as u64);
    // The first 5 messages, each as strict mode words it; bad row k is on line 2k + 3
    // (the header, then good, bad, good, bad, ...).
    let want: Vec<String> = cases
        .iter()
        .take(5)
        .enumerate()
        .map(|(k, (_, m))| m.replacen("t.csv:3:", &format!("t.csv:{}:", 2 * k + 3), 1))
        .collect();
    assert_eq!(report.first_errors, want);
    // The good rows are frames 1, 3, 5, ...: every skipped row cuts the track.
    let rec = &recs[0];
    assert_eq!(rec.tracks.len(), cases.len());
    assert!(rec.tracks.iter().all(|t| t.len() == 1));
    // Strict mode stops at the first bad row (line 3).
    assert_eq!(error_of(text.as_bytes(), "t.csv", &strict()), cases[0].1);
}

// ---------------------------------------------------------------------------------------
// 5. Tracks
// ---------------------------------------------------------------------------------------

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
    let lines = |loc| -> Vec<Line> {
        lanes.iter().enumerate().map(|(k, &l)| Line::new(1, k as u32 + 1, 1.0, k as f32, l).at(loc)).collect()
    };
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
    let period = |epoch: i64, id: u32, y: f32| -> Vec<Line> {
        (10..13).map(|f| Line::new(id, f, 1.0, y + f as f32, 1).epoch(epoch)).collect()
    };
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
    let lines: Vec<Line> =
        (1..=10).map(|f| Line::new(1, f, 1.0, f as f32, 1).epoch(T0 + 29_950 + 100 * (f as i64 % 2))).collect();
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

// ---------------------------------------------------------------------------------------
// 6. Maneuver labels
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
    let ys: Vec<f32> =
        (0..101).map(|k| if k <= 50 { 10.0 * k as f32 } else { 500.0 + 5.0 * (k - 50) as f32 }).collect();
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
    let ys: Vec<f32> =
        (0..101).map(|k| if k <= 50 { 5.0 * k as f32 } else { 250.0 + 10.0 * (k - 50) as f32 }).collect();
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
// 7. Neighbour grid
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
// 8. Split
// ---------------------------------------------------------------------------------------

#[test]
fn split_boundaries() {
    // max 100: 65 / 100 = 0.65 is train, 75 / 100 = 0.75 validation, 76 / 100 test.
    let cases = [
        (0, Split::Train),
        (1, Split::Train),
        (65, Split::Train),
        (66, Split::Val),
        (75, Split::Val),
        (76, Split::Test),
        (100, Split::Test),
    ];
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

// ---------------------------------------------------------------------------------------
// 9. prepare() and scenes
// ---------------------------------------------------------------------------------------

#[test]
fn prepare_samples_per_track() {
    let p = synthetic();
    // Every row with 30 frames before it is a sample: a track of n > 30 frames gives n - 30.
    let want: usize = p.recording.tracks.iter().map(|t| t.len().saturating_sub(HIST_FRAMES)).sum();
    assert_eq!(HIST_FRAMES, 30);
    assert_eq!(p.samples.len(), want);
    assert_eq!(p.nbr_offsets.len(), p.samples.len() + 1);
    for s in &p.samples {
        let t = p.track_of(s);
        let (row, n) = (s.row as usize, t.len());
        assert!(row >= HIST_FRAMES && row < n);
        // (n - 1 - row) frames ahead, one future point per 2 frames, at most 25.
        assert_eq!(s.fut_len as usize, ((n - 1 - row) / STEP).min(FUT_LEN));
        assert_eq!(s.maneuver, maneuver(t, row));
    }
}

#[test]
fn fut_len_masks_at_track_ends() {
    // One vehicle, frames 1..=90: samples at rows 30..=89.
    let lines: Vec<Line> = (1..=90).map(|f| Line::new(1, f, 1.0, 2.0 * f as f32, 1)).collect();
    let p = prepare(recording_of(&csv_of(&lines)));
    let fut: Vec<u8> = p.samples.iter().map(|s| s.fut_len).collect();
    assert_eq!(fut.len(), 60);
    // row 39: (89 - 39) / 2 = 25; row 40: 49 / 2 = 24; row 87: 2 / 2 = 1; rows 88, 89: 0.
    assert_eq!(fut[..10], [25; 10]);
    assert_eq!((fut[10], fut[57], fut[58], fut[59]), (24, 1, 0, 0));
    let sc = p.scene(p.scene_at(1 + 87).unwrap()); // row 87 is frame 88
    assert_eq!(sc.agents[0].fut, vec![[1.0, 2.0 * 90.0]]); // row 89 = frame 90, y = 180
                                                           // A track of 30 frames has no sample, one of 31 exactly one (fut_len 0).
    for (n, samples) in [(30u32, 0usize), (31, 1)] {
        let lines: Vec<Line> = (1..=n).map(|f| Line::new(1, f, 1.0, f as f32, 1)).collect();
        assert_eq!(prepare(recording_of(&csv_of(&lines))).samples.len(), samples, "{n} frames");
    }
}

#[test]
fn scenes_hold_the_histories_and_futures_of_one_frame() {
    let p = synthetic();
    assert!(p.scenes.len() > 100);
    assert!(p.scenes.windows(2).all(|w| w[0].frame < w[1].frame));
    let mut max_agents = 0;
    for (k, r) in p.scenes.iter().enumerate() {
        assert_eq!(p.scene_at(r.frame), Some(k));
        let sc = p.scene(k);
        assert_eq!((sc.frame, sc.len()), (r.frame, r.len as usize));
        max_agents = max_agents.max(sc.len());
        // Agents in Vehicle_ID order, all at this frame.
        assert!(sc.agents.windows(2).all(|w| w[0].id < w[1].id));
        for (i, a) in sc.agents.iter().enumerate() {
            let s = &p.samples[r.start as usize + i];
            let t = p.track_of(s);
            assert_eq!((a.id, t.first_frame + s.row), (t.vehicle_id, sc.frame));
            let row = t.row_of(sc.frame).unwrap();
            let point = |i: usize| [t.x[i], t.y[i]];
            // 16 points, 2 frames apart, the last at the current frame.
            let want_hist: Vec<[f32; 2]> = (0..HIST_LEN).map(|h| point(row - 30 + 2 * h)).collect();
            assert_eq!(a.hist.to_vec(), want_hist);
            assert_eq!(a.position(), point(row));
            let want_fut: Vec<[f32; 2]> = (1..=s.fut_len as usize).map(|f| point(row + 2 * f)).collect();
            assert_eq!(a.fut, want_fut);
            assert!(a.fut.len() <= FUT_LEN);
            assert_eq!((a.lane, a.length, a.width), (t.lane[row], t.length, t.width));
            assert_eq!((a.maneuver, a.split), (Some(s.maneuver), Some(s.split)));
        }
        // The prepared neighbours are the grids Scene::new computes.
        let fresh = Scene::new(sc.frame, sc.agents.clone()).unwrap();
        for i in 0..sc.len() {
            assert_eq!(sc.grid(i), fresh.grid(i), "frame {} agent {i}", sc.frame);
        }
        assert_eq!(sc, fresh);
    }
    assert!(max_agents > 10, "the synthetic scenes are crowded enough to have neighbours");
    assert!(p.nbrs.len() > p.samples.len(), "on average more than one neighbour a sample");
}

#[test]
fn scene_subset_drops_the_others_from_every_grid() {
    let sc = Scene::new(7, vec![agent(1, 2, 100.0), agent(2, 2, 115.0), agent(3, 3, 100.0)]).unwrap();
    // Agent 1: agent 2 at dy +15 (105 / 15 = 7 -> 20), agent 3 right at dy 0 (26 + 6 = 32).
    let cells = |sc: &Scene, i: usize| {
        sc.grid(i)
            .iter()
            .enumerate()
            .filter(|(_, &a)| a != EMPTY)
            .map(|(c, &a)| (c, sc.agents[a as usize].id))
            .collect::<Vec<_>>()
    };
    assert_eq!(cells(&sc, 0), vec![(20, 2), (32, 3)]);
    let sub = sc.subset(&[0, 2]).unwrap();
    assert_eq!(cells(&sub, 0), vec![(32, 3)]);
    assert_eq!(sub.index_of(3), Some(1));
    assert_eq!(sub.index_of(2), None);
}

// ---------------------------------------------------------------------------------------
// 10. Scene::new errors
// ---------------------------------------------------------------------------------------

#[test]
fn scene_new_errors_name_the_agent_and_frame() {
    let with = |f: &dyn Fn(&mut Agent)| {
        let mut a = agent(4, 2, 50.0);
        f(&mut a);
        vec![agent(1, 1, 0.0), a]
    };
    assert_eq!(scene_error(vec![]), "scene at frame 7 has no agents");
    assert_eq!(
        scene_error(vec![agent(3, 1, 0.0), agent(1, 1, 9.0), agent(3, 2, 5.0)]),
        "scene at frame 7: agent id 3 appears twice"
    );
    assert_eq!(
        scene_error(with(&|a| a.hist[2][1] = f32::NAN)),
        "scene at frame 7, agent 4: history point 2 is not finite"
    );
    assert_eq!(
        scene_error(with(&|a| a.hist[15][0] = f32::INFINITY)),
        "scene at frame 7, agent 4: history point 15 is not finite"
    );
    assert_eq!(scene_error(with(&|a| a.lane = 0)), "scene at frame 7, agent 4: lane must be at least 1 (1 = leftmost)");
    assert_eq!(
        scene_error(with(&|a| a.fut = vec![[0.0, 1.0]; 26])),
        "scene at frame 7, agent 4: future has 26 points; at most 25"
    );
    assert_eq!(
        scene_error(with(&|a| a.fut = vec![[0.0, 1.0], [f32::NAN, 1.0]])),
        "scene at frame 7, agent 4: future point 1 is not finite"
    );
    assert_eq!(
        scene_error(with(&|a| a.length = f32::NAN)),
        "scene at frame 7, agent 4: length and width must be finite"
    );
    // 25 future points is allowed.
    assert!(Scene::new(7, with(&|a| a.fut = vec![[0.0, 1.0]; 25])).is_ok());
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
        }
    );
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
// 11, 12. `mfrbp stats`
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
    assert!(
        stderr(&out).contains("no NGSIM files (*.csv, *.txt, optionally .gz) in this directory"),
        "{}",
        stderr(&out)
    );
    let missing = dir.path().join("nope");
    let out = mfrbp(&["stats", "--data", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("nope: no such directory"), "{}", stderr(&out));
}
