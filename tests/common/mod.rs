//! Scenes made in code for the tests.
#![allow(dead_code)]

use mfrbp::ngsim::samples::HIST_LEN;
use mfrbp::ngsim::{Agent, Scene};

/// An agent driving at a constant velocity (feet per 5 Hz step), at `pos` now.
pub fn cv_agent(id: u32, lane: u8, pos: [f32; 2], v: [f32; 2]) -> Agent {
    let back = |k: usize| (HIST_LEN - 1 - k) as f32;
    Agent {
        id,
        lane,
        length: 15.0,
        width: 6.0,
        hist: std::array::from_fn(|k| [pos[0] - v[0] * back(k), pos[1] - v[1] * back(k)]),
        fut: Vec::new(),
        maneuver: None,
        split: None,
    }
}

/// A small deterministic pseudo-random number in [0, 1).
pub fn noise(seed: u32) -> f32 {
    let x = seed.wrapping_mul(2_654_435_761).rotate_left(13) ^ 0x9e37_79b9;
    (x % 10_000) as f32 / 10_000.0
}

/// `n` agents on 5 lanes, spaced so that most have several neighbours, with a little
/// curvature in their histories so that the encoders see more than straight lines.
pub fn traffic(n: usize) -> Scene {
    let agents = (0..n)
        .map(|i| {
            let lane = (i % 5) as u8 + 1;
            let y = 40.0 * (i / 5) as f32 + 13.0 * noise(i as u32);
            let x = 12.0 * lane as f32 - 6.0 + 2.0 * noise(i as u32 + 99);
            let mut a = cv_agent(100 + i as u32, lane, [x, y], [0.3 * (noise(i as u32 + 7) - 0.5), 8.0 + 4.0 * noise(i as u32 + 3)]);
            for (k, p) in a.hist.iter_mut().enumerate() {
                p[0] += 0.02 * (k as f32 - 15.0).powi(2) * (noise(i as u32 + 11) - 0.5);
            }
            a
        })
        .collect();
    Scene::new(0, agents).expect("a valid scene")
}
