#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The NGSIM reader on well-formed input: the CSV export (fields, CRLF, empty optional
//! fields, location names), the original whitespace .txt format (columns, location from
//! the file name) and gzip (same rows as plain, several members, errors on the same line).
//!
//! Every expected value is computed by hand; the comments show the arithmetic.

mod common;

use common::{csv_file, csv_of, error_of, gzip, rows_of, strict, txt_of, with_field, Line, T0};
use mfrbp::ngsim::reader::{guess_location, normalise_location, TXT_COLUMNS};
use mfrbp::ngsim::{Format, ReadOptions, Row};
use mfrbp::units::CSV_HEADER;

fn at_location(loc: &str) -> ReadOptions {
    ReadOptions { location: Some(loc.into()), ..Default::default() }
}

// ---------------------------------------------------------------------------------------
// The CSV export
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
    for (raw, want) in [("US-101", "us-101"), ("us_101", "us-101"), (" US 101 ", "us-101"), ("I-80", "i-80"), ("i80", "i-80"), ("Lankershim", "lankershim")] {
        assert_eq!(normalise_location(raw), want, "{raw:?}");
    }
}

// ---------------------------------------------------------------------------------------
// The original whitespace .txt format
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
// gzip input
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
}

/// A gzip file cut short: strict reading says so once (not "incomplete deflate stream:
/// incomplete deflate stream") and how to go on; lenient reading keeps the rows before the
/// break and reports where it stopped.
#[test]
fn a_truncated_gzip_is_named_and_lenient_reading_keeps_what_was_read() {
    let lines: Vec<String> = (1..=2000).map(|f| Line::new(1, f, 1.0, f as f32, 1).csv()).collect();
    let gz = gzip(csv_file(&lines).as_bytes());
    let cut = &gz[..gz.len() / 2];
    let msg = error_of(cut, "t.csv.gz", &strict());
    assert!(msg.starts_with("t.csv.gz:"), "{msg}");
    assert_eq!(msg.matches("incomplete deflate stream").count(), 1, "{msg}");
    assert!(msg.contains("the file is probably truncated; download it again, or read it leniently (--lenient) to keep the"), "{msg}");
    let (rows, report) = rows_of(cut, "t.csv.gz", &ReadOptions { lenient: true, ..Default::default() }).unwrap();
    assert!(rows.len() > 100 && rows.len() < 2000, "{} rows", rows.len());
    assert_eq!(report.rows as usize, rows.len());
    let why = report.stopped_early.expect("the report says reading stopped early");
    assert!(why.starts_with("t.csv.gz:") && why.contains("ends early"), "{why}");
    // Rows are whole: the kept ones are frames 1..=n in order (a cut last line is skipped).
    assert!(rows.iter().enumerate().all(|(k, (_, r))| r.frame == k as u32 + 1));
}
