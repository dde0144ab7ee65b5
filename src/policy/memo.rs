//! FC-CSP with its track encodings memoised: a plan session predicts the same scene again and
//! again with one agent's future changed, so every history and almost every predicted future
//! it encodes has been encoded before. Encodings are keyed by their input's exact bits (an
//! encoding depends on its own track alone, see [`super::nn::batch`]), so a memo cannot serve
//! a stale one.

use std::cell::RefCell;
use std::collections::HashMap;

use candle_core::Tensor;

use super::nn::FcCsp;
use super::{Policy, Prediction};
use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::units::{FUT_LEN, HIST_LEN};

/// Predicted futures kept at most (a long plan-editing session adds the ego's every plan).
const MAX_FUTURES: usize = 4096;

/// Encodings of tracks already seen: input bits -> encoding.
#[derive(Debug, Clone, Default)]
pub struct Encodings {
    hist: HashMap<Vec<u32>, Vec<f32>>,
    fut: HashMap<Vec<u32>, Vec<f32>>,
}

/// FC-CSP reusing (and filling) `memo`'s encodings; predicts exactly as FC-CSP (its batches
/// padded alike, see [`super::nn::fccsp::MIN_BATCH`]).
pub struct Memoised<'a> {
    pub net: &'a FcCsp,
    pub memo: &'a RefCell<Encodings>,
}

/// The (N, width) encodings of `tracks` (N rows of `len` points), encoding only those not in `memo`.
fn encodings(tracks: &Tensor, len: usize, memo: &mut HashMap<Vec<u32>, Vec<f32>>, encode: impl Fn(&Tensor) -> Result<Tensor>) -> Result<Tensor> {
    let data: Vec<f32> = tracks.flatten_all()?.to_vec1()?;
    let keys: Vec<Vec<u32>> = data.chunks_exact(len * 2).map(|row| row.iter().map(|v| v.to_bits()).collect()).collect();
    let mut missing: Vec<usize> = Vec::new();
    for (i, k) in keys.iter().enumerate() {
        if !memo.contains_key(k) && !missing.iter().any(|&j| keys[j] == *k) {
            missing.push(i);
        }
    }
    if !missing.is_empty() {
        let rows: Vec<f32> = missing.iter().flat_map(|&i| data[i * len * 2..(i + 1) * len * 2].iter().copied()).collect();
        let enc: Vec<Vec<f32>> = encode(&Tensor::from_vec(rows, (missing.len(), len, 2), tracks.device())?)?.to_vec2()?;
        for (&i, e) in missing.iter().zip(enc) {
            memo.insert(keys[i].clone(), e);
        }
    }
    let width = memo.get(&keys[0]).map_or(0, Vec::len);
    let out: Vec<f32> = keys.iter().flat_map(|k| memo[k].iter().copied()).collect();
    Ok(Tensor::from_vec(out, (keys.len(), width), tracks.device())?)
}

impl Policy for Memoised<'_> {
    fn name(&self) -> &str {
        self.net.name()
    }
    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        self.net.predict_with(scene, targets, others, |inp| {
            let fut = inp.fut.as_ref().ok_or_else(|| Error::invalid("FC-CSP needs the neighbours' predicted futures"))?;
            let mut memo = self.memo.borrow_mut();
            if memo.fut.len() > MAX_FUTURES {
                memo.fut.clear();
            }
            let hist_enc = encodings(&inp.hist, HIST_LEN, &mut memo.hist, |h| self.net.encode_histories(h))?;
            let fut_enc = encodings(fut, FUT_LEN, &mut memo.fut, |f| self.net.encode_futures(f))?;
            self.net.context_of(inp, &hist_enc, &fut_enc)
        })
    }
}
