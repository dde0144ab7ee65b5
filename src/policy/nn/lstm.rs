//! A one-layer LSTM with PyTorch's weight names (`weight_ih_l0`, `weight_hh_l0`,
//! `bias_ih_l0`, `bias_hh_l0`; gates i, f, g, o).
//!
//! The inputs of all time steps are projected with one matmul; the recurrence is one fused
//! candle op (`LstmRecurrence`) with a hand-written backward, so a sequence costs one
//! graph node instead of a dozen per step (candle's per-op overhead dominated training).

use std::sync::Mutex;

use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};
use candle_nn::{Init, VarBuilder};

#[derive(Debug, Clone)]
/// A one-layer LSTM in PyTorch's layout (`weight_ih_l0`, `weight_hh_l0`, biases), its recurrence fused by default.
pub struct Lstm {
    w_ih_t: Tensor,
    w_hh: Tensor,
    /// W_hh^T (H, 4H), contiguous, made once where W_hh is a constant (inference): the
    /// recurrence otherwise transposes it at each call (a variable may change between calls).
    w_hh_t: Option<Tensor>,
    // Kept apart (not summed once) so that updates of the variables show in the forward.
    b_ih: Tensor,
    b_hh: Tensor,
    hidden: usize,
    /// The fused recurrence (the default) or plain per-step candle ops (the baseline the
    /// training benchmark compares with).
    fused: bool,
}

impl Lstm {
    /// An LSTM from `in_dim` inputs to `hidden` units, weights from `vb` (PyTorch's initialisation where it creates them).
    pub fn new(in_dim: usize, hidden: usize, vb: VarBuilder) -> Result<Self> {
        // PyTorch's default: U(-1/sqrt(hidden), 1/sqrt(hidden)) for every parameter.
        let k = 1.0 / (hidden as f64).sqrt();
        let init = Init::Uniform { lo: -k, up: k };
        let w_ih = vb.get_with_hints((4 * hidden, in_dim), "weight_ih_l0", init)?;
        let w_hh = vb.get_with_hints((4 * hidden, hidden), "weight_hh_l0", init)?;
        let b_ih = vb.get_with_hints(4 * hidden, "bias_ih_l0", init)?;
        let b_hh = vb.get_with_hints(4 * hidden, "bias_hh_l0", init)?;
        let w_hh_t = super::laid_out_once(&[&w_hh], || w_hh.t()?.contiguous())?;
        Ok(Lstm { w_ih_t: w_ih.t()?, w_hh, w_hh_t, b_ih, b_hh, hidden, fused: true })
    }

    /// The same LSTM computing its recurrence fused (`true`, the default) or step by step.
    pub fn with_fused_recurrence(mut self, fused: bool) -> Self {
        self.fused = fused;
        self
    }

    /// Input projection `x W_ih^T + b` of inputs shaped (..., in_dim); the two biases are
    /// summed first (4H values), so the (B, T, 4H) projection gets one add, not two.
    pub fn project(&self, xs: &Tensor) -> Result<Tensor> {
        xs.broadcast_matmul(&self.w_ih_t)?.broadcast_add(&(&self.b_ih + &self.b_hh)?)
    }

    /// Every hidden state (B, T, H) from projected inputs (B, T, 4H), zero initial state.
    pub fn recurrence(&self, gx: &Tensor) -> Result<Tensor> {
        if !self.fused {
            return self.recurrence_per_step(gx);
        }
        self.fused(gx, None)
    }

    /// The fused op; `repeat`: gx is (B, 1, 4H), the same input at each of `repeat` steps.
    fn fused(&self, gx: &Tensor, repeat: Option<usize>) -> Result<Tensor> {
        // Gate activations are kept for the backward only where a gradient can flow.
        let keep = gx.track_op() || self.w_hh.track_op();
        match &self.w_hh_t {
            Some(w_t) if !keep => gx.contiguous()?.apply_op2_no_bwd(w_t, &LstmRecurrence::new(repeat, keep).transposed()),
            _ => gx.contiguous()?.apply_op2(&self.w_hh.contiguous()?, LstmRecurrence::new(repeat, keep)),
        }
    }

