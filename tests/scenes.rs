#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! prepare() and scenes: one sample per row with a 3 s history, futures masked at track
//! ends, each scene the histories and futures of one frame with the grids Scene::new
//! computes, subsets; and every Scene::new error naming the agent and frame.

mod common;

use common::{csv_of, recording_of, synthetic, Line};
use mfrbp::ngsim::samples::{maneuver, EMPTY, FUT_LEN, HIST_FRAMES, HIST_LEN, STEP};
use mfrbp::ngsim::{prepare, Agent, Scene};

/// An agent standing at (x, y) for its whole history, with no future.
fn agent(id: u32, lane: u8, y: f32) -> Agent {
    Agent { id, lane, length: 15.0, width: 6.0, hist: [[6.0, y]; HIST_LEN], fut: Vec::new(), maneuver: None, split: None }
}

fn scene_error(agents: Vec<Agent>) -> String {
    Scene::new(7, agents).expect_err("invalid scene").to_string()
}

// ---------------------------------------------------------------------------------------
// prepare() and scenes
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
    let cells =
        |sc: &Scene, i: usize| sc.grid(i).iter().enumerate().filter(|(_, &a)| a != EMPTY).map(|(c, &a)| (c, sc.agents[a as usize].id)).collect::<Vec<_>>();
    assert_eq!(cells(&sc, 0), vec![(20, 2), (32, 3)]);
    let sub = sc.subset(&[0, 2]).unwrap();
    assert_eq!(cells(&sub, 0), vec![(32, 3)]);
    assert_eq!(sub.index_of(3), Some(1));
    assert_eq!(sub.index_of(2), None);
}

// ---------------------------------------------------------------------------------------
// Scene::new errors
// ---------------------------------------------------------------------------------------

#[test]
fn scene_new_errors_name_the_agent_and_frame() {
    let with = |f: &dyn Fn(&mut Agent)| {
        let mut a = agent(4, 2, 50.0);
        f(&mut a);
        vec![agent(1, 1, 0.0), a]
    };
    assert_eq!(scene_error(vec![]), "scene at frame 7 has no agents");
    assert_eq!(scene_error(vec![agent(3, 1, 0.0), agent(1, 1, 9.0), agent(3, 2, 5.0)]), "scene at frame 7: agent id 3 appears twice");
    assert_eq!(scene_error(with(&|a| a.hist[2][1] = f32::NAN)), "scene at frame 7, agent 4: history point 2 is not finite");
    assert_eq!(scene_error(with(&|a| a.hist[15][0] = f32::INFINITY)), "scene at frame 7, agent 4: history point 15 is not finite");
    assert_eq!(scene_error(with(&|a| a.lane = 0)), "scene at frame 7, agent 4: lane must be at least 1 (1 = leftmost)");
    assert_eq!(scene_error(with(&|a| a.fut = vec![[0.0, 1.0]; 26])), "scene at frame 7, agent 4: future has 26 points; at most 25");
    assert_eq!(scene_error(with(&|a| a.fut = vec![[0.0, 1.0], [f32::NAN, 1.0]])), "scene at frame 7, agent 4: future point 1 is not finite");
    assert_eq!(scene_error(with(&|a| a.length = f32::NAN)), "scene at frame 7, agent 4: length and width must be finite");
    // 25 future points is allowed.
    assert!(Scene::new(7, with(&|a| a.fut = vec![[0.0, 1.0]; 25])).is_ok());
}
