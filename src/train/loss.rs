//! Training losses, as the reference train.py / utils.py (all means over valid steps).
//!
//! `pred`: (B, 25, 5) = mu_x, mu_y, 1/sigma_x, 1/sigma_y, rho; `fut`: (B, 25, 2);
//! `mask`: (B, 25), 1 where the ground truth exists and the sample counts.
//!
//! Each mean is a sum (the `*_sum` functions) over a count; a data-parallel step divides
//! each shard's sum by the whole batch's count, so that the shards' losses add up to the
//! batch's mean and their gradients to its gradient.

use candle_core::{Result, Tensor, D};

fn parts(pred: &Tensor, fut: &Tensor) -> Result<(Tensor, Tensor)> {
    let d = (fut - pred.narrow(D::Minus1, 0, 2)?)?; // (B, 25, 2)
    Ok((d.narrow(D::Minus1, 0, 1)?.squeeze(D::Minus1)?, d.narrow(D::Minus1, 1, 1)?.squeeze(D::Minus1)?))
}

/// Sum of `per_step` where `mask` > 0; masked steps are selected out, not multiplied by
/// 0, so an infinite value there cannot turn the loss into NaN.
fn masked_sum(per_step: &Tensor, mask: &Tensor) -> Result<Tensor> {
    mask.gt(0.0)?.where_cond(&(per_step * mask)?, &per_step.zeros_like()?)?.sum_all()
}

/// `sum` over the count of `mask` (at least 1).
fn over_count(sum: Tensor, mask: &Tensor) -> Result<Tensor> {
    sum.div(&mask.sum_all()?.maximum(1.0)?)
}

/// tanh saturates to exactly +-1 in f32; keep 1 - rho^2 away from 0.
pub const RHO_LIMIT: f64 = 1.0 - 1e-6;

/// Squared Euclidean error, mean over valid steps (feet^2).
pub fn masked_mse(pred: &Tensor, fut: &Tensor, mask: &Tensor) -> Result<Tensor> {
    over_count(squared_error_sum(pred, fut, mask)?, mask)
}

/// Squared Euclidean error summed over valid steps (feet^2).
pub fn squared_error_sum(pred: &Tensor, fut: &Tensor, mask: &Tensor) -> Result<Tensor> {
    let (dx, dy) = parts(pred, fut)?;
    masked_sum(&(dx.sqr()? + dy.sqr()?)?, mask)
}

/// Bivariate Gaussian negative log-likelihood with s = 1/sigma, mean over valid steps (nats):
/// 0.5/(1-rho^2) (sx^2 dx^2 + sy^2 dy^2 - 2 rho sx sy dx dy) - log(sx sy / sqrt(1-rho^2)) + log(2 pi).
pub fn masked_nll(pred: &Tensor, fut: &Tensor, mask: &Tensor) -> Result<Tensor> {
    over_count(nll_sum(pred, fut, mask)?, mask)
}

/// [`masked_nll`] summed over valid steps instead of averaged.
pub fn nll_sum(pred: &Tensor, fut: &Tensor, mask: &Tensor) -> Result<Tensor> {
    let (dx, dy) = parts(pred, fut)?;
    let ch = |i| pred.narrow(D::Minus1, i, 1).and_then(|t| t.squeeze(D::Minus1));
    let (sx, sy, rho) = (ch(2)?, ch(3)?, ch(4)?.clamp(-RHO_LIMIT, RHO_LIMIT)?);
    let one_minus_r2 = (1.0 - rho.sqr()?)?;
    let (ax, ay) = ((&sx * &dx)?, (&sy * &dy)?);
    let quad = ((ax.sqr()? + ay.sqr()?)? - ((&rho * &ax)? * &ay)?.affine(2.0, 0.0)?)?;
    let quad = (quad * 0.5)?.div(&one_minus_r2)?;
    let log_det = ((sx.log()? + sy.log()?)? - (one_minus_r2.log()? * 0.5)?)?;
    let per_step = ((quad - log_det)? + (2.0 * std::f64::consts::PI).ln())?;
    masked_sum(&per_step, mask)
}

/// Categorical cross-entropy of logits (B, C) against class indices (B,) u32, weighted
/// by `weight` (B,) (mean over weighted samples).
pub fn weighted_cross_entropy(logits: &Tensor, classes: &Tensor, weight: &Tensor) -> Result<Tensor> {
    over_count(cross_entropy_sum(logits, classes, weight)?, weight)
}

/// [`weighted_cross_entropy`] summed over the weighted samples instead of averaged.
pub fn cross_entropy_sum(logits: &Tensor, classes: &Tensor, weight: &Tensor) -> Result<Tensor> {
    let logp = candle_nn::ops::log_softmax(logits, D::Minus1)?;
    let picked = logp.gather(&classes.unsqueeze(1)?, 1)?.squeeze(1)?;
    (picked * weight)?.sum_all()?.neg()
}
