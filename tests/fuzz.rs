#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! The fuzz targets (fuzz/src/targets.rs) on stable: every committed corpus seed and past
//! finding (tests/fuzz/<target>/) replayed through the same code cargo-fuzz runs. Ignored:
//! `random_inputs`, the stable engine tests/fuzz.sh falls back to without a nightly toolchain
//! (random mutations of the seeds for FUZZ_SECONDS per target), and `write_seeds`, which made
//! the synthetic seeds.

mod common;
#[path = "../fuzz/src/targets.rs"]
mod targets;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{csv_of, gzip, txt_of, Line};
use mfrbp::api::{AgentInput, SceneInput};
use mfrbp::rng::Rng;

type Target = fn(&[u8]);
const TARGETS: [(&str, Target); 3] = [("reader", targets::reader), ("read_ngsim", targets::read_ngsim), ("predict", targets::predict)];

fn dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz").join(target)
}

/// The committed inputs of a target: its corpus seeds and its findings (kept in the same folder).
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir(target)).map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect()).unwrap_or_default();
    files.sort();
    files.into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
}

#[test]
fn every_seed_and_past_finding_runs_clean() {
    for (target, run) in TARGETS {
        let inputs = inputs(target);
        assert!(inputs.len() >= 4, "tests/fuzz/{target}/ holds {} inputs: run `cargo test --test fuzz -- --ignored write_seeds`", inputs.len());
        for (path, data) in inputs {
            if catch_unwind(|| run(&data)).is_err() {
                panic!("{target}: {} fails (reproduce: cargo +nightly fuzz run {target} {})", path.display(), path.display());
            }
        }
    }
}

/// One random change of `data`: a byte set, bytes inserted, removed or repeated, a splice
/// with another input, or a special token written in (a number, a separator, a line break).
fn mutate(rng: &mut Rng, data: &mut Vec<u8>, other: &[u8]) {
    const TOKENS: [&[u8]; 12] = [b",", b"\n", b" ", b"nan", b"-0", b"1e39", b"4294967296", b"-1", b"\xff", b"\r\n", b"0", b"99999999999"];
    let at = rng.below(data.len() + 1);
    match rng.below(6) {
        0 if !data.is_empty() => {
            let i = at.min(data.len() - 1);
            data[i] = rng.next_u64() as u8;
        }
        1 => data.splice(at..at, (0..1 + rng.below(8)).map(|_| rng.next_u64() as u8)).for_each(drop),
        2 if at < data.len() => data.drain(at..(at + 1 + rng.below(16)).min(data.len())).for_each(drop),
        3 if at < data.len() => {
            let end = (at + 1 + rng.below(64)).min(data.len());
            let piece = data[at..end].to_vec();
            data.splice(at..at, piece).for_each(drop);
        }
        4 if !other.is_empty() => {
            let from = rng.below(other.len());
            data.truncate(at);
            data.extend_from_slice(&other[from..]);
        }
        _ => data.splice(at..at, TOKENS[rng.below(TOKENS.len())].iter().copied()).for_each(drop),
    }
}

