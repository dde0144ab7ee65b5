//! Streaming reader for both public NGSIM trajectory formats.
//!
//! - The US DOT data-portal CSV export: a header line and 25 comma-separated columns
//!   (`Vehicle_ID,Frame_ID,...,Location`). Columns are found by header name
//!   (case-insensitive), so a reordered export reads the same.
//! - The original `trajectories-*.txt` files: 18 whitespace-separated columns, no header
//!   and no location (taken from [`ReadOptions::location`] or guessed from the file name).
//!
//! Either may be gzip-compressed (detected by its magic bytes). Lines are read one at a time
//! into a reused buffer of at most [`MAX_LINE_BYTES`], so memory does not grow with the file
//! size, nor with the length of a line. Rows are handed to a callback; grouping them into
//! tracks is [`super::tracks`]' job.

use std::io::{BufRead, BufReader, Read};

use crate::error::{Error, Location, Result};

/// One NGSIM row, the columns this project uses. Feet, ft/s, 10 Hz frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// NGSIM Vehicle_ID.
    pub vehicle_id: u32,
    /// NGSIM Frame_ID (10 Hz).
    pub frame: u32,
    /// Epoch milliseconds; 0 where the file does not give it.
    pub global_time_ms: i64,
    /// Lateral position from the left road edge (grows to the right).
    pub x: f32,
    /// Longitudinal position in the direction of travel.
    pub y: f32,
    /// Vehicle length and width; 0 where unknown.
    pub length: f32,
    /// Feet; 0 where unknown.
    pub width: f32,
    /// NGSIM v_Class (1 motorcycle, 2 car, 3 truck).
    pub class: u8,
    /// NGSIM v_Vel, ft/s.
    pub speed: f32,
    /// 1 = leftmost lane.
    pub lane: u8,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
/// The two NGSIM file formats.
pub enum Format {
    /// US DOT CSV export (header, 25 columns, `Location`).
    Csv,
    /// Original whitespace-separated 18-column trajectories file.
    Txt,
}

#[derive(Debug, Clone, Default)]
/// How to read an NGSIM file.
pub struct ReadOptions {
    /// Skip malformed rows (counted in [`ReadReport`]) instead of failing on the first.
    pub lenient: bool,
    /// Location for files that carry none (the .txt format); guessed from the name if unset.
    pub location: Option<String>,
    /// Stop with an error past this many bytes of (decompressed) text: a bound on memory
    /// where the rows are kept (the browser), whatever a small gzip file unpacks to.
    pub max_text_bytes: Option<u64>,
}

/// What reading one file found.
#[derive(Debug, Clone, Default)]
pub struct ReadReport {
    /// The format found.
    pub format: Option<Format>,
    /// Rows read (kept).
    pub rows: u64,
    /// Rows skipped in lenient mode, and the first few reasons.
    pub skipped: u64,
    /// The first few skipped rows' messages.
    pub first_errors: Vec<String>,
    /// In lenient mode, why reading stopped before the end (a truncated or damaged gzip
    /// stream); the rows before the break are kept.
    pub stopped_early: Option<String>,
}

const KEEP_ERRORS: usize = 5;

/// Largest Frame_ID accepted: NGSIM's are below 20,000 (10 Hz over an hour is 36,000);
/// the bound keeps the per-frame tables of sample preparation small.
pub const MAX_FRAME: u32 = 10_000_000;

/// Most fields a line may have (a row's fields are split into a fixed array).
const MAX_FIELDS: usize = 32;

/// Longest line read, in bytes. NGSIM rows are under 300 bytes and the CSV header under 400;
/// the bound keeps a file without line breaks (a 100 MB line) from being buffered whole.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// What [`read_line_bounded`] found.
enum LineRead {
    End,
    Line,
    /// A line longer than [`MAX_LINE_BYTES`]: its first bytes are in the buffer, the rest
    /// (this many bytes) was skipped.
    TooLong(usize),
}

