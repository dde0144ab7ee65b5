#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs readNgsim under wasm-pack
//! Replays (what the web page shows) from NGSIM bytes: metres, lanes, the busiest window,
//! errors; and a scene built from a replay the page's way equals the library's scene.

use mfrbp::api::{read_ngsim, scene_of, AgentInput, ReadNgsimOptions, SceneInput};
use mfrbp::ngsim::{prepare, read_recordings, ReadOptions, Replay};
use mfrbp::synth::{csv_bytes, SynthConfig};
use mfrbp::units::M_PER_FT;

fn synthetic(rows: u64) -> Vec<u8> {
    csv_bytes(&SynthConfig { rows, location: "us-101".into(), ..Default::default() })
}

#[test]
fn replays_are_in_metres_with_ordered_lanes() {
    let bytes = synthetic(20_000);
    let replays = read_ngsim(&bytes, "synth.csv", &ReadNgsimOptions::default()).unwrap();
    assert_eq!(replays.len(), 1);
    let r = &replays[0];
    let (recs, _) = read_recordings(&bytes[..], "synth.csv", &ReadOptions::default()).unwrap();
    let rec = &recs[0];
    let (lo, hi) = rec.frame_range().unwrap();
    assert_eq!((r.first_frame, r.frames), (lo, hi - lo + 1), "no window asked: the whole recording");
    assert_eq!(r.vehicles.len(), rec.tracks.len());
    for (v, t) in r.vehicles.iter().zip(&rec.tracks) {
        assert_eq!((v.id, v.start, v.x.len()), (t.vehicle_id, t.first_frame - lo, t.len()));
        for i in [0, t.len() / 2, t.len() - 1] {
            assert!((v.x[i] - t.x[i] * M_PER_FT).abs() <= 0.005 && (v.y[i] - t.y[i] * M_PER_FT).abs() <= 0.005);
            assert_eq!(v.lane[i], t.lane[i]);
        }
    }
    // Synthetic lanes are 12 ft = 3.66 m wide, centred at 6 ft + 12 ft per lane.
    assert_eq!(r.lanes.len(), 6);
    for (k, l) in r.lanes.iter().enumerate() {
        assert_eq!(l.id as usize, k + 1);
        assert!(l.left < l.center && l.center < l.right, "{l:?}");
        assert!((l.right - l.left - 12.0 * M_PER_FT).abs() < 0.1, "{l:?}");
        if k > 0 {
            assert_eq!(l.left, r.lanes[k - 1].right, "lanes share their edges");
        }
    }
}

#[test]
fn a_window_keeps_the_busiest_seconds() {
    let bytes = synthetic(20_000);
    let all = &read_ngsim(&bytes, "synth.csv", &ReadNgsimOptions::default()).unwrap()[0];
    let w = &read_ngsim(&bytes, "synth.csv", &ReadNgsimOptions { max_seconds: Some(10.0), ..Default::default() }).unwrap()[0];
    assert_eq!(w.frames, 100);
    // Vehicle-frames of every 100-frame window of the whole replay: the chosen one is the max.
    let per_frame = |r: &Replay, f: u32| r.vehicles.iter().filter(|v| f >= v.start && f < v.start + v.x.len() as u32).count();
    let window = |s: u32| (s..s + 100).map(|f| per_frame(all, f)).sum::<usize>();
    let best = (0..=all.frames - 100).map(window).max().unwrap();
    let chosen = w.first_frame - all.first_frame;
    assert_eq!(window(chosen), best);
    assert_eq!((0..100).map(|f| per_frame(w, f)).sum::<usize>(), best);
    for v in &w.vehicles {
        assert!(v.start + v.x.len() as u32 <= w.frames && !v.x.is_empty());
    }
}

