//! The networks (candle): CSP and FC-CSP, the parts they share, their inputs and their
//! weights. The candle-free half of the policies (the trait, CV, the plan) is the parent
//! module's.
//!
//! - [`lstm`]: a PyTorch-compatible LSTM with a fused recurrence;
//! - [`social`]: the track encoder and the social pooling block CSP and FC-CSP share;
//! - [`batch`]: scenes -> input tensors, each agent encoded once;
//! - [`csp`], [`fccsp`]: the two networks (one file each, a config, a plain `forward`);
//! - [`decode`]: network output -> predictions (the most likely mode, one-hot encodings);
//! - [`calibration`]: per-step σ factors fitted on validation, applied to every prediction;
//! - [`weights`]: storage of tensors (f32, f16, q8); [`weight_set`]: a trained set of them;
//! - [`torch_import`]: the reference's PyTorch checkpoints as CSP weights.

pub mod batch;
pub mod calibration;
pub mod csp;
pub mod decode;
pub mod fccsp;
pub mod lstm;
pub mod social;
pub mod torch_import;
pub mod weight_set;
pub mod weights;

use candle_core::{Result, Tensor};

/// `make`'s layout of `weights`, made once where they are all constants (inference) and None
/// where one is a variable (training), whose value an optimiser changes between calls.
pub(crate) fn laid_out_once<T>(weights: &[&Tensor], make: impl FnOnce() -> Result<T>) -> Result<Option<T>> {
    if weights.iter().any(|w| w.is_variable()) {
        return Ok(None);
    }
    make().map(Some)
}

pub use batch::NeighbourFrame;
pub use calibration::{Calibration, SetCalibration};
pub use csp::{Csp, CspConfig, Modes};
pub use fccsp::FcCsp;
pub use weight_set::{Experiment, WeightSet};
