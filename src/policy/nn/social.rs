//! The pieces CSP and FC-CSP share: the track encoder and the convolutional social
//! pooling block (Deo & Trivedi's CS-LSTM, layer sizes as the reference).

use candle_core::{Module, Result, Tensor};
use candle_nn::{linear, Init, Linear, VarBuilder};

use super::lstm::Lstm;
use crate::units::{GRID_LANES, GRID_ROWS};

/// Leaky ReLU with negative slope `slope`.
pub fn leaky(xs: &Tensor, slope: f64) -> Result<Tensor> {
    candle_nn::ops::leaky_relu(xs, slope)
}

/// Linear(2 -> input_embedding), leaky ReLU, LSTM -> last hidden state.
#[derive(Debug, Clone)]
pub struct TrackEncoder {
    ip_emb: Linear,
    lstm: Lstm,
    slope: f64,
}

impl TrackEncoder {
    /// The encoder with weights from `vb` (`ip_emb`, `lstm`).
    pub fn new(embedding: usize, hidden: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        Ok(TrackEncoder { ip_emb: linear(2, embedding, vb.pp("ip_emb"))?, lstm: Lstm::new(embedding, hidden, vb.pp("lstm"))?, slope })
    }

    /// The same encoder with its LSTM's recurrence fused or step by step.
    pub fn with_fused_recurrence(mut self, fused: bool) -> Self {
        self.lstm = self.lstm.with_fused_recurrence(fused);
        self
    }

    /// (N, T, 2) -> (N, hidden).
    pub fn forward(&self, xs: &Tensor) -> Result<Tensor> {
        self.lstm.last_hidden(&leaky(&self.ip_emb.forward(xs)?, self.slope)?)
    }
}

/// Encodings placed in the 13 x 3 grid, Conv2d(3x3), Conv2d(3x1), max-pool (2,1) with
/// padding (1,0), flattened channel-major: (B, conv_3x1 * 5). As the reference, with the
/// weights in PyTorch's Conv2d layout (`conv.weight` (64, 64, 3, 3), `conv_3x1.weight`
/// (16, 64, 3, 1)).
///
/// The convolutions are computed as matmuls over gathered patches: each output row of the
/// 3x3 convolution is the 3 lanes x 3 cells around it, gathered straight from the encodings
/// by index, so no social tensor is materialised and the backward is a matmul and a
/// scatter-add (candle's CPU convolution backward dominated a training step).
#[derive(Debug, Clone)]
pub struct SocialPooling {
    w1: Tensor,
    b1: Tensor,
    w2: Tensor,
    b2: Tensor,
    /// The two kernels as the patches' matmuls read them (see [`SocialPooling::kernels`]),
    /// made once where the weights are constants (inference): the per-call permuted copy
    /// was 5 % of a plan update's instructions. Variables (training) permute at each call.
    kernels: Option<(Tensor, Tensor)>,
    /// Gather indices, fixed by the grid's shape: the 9 cells of each 3x3 patch (11 x 9)
    /// and the 3 rows of each 3x1 patch (9 x 3).
    cells: Tensor,
    rows: Tensor,
    slope: f64,
}

/// Output rows after the two convolutions and the pooling: 13 -> 11 -> 9 -> 5.
pub const POOLED_ROWS: usize = 5;
const ROWS1: usize = GRID_ROWS - 2;
const ROWS2: usize = ROWS1 - 2;

