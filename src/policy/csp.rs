//! CSP: Convolutional Social Pooling (Deo & Trivedi's CS-LSTM with maneuvers), as the
//! reference model.py: shared track encoder, dynamics embedding, social pooling, maneuver
//! heads and an LSTM decoder with 6 maneuver modes and 1/sigma outputs.
//!
//! Weights (VarBuilder prefixes): `enc.{ip_emb,lstm}`, `dyn_emb`, `soc.{conv,conv_3x1}`,
//! `dec.{op_lat,op_lon,lstm,op}`.

use candle_core::{Device, Module, Tensor, D};
use candle_nn::{linear, Linear, VarBuilder};
use serde::{Deserialize, Serialize};

use super::batch::{Inputs, Part};
use super::social::{leaky, SocialPooling, TrackEncoder, POOLED_ROWS};
use super::{lstm::Lstm, Gaussian, Mode, Policy, Prediction};
use crate::error::Result;
use crate::ngsim::samples::{FUT_LEN, HIST_LEN, LAT_MODES, LON_MODES};
use crate::ngsim::Scene;

/// Number of maneuver modes decoded at inference: lon (2) x lat (3), index lon * 3 + lat.
pub const MODES: usize = LAT_MODES * LON_MODES;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CspConfig {
    pub input_embedding: usize,
    pub encoder: usize,
    pub dyn_embedding: usize,
    pub soc_conv: usize,
    pub conv_3x1: usize,
    pub decoder: usize,
    pub leaky_slope: f64,
    /// Positions are divided by this on input and multiplied on output (the reference: 1,
    /// raw feet).
    #[serde(default = "one")]
    pub pos_scale: f32,
    /// Predict the offset from the constant-velocity extrapolation instead of the position
    /// (the reference: false).
    #[serde(default)]
    pub cv_residual: bool,
}

fn one() -> f32 {
    1.0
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
    MostLikely,
    All,
}

/// Raw network output for B targets.
#[derive(Debug, Clone)]
pub struct Output {
    /// (B, 3) and (B, 2) maneuver logits.
    pub lat_logits: Tensor,
    pub lon_logits: Tensor,
    /// (K, B, 25, 5): mu_x, mu_y (feet, relative to the target's position at t), 1/sigma_x,
    /// 1/sigma_y (1/feet), rho. K = 6 (all modes, index lon * 3 + lat) or the given modes.
    pub traj: Tensor,
    /// Where only the most likely mode was decoded (K = 1): its index per target.
    pub most_likely: Option<Vec<usize>>,
}

/// Maneuver heads and the LSTM decoder: context -> trajectory distribution.
#[derive(Debug, Clone)]
pub(crate) struct Decoder {
    op_lat: Linear,
    op_lon: Linear,
    lstm: Lstm,
    op: Linear,
}

impl Decoder {
    fn new(context: usize, hidden: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Decoder {
            op_lat: linear(context, LAT_MODES, vb.pp("op_lat"))?,
            op_lon: linear(context, LON_MODES, vb.pp("op_lon"))?,
            lstm: Lstm::new(context + LAT_MODES + LON_MODES, hidden, vb.pp("lstm"))?,
            op: linear(hidden, 5, vb.pp("op"))?,
        })
    }

    fn maneuver_logits(&self, ctx: &Tensor) -> Result<(Tensor, Tensor)> {
        Ok((self.op_lat.forward(ctx)?, self.op_lon.forward(ctx)?))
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
                all = all_modes(b, ctx)?;
                &all
            }
        };
        let k = onehot.dim(0)? / b;
        let ctx = ctx.unsqueeze(0)?.broadcast_as((k, b, ctx.dim(1)?))?.reshape((k * b, ()))?;
        let hs = self.lstm.repeat_input(&Tensor::cat(&[&ctx, onehot], 1)?, FUT_LEN)?; // (K B, 25, H)
        let raw = self.op.forward(&hs)?;
        let mu = raw.narrow(D::Minus1, 0, 2)?;
        let inv_sigma = raw.narrow(D::Minus1, 2, 2)?.exp()?;
        let rho = raw.narrow(D::Minus1, 4, 1)?.tanh()?;
        let traj = Tensor::cat(&[mu, inv_sigma, rho], D::Minus1)?.reshape((k, b, FUT_LEN, 5))?;
        Ok((lat_logits, lon_logits, traj))
    }
}

/// One-hot (lat | lon) rows of every mode for B targets, mode-major (index lon * 3 + lat).
fn all_modes(b: usize, like: &Tensor) -> Result<Tensor> {
    onehot_rows(&(0..MODES).flat_map(|m| std::iter::repeat_n(m, b)).collect::<Vec<_>>(), like)
}

/// One one-hot (lat | lon) row per mode index (lon * 3 + lat).
fn onehot_rows(modes: &[usize], like: &Tensor) -> Result<Tensor> {
    let mut onehot = vec![0f32; modes.len() * 5];
    for (row, &m) in onehot.chunks_exact_mut(5).zip(modes) {
        row[m % LAT_MODES] = 1.0;
        row[LAT_MODES + m / LAT_MODES] = 1.0;
    }
    Ok(Tensor::from_vec(onehot, (modes.len(), 5), like.device())?.to_dtype(like.dtype())?)
}

#[derive(Debug, Clone)]
pub struct Csp {
    enc: TrackEncoder,
    dyn_emb: Linear,
    soc: SocialPooling,
    dec: Decoder,
    cfg: CspConfig,
    device: Device,
    modes: Modes,
}