#[test]
fn bad_input_names_what_is_wrong() {
    let bytes = synthetic(2_000);
    for (s, want) in [(0.0, "maxSeconds"), (-3.0, "maxSeconds"), (f32::NAN, "maxSeconds")] {
        let e = read_ngsim(&bytes, "a.csv", &ReadNgsimOptions { max_seconds: Some(s), ..Default::default() }).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
    let header_only = &bytes[..bytes.iter().position(|&b| b == b'\n').unwrap() + 1];
    let e = read_ngsim(header_only, "empty.csv", &ReadNgsimOptions::default()).unwrap_err().to_string();
    assert!(e.contains("empty.csv") && e.contains("no trajectory rows"), "{e}");
    let mut broken = bytes.clone();
    let third_line = broken.iter().enumerate().filter(|(_, &b)| b == b'\n').nth(1).unwrap().0 + 1;
    broken.splice(third_line..third_line + 1, b"x".iter().copied());
    let e = read_ngsim(&broken, "broken.csv", &ReadNgsimOptions::default()).unwrap_err().to_string();
    assert!(e.starts_with("broken.csv:3:"), "{e}");
    let ok = read_ngsim(&broken, "broken.csv", &ReadNgsimOptions { lenient: true, ..Default::default() });
    assert!(ok.is_ok(), "lenient reading skips the row");
}

/// The web page's way: every vehicle with 3 s of track at frame `f`, 31 points at 10 Hz.
fn page_scene(r: &Replay, f: u32) -> SceneInput {
    let agents = r
        .vehicles
        .iter()
        .filter(|v| f >= v.start + 30 && f < v.start + v.x.len() as u32)
        .map(|v| {
            let i = (f - v.start) as usize;
            AgentInput {
                id: v.id,
                history: (i - 30..=i).map(|k| [v.x[k], v.y[k]]).collect(),
                lane: Some(v.lane[i]),
                length: Some(v.length),
                width: Some(v.width),
                ..Default::default()
            }
        })
        .collect();
    SceneInput { agents, frame: r.first_frame + f, ..Default::default() }
}

#[test]
fn a_scene_from_a_replay_equals_the_librarys_scene() {
    let bytes = synthetic(20_000);
    let r = &read_ngsim(&bytes, "synth.csv", &ReadNgsimOptions::default()).unwrap()[0];
    let (mut recs, _) = read_recordings(&bytes[..], "synth.csv", &ReadOptions::default()).unwrap();
    let p = prepare(recs.remove(0));
    let mut checked = 0;
    for f in (40..r.frames).step_by(97) {
        let Some(k) = p.scene_at(r.first_frame + f) else { continue };
        let lib = p.scene(k);
        let page = scene_of(&page_scene(r, f)).unwrap();
        assert_eq!(page.agents.len(), lib.agents.len(), "frame {f}");
        for (a, b) in page.agents.iter().zip(&lib.agents) {
            assert_eq!((a.id, a.lane), (b.id, b.lane));
            for (p, q) in a.hist.iter().zip(&b.hist) {
                // Centimetre rounding of the replay: 0.005 m = 0.016 ft.
                assert!((p[0] - q[0]).abs() < 0.02 && (p[1] - q[1]).abs() < 0.02, "frame {f} agent {}: {p:?} vs {q:?}", a.id);
            }
        }
        checked += 1;
    }
    assert!(checked > 3, "{checked} frames compared");
}

#[test]
fn the_committed_default_scene_is_simulated_traffic_under_1_mb() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/www/default-scene/us101-simulated-36s-seed1.csv.gz");
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.len() < 1_000_000, "{} bytes", bytes.len());
    let replays = read_ngsim(&bytes, "us101-simulated-36s-seed1.csv.gz", &ReadNgsimOptions::default()).unwrap();
    assert_eq!(replays.len(), 1);
    let r = &replays[0];
    assert!(r.simulated && r.location == "us-101");
    assert!(r.vehicles.len() > 100 && r.frames >= 300, "{} vehicles, {} frames", r.vehicles.len(), r.frames);
    // A scene of it predicts like any other.
    let scene = page_scene(r, r.frames / 2);
    assert!(scene.agents.len() > 10);
    let opts = serde_json::from_str(r#"{"configuration":"rbp"}"#).unwrap();
    let out = mfrbp::api::Predictor::embedded().unwrap().predict(&scene, &opts).unwrap();
    assert_eq!(out.len(), scene.agents.len());
}
