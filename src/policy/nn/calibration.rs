//! Calibration of the predicted Gaussians: per future step, a factor on each standard
//! deviation (lateral σx, longitudinal σy), and optionally a map of the Mahalanobis radius,
//! so that the 1σ and 2σ ellipses hold the truth as often as a Gaussian's should (39.3 % and
//! 86.5 %). Fitted on the validation split (`mfrbp calibrate`, in
//! `crate::eval::calibration`) and stored in the weights' `config.json`; a factor moves no
//! mean, so RMSE, ADE and FDE are those of the raw output.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::policy::Prediction;
use crate::units::FUT_LEN;

/// One network's calibration: `sigma_scale[k]` = [a, b] multiplies σx by a and σy by b at
/// future step k (0-based, 5 Hz); with `confidence_power`, both are further multiplied by
/// p^β\[k\], p the probability of the prediction's most likely maneuver mode (β < 0 widens
/// the predictions the network is least sure of, which gives the mixture over samples the
/// heavier tail one factor cannot); with `speed_slope`, by exp(γ\[k\] v), v the prediction's
/// own mean speed ([`predicted_speed`], m/s), so that a prediction in slow traffic can be
/// wider than one at speed. ρ is left as it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Per future step, the factors of σx and σy.
    pub sigma_scale: Vec<[f32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Per future step, the confidence power β; None: none.
    pub confidence_power: Option<Vec<f32>>,
    /// Per future step, the power β of a radius map (set on the predictions as
    /// [`Prediction::radial_power`]): with σ scaled so that the 2σ ellipse holds 86.5 %, the
    /// radius d maps to 2 (d/2)^β, so the 1σ region holds 39.3 % too. Errors heavier-tailed
    /// than a Gaussian's have β < 1. None: the Gaussian's own radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial_power: Option<Vec<f32>>,
    /// Per future step, the slope γ (per m/s) of ln σ's factor in the prediction's own mean
    /// speed ([`predicted_speed`]); None: a factor that does not depend on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_slope: Option<Vec<f32>>,
}

/// The least mode probability `confidence_power` is applied with (a floor against p^β blowing up).
pub const MIN_CONFIDENCE: f32 = 0.05;

/// The most `speed_slope` may be, per m/s (either sign).
pub const MAX_SPEED_SLOPE: f32 = 0.5;

/// The mean speed (m/s) of a prediction's means over its horizon, first step to last: what
/// the network expects the vehicle to do, from its history alone (0 with under two steps).
pub fn predicted_speed(pred: &Prediction) -> f32 {
    match (pred.steps.first(), pred.steps.last()) {
        (Some(a), Some(b)) if pred.steps.len() > 1 => {
            (b.mean[0] - a.mean[0]).hypot(b.mean[1] - a.mean[1]) * crate::units::M_PER_FT / ((pred.steps.len() - 1) as f32 * crate::units::DT_S)
        }
        _ => 0.0,
    }
}

/// The factor exp(γ v) of a prediction of mean speed v (m/s).
pub fn speed_factor(v: f32, slope: f32) -> f32 {
    (slope * v).exp()
}

/// The factor p^β of a prediction whose most likely mode has probability p.
pub fn confidence_factor(p: f32, beta: f32) -> f32 {
    p.clamp(MIN_CONFIDENCE, 1.0).powf(beta)
}

impl Calibration {
    /// Checks the factors: one per future step, finite and positive.
    pub fn checked(self) -> Result<Self> {
        if self.sigma_scale.len() != FUT_LEN {
            return Err(Error::invalid(format!("calibration has {} sigma_scale factors; it needs one per future step ({FUT_LEN})", self.sigma_scale.len())));
        }
        if let Some(s) = self.sigma_scale.iter().flatten().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(Error::invalid(format!("calibration sigma_scale {s} is not a positive number")));
        }
        if let Some(b) = &self.confidence_power {
            if b.len() != FUT_LEN || b.iter().any(|b| !b.is_finite() || b.abs() > 10.0) {
                return Err(Error::invalid(format!("calibration confidence_power needs {FUT_LEN} finite numbers within +-10")));
            }
        }
        if let Some(b) = &self.radial_power {
            if b.len() != FUT_LEN || b.iter().any(|b| !(b.is_finite() && (0.2..=5.0).contains(b))) {
                return Err(Error::invalid(format!("calibration radial_power needs {FUT_LEN} numbers within 0.2 to 5")));
            }
        }
        if let Some(b) = &self.speed_slope {
            if b.len() != FUT_LEN || b.iter().any(|b| !(b.is_finite() && b.abs() <= MAX_SPEED_SLOPE)) {
                return Err(Error::invalid(format!("calibration speed_slope needs {FUT_LEN} numbers within +-{MAX_SPEED_SLOPE}")));
            }
        }
        Ok(self)
    }

    /// Scales every step's σ of the prediction and of each of its modes, and sets its radius map.
    pub fn apply(&self, p: &mut Prediction) {
        p.radial_power = self.radial_power.clone();
        let (confidence, speed) = (best_mode_probability(p), predicted_speed(p));
        let factors: Vec<[f32; 2]> = (0..FUT_LEN)
            .map(|k| {
                let t = self.confidence_power.as_ref().map_or(1.0, |b| confidence_factor(confidence, b[k]))
                    * self.speed_slope.as_ref().map_or(1.0, |b| speed_factor(speed, b[k]));
                self.sigma_scale[k].map(|s| s * t)
            })
            .collect();
        let modes = p.modes.iter_mut().map(|m| &mut m.steps);
        for steps in std::iter::once(&mut p.steps).chain(modes) {
            for (g, &[a, b]) in steps.iter_mut().zip(&factors) {
                g.sigma_x *= a;
                g.sigma_y *= b;
            }
        }
    }
}

