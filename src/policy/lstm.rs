//! A one-layer LSTM with PyTorch's weight names (`weight_ih_l0`, `weight_hh_l0`,
//! `bias_ih_l0`, `bias_hh_l0`; gates i, f, g, o) that projects the inputs of all time steps
//! with one matmul and keeps only the recurrent matmul inside the time loop.

use candle_core::{Result, Tensor, D};
use candle_nn::{ops::sigmoid, Init, VarBuilder};

#[derive(Debug, Clone)]
pub struct Lstm {
    w_ih_t: Tensor,
    w_hh_t: Tensor,
    // Kept apart (not summed once) so that updates of the variables show in the forward.
    b_ih: Tensor,
    b_hh: Tensor,
    hidden: usize,
}

impl Lstm {
    pub fn new(in_dim: usize, hidden: usize, vb: VarBuilder) -> Result<Self> {
        // PyTorch's default: U(-1/sqrt(hidden), 1/sqrt(hidden)) for every parameter.
        let k = 1.0 / (hidden as f64).sqrt();
        let init = Init::Uniform { lo: -k, up: k };
        let w_ih = vb.get_with_hints((4 * hidden, in_dim), "weight_ih_l0", init)?;
        let w_hh = vb.get_with_hints((4 * hidden, hidden), "weight_hh_l0", init)?;
        let b_ih = vb.get_with_hints(4 * hidden, "bias_ih_l0", init)?;
        let b_hh = vb.get_with_hints(4 * hidden, "bias_hh_l0", init)?;
        Ok(Lstm { w_ih_t: w_ih.t()?, w_hh_t: w_hh.t()?, b_ih, b_hh, hidden })
    }

    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// Input projection `x W_ih^T + b` of inputs shaped (..., in_dim).
    pub fn project(&self, xs: &Tensor) -> Result<Tensor> {
        xs.broadcast_matmul(&self.w_ih_t)?.broadcast_add(&self.b_ih)?.broadcast_add(&self.b_hh)
    }

    /// One step from projected input gates (B, 4H) and state (h, c).
    fn step(&self, gates_x: &Tensor, h: &Tensor, c: &Tensor) -> Result<(Tensor, Tensor)> {
        let gates = (gates_x + h.matmul(&self.w_hh_t)?)?;
        let chunks = gates.chunk(4, D::Minus1)?;
        let (i, f, g, o) = (sigmoid(&chunks[0])?, sigmoid(&chunks[1])?, chunks[2].tanh()?, sigmoid(&chunks[3])?);
        let c = ((f * c)? + (i * g)?)?;
        let h = (o * c.tanh()?)?;
        Ok((h, c))
    }

    fn zeros(&self, batch: usize, like: &Tensor) -> Result<Tensor> {
        Tensor::zeros((batch, self.hidden), like.dtype(), like.device())
    }

    /// Last hidden state of a sequence (B, T, in_dim), from a zero state: (B, H).
    pub fn last_hidden(&self, xs: &Tensor) -> Result<Tensor> {
        let (b, t, _) = xs.dims3()?;
        let gx = self.project(xs)?;
        let (mut h, mut c) = (self.zeros(b, xs)?, self.zeros(b, xs)?);
        for s in 0..t {
            (h, c) = self.step(&gx.narrow(1, s, 1)?.squeeze(1)?, &h, &c)?;
        }
        Ok(h)
    }

    /// Every hidden state for an input (B, in_dim) repeated `steps` times: (B, steps, H).
    /// The constant input is projected once.
    pub fn repeat_input(&self, x: &Tensor, steps: usize) -> Result<Tensor> {
        let b = x.dim(0)?;
        let gx = self.project(x)?;
        let (mut h, mut c) = (self.zeros(b, x)?, self.zeros(b, x)?);
        let mut hs = Vec::with_capacity(steps);
        for _ in 0..steps {
            (h, c) = self.step(&gx, &h, &c)?;
            hs.push(h.clone());
        }
        Tensor::stack(&hs, 1)
    }
}

/// Reference semantics: candle-nn's own LSTM on the same weights, stepping one input at a
/// time. Used by tests and the training benchmark as the plain baseline.
pub fn candle_nn_lstm(in_dim: usize, hidden: usize, vb: VarBuilder) -> Result<candle_nn::LSTM> {
    candle_nn::lstm(in_dim, hidden, candle_nn::LSTMConfig::default(), vb)
}