impl SocialPooling {
    /// The pooling block with weights from `vb` (its two convolutions).
    pub fn new(channels: usize, conv: usize, conv_3x1: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        let get = |i: usize, o: usize, kh: usize, kw: usize, vb: VarBuilder| -> Result<(Tensor, Tensor)> {
            // PyTorch's default init: U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
            let k = 1.0 / ((i * kh * kw) as f64).sqrt();
            let init = Init::Uniform { lo: -k, up: k };
            Ok((vb.get_with_hints((o, i, kh, kw), "weight", init)?, vb.get_with_hints(o, "bias", init)?))
        };
        let (w1, b1) = get(channels, conv, 3, 3, vb.pp("conv"))?;
        let (w2, b2) = get(conv, conv_3x1, 3, 1, vb.pp("conv_3x1"))?;
        // Patch of output row r: (lane, kh) for lane in 0..3, kh in 0..3 -> cell r + kh.
        let mut cells = Vec::with_capacity(ROWS1 * 9);
        for r in 0..ROWS1 {
            for lane in 0..GRID_LANES {
                for kh in 0..3 {
                    cells.push((lane * GRID_ROWS + r + kh) as u32);
                }
            }
        }
        let rows: Vec<u32> = (0..ROWS2).flat_map(|r| (0..3).map(move |kh| (r + kh) as u32)).collect();
        let cells = Tensor::from_vec(cells, ROWS1 * 9, vb.device())?;
        let rows = Tensor::from_vec(rows, ROWS2 * 3, vb.device())?;
        let kernels = super::laid_out_once(&[&w1, &w2], || Self::kernels(&w1, &w2))?;
        Ok(SocialPooling { w1, b1, w2, b2, kernels, cells, rows, slope })
    }

    /// The kernels transposed for `patches.matmul`: PyTorch's (out, in, kh, kw) ->
    /// (kw, kh, in) x out for the 3x3 one, the patches' order; (out, in, kh, 1) -> (kh, in) x out.
    fn kernels(w1: &Tensor, w2: &Tensor) -> Result<(Tensor, Tensor)> {
        let (o1, o2) = (w1.dim(0)?, w2.dim(0)?);
        let k1 = w1.permute((0, 3, 2, 1))?.reshape((o1, ()))?.t()?;
        let k2 = w2.squeeze(3)?.permute((0, 2, 1))?.reshape((o2, ()))?.t()?;
        Ok((k1, k2))
    }

    /// `encodings` (M, C); `grid` (B * 39,) u32 rows of `encodings`, M meaning empty.
    pub fn forward(&self, encodings: &Tensor, grid: &Tensor) -> Result<Tensor> {
        let (_, c) = encodings.dims2()?;
        let b = grid.dim(0)? / (GRID_LANES * GRID_ROWS);
        let empty = Tensor::zeros((1, c), encodings.dtype(), encodings.device())?;
        let table = Tensor::cat(&[encodings, &empty], 0)?;
        let patch_rows = grid.reshape((b, GRID_LANES * GRID_ROWS))?.index_select(&self.cells, 1)?.flatten_all()?;
        let patches = table.index_select(&patch_rows, 0)?.reshape((b * ROWS1, 9 * c))?;
        let (k1, k2) = match &self.kernels {
            Some((k1, k2)) => (k1.clone(), k2.clone()),
            None => Self::kernels(&self.w1, &self.w2)?,
        };
        let x = patches.matmul(&k1)?.broadcast_add(&self.b1)?;
        let x = leaky(&x, self.slope)?.reshape((b, ROWS1, ()))?; // (B, 11, conv)
        let conv = x.dim(2)?;
        let patches = x.index_select(&self.rows, 1)?.reshape((b * ROWS2, 3 * conv))?;
        let x = leaky(&patches.matmul(&k2)?.broadcast_add(&self.b2)?, self.slope)?.reshape((b, ROWS2, ()))?; // (B, 9, C')
        let ch = x.dim(2)?;
        // MaxPool2d((2,1), padding (1,0)): row 0 alone, then pairs (1,2), (3,4), ...
        let first = x.narrow(1, 0, 1)?;
        let pairs = x.narrow(1, 1, ROWS2 - 1)?.reshape((b, (ROWS2 - 1) / 2, 2, ch))?.max(2)?;
        // Flatten channel-major, as the reference's view(-1, C' * 5).
        Tensor::cat(&[first, pairs], 1)?.transpose(1, 2)?.reshape((b, ch * POOLED_ROWS))
    }
}
