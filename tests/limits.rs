#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The API's limits (mfrbp::api::limits) and the reader's: each refused with an error that
//! says the limit, and none of them reached by buffering the input first. A counting
//! allocator measures the peak heap of each read; the tests take turns so that one test's
//! allocations are not counted in another's.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::sync::Mutex;

use common::{csv_of, Line};
use mfrbp::api::limits::{self, MAX_AGENTS, MAX_HISTORY, MAX_NGSIM_BYTES, MAX_PLAN};
use mfrbp::api::{read_ngsim, AgentInput, Options, Predictor, ReadNgsimOptions, SceneInput};
use mfrbp::ngsim::reader::MAX_LINE_BYTES;
use mfrbp::ngsim::{read_rows, ReadOptions};

struct Counting;
static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc(layout);
        if !p.is_null() {
            let now = NOW.fetch_add(layout.size(), Relaxed) + layout.size();
            PEAK.fetch_max(now, Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        System.dealloc(p, layout);
        NOW.fetch_sub(layout.size(), Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

static TURNS: Mutex<()> = Mutex::new(());

/// `f`'s result and the most heap it held at once beyond what was held before (bytes).
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = NOW.load(Relaxed);
    PEAK.store(before, Relaxed);
    let out = f();
    (out, PEAK.load(Relaxed) - before)
}

const MB: usize = 1 << 20;

/// `head`, then `len` bytes of 'x' with no line break, then `tail`: made as it is read, so
/// the test itself holds none of it.
struct LongLine {
    head: std::io::Cursor<Vec<u8>>,
    left: usize,
    tail: std::io::Cursor<Vec<u8>>,
}

impl Read for LongLine {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.head.read(buf)?;
        if n > 0 {
            return Ok(n);
        }
        if self.left > 0 {
            let n = buf.len().min(self.left);
            buf[..n].fill(b'x');
            self.left -= n;
            return Ok(n);
        }
        self.tail.read(buf)
    }
}

fn long_line(head: &str, len: usize, tail: &str) -> LongLine {
    LongLine { head: std::io::Cursor::new(head.as_bytes().to_vec()), left: len, tail: std::io::Cursor::new(tail.as_bytes().to_vec()) }
}

#[test]
fn a_100_mb_line_is_refused_without_being_buffered() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let good = csv_of(&[Line::new(1, 1, 1.0, 1.0, 1)]);
    let row2 = Line::new(1, 2, 1.0, 2.0, 1).csv();
    let strict = ReadOptions::default();
    let (result, peak) = peak_of(|| read_rows(long_line(&good, 100 * MB, "\n"), "long.csv", &strict, |_, _| {}));
    let e = result.unwrap_err().to_string();
    assert!(e.starts_with(&format!("long.csv:3: the line is longer than {MAX_LINE_BYTES} bytes")), "{e}");
    assert!(peak < 2 * MB, "reading a 100 MB line held {peak} bytes");
    // Lenient: the line is skipped and counted, the rows around it kept.
    let lenient = ReadOptions { lenient: true, ..Default::default() };
    let (result, peak) = peak_of(|| read_rows(long_line(&good, 100 * MB, &format!("\n{row2}\n")), "long.csv", &lenient, |_, _| {}));
    let report = result.unwrap();
    assert_eq!((report.rows, report.skipped), (2, 1));
    assert!(peak < 2 * MB, "skipping a 100 MB line held {peak} bytes");
    // A first line that long is no NGSIM file, lenient or not.
    let e = read_rows(long_line("", 100 * MB, ""), "blob.txt", &lenient, |_, _| {}).unwrap_err().to_string();
    assert!(e.starts_with("blob.txt:1: the line is longer than"), "{e}");
}

#[test]
fn a_line_at_the_limit_is_read() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    // A row padded with spaces to exactly MAX_LINE_BYTES before its line break.
    let text = csv_of(&[Line::new(1, 1, 1.0, 1.0, 1)]);
    let row = Line::new(1, 2, 1.0, 2.0, 1).csv();
    let padded = format!("{text}{row}{}\n", " ".repeat(MAX_LINE_BYTES - row.len()));
    let report = read_rows(padded.as_bytes(), "t.csv", &ReadOptions::default(), |_, _| {}).unwrap();
    assert_eq!(report.rows, 2);
}

