//! How honest the predicted Gaussians are, and the multi-modal literature's displacement
//! metrics: functions of one prediction and its truth, which [`super::Errors`] accumulates.
//!
//! - Coverage: the truth lies in a Gaussian's central region of probability p when its
//!   squared Mahalanobis distance d² is at most the χ²(2) quantile -2 ln(1 - p); the kσ
//!   ellipse (d ≤ k) holds 1 - exp(-k²/2): 39.3 % for 1σ, 86.5 % for 2σ.
//! - NLL: -ln N(truth; μ, Σ) with positions in metres, every constant term in:
//!   d²/2 + ln(σx σy sqrt(1 - ρ²)) + ln 2π. Under a radius map (d' = 2 (d/2)^β, see
//!   [`crate::policy::Prediction::radial_power`]) the density is the elliptical one whose
//!   radius has that law, and d²/2 becomes d'²/2 - ln β - ln(d'²/d²) ([`radial_nll`]).
//! - ADE / FDE: mean displacement (metres) over the steps up to a horizon / at it;
//!   minADE / minFDE: the least over the modes (K = 6 for CSP and FC-CSP decoding all),
//!   each minimised on its own; a miss is a minFDE above [`MISS_M`].

use crate::policy::{Gaussian, Prediction};
use crate::units::M_PER_FT;

/// A central region of the predicted Gaussian, by its squared Mahalanobis radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// As printed: "1σ", "2σ", "50%", ...
    pub name: &'static str,
    /// Its probability under the Gaussian.
    pub nominal: f64,
    /// The bound on d² (the χ²(2) quantile of `nominal`).
    pub d2: f64,
}

impl Region {
    /// The kσ ellipse.
    pub fn sigma(name: &'static str, k: f64) -> Self {
        Region { name, nominal: 1.0 - (-k * k / 2.0).exp(), d2: k * k }
    }

    /// The central region of probability p.
    pub fn central(name: &'static str, p: f64) -> Self {
        Region { name, nominal: p, d2: -2.0 * (1.0 - p).ln() }
    }
}

/// The regions `mfrbp eval` reports: the 1σ and 2σ ellipses the page draws, and the
/// central 50, 90 and 95 % regions.
pub fn regions() -> [Region; REGIONS] {
    [Region::sigma("1σ", 1.0), Region::sigma("2σ", 2.0), Region::central("50%", 0.5), Region::central("90%", 0.9), Region::central("95%", 0.95)]
}

/// The number of coverage regions ([`regions`]).
pub const REGIONS: usize = 5;

/// A miss: the closest mode's final displacement above 2 m (the Argoverse convention).
pub const MISS_M: f64 = 2.0;

/// Squared Mahalanobis distance of `truth` from `g` (both in the same unit).
pub fn mahalanobis_sq(g: &Gaussian, truth: [f32; 2]) -> f64 {
    scaled_mahalanobis_sq(standardized(g, truth), [1.0, 1.0])
}

/// The truth's offset from the mean in σ units per axis, with ρ: (dx/σx, dy/σy, ρ).
pub fn standardized(g: &Gaussian, truth: [f32; 2]) -> [f32; 3] {
    let (dx, dy) = ((truth[0] - g.mean[0]) as f64, (truth[1] - g.mean[1]) as f64);
    [(dx / g.sigma_x as f64) as f32, (dy / g.sigma_y as f64) as f32, clamped_rho(g) as f32]
}

pub use crate::policy::nn::calibration::best_mode_probability;

/// Squared Mahalanobis distance of a [`standardized`] offset once σx and σy are multiplied by `scale`.
pub fn scaled_mahalanobis_sq(z: [f32; 3], scale: [f64; 2]) -> f64 {
    let (zx, zy, r) = (z[0] as f64 / scale[0], z[1] as f64 / scale[1], z[2] as f64);
    (zx * zx + zy * zy - 2.0 * r * zx * zy) / (1.0 - r * r)
}

fn clamped_rho(g: &Gaussian) -> f64 {
    (g.rho as f64).clamp(-1.0 + 1e-6, 1.0 - 1e-6)
}

