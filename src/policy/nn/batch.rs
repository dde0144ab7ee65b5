//! Scenes -> model input tensors, built so that each agent is encoded once per model.
//!
//! Every history (and predicted future) is expressed relative to its own agent's current
//! position, so an agent's encoding does not depend on which target it is a neighbour of
//! and can be shared by all of them. (The reference expresses a neighbour's history
//! relative to the target, which forces one encoding per (target, neighbour) pair; its
//! relative position survives here in the grid cell it is placed in.)

use candle_core::{Device, Tensor};

use crate::error::{Error, Result};
use crate::ngsim::samples::EMPTY;
use crate::ngsim::Scene;
use crate::policy::{check_targets, Prediction};
use crate::units::{FUT_LEN, GRID_CELLS, HIST_LEN};

/// The agents to predict in one scene.
#[derive(Debug, Clone, Copy)]
pub struct Part<'a> {
    pub scene: &'a Scene,
    pub targets: &'a [usize],
}

#[derive(Debug, Clone)]
pub struct Inputs {
    /// (M, 16, 2): histories of the M encoded agents, relative to their own position at t.
    pub hist: Tensor,
    /// (B * 39,) u32: per target and grid cell, the row of `hist` of the neighbour there,
    /// or M (the empty row).
    pub grid: Tensor,
    /// (B,) u32: the row of `hist` of each target.
    pub targets: Tensor,
    /// (M, 25, 2): predicted futures of the encoded agents relative to their position at t
    /// (FC-CSP only).
    pub fut: Option<Tensor>,
    /// (part, agent) of each encoded row.
    pub rows: Vec<(usize, usize)>,
    /// (part, agent) of each target, in order.
    pub target_agents: Vec<(usize, usize)>,
}

impl Inputs {
    /// Encodes the targets and their neighbours only.
    pub fn new(parts: &[Part], device: &Device) -> Result<Self> {
        let mut rows = Vec::new();
        let mut row_of: Vec<Vec<u32>> = Vec::with_capacity(parts.len());
        for (p, part) in parts.iter().enumerate() {
            let mut map = vec![u32::MAX; part.scene.len()];
            let mut add = |a: usize, rows: &mut Vec<(usize, usize)>| {
                if map[a] == u32::MAX {
                    map[a] = rows.len() as u32;
                    rows.push((p, a));
                }
            };
            check_targets(part.scene, part.targets)?;
            for &t in part.targets {
                add(t, &mut rows);
                for &n in part.scene.grid(t).iter().filter(|&&n| n != EMPTY) {
                    add(n as usize, &mut rows);
                }
            }
            row_of.push(map);
        }
        let m = rows.len();
        let mut hist = Vec::with_capacity(m * HIST_LEN * 2);
        for &(p, a) in &rows {
            let agent = &parts[p].scene.agents[a];
            let o = agent.position();
            hist.extend(agent.hist.iter().flat_map(|q| [q[0] - o[0], q[1] - o[1]]));
        }
        let mut grid = Vec::new();
        let mut targets = Vec::new();
        let mut target_agents = Vec::new();
        for (p, part) in parts.iter().enumerate() {
            for &t in part.targets {
                targets.push(row_of[p][t]);
                target_agents.push((p, t));
                grid.extend(part.scene.grid(t).iter().map(|&n| if n == EMPTY { m as u32 } else { row_of[p][n as usize] }));
            }
        }
        debug_assert_eq!(grid.len(), targets.len() * GRID_CELLS);
        Ok(Inputs {
            hist: Tensor::from_vec(hist, (m, HIST_LEN, 2), device)?,
            grid: Tensor::from_vec(grid, targets.len() * GRID_CELLS, device)?,
            targets: Tensor::from_vec(targets, target_agents.len(), device)?,
            fut: None,
            rows,
            target_agents,
        })
    }

    pub fn n_targets(&self) -> usize {
        self.target_agents.len()
    }

    /// Adds the encoded agents' predicted futures (their most likely means), relative to
    /// their own positions. `others[p][j]` is agent j of part p's prediction.
    /// Rows no target has as a neighbour (targets only) need none; they are zero.
    pub fn with_predictions(mut self, parts: &[Part], others: &[&[Option<&Prediction>]]) -> Result<Self> {
        let m = self.rows.len();
        let mut needed = vec![false; m];
        for r in self.grid.to_vec1::<u32>()? {
            if (r as usize) < m {
                needed[r as usize] = true;
            }
        }
        let mut fut = Vec::with_capacity(m * FUT_LEN * 2);
        for (row, &(p, a)) in self.rows.iter().enumerate() {
            let agent = &parts[p].scene.agents[a];
            if !needed[row] {
                fut.extend(std::iter::repeat_n(0.0, FUT_LEN * 2));
                continue;
            }
            let pred = others[p].get(a).copied().flatten().ok_or_else(|| {
                Error::invalid(format!("FC-CSP needs a lower-level prediction of agent {} (it is a neighbour of a target); none was made", agent.id))
            })?;
            if pred.steps.len() != FUT_LEN {
                return Err(Error::invalid(format!("prediction of agent {} has {} steps; FC-CSP needs {FUT_LEN}", agent.id, pred.steps.len())));
            }
            if pred.steps.iter().any(|g| !g.mean[0].is_finite() || !g.mean[1].is_finite()) {
                return Err(Error::invalid(format!("prediction of agent {} has a non-finite mean", agent.id)));
            }
            let o = agent.position();
            fut.extend(pred.steps.iter().flat_map(|g| [g.mean[0] - o[0], g.mean[1] - o[1]]));
        }
        self.fut = Some(Tensor::from_vec(fut, (self.rows.len(), FUT_LEN, 2), self.hist.device())?);
        Ok(self)
    }
}