/// Reads one line (with its line break) into `buf`, at most [`MAX_LINE_BYTES`] of it; the
/// rest of a longer line is read and dropped without being kept.
fn read_line_bounded(input: &mut dyn BufRead, buf: &mut Vec<u8>) -> std::io::Result<LineRead> {
    buf.clear();
    let n = (&mut *input).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', buf)?;
    if n == 0 {
        return Ok(LineRead::End);
    }
    if buf.len() <= MAX_LINE_BYTES || buf.ends_with(b"\n") {
        return Ok(LineRead::Line);
    }
    Ok(LineRead::TooLong(input.skip_until(b'\n')?))
}

/// Column names of the .txt format, in file order (the CSV export uses the same names).
pub const TXT_COLUMNS: [&str; 18] = [
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
];

/// The fields we read: (column name, required). Indices into this table are used below.
const FIELDS: [(&str, bool); 11] = [
    ("Vehicle_ID", true),
    ("Frame_ID", true),
    ("Global_Time", false),
    ("Local_X", true),
    ("Local_Y", true),
    ("v_Length", false),
    ("v_Width", false),
    ("v_Class", false),
    ("v_Vel", false),
    ("Lane_ID", true),
    ("Location", false),
];

/// Field index (0-based) of each of [`FIELDS`] in a line, and the line's field count.
struct Columns {
    index: [Option<usize>; 11],
    count: usize,
    names: Vec<String>,
}

impl Columns {
    fn from_names<S: AsRef<str>>(names: &[S]) -> std::result::Result<Self, String> {
        if names.len() > MAX_FIELDS {
            return Err(format!("the header has {} columns; at most {MAX_FIELDS} are supported", names.len()));
        }
        let mut index = [None; 11];
        for (k, (name, required)) in FIELDS.iter().enumerate() {
            index[k] = names.iter().position(|n| n.as_ref().trim().eq_ignore_ascii_case(name));
            if *required && index[k].is_none() {
                return Err(format!("the header has no {name} column"));
            }
        }
        Ok(Columns { index, count: names.len(), names: names.iter().map(|n| n.as_ref().trim().to_string()).collect() })
    }
}

/// Guess `us-101` / `i-80` from a file name or path, as the public files are named
/// (`us-101-vehicle-trajectory-data/.../trajectories-0750am-0805am.txt`, `i80_...`).
pub fn guess_location(path: &str) -> Option<String> {
    let p = path.to_ascii_lowercase().replace(['-', '_', ' '], "");
    if p.contains("us101") || p.contains("0750am") || p.contains("0805am") || p.contains("0820am") {
        Some("us-101".into())
    } else if p.contains("i80") || p.contains("0400") || p.contains("0500") || p.contains("0515") {
        Some("i-80".into())
    } else {
        None
    }
}

/// Normalised location name: `us-101`, `i-80`, or the file's own text in lower case.
pub fn normalise_location(loc: &str) -> String {
    let l = loc.trim().to_ascii_lowercase();
    match l.replace(['-', '_', ' '], "").as_str() {
        "us101" => "us-101".into(),
        "i80" => "i-80".into(),
        _ => l,
    }
}

