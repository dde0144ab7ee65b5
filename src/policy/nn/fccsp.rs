//! FC-CSP: future-conditional convolutional social pooling (the MFRBP paper). CSP plus a
//! second social pooling block, architecturally identical to the history block, over the
//! neighbours' predicted futures, encoded by a track encoder of its own; the decoder sees
//! both social tensors.
//!
//! Weights: CSP's (`enc`, `dyn_emb`, `soc`, `dec`; the decoder is wider) plus
//! `fut_enc.{ip_emb,lstm}` and `fut_soc.{conv,conv_3x1}`.

use candle_core::{Device, Tensor};
use candle_nn::VarBuilder;

use super::batch::{Inputs, Part};
use super::csp::{Csp, CspConfig, Modes};
use super::decode::Output;
use super::social::{SocialPooling, TrackEncoder};
use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::policy::{Policy, Prediction};

/// Batches of fewer targets (or a single encoded track) run other gemm kernels, which round
/// differently: FC-CSP's inference pads them with repeats, so that a target's prediction does
/// not depend on the batch it was in (a plan update's few targets equal a full prediction's).
/// Natively (AVX2) batches of 9 or more already agree bit for bit; tests/wasm.rs checks the
/// wasm build.
pub const MIN_BATCH: usize = 10;

/// `targets` repeated to at least [`MIN_BATCH`] (the first `targets.len()` are the targets).
pub(crate) fn padded(targets: &[usize]) -> Vec<usize> {
    targets.iter().copied().cycle().take(targets.len().max(MIN_BATCH)).collect()
}

/// A single track twice (see [`MIN_BATCH`]); the caller keeps the first row.
fn two_rows(tracks: &Tensor) -> Result<Tensor> {
    Ok(if tracks.dim(0)? == 1 { Tensor::cat(&[tracks, tracks], 0)? } else { tracks.clone() })
}

#[derive(Debug, Clone)]
/// FC-CSP: CSP plus a second social pooling block over the neighbours' predicted futures (the level-k network).
pub struct FcCsp {
    base: Csp,
    fut_enc: TrackEncoder,
    fut_soc: SocialPooling,
}

impl FcCsp {
    /// The network with its weights from `vb`: CSP's prefixes plus `fut_enc` and `fut_soc`.
    pub fn new(cfg: &CspConfig, vb: VarBuilder) -> Result<Self> {
        let s = cfg.leaky_slope;
        Ok(FcCsp {
            base: Csp::with_extra_context(cfg, cfg.social_dim(), vb.clone())?,
            fut_enc: TrackEncoder::new(cfg.input_embedding, cfg.encoder, s, vb.pp("fut_enc"))?,
            fut_soc: SocialPooling::new(cfg.encoder, cfg.soc_conv, cfg.conv_3x1, s, vb.pp("fut_soc"))?,
        })
    }

    /// Loads weights from safetensors bytes of any storage (f32, f16, q8).
    pub fn from_safetensors(cfg: &CspConfig, bytes: &[u8], device: &Device) -> Result<Self> {
        Self::new(cfg, super::weights::var_builder(bytes, device)?)
    }

    /// Its sizes.
    pub fn config(&self) -> &CspConfig {
        self.base.config()
    }

    /// The device its tensors live on.
    pub fn device(&self) -> &Device {
        self.base.device()
    }

    /// The same model decoding `modes` in [`Policy::predict`].
    pub fn with_modes(mut self, modes: Modes) -> Self {
        self.base = self.base.with_modes(modes);
        self
    }

    /// As [`Csp::with_calibration`].
    pub fn with_calibration(mut self, calibration: Option<super::calibration::Calibration>) -> Self {
        self.base = self.base.with_calibration(calibration);
        self
    }

    /// The σ calibration it applies, if any.
    pub fn calibration(&self) -> Option<&super::calibration::Calibration> {
        self.base.calibration()
    }

    /// As [`Csp::with_fused_recurrence`].
    pub fn with_fused_recurrence(mut self, fused: bool) -> Self {
        self.base = self.base.with_fused_recurrence(fused);
        self.fut_enc = self.fut_enc.with_fused_recurrence(fused);
        self
    }