/// The stable engine: random mutations of the committed inputs for FUZZ_SECONDS (default 30)
/// per target. A failing input is written to fuzz/artifacts/<target>/ and fails the test.
#[test]
#[ignore]
fn random_inputs() {
    let seconds: u64 = std::env::var("FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(30);
    let only = std::env::var("FUZZ_TARGET").ok();
    std::panic::set_hook(Box::new(|_| {})); // the failing input is reported below
    for (target, run) in TARGETS.into_iter().filter(|(t, _)| only.as_deref().is_none_or(|o| o == *t)) {
        let seeds: Vec<Vec<u8>> = inputs(target).into_iter().map(|(_, d)| d).collect();
        let mut rng = Rng::new(Instant::now().elapsed().as_nanos() as u64 ^ 0x5eed);
        let (start, mut runs, mut slowest) = (Instant::now(), 0u64, Duration::ZERO);
        while start.elapsed() < Duration::from_secs(seconds) {
            let mut data = seeds[rng.below(seeds.len())].clone();
            for _ in 0..1 + rng.below(8) {
                let other = rng.below(seeds.len());
                mutate(&mut rng, &mut data, &seeds[other]);
            }
            let t = Instant::now();
            let ok = catch_unwind(AssertUnwindSafe(|| run(&data))).is_ok();
            slowest = slowest.max(t.elapsed());
            runs += 1;
            if !ok {
                let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/artifacts").join(target);
                std::fs::create_dir_all(&out).unwrap();
                let path = out.join(format!("crash-{runs}"));
                std::fs::write(&path, &data).unwrap();
                let _ = std::panic::take_hook();
                panic!("{target}: a finding, written to {}", path.display());
            }
        }
        println!("{target}: {runs} random inputs in {seconds} s, none failed; slowest {} ms", slowest.as_millis());
    }
    let _ = std::panic::take_hook();
}

/// A reader/read_ngsim input: the option bytes the targets read first, then the file.
fn file_input(name: usize, options: &[u8], gzip_it: bool, body: &[u8]) -> Vec<u8> {
    let mut v = vec![name as u8];
    v.extend_from_slice(options);
    v.push(gzip_it as u8);
    v.push(0); // cut nothing off the gzip stream
    v.extend_from_slice(body);
    v
}

/// Writes the synthetic seeds into tests/fuzz/<target>/ (no NGSIM rows: made in code).
#[test]
#[ignore]
fn write_seeds() {
    let lines =
        |n: u32| -> Vec<Line> { (0..n).flat_map(|f| (1..=3).map(move |id| Line::new(id, f + 1, 6.0 + 12.0 * id as f32, 40.0 * f as f32, id as u8))).collect() };
    let csv = csv_of(&lines(12));
    let txt = txt_of(&lines(12));
    let mixed = csv_of(&[Line::new(1, 1, 1.0, 1.0, 1), Line::new(1, 2, 1.0, 2.0, 1).at("i-80").epoch(common::T0 + 3_600_000), Line::new(1, 1, 1.0, 1.0, 1)]);
    // (seed name, file name index, gzip it, file bytes)
    let files: [(&str, usize, bool, Vec<u8>); 6] = [
        ("csv", 0, false, csv.clone().into_bytes()),
        ("txt", 1, false, txt.clone().into_bytes()),
        ("csv-gzip", 0, true, csv.clone().into_bytes()),
        ("txt-gzip-file", 2, false, gzip(txt.as_bytes())),
        ("mixed-periods", 0, false, mixed.into_bytes()),
        ("bad-row-lenient", 0, false, format!("{csv}1,2,x\n").into_bytes()),
    ];
    for target in ["reader", "read_ngsim"] {
        let d = dir(target);
        std::fs::create_dir_all(&d).unwrap();
        for (name, file_name, gz, body) in &files {
            // reader: location, lenient, text limit; read_ngsim: maxSeconds, location, lenient.
            let mut opts = vec![0; 3];
            if *name == "bad-row-lenient" {
                opts[if target == "reader" { 1 } else { 2 }] = 1;
            }
            std::fs::write(d.join(format!("seed-{name}")), file_input(*file_name, &opts, *gz, body)).unwrap();
        }
    }
    // Six vehicles on three lanes at 20 m/s, as the JS API's JSON.
    let agents = (0..6u32)
        .map(|i| {
            let x = 3.66 * (i % 3 + 1) as f32 - 1.83;
            let history = (0..16).map(|k| [x, 15.0 * (i / 3) as f32 + 4.0 * (k as f32 - 15.0)]).collect();
            AgentInput { id: i + 1, history, lane: Some(i as u8 % 3 + 1), length: Some(4.5), width: Some(1.8), future: None }
        })
        .collect();
    let scene = serde_json::to_string(&SceneInput { agents, frame: 0, lanes: None }).unwrap();
    let d = dir("predict");
    std::fs::create_dir_all(&d).unwrap();
    for (name, options) in [
        ("rbp", r#"{"configuration":"rbp"}"#),
        ("mfrbp", r#"{"configuration":"mfrbp","ego":2,"rangeM":60,"maxLevel":2}"#),
        ("planning", r#"{"configuration":"planning","ego":2,"rangeM":60,"plan":[[5.49,4],[5.49,8]],"allModes":true}"#),
    ] {
        std::fs::write(d.join(format!("seed-json-{name}")), format!("\x01{scene}\0{options}")).unwrap();
    }
    // Structured inputs: the first byte even, then the generator's choices.
    let mut rng = Rng::new(7);
    for k in 0..4 {
        let bytes: Vec<u8> = std::iter::once(0).chain((0..96).map(|_| rng.next_u64() as u8)).collect();
        std::fs::write(d.join(format!("seed-structured-{k}")), bytes).unwrap();
    }
}
