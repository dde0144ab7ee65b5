#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The NGSIM reader's errors and lenient mode: every malformed row names file, line,
//! column and text; bad headers, unrecognised, empty and non-UTF-8 files; lenient mode
//! skips and counts bad rows, strict mode stops at the first.

mod common;

use common::{csv_file, csv_of, error_of, gzip, strict, with_field, Line};
use mfrbp::ngsim::{read_recordings, ReadOptions};
use mfrbp::units::CSV_HEADER;

fn lenient() -> ReadOptions {
    ReadOptions { lenient: true, ..Default::default() }
}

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
        ("1,2,3".to_string(), "t.csv:3: expected 25 fields, found 3; the line reads \"1,2,3\"".to_string()),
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
    assert!(msg.starts_with("t.csv:3: expected 25 fields, found 26; the line reads \"1,2,10,"), "{msg}");
}

#[test]
fn txt_errors_name_the_txt_columns() {
    let name = "trajectories-0750am-0805am.txt";
    let good = Line::new(1, 1, 1.0, 1.0, 1).txt();
    let abc = good.replacen(" 1 1  0 0 ", " abc 1  0 0 ", 1); // Local_X, the 5th field
    assert_eq!(abc.split_whitespace().nth(4), Some("abc"));
    let text = format!("{good}\n{abc}\n");
    assert_eq!(error_of(text.as_bytes(), name, &strict()), format!("{name}:2: column 5 (Local_X): expected a number, found \"abc\""));
    let short: String = good.split_whitespace().take(17).collect::<Vec<_>>().join(" ");
    let text = format!("{good}\n{short}\n");
    assert!(error_of(text.as_bytes(), name, &strict()).starts_with(&format!("{name}:2: expected 18 fields, found 17; the line reads ")));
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
            assert_eq!(msg, format!("t.csv:1: the header has no {missing} column; the line reads {shown:?}"));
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
    assert_eq!(msg, "t.txt:1: not an NGSIM file: expected a CSV header or 18 whitespace-separated columns, found 2 fields; the line reads \"hello world\"");
    let msg = error_of(b"id,frame,x,y\n1,2,3,4\n", "t.csv", &lenient());
    assert_eq!(msg, "t.csv:1: a comma-separated file must start with the NGSIM header (Vehicle_ID,Frame_ID,...); the line reads \"id,frame,x,y\"");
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
    let want: Vec<String> = cases.iter().take(5).enumerate().map(|(k, (_, m))| m.replacen("t.csv:3:", &format!("t.csv:{}:", 2 * k + 3), 1)).collect();
    assert_eq!(report.first_errors, want);
    // The good rows are frames 1, 3, 5, ...: every skipped row cuts the track.
    let rec = &recs[0];
    assert_eq!(rec.tracks.len(), cases.len());
    assert!(rec.tracks.iter().all(|t| t.len() == 1));
    // Strict mode stops at the first bad row (line 3).
    assert_eq!(error_of(text.as_bytes(), "t.csv", &strict()), cases[0].1);
}
