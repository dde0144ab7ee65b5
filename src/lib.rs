//! # mfrbp: Multi-Fidelity Recursive Behavior Prediction
//!
//! Level-k trajectory prediction for highway traffic (Algorithm 1 of the MFRBP paper) with
//! three policies: constant velocity (CV), convolutional social pooling (CSP) and
//! future-conditional CSP (FC-CSP), on NGSIM data.
//!
//! The layout follows the paper's data flow:
//! [`ngsim`] (files -> tracks -> samples and scenes) -> [`policy`] (CV, CSP, FC-CSP) ->
//! [`scheduler`] (Algorithm 1 and its configurations) -> evaluation, training, wasm API.

pub mod api;
pub mod error;
pub mod eval;
pub mod ngsim;
pub mod policy;
pub mod rng;
pub mod scheduler;
#[cfg(not(target_arch = "wasm32"))]
pub mod sim;
pub mod synth;
#[cfg(all(feature = "cli", not(target_arch = "wasm32")))]
pub mod train;
pub mod units;

#[cfg(target_arch = "wasm32")]
pub mod wasm;

pub use error::{Error, Result};
