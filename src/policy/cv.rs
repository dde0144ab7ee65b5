//! CV: constant velocity, the mean velocity vector of the last second, extrapolated 5 s.
//!
//! Its Gaussian grows with the horizon: per future step, sigma_x, sigma_y and rho are the
//! maximum-likelihood values of a zero-mean Gaussian over CV's own errors on the training
//! split (the RMS error per axis and its correlation), fitted by `mfrbp fit-cv` and stored
//! in `weights/cv.json`.
//!
//! [`Cv::holding_lane`] is the variant the library's reactive prediction gives the periphery
//! of an ego-centric scene: the same longitudinal motion, its lateral position held. The
//! lateral velocity of the last second, extrapolated 5 s, mostly drifts a car out of a lane
//! it keeps (the held variant's RMSE is lower at every horizon on the validation and test
//! splits), and followers answered that drift as a cut-in or were drawn through it.

use serde::{Deserialize, Serialize};

use super::{Gaussian, Policy, Prediction};
use crate::error::{Error, Result};
use crate::ngsim::{Agent, Scene};
use crate::units::{FUT_LEN, HIST_LEN, STEPS_PER_S};

/// The mean position change per 5 Hz step over the last second of a history.
pub fn velocity_per_step(hist: &[[f32; 2]; HIST_LEN]) -> [f32; 2] {
    let (a, b) = (hist[HIST_LEN - 1 - STEPS_PER_S], hist[HIST_LEN - 1]);
    [(b[0] - a[0]) / STEPS_PER_S as f32, (b[1] - a[1]) / STEPS_PER_S as f32]
}

/// An agent's current longitudinal speed (ft/s): CV's, the mean of its last second.
pub fn speed_ft_s(agent: &Agent) -> f32 {
    velocity_per_step(&agent.hist)[1] / crate::units::DT_S
}

/// CV's mean trajectory for one agent: FUT_LEN points at t + 0.2 s, ..., t + 5 s.
pub fn extrapolate(agent: &Agent) -> [[f32; 2]; FUT_LEN] {
    let p = agent.position();
    let v = velocity_per_step(&agent.hist);
    std::array::from_fn(|k| [p[0] + v[0] * (k + 1) as f32, p[1] + v[1] * (k + 1) as f32])
}

/// The same, its lateral position held where it is now ([`Cv::holding_lane`]).
pub fn extrapolate_in_lane(agent: &Agent) -> [[f32; 2]; FUT_LEN] {
    let x = agent.position()[0];
    extrapolate(agent).map(|[_, y]| [x, y])
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
/// CV's fitted Gaussian (`weights/cv.json`, written by `mfrbp fit-cv`).
pub struct CvConfig {
    /// Per future step: [sigma_x, sigma_y, rho] (feet).
    pub sigma: Vec<[f32; 3]>,
    /// The same for the variant that holds its lane ([`extrapolate_in_lane`]), fitted to its
    /// own errors; empty (an older file): `sigma`.
    #[serde(default)]
    pub held_sigma: Vec<[f32; 3]>,
    /// What the figures were fitted on, for the record.
    #[serde(default)]
    pub fitted_on: String,
}

impl Default for CvConfig {
    /// The fit shipped in `weights/cv.json`.
    fn default() -> Self {
        serde_json::from_str(include_str!("../../weights/cv.json")).expect("weights/cv.json is valid")
    }
}

impl CvConfig {
    /// Fit to CV's errors on the given agents (those with ground truth), and to those of
    /// the variant that holds its lane: per step, the RMS error per axis and the correlation
    /// of the errors.
    pub fn fit<'a>(agents: impl IntoIterator<Item = &'a Agent>, fitted_on: impl Into<String>) -> Result<Self> {
        let mut sums = [[[0.0f64; 4]; FUT_LEN]; 2]; // per variant: sum ex^2, ey^2, ex*ey, count
        for a in agents {
            for (sums, pred) in sums.iter_mut().zip([extrapolate(a), extrapolate_in_lane(a)]) {
                for (k, truth) in a.fut.iter().enumerate() {
                    let (ex, ey) = ((truth[0] - pred[k][0]) as f64, (truth[1] - pred[k][1]) as f64);
                    let s = &mut sums[k];
                    s[0] += ex * ex;
                    s[1] += ey * ey;
                    s[2] += ex * ey;
                    s[3] += 1.0;
                }
            }
        }
        if let Some(k) = sums[0].iter().position(|s| s[3] < 2.0) {
            return Err(Error::invalid(format!("cannot fit CV: fewer than 2 samples reach future step {}", k + 1)));
        }
        let [sigma, held_sigma] = sums.map(|sums| {
            sums.iter()
                .map(|s| {
                    let (sx, sy) = ((s[0] / s[3]).sqrt(), (s[1] / s[3]).sqrt());
                    let rho = (s[2] / s[3] / (sx * sy).max(1e-12)).clamp(-0.99, 0.99);
                    [sx.max(1e-3) as f32, sy.max(1e-3) as f32, rho as f32]
                })
                .collect()
        });
        Ok(CvConfig { sigma, held_sigma, fitted_on: fitted_on.into() })
    }
}

/// The default is the fit shipped in `weights/cv.json`, extrapolating both axes (the paper's CV).
#[derive(Debug, Clone, Default)]
pub struct Cv {
    cfg: CvConfig,
    hold_lane: bool,
}

impl Cv {
    /// CV with this Gaussian (which must have 25 steps, and so must `held_sigma` where given).
    pub fn new(cfg: CvConfig) -> Result<Self> {
        for (name, s) in [("sigma", &cfg.sigma), ("held_sigma", &cfg.held_sigma)] {
            if s.len() != FUT_LEN && !(name == "held_sigma" && s.is_empty()) {
                return Err(Error::invalid(format!("CV config has {} {name} steps; expected {FUT_LEN}", s.len())));
            }
        }
        Ok(Cv { cfg, hold_lane: false })
    }

    /// The variant that holds its lateral position ([`extrapolate_in_lane`]), with the
    /// Gaussian fitted to its own errors.
    pub fn holding_lane(self) -> Self {
        Cv { hold_lane: true, ..self }
    }

    /// The constant-velocity prediction of one agent.
    pub fn predict_agent(&self, agent: &Agent) -> Prediction {
        let (means, sigma) = match self.hold_lane {
            true => (extrapolate_in_lane(agent), if self.cfg.held_sigma.is_empty() { &self.cfg.sigma } else { &self.cfg.held_sigma }),
            false => (extrapolate(agent), &self.cfg.sigma),
        };
        let steps = means.iter().zip(sigma).map(|(&mean, s)| Gaussian { mean, sigma_x: s[0], sigma_y: s[1], rho: s[2] }).collect();
        Prediction::of_steps(steps)
    }
}

impl Policy for Cv {
    fn name(&self) -> &str {
        "CV"
    }
    fn predict(&self, scene: &Scene, targets: &[usize], _others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        super::check_targets(scene, targets)?;
        Ok(targets.iter().map(|&i| self.predict_agent(&scene.agents[i])).collect())
    }
}