/// The probability of the prediction's most likely maneuver mode (P(lat) P(lon)); 1 for
/// policies without maneuvers.
pub fn best_mode_probability(pred: &Prediction) -> f32 {
    let max = |p: &[f32]| p.iter().copied().fold(0.0, f32::max);
    match (&pred.lat_probs, &pred.lon_probs) {
        (Some(lat), Some(lon)) => max(lat) * max(lon),
        _ => 1.0,
    }
}

/// What a weight set's `config.json` records under `calibration`: each network's factors
/// and what they were fitted on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetCalibration {
    /// The data and protocol of the fit (split, files, samples, method).
    pub fitted_on: String,
    /// CSP's calibration.
    pub csp: Calibration,
    /// None for the csp experiment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fccsp: Option<Calibration>,
    /// The fit's own figures on the split it was fitted on (coverage before and after), for the record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<serde_json::Value>,
}

impl SetCalibration {
    /// The same, both calibrations checked ([`Calibration::checked`]).
    pub fn checked(self) -> Result<Self> {
        Ok(SetCalibration { csp: self.csp.checked()?, fccsp: self.fccsp.map(Calibration::checked).transpose()?, ..self })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Gaussian, Mode};

    #[test]
    fn apply_scales_sigma_of_every_mode_and_leaves_means_and_rho() {
        let g = Gaussian { mean: [1.0, 2.0], sigma_x: 1.0, sigma_y: 2.0, rho: 0.3 };
        let steps = vec![g; FUT_LEN];
        let mut p = Prediction {
            steps: steps.clone(),
            lat_probs: None,
            lon_probs: None,
            modes: vec![Mode { lat: 0, lon: 0, probability: 1.0, steps }],
            reaction: None,
            radial_power: None,
        };
        let c = Calibration {
            sigma_scale: (0..FUT_LEN).map(|k| [1.0 + k as f32, 2.0 + 2.0 * k as f32]).collect(),
            confidence_power: None,
            radial_power: None,
            speed_slope: None,
        }
        .checked()
        .unwrap();
        c.apply(&mut p);
        for steps in [&p.steps, &p.modes[0].steps] {
            assert_eq!(steps[0], Gaussian { sigma_x: 1.0, sigma_y: 4.0, ..g });
            assert_eq!(steps[24], Gaussian { sigma_x: 25.0, sigma_y: 100.0, ..g });
        }
        // With a confidence power: the most likely mode at probability 0.5 * 0.5, β = -1: x 4.
        let (mut q, steps) = (p.clone(), vec![g; FUT_LEN]);
        (q.steps, q.modes[0].steps, q.lat_probs, q.lon_probs) = (steps.clone(), steps, Some([0.5, 0.3, 0.2]), Some([0.5, 0.5]));
        Calibration { sigma_scale: vec![[1.0; 2]; FUT_LEN], confidence_power: Some(vec![-1.0; FUT_LEN]), radial_power: None, speed_slope: None }.apply(&mut q);
        assert_eq!((q.steps[3].sigma_x, q.modes[0].steps[3].sigma_y), (4.0, 8.0));
        // With a speed slope: means 1 ft apart per step are 5 ft/s; γ = ln 2 / that: x 2.
        let (mut r, v) = (q.clone(), 5.0 * crate::units::M_PER_FT);
        r.steps = (0..FUT_LEN).map(|k| Gaussian { mean: [0.0, k as f32], ..g }).collect();
        r.modes[0].steps = r.steps.clone();
        assert!((predicted_speed(&r) - v).abs() < 1e-5 && predicted_speed(&Prediction::of_steps(vec![g])) == 0.0);
        let slope = std::f32::consts::LN_2 / v;
        Calibration { sigma_scale: vec![[1.0; 2]; FUT_LEN], confidence_power: None, radial_power: None, speed_slope: Some(vec![slope; FUT_LEN]) }.apply(&mut r);
        assert!((r.steps[3].sigma_x - 2.0).abs() < 1e-5 && (r.modes[0].steps[3].sigma_y - 4.0).abs() < 1e-5 && r.steps[3].mean == [0.0, 3.0]);
        let steep = Calibration { sigma_scale: vec![[1.0; 2]; FUT_LEN], confidence_power: None, radial_power: None, speed_slope: Some(vec![1.0; FUT_LEN]) };
        assert!(steep.checked().is_err());
        assert!(Calibration { sigma_scale: vec![[1.0; 2]; 3], confidence_power: None, radial_power: None, speed_slope: None }.checked().is_err());
        assert!(Calibration { sigma_scale: vec![[1.0, 0.0]; FUT_LEN], confidence_power: None, radial_power: None, speed_slope: None }.checked().is_err());
    }
}