    /// The same recurrence as plain candle ops, one small graph per step (the baseline the
    /// training benchmark compares with).
    fn recurrence_per_step(&self, gx: &Tensor) -> Result<Tensor> {
        let (b, t, _) = gx.dims3()?;
        let w_hh_t = self.w_hh.t()?;
        let mut h = Tensor::zeros((b, self.hidden), gx.dtype(), gx.device())?;
        let mut c = h.clone();
        let mut hs = Vec::with_capacity(t);
        for s in 0..t {
            let gates = (gx.narrow(1, s, 1)?.squeeze(1)? + h.matmul(&w_hh_t)?)?;
            let ch = gates.chunk(4, candle_core::D::Minus1)?;
            let (i, f, g, o) = (candle_nn::ops::sigmoid(&ch[0])?, candle_nn::ops::sigmoid(&ch[1])?, ch[2].tanh()?, candle_nn::ops::sigmoid(&ch[3])?);
            c = ((f * c)? + (i * g)?)?;
            h = (o * c.tanh()?)?;
            hs.push(h.clone());
        }
        Tensor::stack(&hs, 1)
    }

    /// Last hidden state of a sequence (B, T, in_dim), from a zero state: (B, H).
    pub fn last_hidden(&self, xs: &Tensor) -> Result<Tensor> {
        let t = xs.dim(1)?;
        self.recurrence(&self.project(xs)?)?.narrow(1, t - 1, 1)?.squeeze(1)?.contiguous()
    }

    /// Every hidden state for an input (B, in_dim) repeated `steps` times: (B, steps, H).
    /// The constant input is projected once.
    pub fn repeat_input(&self, x: &Tensor, steps: usize) -> Result<Tensor> {
        let gx = self.project(x)?.unsqueeze(1)?;
        if !self.fused {
            let (b, _, g) = gx.dims3()?;
            return self.recurrence_per_step(&gx.broadcast_as((b, steps, g))?);
        }
        self.fused(&gx, Some(steps))
    }
}

/// The LSTM recurrence as one op: (gx (B, T, 4H), W_hh (4H, H)) -> hs (B, T, H), with
/// h_0 = c_0 = 0; or gx (B, 1, 4H) fed at each of `repeat` steps (a constant input, not
/// copied T times). Where `keep`, the forward keeps the gate activations and cell states
/// for the backward. Where `transposed`, the second operand is W_hh^T (H, 4H) (forward only).
struct LstmRecurrence {
    repeat: Option<usize>,
    keep: bool,
    transposed: bool,
    saved: Mutex<Option<Saved>>,
}

impl LstmRecurrence {
    /// The op on a (B, T, 4H) input, or with `repeat` on a (B, 1, 4H) input fed at each of
    /// that many steps; `keep`: keep what its backward needs.
    fn new(repeat: Option<usize>, keep: bool) -> Self {
        LstmRecurrence { repeat, keep, transposed: false, saved: Mutex::new(None) }
    }

    /// The same op reading W_hh^T (H, 4H) as its second operand (no backward).
    fn transposed(self) -> Self {
        LstmRecurrence { transposed: true, ..self }
    }
}

struct Saved {
    /// Activated gates i, f, g, o: (B, T, 4H).
    gates: Vec<f32>,
    /// Cell states: (B, T, H).
    cells: Vec<f32>,
}

/// tanh as a rational function (odd degree-13 over even degree-6 polynomial, the minimax
/// fit Eigen uses for float), clamped where tanh is 1 in f32: within a few ulp, branch-free
/// so the gate loops vectorise. libm's tanhf was half of all inference time.
#[inline(always)]
fn fast_tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const A: [f32; 7] = [4.893_524_6e-3, 6.372_619_3e-4, 1.485_722_4e-5, 5.122_297e-8, -8.604_672e-11, 2.000_188e-13, -2.760_768_5e-16];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    // Plain multiply-adds: mul_add is a libm call where the target has no FMA.
    let p = ((((((A[6] * x2 + A[5]) * x2 + A[4]) * x2 + A[3]) * x2 + A[2]) * x2 + A[1]) * x2) + A[0];
    let q = ((B[3] * x2 + B[2]) * x2 + B[1]) * x2 + B[0];
    x * p / q
}

