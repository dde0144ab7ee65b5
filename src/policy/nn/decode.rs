//! From network output to predictions: the maneuver modes' one-hot encodings, the rule that
//! picks the most likely mode (the one the paper's prediction uses), and the decoded
//! Gaussians in the scene's frame. Inference and training share these.

use candle_core::{Device, Tensor, D};

use super::batch::{Inputs, Part};
use crate::error::{Error, Result};
use crate::ngsim::Maneuver;
use crate::policy::{Gaussian, Mode, Prediction};
use crate::units::{FUT_LEN, LAT_MODES, MANEUVER_WIDTH, MODES};

/// Raw network output for B targets.
#[derive(Debug, Clone)]
pub struct Output {
    /// (B, 3) and (B, 2) maneuver logits.
    pub lat_logits: Tensor,
    /// (B, 2) longitudinal maneuver logits.
    pub lon_logits: Tensor,
    /// (K, B, 25, 5): mu_x, mu_y (feet, relative to the target's position at t), 1/sigma_x,
    /// 1/sigma_y (1/feet), rho. K = 6 (all modes, index lon * 3 + lat) or the given modes.
    pub traj: Tensor,
    /// Where only the most likely mode was decoded (K = 1): its index per target.
    pub most_likely: Option<Vec<usize>>,
}

/// The mode index (lon * 3 + lat) of a maneuver.
pub fn mode_index(m: Maneuver) -> usize {
    m.lon as usize * LAT_MODES + m.lat as usize
}

/// The reference's most likely mode of each target: argmax lat, argmax lon (of the logits,
/// as of their softmax), as a mode index.
pub fn most_likely(lat_logits: &Tensor, lon_logits: &Tensor) -> Result<Vec<usize>> {
    let (lat, lon): (Vec<Vec<f32>>, Vec<Vec<f32>>) = (lat_logits.to_vec2()?, lon_logits.to_vec2()?);
    Ok(lat.iter().zip(&lon).map(|(la, lo)| best_of(la, lo)).collect())
}

/// The most likely mode index of one target's lateral and longitudinal scores.
fn best_of(lat: &[f32], lon: &[f32]) -> usize {
    argmax(lon) * LAT_MODES + argmax(lat)
}

/// One one-hot (lat | lon) row per mode index, shaped (N, 5), f32.
pub fn onehot(modes: &[usize], device: &Device) -> Result<Tensor> {
    let mut rows = vec![0f32; modes.len() * MANEUVER_WIDTH];
    for (row, &m) in rows.chunks_exact_mut(MANEUVER_WIDTH).zip(modes) {
        row[m % LAT_MODES] = 1.0;
        row[LAT_MODES + m / LAT_MODES] = 1.0;
    }
    Ok(Tensor::from_vec(rows, (modes.len(), MANEUVER_WIDTH), device)?)
}

/// One-hot rows of every mode for B targets, mode-major (index lon * 3 + lat).
pub fn all_modes(b: usize, device: &Device) -> Result<Tensor> {
    onehot(&(0..MODES).flat_map(|m| std::iter::repeat_n(m, b)).collect::<Vec<_>>(), device)
}

fn argmax(v: &[f32]) -> usize {
    v.iter().enumerate().fold(0, |best, (i, &x)| if x > v[best] { i } else { best })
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
            return Err(Error::invalid(format!("{k} decoded modes without their labels")));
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
                            .map(|s| Gaussian { mean: [origin[0] + s[0], origin[1] + s[1]], sigma_x: 1.0 / s[2], sigma_y: 1.0 / s[3], rho: s[4] })
                            .collect();
                        let index = self.most_likely.as_ref().map_or(m, |best| best[i]);
                        let (la, lo) = (index % LAT_MODES, index / LAT_MODES);
                        Mode { lat: la as u8, lon: lo as u8, probability: lat[i][la] * lon[i][lo], steps }
                    })
                    .collect();
                let best = if self.most_likely.is_some() { 0 } else { best_of(&lat[i], &lon[i]) };
                Prediction {
                    steps: modes[best].steps.clone(),
                    lat_probs: Some([lat[i][0], lat[i][1], lat[i][2]]),
                    lon_probs: Some([lon[i][0], lon[i][1]]),
                    modes,
                    reaction: None,
                    radial_power: None,
                }
            })
            .collect())
    }
}
