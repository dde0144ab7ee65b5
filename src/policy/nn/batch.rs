//! Scenes -> model input tensors, built so that each agent is encoded once per model.
//!
//! Every history (and predicted future) is expressed relative to its own agent's current
//! position, so an agent's encoding does not depend on which target it is a neighbour of
//! and can be shared by all of them; its relative position survives in the grid cell it is
//! placed in. The reference expresses a neighbour's history relative to the target, which
//! forces one encoding per (target, neighbour) pair: [`NeighbourFrame::Target`], the input
//! convention of imported reference weights.

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::ngsim::samples::EMPTY;
use crate::ngsim::Scene;
use crate::policy::{check_targets, Prediction};
use crate::units::{FUT_LEN, GRID_CELLS, HIST_LEN};

/// The agents to predict in one scene.
#[derive(Debug, Clone, Copy)]
pub struct Part<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Indices of the agents to predict.
    pub targets: &'a [usize],
}

/// Where a neighbour's history is measured from: a model's input convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NeighbourFrame {
    /// Its own current position: one encoding per agent, shared by every target (ours).
    #[default]
    Own,
    /// The target's current position (the reference's): one encoding per (target,
    /// neighbour) pair.
    Target,
}

#[derive(Debug, Clone)]
/// The networks' input tensors for the targets of one or more scenes.
pub struct Inputs {
    /// (M, 16, 2): histories of the M encoded rows, relative to `origins`.
    pub hist: Tensor,
    /// (B * 39,) u32: per target and grid cell, the row of `hist` of the neighbour there,
    /// or M (the empty row).
    pub grid: Tensor,
    /// (B,) u32: the row of `hist` of each target.
    pub targets: Tensor,
    /// (M, 25, 2): predicted futures of the encoded rows relative to `origins` (FC-CSP only).
    pub fut: Option<Tensor>,
    /// (part, agent) of each encoded row.
    pub rows: Vec<(usize, usize)>,
    /// The position each row's history is relative to: its agent's own current one, or in
    /// the `Target` frame a neighbour row's target's.
    pub origins: Vec<[f32; 2]>,
    /// (part, agent) of each target, in order.
    pub target_agents: Vec<(usize, usize)>,
    /// Where neighbour histories are measured from.
    pub frame: NeighbourFrame,
}

impl Inputs {
    /// Encodes the targets and their neighbours only, each agent once (the `Own` frame).
    pub fn new(parts: &[Part], device: &Device) -> Result<Self> {
        Self::in_frame(parts, NeighbourFrame::Own, device)
    }

    /// Encodes the targets and their neighbours in `frame`: each agent once (`Own`), or each
    /// target once and each of its neighbours again for it (`Target`).
    pub fn in_frame(parts: &[Part], frame: NeighbourFrame, device: &Device) -> Result<Self> {
        const EMPTY_ROW: u32 = u32::MAX;
        let (mut rows, mut origins) = (Vec::new(), Vec::new());
        let (mut grid, mut targets, mut target_agents) = (Vec::new(), Vec::new(), Vec::new());
        for (p, part) in parts.iter().enumerate() {
            check_targets(part.scene, part.targets)?;
            let agents = &part.scene.agents;
            let mut shared = vec![EMPTY_ROW; agents.len()];
            let mut own_row = |a: usize, rows: &mut Vec<(usize, usize)>, origins: &mut Vec<[f32; 2]>| {
                if shared[a] == EMPTY_ROW {
                    shared[a] = rows.len() as u32;
                    rows.push((p, a));
                    origins.push(agents[a].position());
                }
                shared[a]
            };
            for &t in part.targets {
                targets.push(own_row(t, &mut rows, &mut origins));
                target_agents.push((p, t));
                for &n in part.scene.grid(t) {
                    grid.push(match (n, frame) {
                        (EMPTY, _) => EMPTY_ROW,
                        (n, NeighbourFrame::Own) => own_row(n as usize, &mut rows, &mut origins),
                        (n, NeighbourFrame::Target) => {
                            rows.push((p, n as usize));
                            origins.push(agents[t].position());
                            (rows.len() - 1) as u32
                        }
                    });
                }
            }
        }
        let m = rows.len();
        grid.iter_mut().filter(|r| **r == EMPTY_ROW).for_each(|r| *r = m as u32);
        let mut hist = Vec::with_capacity(m * HIST_LEN * 2);
        for (&(p, a), o) in rows.iter().zip(&origins) {
            hist.extend(parts[p].scene.agents[a].hist.iter().flat_map(|q| [q[0] - o[0], q[1] - o[1]]));
        }
        debug_assert_eq!(grid.len(), targets.len() * GRID_CELLS);
        Ok(Inputs {
            hist: Tensor::from_vec(hist, (m, HIST_LEN, 2), device)?,
            grid: Tensor::from_vec(grid, targets.len() * GRID_CELLS, device)?,
            targets: Tensor::from_vec(targets, target_agents.len(), device)?,
            fut: None,
            rows,
            origins,
            target_agents,
            frame,
        })
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.target_agents.len()
    }

    /// Adds the encoded agents' predicted futures (their most likely means), relative to
    /// their rows' origins. `others[p][j]` is agent j of part p's prediction.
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
        for (row, (&(p, a), o)) in self.rows.iter().zip(&self.origins).enumerate() {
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
            fut.extend(pred.steps.iter().flat_map(|g| [g.mean[0] - o[0], g.mean[1] - o[1]]));
        }
        self.fut = Some(Tensor::from_vec(fut, (self.rows.len(), FUT_LEN, 2), self.hist.device())?);
        Ok(self)
    }
}