/// sigmoid(x) = (1 + tanh(x / 2)) / 2.
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    0.5 * fast_tanh(0.5 * x) + 0.5
}

/// `dst (m x n) += lhs (m x k) * rhs (k x n)`, row/column strides in elements.
#[allow(clippy::too_many_arguments)]
fn gemm_acc(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    lhs: &[f32],
    lhs_rs: usize,
    lhs_cs: usize,
    rhs: &[f32],
    rhs_rs: usize,
    rhs_cs: usize,
) {
    // Bounds: the last element each operand touches lies inside its slice.
    assert!(m == 0 || n == 0 || (m - 1) * dst_rs + n <= dst.len());
    assert!(m == 0 || k == 0 || (m - 1) * lhs_rs + (k - 1) * lhs_cs < lhs.len());
    assert!(k == 0 || n == 0 || (k - 1) * rhs_rs + (n - 1) * rhs_cs < rhs.len());
    // SAFETY: the strides and sizes above keep every access inside the three slices, and
    // dst does not alias lhs or rhs (distinct borrows).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            dst_rs as isize,
            true,
            lhs.as_ptr(),
            lhs_cs as isize,
            lhs_rs as isize,
            rhs.as_ptr(),
            rhs_cs as isize,
            rhs_rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        )
    }
}

/// W_hh (4H x H, row-major) transposed (H x 4H), for a recurrence of `t` steps (empty for
/// one step, which never multiplies by it).
fn transpose(w: &[f32], h: usize, t: usize) -> Vec<f32> {
    let g4 = w.len() / h.max(1);
    let mut w_t = vec![0f32; if t > 1 { g4 * h } else { 0 }];
    if t > 1 {
        for (n, row) in w.chunks_exact(h).enumerate() {
            for (k, &v) in row.iter().enumerate() {
                w_t[k * g4 + n] = v;
            }
        }
    }
    w_t
}

fn f32_slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let v = match s {
        CpuStorage::F32(v) => v.as_slice(),
        _ => candle_core::bail!("LSTM recurrence: {what} must be f32"),
    };
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&v[a..b]),
        None => candle_core::bail!("LSTM recurrence: {what} must be contiguous"),
    }
}