impl Csp {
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
            dec: Decoder::new(context, cfg.decoder, vb.pp("dec"))?,
            cfg: cfg.clone(),
            device: vb.device().clone(),
            modes: Modes::default(),
        })
    }

    /// The same model decoding `modes` in [`Policy::predict`].
    pub fn with_modes(mut self, modes: Modes) -> Self {
        self.modes = modes;
        self
    }

    pub fn config(&self) -> &CspConfig {
        &self.cfg
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Maneuver logits (B, 3), (B, 2) of a context.
    pub fn maneuver_logits(&self, ctx: &Tensor) -> Result<(Tensor, Tensor)> {
        self.dec.maneuver_logits(ctx)
    }

    /// The history context of each target: (B, social 80 + dynamics 32).
    pub fn context(&self, inp: &Inputs) -> Result<Tensor> {
        let hist = scale(&inp.hist, self.cfg.pos_scale)?;
        let enc = self.enc.forward(&hist)?;
        let dynamics = leaky(&self.dyn_emb.forward(&enc.index_select(&inp.targets, 0)?)?, self.cfg.leaky_slope)?;
        let social = self.soc.forward(&enc, &inp.grid)?;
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

    /// The targets' predictions from their context, decoding the modes this model is set to.
    pub(crate) fn predict_context(&self, inp: &Inputs, parts: &[Part], ctx: &Tensor) -> Result<Vec<Prediction>> {
        if self.modes == Modes::All {
            return self.decode(inp, ctx, None)?.predictions(inp, parts);
        }
        // The reference's most likely mode: argmax lat, argmax lon (of the logits, as of
        // their softmax).
        let (lat, lon) = self.maneuver_logits(ctx)?;
        let (lat, lon): (Vec<Vec<f32>>, Vec<Vec<f32>>) = (lat.to_vec2()?, lon.to_vec2()?);
        let best: Vec<usize> = lat.iter().zip(&lon).map(|(la, lo)| argmax(lo) * LAT_MODES + argmax(la)).collect();
        let onehot = onehot_rows(&best, ctx)?;
        let mut out = self.decode(inp, ctx, Some(&onehot))?;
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
/// velocity of the last second, as [`super::cv`].
fn cv_offsets(hist: &Tensor) -> Result<Tensor> {
    let back = hist.narrow(1, HIST_LEN - 6, 1)?; // 1 s before t; the point at t is (0, 0)
    let v = (back * (-1.0 / 5.0))?; // (B, 1, 2) per 5 Hz step
    let steps: Vec<f32> = (1..=FUT_LEN).map(|k| k as f32).collect();
    let steps = Tensor::from_vec(steps, (1, FUT_LEN, 1), hist.device())?.to_dtype(hist.dtype())?;
    Ok(v.broadcast_mul(&steps)?)
}

impl Output {
    /// Per target: the decoded modes with their probabilities and the most likely one, in
    /// the scene's absolute frame (feet). Needs all 6 modes or `most_likely`.
    pub fn predictions(&self, inp: &Inputs, parts: &[Part]) -> Result<Vec<Prediction>> {
        let softmax = |t: &Tensor| -> Result<Vec<Vec<f32>>> { Ok(candle_nn::ops::softmax(t, D::Minus1)?.to_vec2()?) };
        let lat = softmax(&self.lat_logits)?;
        let lon = softmax(&self.lon_logits)?;
        let (k, b, _, _) = self.traj.dims4()?;
        if k != MODES && self.most_likely.is_none() {
            return Err(crate::Error::invalid(format!("{k} decoded modes without their labels")));
        }
        let traj: Vec<f32> = self.traj.flatten_all()?.to_vec1()?;
        Ok((0..b)
            .map(|i| {
                let (p, a) = inp.target_agents[i];
                let origin = parts[p].scene.agents[a].position();
                let modes: Vec<Mode> = (0..k)
                    .map(|m| {
                        let steps = traj[(m * b + i) * FUT_LEN * 5..][..FUT_LEN * 5]
                            .chunks_exact(5)
                            .map(|s| Gaussian {
                                mean: [origin[0] + s[0], origin[1] + s[1]],
                                sigma_x: 1.0 / s[2],
                                sigma_y: 1.0 / s[3],
                                rho: s[4],
                            })
                            .collect();
                        let index = self.most_likely.as_ref().map_or(m, |best| best[i]);
                        let (la, lo) = (index % LAT_MODES, index / LAT_MODES);
                        Mode { lat: la as u8, lon: lo as u8, probability: lat[i][la] * lon[i][lo], steps }
                    })
                    .collect();
                // The reference's most likely mode: argmax lat, argmax lon.
                let best = if self.most_likely.is_some() { 0 } else { argmax(&lon[i]) * LAT_MODES + argmax(&lat[i]) };
                Prediction {
                    steps: modes[best].steps.clone(),
                    lat_probs: Some([lat[i][0], lat[i][1], lat[i][2]]),
                    lon_probs: Some([lon[i][0], lon[i][1]]),
                    modes,
                }
            })
            .collect())
    }
}

fn argmax(v: &[f32]) -> usize {
    v.iter().enumerate().fold(0, |best, (i, &x)| if x > v[best] { i } else { best })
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
        let inp = Inputs::new(&parts, &self.device)?;
        self.predict_context(&inp, &parts, &self.context(&inp)?)
    }
}
