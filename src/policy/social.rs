//! The pieces CSP and FC-CSP share: the track encoder and the convolutional social
//! pooling block (Deo & Trivedi's CS-LSTM, layer sizes as the reference).

use candle_core::{Module, Result, Tensor};
use candle_nn::{conv::Conv2dConfig, linear, Conv2d, Init, Linear, VarBuilder};

use super::lstm::Lstm;
use crate::ngsim::samples::{GRID_LANES, GRID_ROWS};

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
    pub fn new(embedding: usize, hidden: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        Ok(TrackEncoder { ip_emb: linear(2, embedding, vb.pp("ip_emb"))?, lstm: Lstm::new(embedding, hidden, vb.pp("lstm"))?, slope })
    }

    /// (N, T, 2) -> (N, hidden).
    pub fn forward(&self, xs: &Tensor) -> Result<Tensor> {
        self.lstm.last_hidden(&leaky(&self.ip_emb.forward(xs)?, self.slope)?)
    }
}

/// Encodings placed in the 13 x 3 grid, Conv2d(3x3), Conv2d(3x1), max-pool (2,1) with
/// padding (1,0), flattened channel-major: (B, conv_3x1 * 5).
#[derive(Debug, Clone)]
pub struct SocialPooling {
    conv: Conv2d,
    conv_3x1: Conv2d,
    slope: f64,
}

/// Output rows after the two convolutions and the pooling: 13 -> 11 -> 9 -> 5.
pub const POOLED_ROWS: usize = 5;

impl SocialPooling {
    pub fn new(channels: usize, conv: usize, conv_3x1: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        let conv2d = |i: usize, o: usize, kh: usize, kw: usize, vb: VarBuilder| -> Result<Conv2d> {
            // PyTorch's default init: U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
            let k = 1.0 / ((i * kh * kw) as f64).sqrt();
            let init = Init::Uniform { lo: -k, up: k };
            let w = vb.get_with_hints((o, i, kh, kw), "weight", init)?;
            let b = vb.get_with_hints(o, "bias", init)?;
            Ok(Conv2d::new(w, Some(b), Conv2dConfig::default()))
        };
        Ok(SocialPooling {
            conv: conv2d(channels, conv, 3, 3, vb.pp("conv"))?,
            conv_3x1: conv2d(conv, conv_3x1, 3, 1, vb.pp("conv_3x1"))?,
            slope,
        })
    }

    /// `encodings` (M, C); `grid` (B * 39,) u32 rows of `encodings`, M meaning empty.
    pub fn forward(&self, encodings: &Tensor, grid: &Tensor) -> Result<Tensor> {
        let (_, c) = encodings.dims2()?;
        let empty = Tensor::zeros((1, c), encodings.dtype(), encodings.device())?;
        let table = Tensor::cat(&[encodings, &empty], 0)?;
        let b = grid.dim(0)? / (GRID_LANES * GRID_ROWS);
        // (B, lane, cell, C) -> (B, C, cell, lane), as the reference's permute(0, 3, 2, 1).
        let social = table.index_select(grid, 0)?.reshape((b, GRID_LANES, GRID_ROWS, c))?.permute((0, 3, 2, 1))?.contiguous()?;
        let x = leaky(&self.conv.forward(&social)?, self.slope)?;
        let x = leaky(&self.conv_3x1.forward(&x)?, self.slope)?.squeeze(3)?; // (B, C', 9)
        let (_, ch, rows) = x.dims3()?;
        // MaxPool2d((2,1), padding (1,0)): row 0 alone, then pairs (1,2), (3,4), ...
        let first = x.narrow(2, 0, 1)?;
        let pairs = x.narrow(2, 1, rows - 1)?.reshape((b, ch, (rows - 1) / 2, 2))?.max(3)?;
        Tensor::cat(&[first, pairs], 2)?.reshape((b, ch * POOLED_ROWS))
    }
}
