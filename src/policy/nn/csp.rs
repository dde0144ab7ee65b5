//! CSP: Convolutional Social Pooling (Deo & Trivedi's CS-LSTM with maneuvers), as the
//! reference model.py: shared track encoder, dynamics embedding, social pooling, maneuver
//! heads and an LSTM decoder with 6 maneuver modes and 1/sigma outputs.
//!
//! Weights (VarBuilder prefixes): `enc.{ip_emb,lstm}`, `dyn_emb`, `soc.{conv,conv_3x1}`,
//! `dec.{op_lat,op_lon,lstm,op}`.

use candle_core::{Device, Module, Tensor, D};
use candle_nn::{linear, Linear, VarBuilder};
use serde::{Deserialize, Serialize};

use super::batch::{Inputs, NeighbourFrame, Part};
use super::calibration::Calibration;
use super::decode::{self, Output};
use super::lstm::Lstm;
use super::social::{leaky, SocialPooling, TrackEncoder, POOLED_ROWS};
use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::policy::{Policy, Prediction};
use crate::units::{FUT_LEN, HIST_LEN, LAT_MODES, LON_MODES, MANEUVER_WIDTH, STEPS_PER_S};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
/// The sizes of CSP and FC-CSP (the reference CS-LSTM's by default) and their input switches.
pub struct CspConfig {
    /// Width of the input embedding of each (x, y) point.
    pub input_embedding: usize,
    /// Hidden size of the history encoder's LSTM.
    pub encoder: usize,
    /// Width of the target's dynamics embedding.
    pub dyn_embedding: usize,
    /// Channels of the social pooling's 3x3 convolution.
    pub soc_conv: usize,
    /// Channels of the social pooling's 3x1 convolution.
    pub conv_3x1: usize,
    /// Hidden size of the decoder's LSTM.
    pub decoder: usize,
    /// Negative slope of the leaky ReLUs.
    pub leaky_slope: f64,
    /// Positions are divided by this on input and multiplied on output (the reference: 1,
    /// raw feet).
    #[serde(default = "one")]
    pub pos_scale: f32,
    /// Predict the offset from the constant-velocity extrapolation instead of the position
    /// (the reference: false).
    #[serde(default)]
    pub cv_residual: bool,
    /// Where neighbour histories are measured from (ours: their own position; the reference:
    /// the target's, one encoding per target-neighbour pair).
    #[serde(default)]
    pub neighbour_frame: NeighbourFrame,
    /// The decoder takes the maneuver encoding and the maneuver heads exist (the reference's
    /// `use_maneuvers`); without, one trajectory per target and no maneuver probabilities.
    #[serde(default = "yes")]
    pub maneuvers: bool,
}

fn one() -> f32 {
    1.0
}

fn yes() -> bool {
    true
}

impl Default for CspConfig {
    /// The reference sizes: 194,954 parameters.
    fn default() -> Self {
        CspConfig {
            input_embedding: 32,
            encoder: 64,
            dyn_embedding: 32,
            soc_conv: 64,
            conv_3x1: 16,
            decoder: 128,
            leaky_slope: 0.1,
            pos_scale: 1.0,
            cv_residual: false,
            neighbour_frame: NeighbourFrame::Own,
            maneuvers: true,
        }
    }
}

impl CspConfig {
    /// Width of the social context one pooling block produces.
    pub fn social_dim(&self) -> usize {
        self.conv_3x1 * POOLED_ROWS
    }
}

/// Which maneuver modes inference decodes: the most likely one (the policy's prediction,
/// a sixth of the decoder's work) or all 6 (for users who show them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Modes {
    #[default]
    /// The most likely mode only.
    MostLikely,
    /// All 6 modes.
    All,
}

/// Maneuver heads and the LSTM decoder: context -> trajectory distribution.
#[derive(Debug, Clone)]
pub(crate) struct Decoder {
    /// The lateral and longitudinal heads; None without maneuvers.
    heads: Option<(Linear, Linear)>,
    lstm: Lstm,
    op: Linear,
}

