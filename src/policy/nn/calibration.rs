//! Calibration of the predicted Gaussians: per future step, a factor on each standard
//! deviation (lateral σx, longitudinal σy), so that the 1σ and 2σ ellipses hold the truth as often as a Gaussian's
//! should (39.3 % and 86.5 %). Fitted on the validation split (`mfrbp calibrate`, in
//! `crate::eval::calibration`) and stored in the weights' `config.json`; a factor moves no
//! mean, so RMSE, ADE and FDE are those of the raw output.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::policy::Prediction;
use crate::units::FUT_LEN;

/// One network's calibration: `sigma_scale[k]` = [a, b] multiplies σx by a and σy by b at
/// future step k (0-based, 5 Hz); ρ is left as it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub sigma_scale: Vec<[f32; 2]>,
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
        Ok(self)
    }

    /// Scales every step's σ of the prediction and of each of its modes.
    pub fn apply(&self, p: &mut Prediction) {
        let modes = p.modes.iter_mut().map(|m| &mut m.steps);
        for steps in std::iter::once(&mut p.steps).chain(modes) {
            for (g, &[a, b]) in steps.iter_mut().zip(&self.sigma_scale) {
                g.sigma_x *= a;
                g.sigma_y *= b;
            }
        }
    }
}

/// What a weight set's `config.json` records under `calibration`: each network's factors
/// and what they were fitted on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetCalibration {
    /// The data and protocol of the fit (split, files, samples, method).
    pub fitted_on: String,
    pub csp: Calibration,
    /// None for the csp experiment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fccsp: Option<Calibration>,
    /// The fit's own figures on the split it was fitted on (coverage before and after), for the record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<serde_json::Value>,
}

impl SetCalibration {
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
        let mut p = Prediction { steps: steps.clone(), lat_probs: None, lon_probs: None, modes: vec![Mode { lat: 0, lon: 0, probability: 1.0, steps }] };
        let c = Calibration { sigma_scale: (0..FUT_LEN).map(|k| [1.0 + k as f32, 1.0 + k as f32]).collect() }.checked().unwrap();
        c.apply(&mut p);
        for steps in [&p.steps, &p.modes[0].steps] {
            assert_eq!(steps[0], g);
            assert_eq!(steps[24], Gaussian { sigma_x: 25.0, sigma_y: 50.0, ..g });
        }
        assert!(Calibration { sigma_scale: vec![[1.0; 2]; 3] }.checked().is_err());
        assert!(Calibration { sigma_scale: vec![[1.0, 0.0]; FUT_LEN] }.checked().is_err());
    }
}