/// ln of the Gaussian's normalising term in metres, ln(2π σx σy sqrt(1 - ρ²)): NLL = d²/2 + this.
pub fn log_norm_m(g: &Gaussian) -> f64 {
    let m = M_PER_FT as f64;
    let r = clamped_rho(g);
    (g.sigma_x as f64 * m * g.sigma_y as f64 * m * (1.0 - r * r).sqrt()).ln() + (2.0 * std::f64::consts::PI).ln()
}

/// The squared radius d'² a region is measured in once the squared Mahalanobis distance d²
/// is mapped by d' = 2 (d/2)^β (β = 1: d² itself).
pub fn radial_d2(d2: f64, power: f64) -> f64 {
    if power == 1.0 {
        d2
    } else {
        4.0 * (d2 / 4.0).powf(power)
    }
}

/// The radial part of the NLL under the map d' = 2 (d/2)^β: d'²/2 - ln β - ln(d'²/d²)
/// (d²/2 at β = 1). With P(D <= s) = 1 - exp(-d'(s)²/2), the density in the plane is
/// f_D(d) / (2π d |Σ|^½) = β d'² exp(-d'²/2) / (2π d² |Σ|^½): the symmetric Kotz-type
/// elliptical distribution.
pub fn radial_nll(d2: f64, power: f64) -> f64 {
    if power == 1.0 {
        return 0.5 * d2;
    }
    let d2 = d2.max(1e-12);
    let mapped = radial_d2(d2, power);
    0.5 * mapped - power.ln() - (mapped / d2).ln()
}

/// -ln N(truth; g) with positions in metres (every constant in); `g` and `truth` in feet.
pub fn nll_m(g: &Gaussian, truth: [f32; 2]) -> f64 {
    radial_nll_m(g, truth, 1.0)
}

/// The NLL (metres) of the distribution `g` stands for under the radius map of power `power`.
pub fn radial_nll_m(g: &Gaussian, truth: [f32; 2], power: f64) -> f64 {
    radial_nll(mahalanobis_sq(g, truth), power) + log_norm_m(g)
}

/// -ln of the mixture of `pred`'s modes (weights: their probabilities, renormalised) at
/// step k, metres; the prediction's own Gaussian where it has no modes.
pub fn mixture_nll_m(pred: &Prediction, k: usize, truth: [f32; 2]) -> f64 {
    let power = pred.radial_power_at(k);
    if pred.modes.is_empty() {
        return radial_nll_m(&pred.steps[k], truth, power);
    }
    let total: f64 = pred.modes.iter().map(|m| m.probability as f64).sum();
    // log-sum-exp of ln w_m - nll_m.
    let terms: Vec<f64> = pred.modes.iter().map(|m| (m.probability as f64 / total).ln() - radial_nll_m(&m.steps[k], truth, power)).collect();
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    -(top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln())
}

/// Displacement (metres) of a mean from the truth (feet).
pub fn displacement_m(mean: [f32; 2], truth: [f32; 2]) -> f64 {
    f64::from((truth[0] - mean[0]).hypot(truth[1] - mean[1]) * M_PER_FT)
}