impl Decoder {
    fn new(context: usize, hidden: usize, maneuvers: bool, vb: VarBuilder) -> Result<Self> {
        let heads = if maneuvers { Some((linear(context, LAT_MODES, vb.pp("op_lat"))?, linear(context, LON_MODES, vb.pp("op_lon"))?)) } else { None };
        Ok(Decoder {
            heads,
            lstm: Lstm::new(context + if maneuvers { MANEUVER_WIDTH } else { 0 }, hidden, vb.pp("lstm"))?,
            // Per step: mu_x, mu_y, log 1/sigma_x, log 1/sigma_y, atanh rho.
            op: linear(hidden, 5, vb.pp("op"))?,
        })
    }

    fn with_fused_recurrence(mut self, fused: bool) -> Self {
        self.lstm = self.lstm.with_fused_recurrence(fused);
        self
    }

    /// Without maneuver heads the logits are zeros: every mode equally likely (and all decode
    /// the same trajectory).
    fn maneuver_logits(&self, ctx: &Tensor) -> Result<(Tensor, Tensor)> {
        match &self.heads {
            Some((lat, lon)) => Ok((lat.forward(ctx)?, lon.forward(ctx)?)),
            None => {
                let b = ctx.dim(0)?;
                Ok((Tensor::zeros((b, LAT_MODES), ctx.dtype(), ctx.device())?, Tensor::zeros((b, LON_MODES), ctx.dtype(), ctx.device())?))
            }
        }
    }

    /// `maneuvers`: (K * B, 5) one-hot lat|lon rows, mode-major, to decode K given modes per
    /// target; None decodes all 6.
    fn forward(&self, ctx: &Tensor, maneuvers: Option<&Tensor>) -> Result<(Tensor, Tensor, Tensor)> {
        let (lat_logits, lon_logits) = self.maneuver_logits(ctx)?;
        let b = ctx.dim(0)?;
        let all;
        let onehot = match maneuvers {
            Some(m) => m,
            None => {
                all = decode::all_modes(b, ctx.device())?;
                &all
            }
        };
        let k = onehot.dim(0)? / b;
        // Without maneuver input one decoding serves every mode asked for.
        let decoded = if self.heads.is_some() { k } else { 1 };
        let hs = if self.heads.is_some() {
            let ctx = ctx.unsqueeze(0)?.broadcast_as((k, b, ctx.dim(1)?))?.reshape((k * b, ()))?;
            self.lstm.repeat_input(&Tensor::cat(&[&ctx, onehot], 1)?, FUT_LEN)? // (K B, 25, H)
        } else {
            self.lstm.repeat_input(ctx, FUT_LEN)?
        };
        let raw = self.op.forward(&hs)?;
        let mu = raw.narrow(D::Minus1, 0, 2)?;
        let inv_sigma = raw.narrow(D::Minus1, 2, 2)?.exp()?;
        let rho = raw.narrow(D::Minus1, 4, 1)?.tanh()?;
        let traj = Tensor::cat(&[mu, inv_sigma, rho], D::Minus1)?.reshape((decoded, b, FUT_LEN, 5))?;
        let traj = if decoded == k { traj } else { traj.broadcast_as((k, b, FUT_LEN, 5))?.contiguous()? };
        Ok((lat_logits, lon_logits, traj))
    }
}

#[derive(Debug, Clone)]
/// CSP: convolutional social pooling over the neighbours' history encodings (the level-0 network).
pub struct Csp {
    enc: TrackEncoder,
    dyn_emb: Linear,
    soc: SocialPooling,
    dec: Decoder,
    cfg: CspConfig,
    device: Device,
    modes: Modes,
    /// Applied to every prediction; None gives the network's raw Gaussians.
    calibration: Option<Calibration>,
}

impl Csp {
    /// The network of `cfg`'s sizes with its weights from `vb` (prefixes `enc`, `dyn_emb`,
    /// `soc`, `dec`; PyTorch's layer suffixes). A `VarBuilder` over a `VarMap` creates them.
    pub fn new(cfg: &CspConfig, vb: VarBuilder) -> Result<Self> {
        Self::with_extra_context(cfg, 0, vb)
    }