    /// History and future context of each target: (B, 80 + 32 + 80). `inp.fut` must hold
    /// the encoded agents' predicted futures.
    pub fn context(&self, inp: &Inputs) -> Result<Tensor> {
        let fut = inp.fut.as_ref().ok_or_else(|| Error::invalid("FC-CSP needs the neighbours' predicted futures"))?;
        self.context_of(inp, &self.encode_histories(&inp.hist)?, &self.encode_futures(fut)?)
    }

    /// As [`Csp::encode_histories`], with FC-CSP's history encoder.
    pub fn encode_histories(&self, hist: &Tensor) -> Result<Tensor> {
        Ok(self.base.encode_histories(&two_rows(hist)?)?.narrow(0, 0, hist.dim(0)?)?)
    }

    /// Encodings (N, encoder) of own-relative predicted futures (N, 25, 2), row by row.
    pub fn encode_futures(&self, fut: &Tensor) -> Result<Tensor> {
        Ok(self.fut_enc.forward(&(two_rows(fut)? / self.config().pos_scale as f64)?)?.narrow(0, 0, fut.dim(0)?)?)
    }

    /// [`FcCsp::context`] from the encodings of `inp.hist`'s and `inp.fut`'s rows.
    pub fn context_of(&self, inp: &Inputs, hist_enc: &Tensor, fut_enc: &Tensor) -> Result<Tensor> {
        Ok(Tensor::cat(&[self.history_context(inp, hist_enc)?, self.future_context(inp, fut_enc)?], 1)?)
    }

    /// The part of the context that depends on histories only: (B, 80 + 32).
    pub fn history_context(&self, inp: &Inputs, hist_enc: &Tensor) -> Result<Tensor> {
        self.base.context_of(inp, hist_enc)
    }

    /// The part that depends on the neighbours' predicted futures: (B, 80).
    pub fn future_context(&self, inp: &Inputs, fut_enc: &Tensor) -> Result<Tensor> {
        Ok(self.fut_soc.forward(fut_enc, &inp.grid)?)
    }

    /// [`Policy::predict`] with the targets' context from `context` (e.g. of memoised
    /// encodings), the batch padded (see [`MIN_BATCH`]).
    pub(crate) fn predict_with(
        &self,
        scene: &Scene,
        targets: &[usize],
        others: &[Option<&Prediction>],
        context: impl FnOnce(&Inputs) -> Result<Tensor>,
    ) -> Result<Vec<Prediction>> {
        if targets.is_empty() {
            return Ok(Vec::new());
        }
        let batch = padded(targets);
        let parts = [Part { scene, targets: &batch }];
        let inp = Inputs::in_frame(&parts, self.config().neighbour_frame, self.base.device())?.with_predictions(&parts, &[others])?;
        let mut out = self.predict_context(&inp, &parts, &context(&inp)?)?;
        out.truncate(targets.len());
        Ok(out)
    }

    /// The targets' predictions from their context, decoding the modes this model is set to.
    pub(crate) fn predict_context(&self, inp: &Inputs, parts: &[Part], ctx: &Tensor) -> Result<Vec<Prediction>> {
        self.base.predict_context(inp, parts, ctx)
    }

    /// The maneuver heads' (lateral, longitudinal) logits of context rows, as [`Csp::maneuver_logits`].
    pub fn maneuver_logits(&self, ctx: &Tensor) -> Result<(Tensor, Tensor)> {
        self.base.maneuver_logits(ctx)
    }

    /// The decoder's output for context rows, as [`Csp::decode`].
    pub fn decode(&self, inp: &Inputs, ctx: &Tensor, maneuvers: Option<&Tensor>) -> Result<Output> {
        self.base.decode(inp, ctx, maneuvers)
    }

    /// As [`Csp::forward`].
    pub fn forward(&self, inp: &Inputs, maneuvers: Option<&Tensor>) -> Result<Output> {
        self.decode(inp, &self.context(inp)?, maneuvers)
    }
}

impl Policy for FcCsp {
    fn name(&self) -> &str {
        "FC-CSP"
    }
    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        self.predict_with(scene, targets, others, |inp| self.context(inp))
    }
}
