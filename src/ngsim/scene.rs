//! A scene: the agents present at one frame with their 3 s histories (and their ground-truth
//! futures where known). The input of the scheduler, the evaluation and the web page.
//!
//! Only agents with a full 3 s history are in a scene: no policy can predict the others,
//! and the reference drops them as neighbours too.

use serde::{Deserialize, Serialize};

use super::samples::{neighbour_grid, Grid, Maneuver, Prepared, Split};
use crate::error::{Error, Result};
use crate::units::{FUT_LEN, HIST_LEN, STEP};

/// Positions are NGSIM's road-following frame in feet: x lateral (right), y longitudinal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Agent {
    /// Vehicle id.
    pub id: u32,
    /// NGSIM Lane_ID (1 = leftmost).
    pub lane: u8,
    /// Feet; 0 where unknown.
    pub length: f32,
    /// Feet; 0 where unknown.
    pub width: f32,
    /// 5 Hz, oldest first; the last point is the current position.
    pub hist: [[f32; 2]; HIST_LEN],
    /// Ground-truth 5 Hz future (t+0.2 s ...), up to 25 points; empty where unknown.
    #[serde(default)]
    pub fut: Vec<[f32; 2]>,
    #[serde(default)]
    /// Maneuver labels, where the data gives them.
    pub maneuver: Option<Maneuver>,
    #[serde(default)]
    /// The vehicle's split, for scenes from NGSIM data.
    pub split: Option<Split>,
}

impl Agent {
    /// The current position (the last history point), feet.
    pub fn position(&self) -> [f32; 2] {
        self.hist[HIST_LEN - 1]
    }
}

#[derive(Debug, Clone, PartialEq)]
/// The agents at one frame, each with its neighbour grid: what the policies predict.
pub struct Scene {
    /// NGSIM Frame_ID (or the caller's frame number).
    pub frame: u32,
    /// The agents, ids unique.
    pub agents: Vec<Agent>,
    grid: Vec<Grid>,
}

impl Scene {
    /// Checks the agents (at least one, unique ids, finite values, lanes >= 1, futures of at
    /// most 25 points) and computes every agent's neighbour grid.
    pub fn new(frame: u32, agents: Vec<Agent>) -> Result<Self> {
        if agents.is_empty() {
            return Err(Error::invalid(format!("scene at frame {frame} has no agents")));
        }
        if agents.len() >= super::samples::EMPTY as usize {
            return Err(Error::invalid(format!("scene at frame {frame} has {} agents; at most 65534", agents.len())));
        }
        let mut ids: Vec<u32> = agents.iter().map(|a| a.id).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::invalid(format!("scene at frame {frame}: agent id {} appears twice", w[0])));
        }
        for a in &agents {
            let bad = |what: &str| Error::invalid(format!("scene at frame {frame}, agent {}: {what}", a.id));
            if a.lane == 0 {
                return Err(bad("lane must be at least 1 (1 = leftmost)"));
            }
            if let Some(k) = a.hist.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
                return Err(bad(&format!("history point {k} is not finite")));
            }
            if let Some(k) = a.fut.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
                return Err(bad(&format!("future point {k} is not finite")));
            }
            if a.fut.len() > FUT_LEN {
                return Err(bad(&format!("future has {} points; at most {FUT_LEN}", a.fut.len())));
            }
            if a.maneuver.is_some_and(|m| m.lat > 2 || m.lon > 1) {
                return Err(bad("maneuver lat must be 0..=2 and lon 0..=1"));
            }
            if !a.length.is_finite() || !a.width.is_finite() {
                return Err(bad("length and width must be finite"));
            }
        }
        let keys: Vec<(u32, u8, f32)> = agents.iter().map(|a| (a.id, a.lane, a.position()[1])).collect();
        let grid = neighbour_grid(&keys);
        Ok(Scene { frame, agents, grid })
    }

    /// Neighbour grid of agent `i`: per cell, the index of the neighbour or [`EMPTY`](super::samples::EMPTY).
    pub fn grid(&self, i: usize) -> &Grid {
        &self.grid[i]
    }

    /// Number of agents.
    pub fn len(&self) -> usize {
        self.agents.len()
    }

    /// Whether there are no agents (never, for a scene [`Scene::new`] made).
    pub fn is_empty(&self) -> bool {
        self.agents.is_empty()
    }

    /// The index of the agent with vehicle id `id`.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.agents.iter().position(|a| a.id == id)
    }

    /// The scene restricted to the agents `keep` (indices); grids are recomputed, so the
    /// dropped agents vanish from every neighbourhood.
    pub fn subset(&self, keep: &[usize]) -> Result<Scene> {
        Scene::new(self.frame, keep.iter().map(|&i| self.agents[i].clone()).collect())
    }
}

impl Prepared {
    /// The `k`-th scene of this recording, with ground truth and splits.
    pub fn scene(&self, k: usize) -> Scene {
        let r = self.scenes[k];
        let agents: Vec<Agent> = self.samples[r.start as usize..(r.start + r.len) as usize]
            .iter()
            .map(|s| {
                let t = self.track_of(s);
                let row = s.row as usize;
                let point = |i: usize| [t.x[i], t.y[i]];
                Agent {
                    id: t.vehicle_id,
                    lane: t.lane[row],
                    length: t.length,
                    width: t.width,
                    hist: std::array::from_fn(|h| point(row + h * STEP - (HIST_LEN - 1) * STEP)),
                    fut: (1..=s.fut_len as usize).map(|k| point(row + k * STEP)).collect(),
                    maneuver: Some(s.maneuver),
                    split: Some(s.split),
                }
            })
            .collect();
        let grid = (r.start as usize..(r.start + r.len) as usize)
            .map(|s| {
                let mut g = [super::samples::EMPTY; super::samples::GRID_CELLS];
                for &(cell, j) in self.neighbours(s) {
                    g[cell as usize] = j;
                }
                g
            })
            .collect();
        Scene { frame: r.frame, agents, grid }
    }

    /// Index of the scene at `frame`, if any agent has a full history then.
    pub fn scene_at(&self, frame: u32) -> Option<usize> {
        self.scenes.binary_search_by_key(&frame, |s| s.frame).ok()
    }
}