    /// Loads weights from safetensors bytes (as `mfrbp train` or `mfrbp store` writes them).
    pub fn from_safetensors(cfg: &CspConfig, bytes: &[u8], device: &Device) -> Result<Self> {
        Self::new(cfg, super::weights::var_builder(bytes, device)?)
    }

    /// A CSP whose decoder takes `extra` more context features (FC-CSP's future block).
    pub(crate) fn with_extra_context(cfg: &CspConfig, extra: usize, vb: VarBuilder) -> Result<Self> {
        let s = cfg.leaky_slope;
        let context = cfg.social_dim() + cfg.dyn_embedding + extra;
        Ok(Csp {
            enc: TrackEncoder::new(cfg.input_embedding, cfg.encoder, s, vb.pp("enc"))?,
            dyn_emb: linear(cfg.encoder, cfg.dyn_embedding, vb.pp("dyn_emb"))?,
            soc: SocialPooling::new(cfg.encoder, cfg.soc_conv, cfg.conv_3x1, s, vb.pp("soc"))?,
            dec: Decoder::new(context, cfg.decoder, cfg.maneuvers, vb.pp("dec"))?,
            cfg: cfg.clone(),
            device: vb.device().clone(),
            modes: Modes::default(),
            calibration: None,
        })
    }

    /// The same model decoding `modes` in [`Policy::predict`].
    pub fn with_modes(mut self, modes: Modes) -> Self {
        self.modes = modes;
        self
    }

    /// The same model with its predicted σ calibrated by `calibration` (None: raw output).
    pub fn with_calibration(mut self, calibration: Option<Calibration>) -> Self {
        self.calibration = calibration;
        self
    }

    /// The σ calibration it applies, if any.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// The same model with its LSTMs' recurrences fused (the default) or computed with plain
    /// per-step candle ops (the training benchmark's baseline).
    pub fn with_fused_recurrence(mut self, fused: bool) -> Self {
        self.enc = self.enc.with_fused_recurrence(fused);
        self.dec = self.dec.with_fused_recurrence(fused);
        self
    }

    /// Its sizes.
    pub fn config(&self) -> &CspConfig {
        &self.cfg
    }

    /// The device its tensors live on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Maneuver logits (B, 3), (B, 2) of a context.
    pub fn maneuver_logits(&self, ctx: &Tensor) -> Result<(Tensor, Tensor)> {
        self.dec.maneuver_logits(ctx)
    }

    /// The history context of each target: (B, social 80 + dynamics 32).
    pub fn context(&self, inp: &Inputs) -> Result<Tensor> {
        if inp.frame != self.cfg.neighbour_frame {
            return Err(Error::invalid(format!(
                "inputs built in the {:?} neighbour frame for a model whose convention is {:?} (build them with Inputs::in_frame)",
                inp.frame, self.cfg.neighbour_frame
            )));
        }
        self.context_of(inp, &self.encode_histories(&inp.hist)?)
    }

    /// Encodings (N, encoder) of the histories' rows (N, 16, 2); each row depends on its
    /// history alone, so a row can be reused wherever that history is encoded again.
    pub fn encode_histories(&self, hist: &Tensor) -> Result<Tensor> {
        Ok(self.enc.forward(&scale(hist, self.cfg.pos_scale)?)?)
    }

    /// [`Csp::context`] from the encodings of `inp.hist`'s rows.
    pub fn context_of(&self, inp: &Inputs, enc: &Tensor) -> Result<Tensor> {
        let dynamics = leaky(&self.dyn_emb.forward(&enc.index_select(&inp.targets, 0)?)?, self.cfg.leaky_slope)?;
        let social = self.soc.forward(enc, &inp.grid)?;
        Ok(Tensor::cat(&[social, dynamics], 1)?)
    }

