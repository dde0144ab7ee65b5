//! FC-CSP with its track encodings memoised: a plan session predicts the same scene again and
//! again with one agent's future changed, so every history and almost every predicted future
//! it encodes has been encoded before. Encodings are keyed by their input's exact bits (an
//! encoding depends on its own track alone, see [`super::nn::batch`]), so a memo cannot serve
//! a stale one.

use foldhash::HashMap;
use std::cell::RefCell;

use candle_core::{Device, Tensor};

use super::nn::batch::Inputs;
use super::nn::fccsp::padded;
use super::nn::FcCsp;
use super::{Policy, Prediction};
use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::units::{FUT_LEN, GRID_CELLS, HIST_LEN};

/// Predicted futures (and contexts) kept at most (a long plan-editing session adds the ego's every plan).
const MAX_ROWS: usize = 4096;

/// Rows computed before, keyed by the exact bits of what they were computed from.
#[derive(Debug, Clone, Default)]
pub struct Encodings {
    /// History encodings, by the history.
    hist: HashMap<Vec<u32>, Vec<f32>>,
    /// Predicted-future encodings, by the future.
    fut: HashMap<Vec<u32>, Vec<f32>>,
    /// Each target's history context (social pooling of its grid's histories and its
    /// dynamics), by its own and its grid cells' histories.
    context: HashMap<Vec<u32>, Vec<f32>>,
}

/// FC-CSP reusing (and filling) `memo`'s rows; predicts exactly as FC-CSP (its batches padded
/// alike, see [`super::nn::fccsp::MIN_BATCH`]).
pub struct Memoised<'a> {
    /// The network.
    pub net: &'a FcCsp,
    /// The encodings kept across calls.
    pub memo: &'a RefCell<Encodings>,
}

/// The (N, width) rows of `keys`, computing those not in `memo` with `compute` (given their
/// indices into `keys`, one row each).
fn rows(keys: &[Vec<u32>], memo: &mut HashMap<Vec<u32>, Vec<f32>>, device: &Device, compute: impl FnOnce(&[usize]) -> Result<Tensor>) -> Result<Tensor> {
    if memo.len() > MAX_ROWS {
        memo.clear();
    }
    let mut missing: Vec<usize> = Vec::new();
    for (i, k) in keys.iter().enumerate() {
        if !memo.contains_key(k) && !missing.iter().any(|&j| keys[j] == *k) {
            missing.push(i);
        }
    }
    if !missing.is_empty() {
        let computed: Vec<Vec<f32>> = compute(&missing)?.to_vec2()?;
        for (&i, row) in missing.iter().zip(computed) {
            memo.insert(keys[i].clone(), row);
        }
    }
    let width = keys.first().and_then(|k| memo.get(k)).map_or(0, Vec::len);
    let out: Vec<f32> = keys.iter().flat_map(|k| memo[k].iter().copied()).collect();
    Ok(Tensor::from_vec(out, (keys.len(), width), device)?)
}

/// The bits of each of `tracks`' rows (N rows of `len` points).
fn track_keys(tracks: &Tensor, len: usize) -> Result<(Vec<f32>, Vec<Vec<u32>>)> {
    let data: Vec<f32> = tracks.flatten_all()?.to_vec1()?;
    let keys = data.chunks_exact(len * 2).map(|row| row.iter().map(|v| v.to_bits()).collect()).collect();
    Ok((data, keys))
}

/// The (N, width) encodings of `tracks`, encoding only those not in `memo`.
fn encodings(
    tracks: &Tensor,
    len: usize,
    memo: &mut HashMap<Vec<u32>, Vec<f32>>,
    encode: impl Fn(&Tensor) -> Result<Tensor>,
) -> Result<(Tensor, Vec<Vec<u32>>)> {
    let (data, keys) = track_keys(tracks, len)?;
    let enc = rows(&keys, memo, tracks.device(), |missing| {
        let picked: Vec<f32> = missing.iter().flat_map(|&i| data[i * len * 2..(i + 1) * len * 2].iter().copied()).collect();
        encode(&Tensor::from_vec(picked, (missing.len(), len, 2), tracks.device())?)
    })?;
    Ok((enc, keys))
}

/// The history contexts of `inp`'s targets, computing those not in `memo` (in a batch padded
/// as FC-CSP's, so that they equal the rows of a full batch).
fn history_contexts(net: &FcCsp, inp: &Inputs, hist_enc: &Tensor, hist_keys: &[Vec<u32>], memo: &mut HashMap<Vec<u32>, Vec<f32>>) -> Result<Tensor> {
    let (grid, targets): (Vec<u32>, Vec<u32>) = (inp.grid.to_vec1()?, inp.targets.to_vec1()?);
    let m = hist_keys.len();
    let keys: Vec<Vec<u32>> = targets
        .iter()
        .zip(grid.chunks_exact(GRID_CELLS))
        .map(|(&t, cells)| {
            let mut k = hist_keys[t as usize].clone();
            for &r in cells {
                k.push(u32::MAX); // cell separator: an empty cell adds nothing after it
                if (r as usize) < m {
                    k.extend(&hist_keys[r as usize]);
                }
            }
            k
        })
        .collect();
    rows(&keys, memo, hist_enc.device(), |missing| {
        let batch = padded(missing);
        let pick = |v: &[u32], width: usize| -> Vec<u32> { batch.iter().flat_map(|&b| v[b * width..(b + 1) * width].iter().copied()).collect() };
        let sub = Inputs {
            grid: Tensor::from_vec(pick(&grid, GRID_CELLS), batch.len() * GRID_CELLS, hist_enc.device())?,
            targets: Tensor::from_vec(pick(&targets, 1), batch.len(), hist_enc.device())?,
            ..inp.clone()
        };
        Ok(net.history_context(&sub, hist_enc)?.narrow(0, 0, missing.len())?)
    })
}

impl Policy for Memoised<'_> {
    fn name(&self) -> &str {
        self.net.name()
    }
    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        self.net.predict_with(scene, targets, others, |inp| {
            let fut = inp.fut.as_ref().ok_or_else(|| Error::invalid("FC-CSP needs the neighbours' predicted futures"))?;
            let memo = &mut *self.memo.borrow_mut();
            let (hist_enc, hist_keys) = encodings(&inp.hist, HIST_LEN, &mut memo.hist, |h| self.net.encode_histories(h))?;
            let (fut_enc, _) = encodings(fut, FUT_LEN, &mut memo.fut, |f| self.net.encode_futures(f))?;
            let history = history_contexts(self.net, inp, &hist_enc, &hist_keys, &mut memo.context)?;
            Ok(Tensor::cat(&[history, self.net.future_context(inp, &fut_enc)?], 1)?)
        })
    }
}