/// Per step k with a truth: (ADE, FDE, minADE, minFDE) of `pred` up to / at k, metres.
/// The modes are `pred.modes` (the prediction alone where it has none).
pub fn displacements(pred: &Prediction, truth: &[[f32; 2]]) -> Vec<[f64; 4]> {
    let n = truth.len().min(pred.steps.len());
    let ade_fde = |steps: &[Gaussian]| -> Vec<(f64, f64)> {
        let mut sum = 0.0;
        (0..n)
            .map(|k| {
                let d = displacement_m(steps[k].mean, truth[k]);
                sum += d;
                (sum / (k + 1) as f64, d)
            })
            .collect()
    };
    let best = ade_fde(&pred.steps);
    let modes: Vec<Vec<(f64, f64)>> = if pred.modes.is_empty() { vec![best.clone()] } else { pred.modes.iter().map(|m| ade_fde(&m.steps)).collect() };
    (0..n)
        .map(|k| {
            let min_ade = modes.iter().map(|m| m[k].0).fold(f64::INFINITY, f64::min);
            let min_fde = modes.iter().map(|m| m[k].1).fold(f64::INFINITY, f64::min);
            [best[k].0, best[k].1, min_ade, min_fde]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Mode;
    use crate::rng::Rng;

    /// A standard normal draw (Box-Muller).
    fn normal(rng: &mut Rng) -> f64 {
        let (u, v) = (1.0 - rng.uniform() as f64, rng.uniform() as f64);
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }

    /// Fraction of `n` draws from `truth_g` that fall in `region` of `pred_g`.
    fn coverage(pred_g: &Gaussian, truth_g: &Gaussian, region: &Region, n: usize) -> f64 {
        let mut rng = Rng::new(7);
        let r = truth_g.rho as f64;
        let hits = (0..n)
            .filter(|_| {
                let (a, b) = (normal(&mut rng), normal(&mut rng));
                // Correlated pair: x = sx a, y = sy (r a + sqrt(1 - r²) b).
                let x = truth_g.mean[0] as f64 + truth_g.sigma_x as f64 * a;
                let y = truth_g.mean[1] as f64 + truth_g.sigma_y as f64 * (r * a + (1.0 - r * r).sqrt() * b);
                mahalanobis_sq(pred_g, [x as f32, y as f32]) <= region.d2
            })
            .count();
        hits as f64 / n as f64
    }

    #[test]
    fn the_radius_map_is_a_density_whose_ellipses_hold_their_nominal_shares() {
        // Integrate the radial density of a unit Gaussian's plane, ∫ exp(-NLL) 2π d dd.
        let mass = |power: f64, upto: f64| {
            let n = 200_000;
            let h = upto / n as f64;
            (0..n).map(|i| (i as f64 + 0.5) * h).map(|d| (-radial_nll(d * d, power)).exp() * d * h).sum::<f64>()
        };
        for power in [1.0, 0.8, 0.6, 1.3] {
            assert!((mass(power, 40.0) - 1.0).abs() < 1e-3, "β {power}: total {}", mass(power, 40.0));
            let r1 = 2.0 * 0.5f64.powf(1.0 / power);
            for (radius, nominal) in [(r1, regions()[0].nominal), (2.0, regions()[1].nominal)] {
                assert!((mass(power, radius) - nominal).abs() < 1e-3, "β {power}: {} inside {radius}", mass(power, radius));
                assert!((radial_d2(radius * radius, power) - [1.0, 4.0][(radius == 2.0) as usize]).abs() < 1e-9);
            }
        }
        assert_eq!(radial_nll(3.0, 1.0), 1.5);
        let p = Prediction { radial_power: Some(vec![0.8; 25]), ..Prediction::of_steps(vec![]) };
        assert!((p.ellipse_radii(3)[0] as f64 - 2.0 * 0.5f64.powf(1.25)).abs() < 1e-6 && Prediction::of_steps(vec![]).ellipse_radii(0) == [1.0, 2.0]);
    }

    #[test]
    fn draws_from_the_predicted_gaussian_give_the_nominal_coverage() {
        let g = Gaussian { mean: [3.0, -20.0], sigma_x: 1.5, sigma_y: 6.0, rho: 0.6 };
        let n = 40_000;
        for region in regions() {
            let c = coverage(&g, &g, &region, n);
            // 4 binomial standard deviations.
            let tol = 4.0 * (region.nominal * (1.0 - region.nominal) / n as f64).sqrt();
            assert!((c - region.nominal).abs() < tol, "{}: {c} against {}", region.name, region.nominal);
        }
        assert!((regions()[0].nominal - 0.3935).abs() < 1e-4 && (regions()[1].nominal - 0.8647).abs() < 1e-4);
    }

    #[test]
    fn a_gaussian_twice_too_narrow_holds_what_theory_says() {
        // The truth spreads twice the predicted σ: d² of the prediction is 4 χ²(2), so the kσ
        // ellipse holds 1 - exp(-k²/8): 11.8 % for 1σ, 39.3 % for 2σ.
        let truth = Gaussian { mean: [0.0, 0.0], sigma_x: 2.0, sigma_y: 4.0, rho: -0.3 };
        let narrow = Gaussian { sigma_x: 1.0, sigma_y: 2.0, ..truth };
        let n = 40_000;
        for region in regions() {
            let expected = 1.0 - (-region.d2 / 8.0).exp();
            let c = coverage(&narrow, &truth, &region, n);
            let tol = 4.0 * (expected * (1.0 - expected) / n as f64).sqrt();
            assert!((c - expected).abs() < tol, "{}: {c} against {expected}", region.name);
            assert!(c < region.nominal - 0.05, "too narrow holds less");
        }
    }

    #[test]
    fn nll_is_the_full_bivariate_normal_density_in_metres() {
        // At the mean of a unit (1 m) isotropic Gaussian: ln 2π.
        let ft = 1.0 / M_PER_FT;
        let g = Gaussian { mean: [0.0, 0.0], sigma_x: ft, sigma_y: ft, rho: 0.0 };
        assert!((nll_m(&g, [0.0, 0.0]) - (2.0 * std::f64::consts::PI).ln()).abs() < 1e-6);
        // One metre along x: + 1/2.
        assert!((nll_m(&g, [ft, 0.0]) - (2.0 * std::f64::consts::PI).ln() - 0.5).abs() < 1e-5);
        // A mixture of two equal modes that are the same Gaussian is that Gaussian.
        let mode = |lat| Mode { lat, lon: 0, probability: 0.5, steps: vec![g] };
        let p = Prediction { steps: vec![g], lat_probs: None, lon_probs: None, modes: vec![mode(0), mode(1)], reaction: None, radial_power: None };
        assert!((mixture_nll_m(&p, 0, [ft, 0.0]) - nll_m(&g, [ft, 0.0])).abs() < 1e-9);
    }

    #[test]
    fn min_ade_and_fde_take_the_closest_mode() {
        // The truth moves 1 ft per step along y; mode A (the prediction) stands still, B
        // moves 1.5 ft per step (off by 0.5 k), C is exact but 6 ft off at the last step.
        let at = |y: f32| Gaussian { mean: [0.0, y], sigma_x: 1.0, sigma_y: 1.0, rho: 0.0 };
        let truth: Vec<[f32; 2]> = (1..=4).map(|k| [0.0, k as f32]).collect();
        let a: Vec<Gaussian> = (1..=4).map(|_| at(0.0)).collect();
        let b: Vec<Gaussian> = (1..=4).map(|k| at(1.5 * k as f32)).collect();
        let c: Vec<Gaussian> = vec![at(1.0), at(2.0), at(3.0), at(10.0)]; // exact, then 6 ft off
        let mode = |steps: &Vec<Gaussian>| Mode { lat: 0, lon: 0, probability: 1.0 / 3.0, steps: steps.clone() };
        let p =
            Prediction { steps: a.clone(), lat_probs: None, lon_probs: None, modes: vec![mode(&a), mode(&b), mode(&c)], reaction: None, radial_power: None };
        let d = displacements(&p, &truth);
        let m = M_PER_FT as f64;
        let close = |x: f64, y: f64| (x - y).abs() < 1e-6;
        // ADE / FDE of the prediction (mode A): at step 3 (0-based) (1+2+3+4)/4 and 4 ft.
        assert!(close(d[3][0], 2.5 * m) && close(d[3][1], 4.0 * m), "{:?}", d[3]);
        // minADE at step 3: C's (0+0+0+6)/4 = 1.5 ft against B's 0.5 (1+2+3+4)/4 = 1.25 ft: B.
        assert!(close(d[3][2], 1.25 * m), "{:?}", d[3]);
        // minFDE at step 3: B's 2 ft (C is 6 ft off); at step 2 C's 0.
        assert!(close(d[3][3], 2.0 * m) && close(d[2][3], 0.0), "{:?}", d);
        // Without modes: the prediction alone.
        let alone = Prediction { modes: Vec::new(), ..p };
        assert!(displacements(&alone, &truth).iter().all(|r| close(r[0], r[2]) && close(r[1], r[3])));
    }
}