    /// Decodes a context into the output distribution, in feet relative to each target;
    /// `maneuvers` as [`Csp::forward`].
    pub fn decode(&self, inp: &Inputs, ctx: &Tensor, maneuvers: Option<&Tensor>) -> Result<Output> {
        let (lat_logits, lon_logits, traj) = self.dec.forward(ctx, maneuvers)?;
        let cfg = &self.cfg;
        let traj = if cfg.pos_scale != 1.0 || cfg.cv_residual {
            let mut mu = scale(&traj.narrow(D::Minus1, 0, 2)?, 1.0 / cfg.pos_scale)?;
            if cfg.cv_residual {
                mu = mu.broadcast_add(&cv_offsets(&inp.hist.index_select(&inp.targets, 0)?)?)?;
            }
            let inv_sigma = scale(&traj.narrow(D::Minus1, 2, 2)?, cfg.pos_scale)?;
            Tensor::cat(&[mu, inv_sigma, traj.narrow(D::Minus1, 4, 1)?], D::Minus1)?
        } else {
            traj
        };
        Ok(Output { lat_logits, lon_logits, traj, most_likely: None })
    }

    /// The targets' predictions from their context, decoding the modes this model is set to,
    /// calibrated if it has a calibration.
    pub(crate) fn predict_context(&self, inp: &Inputs, parts: &[Part], ctx: &Tensor) -> Result<Vec<Prediction>> {
        let mut preds = self.predict_context_raw(inp, parts, ctx)?;
        if let Some(c) = &self.calibration {
            preds.iter_mut().for_each(|p| c.apply(p));
        }
        Ok(preds)
    }

    fn predict_context_raw(&self, inp: &Inputs, parts: &[Part], ctx: &Tensor) -> Result<Vec<Prediction>> {
        if !self.cfg.maneuvers {
            // One trajectory: no maneuver probabilities, no modes (as CV).
            let mut out = self.decode(inp, ctx, Some(&decode::onehot(&vec![0; inp.n_targets()], ctx.device())?))?;
            out.most_likely = Some(vec![0; inp.n_targets()]);
            let mut preds = out.predictions(inp, parts)?;
            preds.iter_mut().for_each(|p| (p.lat_probs, p.lon_probs, p.modes) = (None, None, Vec::new()));
            return Ok(preds);
        }
        if self.modes == Modes::All {
            return self.decode(inp, ctx, None)?.predictions(inp, parts);
        }
        let (lat, lon) = self.maneuver_logits(ctx)?;
        let best = decode::most_likely(&lat, &lon)?;
        let mut out = self.decode(inp, ctx, Some(&decode::onehot(&best, ctx.device())?))?;
        out.most_likely = Some(best);
        out.predictions(inp, parts)
    }

    /// The network on prepared inputs. `maneuvers`: (K * B, 5) one-hot lat|lon rows,
    /// mode-major, decode K given modes per target; None decodes all 6.
    pub fn forward(&self, inp: &Inputs, maneuvers: Option<&Tensor>) -> Result<Output> {
        self.decode(inp, &self.context(inp)?, maneuvers)
    }
}

fn scale(xs: &Tensor, by: f32) -> Result<Tensor> {
    Ok(if by == 1.0 { xs.clone() } else { (xs / by as f64)? })
}

/// Constant-velocity offsets (B, 25, 2) from own-relative histories (B, 16, 2): the mean
/// velocity of the last second, as [`crate::policy::cv`].
fn cv_offsets(hist: &Tensor) -> Result<Tensor> {
    let back = hist.narrow(1, HIST_LEN - 1 - STEPS_PER_S, 1)?; // 1 s before t; the point at t is (0, 0)
    let v = (back * (-1.0 / STEPS_PER_S as f64))?; // (B, 1, 2) per 5 Hz step
    let steps: Vec<f32> = (1..=FUT_LEN).map(|k| k as f32).collect();
    let steps = Tensor::from_vec(steps, (1, FUT_LEN, 1), hist.device())?.to_dtype(hist.dtype())?;
    Ok(v.broadcast_mul(&steps)?)
}

impl Policy for Csp {
    fn name(&self) -> &str {
        "CSP"
    }
    fn predict(&self, scene: &Scene, targets: &[usize], _others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        if targets.is_empty() {
            return Ok(Vec::new());
        }
        let parts = [Part { scene, targets }];
        let inp = Inputs::in_frame(&parts, self.cfg.neighbour_frame, &self.device)?;
        self.predict_context(&inp, &parts, &self.context(&inp)?)
    }
}