#[test]
fn read_ngsim_refuses_a_file_over_its_limit_before_reading_it() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let e = limits::check_ngsim_bytes(MAX_NGSIM_BYTES + 1, "big.csv").unwrap_err().to_string();
    assert_eq!(e, "big.csv: the file is 512.0 MB; readNgsim takes at most 512 MB (read it natively, e.g. `mfrbp export-scenes`)");
    // Zeroed pages are not touched until written: the check is what this costs.
    let big = vec![0u8; MAX_NGSIM_BYTES + 100 * (1 << 20)];
    let e = read_ngsim(&big, "big.csv", &ReadNgsimOptions::default()).unwrap_err().to_string();
    assert!(e.starts_with("big.csv: the file is 612.0 MB; readNgsim takes at most 512 MB"), "{e}");
}

#[test]
fn a_gzip_bomb_stops_at_the_text_limit() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    // 1.1 GB of 1 MB lines in about 1 MB of gzip, read leniently (so the long lines are
    // skipped, not fatal): readNgsim stops at 1 GB of text, holding a few MB at most.
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(csv_of(&[Line::new(1, 1, 1.0, 1.0, 1)]).as_bytes()).unwrap();
    let mut line = vec![b'x'; MB];
    line[MB - 1] = b'\n';
    for _ in 0..1100 {
        z.write_all(&line).unwrap();
    }
    let bomb = z.finish().unwrap();
    drop(line);
    assert!(bomb.len() < 4 * MB, "{} bytes of gzip", bomb.len());
    let o = ReadNgsimOptions { lenient: true, ..Default::default() };
    let (result, peak) = peak_of(|| read_ngsim(&bomb, "bomb.csv.gz", &o));
    let e = result.unwrap_err().to_string();
    assert!(e.contains("the file's text is longer than 1024 MB"), "{e}");
    assert!(peak < 4 * MB, "reading the gzip bomb held {peak} bytes");
}