/// Read every row of `input` (plain or gzip), calling `sink(location, row)` for each.
/// `name` is used in error messages.
pub fn read_rows<R: Read>(input: R, name: &str, opts: &ReadOptions, mut sink: impl FnMut(&str, Row)) -> Result<ReadReport> {
    let io_err = |e: std::io::Error| Error::Io { path: name.to_string(), error: e };
    let mut buffered = BufReader::with_capacity(1 << 16, input);
    let is_gzip = buffered.fill_buf().map_err(io_err)?.starts_with(&[0x1f, 0x8b]);
    let mut lines: Box<dyn BufRead> =
        if is_gzip { Box::new(BufReader::with_capacity(1 << 16, flate2::bufread::MultiGzDecoder::new(buffered))) } else { Box::new(buffered) };

    let mut report = ReadReport::default();
    let fallback_location = opts.location.as_deref().map(normalise_location).or_else(|| guess_location(name)).unwrap_or_else(|| "unknown".into());
    let mut line = Vec::new();
    let mut line_no = 0u64;
    let mut text_bytes = 0u64;
    let mut columns: Option<Columns> = None;
    let mut csv_location = String::new();
    let mut last_raw_location = String::new();
    loop {
        let read = match read_line_bounded(&mut *lines, &mut line) {
            Ok(r) => r,
            Err(e) if is_gzip => {
                // flate2 reports a cut or damaged stream as an I/O error; say what it means.
                let at = Location { file: name.into(), line: line_no + 1, column: None };
                let what = format!("the gzip data ends early or is damaged ({e}): the file is probably truncated");
                if !opts.lenient || report.format.is_none() {
                    let message = format!("{what}; download it again, or read it leniently (--lenient) to keep the {} rows before the break", report.rows);
                    return Err(Error::Parse { at, message, text: String::new() });
                }
                report.stopped_early = Some(format!("{at}: {what}"));
                break;
            }
            Err(e) => return Err(io_err(e)),
        };
        let at = |line: u64| Location { file: name.into(), line, column: None };
        text_bytes += (line.len() + if let LineRead::TooLong(skipped) = read { skipped } else { 0 }) as u64;
        if let Some(max) = opts.max_text_bytes.filter(|&max| text_bytes > max) {
            let message = format!("the file's text is longer than {} MB, the most read here (read it natively, or cut it up)", max >> 20);
            return Err(Error::Parse { at: at(line_no + 1), message, text: String::new() });
        }
        match read {
            LineRead::End => break,
            LineRead::Line => line_no += 1,
            LineRead::TooLong(_) => {
                line_no += 1;
                let err = Error::Parse {
                    at: at(line_no),
                    message: format!("the line is longer than {MAX_LINE_BYTES} bytes (NGSIM rows are under 300): is this an NGSIM trajectory file?"),
                    text: String::from_utf8_lossy(&line[..80]).into_owned(),
                };
                if columns.is_none() {
                    return Err(err);
                }
                skip_row(opts, &mut report, err)?;
                continue;
            }
        }
        let Ok(text) = std::str::from_utf8(&line) else {
            return Err(Error::Parse { at: at(line_no), message: "the file is not UTF-8 text (is it an NGSIM trajectory file?)".into(), text: String::new() });
        };
        let text = text.trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            continue;
        }
        let cols = match &columns {
            Some(c) => c,
            None => {
                // The first line decides the format.
                let (format, cols) =
                    detect_format(text).map_err(|message| Error::in_line(Location { file: name.into(), line: line_no, column: None }, message, text))?;
                report.format = Some(format);
                columns = Some(cols);
                if format == Format::Csv {
                    continue; // the header
                }
                columns.as_ref().unwrap()
            }
        };
        let csv = report.format == Some(Format::Csv);
        match parse_row(text, csv, cols) {
            Ok((row, loc)) => {
                report.rows += 1;
                let location = match loc {
                    Some(raw) => {
                        if raw != last_raw_location {
                            last_raw_location = raw.to_string();
                            csv_location = normalise_location(raw);
                        }
                        csv_location.as_str()
                    }
                    None => fallback_location.as_str(),
                };
                sink(location, row);
            }
            Err((column, message, found)) => {
                let at = Location { file: name.into(), line: line_no, column: column.map(|c| (c + 1, cols.names.get(c).cloned().unwrap_or_default())) };
                let err = if column.is_some() { Error::Parse { at, message, text: found } } else { Error::in_line(at, message, &found) };
                skip_row(opts, &mut report, err)?;
            }
        }
    }
    if report.format.is_none() {
        return Err(Error::Parse {
            at: Location { file: name.into(), line: line_no.max(1), column: None },
            message: "the file holds no rows".into(),
            text: String::new(),
        });
    }
    Ok(report)
}

/// A malformed row: the error in strict mode; in lenient mode, counted (and its message kept
/// among the first few).
fn skip_row(opts: &ReadOptions, report: &mut ReadReport, err: Error) -> Result<()> {
    if !opts.lenient {
        return Err(err);
    }
    report.skipped += 1;
    if report.first_errors.len() < KEEP_ERRORS {
        report.first_errors.push(err.to_string());
    }
    Ok(())
}

