//! # mfrbp: Multi-Fidelity Recursive Behavior Prediction
//!
//! Level-k trajectory prediction for highway traffic (Algorithm 1 of the MFRBP paper) with
//! three policies: constant velocity (CV), convolutional social pooling (CSP) and
//! future-conditional CSP (FC-CSP), on NGSIM data.
//!
//! The layout follows the paper's data flow:
//! [`ngsim`] (files -> tracks -> samples and scenes) -> [`policy`] (CV, CSP, FC-CSP) ->
//! [`scheduler`] (Algorithm 1 and its configurations) -> evaluation, training, wasm API.
//!
//! [`api`] is the one way to predict a scene, natively as in WebAssembly (the npm package
//! `mfrbp` wraps it): metres in NGSIM's road-following frame (x lateral, growing to the right;
//! y along the road), 3 s of history in, 5 s of prediction out (25 points at 5 Hz, a Gaussian
//! per point).
//!
//! ```
//! use mfrbp::api::{AgentInput, Options, Predictor, SceneInput};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let p = Predictor::embedded()?; // the weights the npm package embeds
//! // Two vehicles at 20 m/s, 3 s of history at 5 Hz (16 points, metres), the last point now.
//! let history = |x: f32, y0: f32| (0..16).map(|k| [x, y0 + 4.0 * (k as f32 - 15.0)]).collect();
//! let agent = |id, x, y0, lane| AgentInput { id, history: history(x, y0), lane: Some(lane), ..Default::default() };
//! let scene = SceneInput { agents: vec![agent(1, 1.8, 0.0, 1), agent(2, 5.5, 12.0, 2)], ..Default::default() };
//! let options: Options = serde_json::from_str(r#"{"configuration":"mfrbp","ego":1,"rangeM":60}"#)?;
//! let out = p.predict(&scene, &options)?; // Vec<AgentOutput>: id, level, policy, role, mean, sigma, ...
//! assert_eq!(out.len(), 2);
//! assert!(out.iter().all(|a| a.mean.len() == 25)); // [x, y] metres at t + 0.2 s .. t + 5 s
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]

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