fn json_scene(agents: usize, points: usize) -> String {
    let history = vec!["[1.8,0]"; points].join(",");
    let agents: Vec<String> = (0..agents).map(|i| format!(r#"{{"id":{},"history":[{history}]}}"#, i + 1)).collect();
    format!(r#"{{"agents":[{}]}}"#, agents.join(","))
}

fn scene_error(json: &str) -> String {
    limits::deserialize::<SceneInput, _>(&mut serde_json::Deserializer::from_str(json), "scene").map(drop).unwrap_err().to_string()
}

#[test]
fn scenes_are_bounded_as_they_are_read() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let ok = limits::deserialize::<SceneInput, _>(&mut serde_json::Deserializer::from_str(&json_scene(MAX_AGENTS, 16)), "scene").unwrap();
    assert_eq!(ok.agents.len(), MAX_AGENTS);
    // (serde_json adds where in the text; serde_wasm_bindgen has no text to point into.)
    assert!(scene_error(&json_scene(MAX_AGENTS + 1, 16)).starts_with("scene.agents: more than 1000 agents: at most 1000 are accepted at line 1"));
    assert!(scene_error(&json_scene(1, MAX_HISTORY + 1)).starts_with("scene.agents[0].history: more than 31 history points: at most 31 are accepted"));
    // A history of a million points is refused at its 32nd: the rest is never kept.
    let huge = json_scene(1, 1_000_000);
    let (e, peak) = peak_of(|| scene_error(&huge));
    assert!(e.contains("more than 31 history points"), "{e}");
    assert!(peak < 64 * 1024, "refusing a 1,000,000-point history held {peak} bytes");
    // Every error names where in the scene it is.
    assert_eq!(
        scene_error(r#"{"agents":[{"id":1,"history":[[1,"a"]]}]}"#),
        "scene.agents[0].history[0][1]: invalid type: string \"a\", expected f32 at line 1 column 36"
    );
    assert!(scene_error(r#"{"agents":[{"id":-1,"history":[]}]}"#).starts_with("scene.agents[0].id: invalid value"));
}

#[test]
fn plans_are_bounded_as_they_are_read() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let options = |points: usize| format!(r#"{{"configuration":"planning","ego":1,"rangeM":60,"plan":[{}]}}"#, vec!["[1.8,4]"; points].join(","));
    let read = |json: &str| limits::deserialize::<Options, _>(&mut serde_json::Deserializer::from_str(json), "options");
    let points = |o: Options| match o.plan {
        Some(mfrbp::api::PlanInput::Points { points }) => points.len(),
        other => panic!("not a plan of points: {other:?}"),
    };
    assert_eq!(points(read(&options(MAX_PLAN)).unwrap()), MAX_PLAN);
    let msg = read(&options(MAX_PLAN + 1)).unwrap_err().to_string();
    assert!(msg.starts_with("options.plan: plan (an array of [x, y] points): more than 25 plan points: at most 25 are accepted"), "{msg}");
    let object =
        format!(r#"{{"configuration":"planning","ego":1,"rangeM":60,"plan":{{"kind":"points","points":[{}]}}}}"#, vec!["[1.8,4]"; MAX_PLAN + 1].join(","));
    let msg = read(&object).unwrap_err().to_string();
    assert!(msg.contains("more than 25 plan points: at most 25 are accepted"), "{msg}");
    assert!(read(r#"{"configuration":"rbp"}"#).unwrap().plan.is_none(), "the plan stays optional");
}

#[test]
fn a_scene_built_in_rust_is_bounded_too() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let agent = |id| AgentInput { id, history: vec![[1.8, 0.0]; 16], lane: None, length: None, width: None, future: None };
    let scene = SceneInput { agents: (0..MAX_AGENTS as u32 + 1).map(agent).collect(), frame: 0, lanes: None };
    let o: Options = serde_json::from_str(r#"{"configuration":"rbp"}"#).unwrap();
    let e = Predictor::embedded().unwrap().predict(&scene, &o).unwrap_err().to_string();
    assert_eq!(e, "the scene has 1001 agents: at most 1000 are accepted");
}

/// Found while writing the fuzz targets: a 1 kB file of 20 recordings (Global_Time an hour
/// apart), each a vehicle at Frame_ID 0 and 10,000,000, made readNgsim count vehicles frame
/// by frame: two 80 MB tables and seconds per recording. Now the window comes from the
/// tracks' ends.
#[test]
fn far_apart_frame_ids_are_read_without_a_table_per_frame() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz/read_ngsim/finding-far-apart-frames")).unwrap();
    let csv = &bytes[6..]; // after the fuzz target's option bytes
    let o = ReadNgsimOptions { max_seconds: Some(120.0), ..Default::default() };
    let (replays, peak) = peak_of(|| read_ngsim(csv, "far.csv", &o).unwrap());
    assert_eq!(replays.len(), 20);
    assert!(replays.iter().all(|r| r.frames == 1200 && r.vehicles.len() == 1), "{:?}", replays.iter().map(|r| r.frames).collect::<Vec<_>>());
    assert!(peak < 4 * MB, "reading 20 recordings of 10,000,000 frames held {peak} bytes");
}

/// Found while writing the fuzz targets: locations were found by a linear search (a file
/// naming a new one per row took quadratic time) and numbered in 16 bits, so the 65,537th
/// location of a file took the first one's name.
#[test]
fn seventy_thousand_locations_keep_their_names() {
    let _turn = TURNS.lock().unwrap_or_else(|e| e.into_inner());
    let lines: Vec<String> = (0..70_000).map(|i| Line::new(i + 1, 1, 1.0, 1.0, 1).csv().replace("us-101", &format!("site-{i}"))).collect();
    let text = common::csv_file(&lines);
    let (recordings, _) = mfrbp::ngsim::read_recordings(text.as_bytes(), "sites.csv", &ReadOptions::default()).unwrap();
    assert_eq!(recordings.len(), 70_000);
    for r in &recordings {
        let id = r.tracks[0].vehicle_id;
        assert_eq!(r.location, format!("site-{}", id - 1), "vehicle {id}");
    }
}