fn detect_format(first: &str) -> std::result::Result<(Format, Columns), String> {
    if first.contains(',') {
        let names: Vec<&str> = first.split(',').collect();
        if !names.iter().any(|n| n.trim().eq_ignore_ascii_case("Vehicle_ID")) {
            return Err("a comma-separated file must start with the NGSIM header (Vehicle_ID,Frame_ID,...)".into());
        }
        Ok((Format::Csv, Columns::from_names(&names)?))
    } else {
        let n = first.split_ascii_whitespace().count();
        if n != TXT_COLUMNS.len() {
            return Err(format!("not an NGSIM file: expected a CSV header or {} whitespace-separated columns, found {n} fields", TXT_COLUMNS.len()));
        }
        Ok((Format::Txt, Columns::from_names(&TXT_COLUMNS)?))
    }
}

type RowError = (Option<usize>, String, String);

/// Parse one data line. Errors carry the 0-based field index, a message and the offending text.
fn parse_row<'a>(text: &'a str, csv: bool, cols: &Columns) -> std::result::Result<(Row, Option<&'a str>), RowError> {
    let mut fields: [&str; MAX_FIELDS] = [""; MAX_FIELDS];
    let mut count = 0usize;
    let mut push = |f: &'a str| {
        if count < fields.len() {
            fields[count] = f;
        }
        count += 1;
    };
    if csv {
        text.split(',').for_each(&mut push);
    } else {
        text.split_ascii_whitespace().for_each(&mut push);
    }
    if count != cols.count {
        return Err((None, format!("expected {} fields, found {count}", cols.count), text.to_string()));
    }
    let get = |k: usize| cols.index[k].map(|i| (i, fields[i].trim()));
    let num = |k: usize, default: f64| -> std::result::Result<f64, RowError> {
        match get(k) {
            None => Ok(default),
            Some((_, "")) if !FIELDS[k].1 => Ok(default),
            Some((i, s)) => match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err((Some(i), "non-finite value".into(), s.to_string())),
                Err(_) => Err((Some(i), "expected a number".into(), s.to_string())),
            },
        }
    };
    let int = |k: usize, max: f64| -> std::result::Result<f64, RowError> {
        let v = num(k, 0.0)?;
        if v < 0.0 || v > max || v.fract() != 0.0 {
            let (i, s) = get(k).unwrap_or((0, ""));
            return Err((Some(i), format!("expected a whole number in 0..={max}"), s.to_string()));
        }
        Ok(v)
    };
    let lane = int(9, 255.0)?;
    if lane < 1.0 {
        let (i, s) = get(9).unwrap();
        return Err((Some(i), "Lane_ID must be at least 1".into(), s.to_string()));
    }
    let row = Row {
        vehicle_id: int(0, u32::MAX as f64)? as u32,
        frame: int(1, MAX_FRAME as f64)? as u32,
        global_time_ms: num(2, 0.0)? as i64,
        x: num(3, 0.0)? as f32,
        y: num(4, 0.0)? as f32,
        length: num(5, 0.0)?.max(0.0) as f32,
        width: num(6, 0.0)?.max(0.0) as f32,
        class: num(7, 0.0)?.clamp(0.0, 255.0) as u8,
        speed: num(8, 0.0)? as f32,
        lane: lane as u8,
    };
    let location = get(10).map(|(_, s)| s).filter(|s| !s.is_empty());
    Ok((row, location))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows_of(text: &str, opts: &ReadOptions) -> Result<(Vec<(String, Row)>, ReadReport)> {
        let mut out = Vec::new();
        let report = read_rows(text.as_bytes(), "t.csv", opts, |l, r| out.push((l.to_string(), r)))?;
        Ok((out, report))
    }

    #[test]
    fn reordered_header_is_read_by_name() {
        let text = "Frame_ID,Vehicle_ID,Local_Y,Local_X,Lane_ID\n7,3,100.5,12.0,2\n";
        let (rows, _) = rows_of(text, &ReadOptions::default()).unwrap();
        assert_eq!(rows[0].1.vehicle_id, 3);
        assert_eq!(rows[0].1.frame, 7);
        assert_eq!(rows[0].1.y, 100.5);
        assert_eq!(rows[0].0, "unknown");
    }
}