impl CustomOp2 for LstmRecurrence {
    fn name(&self) -> &'static str {
        "lstm-recurrence"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (b, t, g4) = l1.shape().dims3()?;
        let (rows, cols) = l2.shape().dims2()?;
        let (g4w, h) = if self.transposed { (cols, rows) } else { (rows, cols) };
        if g4 != 4 * h || g4w != g4 {
            candle_core::bail!("LSTM recurrence: gates {g4} and W_hh {g4w}x{h} do not match");
        }
        let gx = f32_slice(s1, l1, "the projected input")?;
        let w = f32_slice(s2, l2, "W_hh")?;
        // Steps of the input, and the row of gx step s reads.
        let (t_in, t) = match self.repeat {
            Some(n) if t == 1 && n > 0 => (1, n),
            Some(_) => candle_core::bail!("LSTM recurrence: a repeated input has one step and repeats at least once"),
            None => (t, t),
        };
        let gx_row = |i: usize, s: usize| (i * t_in + s.min(t_in - 1)) * g4;
        // Activated gates are only stored where the backward will need them.
        let mut gates = if self.keep { vec![0f32; b * t * g4] } else { Vec::new() };
        let mut cells = vec![0f32; b * t * h];
        let mut hs = vec![0f32; b * t * h];
        let mut pre = vec![0f32; b * g4];
        // W_hh^T (H x 4H) row-major, given or made once per call: in the layout gemm would
        // otherwise repack at every step (the packing had cost as much as the multiplications
        // in inference).
        let transposed;
        let w_t = if self.transposed {
            w
        } else {
            transposed = transpose(w, h, t);
            &transposed
        };
        for s in 0..t {
            for i in 0..b {
                pre[i * g4..(i + 1) * g4].copy_from_slice(&gx[gx_row(i, s)..][..g4]);
            }
            if s > 0 {
                // pre += h_{s-1} W_hh^T.
                gemm_acc(b, g4, h, &mut pre, g4, &hs[(s - 1) * h..], t * h, 1, w_t, g4, 1);
            }
            for i in 0..b {
                let p = &mut pre[i * g4..(i + 1) * g4];
                // Activations in place, one gate at a time (vectorised loops).
                let (ifg, go) = p.split_at_mut(2 * h);
                let (g, o) = go.split_at_mut(h);
                ifg.iter_mut().chain(o.iter_mut()).for_each(|v| *v = sigmoid(*v));
                g.iter_mut().for_each(|v| *v = fast_tanh(*v));
                let p = &pre[i * g4..(i + 1) * g4];
                let row = (i * t + s) * h;
                if s > 0 {
                    let (prev, cur) = cells.split_at_mut(row);
                    let prev = &prev[row - h..];
                    for j in 0..h {
                        cur[j] = p[h + j] * prev[j] + p[j] * p[2 * h + j];
                    }
                } else {
                    for j in 0..h {
                        cells[row + j] = p[j] * p[2 * h + j];
                    }
                }
                for j in 0..h {
                    hs[row + j] = p[3 * h + j] * fast_tanh(cells[row + j]);
                }
                if self.keep {
                    gates[(i * t + s) * g4..][..g4].copy_from_slice(p);
                }
            }
        }
        if self.keep {
            *self.saved.lock().expect("no poisoned lock") = Some(Saved { gates, cells });
        }
        Ok((CpuStorage::F32(hs), Shape::from((b, t, h))))
    }

    fn bwd(&self, gx: &Tensor, w_hh: &Tensor, hs: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (b, _, g4) = gx.dims3()?;
        let t = hs.dim(1)?;
        let h = g4 / 4;
        let guard = self.saved.lock().expect("no poisoned lock");
        let saved = guard.as_ref().ok_or_else(|| candle_core::Error::Msg("LSTM recurrence: backward before forward".into()))?;
        let dhs: Vec<f32> = grad.contiguous()?.flatten_all()?.to_vec1()?;
        let w: Vec<f32> = w_hh.contiguous()?.flatten_all()?.to_vec1()?;
        let mut dgx = vec![0f32; b * t * g4];
        let mut dh_next = vec![0f32; b * h];
        let mut dc_next = vec![0f32; b * h];
        for s in (0..t).rev() {
            for i in 0..b {
                let gate = &saved.gates[(i * t + s) * g4..(i * t + s + 1) * g4];
                let dg = &mut dgx[(i * t + s) * g4..(i * t + s + 1) * g4];
                for j in 0..h {
                    let (ig, fg, gg, og) = (gate[j], gate[h + j], gate[2 * h + j], gate[3 * h + j]);
                    let c = saved.cells[(i * t + s) * h + j];
                    let c_prev = if s > 0 { saved.cells[(i * t + s - 1) * h + j] } else { 0.0 };
                    let tc = fast_tanh(c);
                    let dh = dhs[(i * t + s) * h + j] + dh_next[i * h + j];
                    let dc = dh * og * (1.0 - tc * tc) + dc_next[i * h + j];
                    dc_next[i * h + j] = dc * fg;
                    dg[j] = dc * gg * ig * (1.0 - ig);
                    dg[h + j] = dc * c_prev * fg * (1.0 - fg);
                    dg[2 * h + j] = dc * ig * (1.0 - gg * gg);
                    dg[3 * h + j] = dh * tc * og * (1.0 - og);
                }
            }
            // dh_{s-1} = dgates_s W_hh (4H x H, row-major).
            dh_next.fill(0.0);
            if s > 0 {
                gemm_acc(b, h, g4, &mut dh_next, h, &dgx[s * g4..], t * g4, 1, &w, h, 1);
            }
        }
        let mut dgx = Tensor::from_vec(dgx, (b, t, g4), gx.device())?;
        // dW_hh = sum over steps of dgates_s^T h_{s-1}: one matmul over all (sample, step) rows.
        let zeros = Tensor::zeros((b, 1, h), hs.dtype(), hs.device())?;
        let h_prev = if t > 1 { Tensor::cat(&[&zeros, &hs.narrow(1, 0, t - 1)?], 1)? } else { zeros };
        let dw = dgx.reshape((b * t, g4))?.t()?.matmul(&h_prev.reshape((b * t, h))?)?;
        if self.repeat.is_some() {
            // One input fed at every step: its gradient is the sum over the steps.
            dgx = dgx.sum_keepdim(1)?;
        }
        Ok((Some(dgx), Some(dw)))
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Device, Tensor};
    use candle_nn::{VarBuilder, VarMap};

    use super::*;

    /// Reference semantics: candle-nn's own LSTM on the same weights, stepping one input at
    /// a time.
    fn candle_nn_lstm(in_dim: usize, hidden: usize, vb: VarBuilder) -> Result<candle_nn::LSTM> {
        candle_nn::lstm(in_dim, hidden, candle_nn::LSTMConfig::default(), vb)
    }

    #[test]
    fn lstm_matches_candle_nn_lstm_on_the_same_weights() {
        use candle_nn::RNN;
        let (vm, dev) = (VarMap::new(), Device::Cpu);
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
        let ours = Lstm::new(7, 11, vb.pp("l")).unwrap();
        let theirs = candle_nn_lstm(7, 11, vb.pp("l")).unwrap();
        let xs = Tensor::randn(0f32, 1.0, (3, 9, 7), &dev).unwrap();
        let h_ours = ours.last_hidden(&xs).unwrap();
        let states = theirs.seq(&xs).unwrap();
        let h_theirs = theirs.states_to_tensor(&states).unwrap().narrow(1, 8, 1).unwrap().squeeze(1).unwrap();
        let d = (h_ours - h_theirs).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d < 1e-5, "last hidden states differ by {d}");
        // A constant input repeated equals feeding the same input every step.
        let x = Tensor::randn(0f32, 1.0, (3, 7), &dev).unwrap();
        let rep = ours.repeat_input(&x, 5).unwrap();
        let seq = x.unsqueeze(1).unwrap().repeat((1, 5, 1)).unwrap();
        let hs = theirs.states_to_tensor(&theirs.seq(&seq).unwrap()).unwrap();
        let d = (rep - hs).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d < 1e-5, "decoder states differ by {d}");
    }

    #[test]
    fn fused_lstm_backward_matches_finite_differences() {
        use candle_core::Var;
        let dev = Device::Cpu;
        let (b, t, h) = (3, 5, 4);
        // A sequence input, and one input repeated at every step (the decoder's).
        for repeated in [false, true] {
            let op = || LstmRecurrence::new(repeated.then_some(t), true);
            let gx = Var::from_tensor(&Tensor::randn(0f32, 1.0, (b, if repeated { 1 } else { t }, 4 * h), &dev).unwrap()).unwrap();
            let w = Var::from_tensor(&Tensor::randn(0f32, 0.5, (4 * h, h), &dev).unwrap()).unwrap();
            let r = Tensor::randn(0f32, 1.0, (b, t, h), &dev).unwrap();
            let loss = |gx: &Tensor, w: &Tensor| -> f32 {
                let hs = gx.apply_op2(w, op()).unwrap();
                (hs * &r).unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap()
            };
            let hs = gx.as_tensor().apply_op2(w.as_tensor(), op()).unwrap();
            let grads = (hs * &r).unwrap().sum_all().unwrap().backward().unwrap();
            for (var, name) in [(&gx, "gx"), (&w, "W_hh")] {
                let analytic: Vec<f32> = grads.get(var.as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap();
                let base: Vec<f32> = var.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                let shape = var.as_tensor().shape().clone();
                for k in (0..base.len()).step_by(if repeated { 3 } else { 7 }) {
                    let eps = 1e-2f32;
                    let at = |d: f32| {
                        let mut v = base.clone();
                        v[k] += d;
                        let t = Tensor::from_vec(v, shape.clone(), &dev).unwrap();
                        if name == "gx" {
                            loss(&t, w.as_tensor())
                        } else {
                            loss(gx.as_tensor(), &t)
                        }
                    };
                    let numeric = (at(eps) - at(-eps)) / (2.0 * eps);
                    let err = (numeric - analytic[k]).abs();
                    assert!(err < 2e-3 + 2e-2 * numeric.abs(), "repeated {repeated}, {name}[{k}]: analytic {} numeric {numeric}", analytic[k]);
                }
            }
        }
    }

    #[test]
    fn fast_tanh_is_within_a_few_ulp_of_tanh() {
        let mut worst = 0f32;
        for k in -200_000..=200_000 {
            let x = k as f32 * 1e-4; // [-20, 20]
            let (a, b) = (fast_tanh(x), x.tanh());
            worst = worst.max((a - b).abs() / b.abs().max(1e-30).max(f32::EPSILON));
        }
        assert!(worst < 8.0 * f32::EPSILON, "relative error {worst}");
        assert_eq!(fast_tanh(0.0), 0.0);
        assert!((fast_tanh(1e4) - 1.0).abs() < 4.0 * f32::EPSILON);
    }

    #[test]
    fn plain_recurrence_matches_the_fused_one() {
        let (vm, dev) = (VarMap::new(), Device::Cpu);
        let fused = Lstm::new(5, 6, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
        let plain = fused.clone().with_fused_recurrence(false);
        let xs = Tensor::randn(0f32, 1.0, (2, 7, 5), &dev).unwrap();
        let d = (fused.last_hidden(&xs).unwrap() - plain.last_hidden(&xs).unwrap()).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d < 1e-5, "fused and plain recurrences differ by {d}");
        let x = Tensor::randn(0f32, 1.0, (2, 5), &dev).unwrap();
        let d =
            (fused.repeat_input(&x, 4).unwrap() - plain.repeat_input(&x, 4).unwrap()).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d < 1e-5, "fused and plain repeated inputs differ by {d}");
    }

    #[test]
    fn constant_weights_laid_out_once_give_the_variables_output_to_the_bit() {
        let (vm, dev) = (VarMap::new(), Device::Cpu);
        let trained = Lstm::new(5, 6, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
        assert!(trained.w_hh_t.is_none(), "a variable W_hh is transposed at each call");
        let weights: std::collections::HashMap<String, Tensor> =
            vm.data().lock().unwrap().iter().map(|(k, v)| (k.clone(), v.as_tensor().copy().unwrap())).collect();
        let loaded = Lstm::new(5, 6, VarBuilder::from_tensors(weights, DType::F32, &dev)).unwrap();
        assert!(loaded.w_hh_t.is_some(), "a constant W_hh is transposed once");
        let bits = |t: Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap().into_iter().map(f32::to_bits).collect::<Vec<_>>();
        let xs = Tensor::randn(0f32, 1.0, (3, 7, 5), &dev).unwrap();
        assert_eq!(bits(trained.last_hidden(&xs).unwrap()), bits(loaded.last_hidden(&xs).unwrap()));
        let x = Tensor::randn(0f32, 1.0, (3, 5), &dev).unwrap();
        assert_eq!(bits(trained.repeat_input(&x, 25).unwrap()), bits(loaded.repeat_input(&x, 25).unwrap()));
    }
}
