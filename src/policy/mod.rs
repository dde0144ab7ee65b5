//! Policies: the models the scheduler assigns to agents, and what they predict.
//!
//! A [`Policy`] predicts a group of agents of one scene in one call (one batched forward),
//! given every agent's highest lower-level prediction (Algorithm 1's conditioning). This
//! module and [`cv`] and [`plan`] need no candle; the networks live in [`nn`].

pub mod cv;
pub mod maneuver;
pub mod memo;
pub mod nn;
pub mod plan;
pub mod reactive;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::ngsim::Scene;

pub use cv::{Cv, CvConfig};
pub use nn::{Csp, CspConfig, FcCsp, Modes};
pub use plan::Plan;
pub use reactive::{Reaction, ReactionConfig, Reactive, ReactiveLevels};

/// A bivariate Gaussian over one future position: mean (x lateral, y longitudinal; feet, in
/// the scene's frame), standard deviations (feet) and correlation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gaussian {
    /// x (lateral) and y (longitudinal), feet.
    pub mean: [f32; 2],
    /// Standard deviation of x, feet.
    pub sigma_x: f32,
    /// Standard deviation of y, feet.
    pub sigma_y: f32,
    /// Correlation of x and y (-1 to 1).
    pub rho: f32,
}

/// One maneuver mode: lateral (0 keep, 1 left, 2 right) x longitudinal (0 normal, 1 brake).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Lateral: 0 keep, 1 left, 2 right.
    pub lat: u8,
    /// Longitudinal: 0 normal, 1 brake.
    pub lon: u8,
    /// The mode's probability (lateral times longitudinal).
    pub probability: f32,
    /// Its 25 steps at 5 Hz.
    pub steps: Vec<Gaussian>,
}

/// A prediction of one agent: 25 steps at 5 Hz (t+0.2 s ... t+5 s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// The most likely mode (the one the paper uses), or the only one.
    pub steps: Vec<Gaussian>,
    /// P(keep, left, right) and P(normal, brake); policies without maneuvers (CV, plan) leave them None.
    pub lat_probs: Option<[f32; 3]>,
    /// P(normal, brake); None for policies without maneuvers.
    pub lon_probs: Option<[f32; 2]>,
    /// The decoded maneuver modes of the multimodal policies (all 6 with `Modes::All`, else
    /// the most likely only); empty for the others.
    pub modes: Vec<Mode>,
    /// Set by [`Reactive`] where the prediction answers a vehicle ahead rather than being the
    /// learned one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reaction: Option<Reaction>,
    /// Per step, the power β of a radius calibration (see
    /// [`nn::calibration::Calibration::radial_power`]): the distribution at step k has the
    /// Gaussian's ellipses, its Mahalanobis radius d mapped to 2 (d/2)^β, so its 2σ ellipse
    /// holds 86.5 % as a Gaussian's does and its "1σ" region (39.3 %) is the ellipse of radius
    /// 2^(1 - 1/β). None: the Gaussian itself (β = 1). It applies to every mode alike.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial_power: Option<Vec<f32>>,
}

impl Prediction {
    /// A prediction of these steps alone (no maneuvers, modes or reaction).
    pub fn of_steps(steps: Vec<Gaussian>) -> Self {
        Prediction { steps, lat_probs: None, lon_probs: None, modes: Vec::new(), reaction: None, radial_power: None }
    }

    /// The power β of the radius map at step k (1: the Gaussian as it is).
    pub fn radial_power_at(&self, k: usize) -> f64 {
        self.radial_power.as_ref().and_then(|b| b.get(k)).map_or(1.0, |&b| f64::from(b))
    }

    /// The radii (in the Gaussian's σ) of the ellipses that hold 39.3 % and 86.5 % at step
    /// k: [1, 2] for a Gaussian, [2^(1 - 1/β), 2] under a radius map.
    pub fn ellipse_radii(&self, k: usize) -> [f32; 2] {
        [(2.0 * 0.5f64.powf(1.0 / self.radial_power_at(k))) as f32, 2.0]
    }

    /// The mean positions of the steps, feet.
    pub fn means(&self) -> impl Iterator<Item = [f32; 2]> + '_ {
        self.steps.iter().map(|g| g.mean)
    }
}

/// An error unless every target indexes an agent of the scene.
pub fn check_targets(scene: &Scene, targets: &[usize]) -> Result<()> {
    match targets.iter().find(|&&t| t >= scene.len()) {
        Some(t) => Err(crate::Error::invalid(format!("target index {t} is outside the scene ({} agents)", scene.len()))),
        None => Ok(()),
    }
}

/// A model the scheduler can assign at some level.
pub trait Policy {
    /// Short name shown to users ("CV", "CSP", "FC-CSP", "plan").
    fn name(&self) -> &str;

    /// Predicts the agents `targets` (indices into `scene.agents`) in one batch.
    ///
    /// `others[j]` is agent j's highest-level prediction computed so far (below the level
    /// being computed), `None` before any; history-only policies ignore it.
    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>>;

    /// The agents whose predictions `predict` reads for agent `i`: the scheduler's incremental
    /// path recomputes `i` when one of them changed. The default, a social policy's, is `i`'s
    /// neighbour grid (a history-only policy reads nobody, which the grid over-covers safely).
    fn reads(&self, scene: &Scene, i: usize) -> Vec<usize> {
        scene.grid(i).iter().filter(|&&n| n != crate::ngsim::samples::EMPTY).map(|&n| n as usize).collect()
    }
}
