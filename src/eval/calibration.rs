//! Fitting the σ calibration ([`crate::policy::nn::Calibration`]) of a weight set on the
//! validation split, and nothing else: every agent not on it loses its future before any
//! network runs, so no test (or training) truth can reach the fit, not even as a planning
//! ego's plan.
//!
//! Each network is fitted on its own predictions: CSP on level 0 (every target), FC-CSP on
//! level 1 under its experiment's protocol (all agents for rbp, the ego-centric passes for
//! mfrbp and planning).

use serde::Serialize;

use super::uncertainty::{radial_d2, radial_nll, regions, scaled_mahalanobis_sq, Region};
use super::{eval_ego_pass, eval_policy, eval_rbp, Errors, HORIZON_STEPS};
use crate::error::Result;
use crate::ngsim::{Scene, Split};
use crate::policy::nn::calibration::{confidence_factor, speed_factor, MAX_SPEED_SLOPE};
use crate::policy::nn::{Calibration, Experiment, SetCalibration, WeightSet};
use crate::policy::Cv;
use crate::rng::Rng;
use crate::scheduler::Policies;
use crate::units::FUT_LEN;

/// How the factors of a step are chosen from the validation samples' offsets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// One factor on both σ: the one that brings the 1σ and 2σ ellipses' coverage closest to
    /// 39.3 % and 86.5 % (the larger of the two misses least).
    Coverage,
    /// A factor per axis (lateral, longitudinal), chosen as `coverage`: two numbers for two
    /// targets, which bends the radial profile one factor cannot.
    Axes,
    /// One factor, the Gaussian's maximum-likelihood one: s² = mean d² / 2.
    Nll,
    /// One factor c and a power β of the most likely mode's probability p per step (σ times
    /// c p^β), chosen as `coverage`: a prediction's own confidence sets how much wider it gets.
    Confidence,
    /// A factor on σ and a map of the Mahalanobis radius per step: σ scaled so that the 2σ
    /// ellipse holds 86.5 % of the samples, the radius d mapped to 2 (d/2)^β with β such that
    /// the 1σ region holds 39.3 % (β = ln 2 / ln(r₂ / r₁), r the radii holding those shares):
    /// both ellipses hold, whatever the tail.
    Radius,
    /// The radius map with σ's factor a function of the prediction's own mean speed v:
    /// exp(a + γ v) per step, γ the slope of ln of the radius that holds 86.5 % against v
    /// over speed bins, a such that the 2σ ellipse holds 86.5 % of all the samples, then the
    /// radius mapped as `radius` does: slow traffic can get wider ellipses than fast.
    Speed,
}

/// One step's fitted factors: [σx, σy], the confidence power β (0: none), the radius map's
/// power (1: none) and the speed slope γ (0: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepFit {
    /// Factors of σx and σy.
    pub scale: [f64; 2],
    /// The confidence power β (0: none).
    pub beta: f64,
    /// The radius map's power (1: none).
    pub power: f64,
    /// The slope γ of ln σ's factor per m/s of the prediction's mean speed (0: none).
    pub slope: f64,
}

impl StepFit {
    fn of(scale: [f64; 2]) -> Self {
        StepFit { scale, beta: 0.0, power: 1.0, slope: 0.0 }
    }

    /// The factor of a sample's σ beyond `scale`: its confidence's and its speed's (1 without either).
    fn factor(&self, z: &[f32; 5]) -> f64 {
        let c = if self.beta == 0.0 { 1.0 } else { confidence_factor(z[3], self.beta as f32) as f64 };
        c * speed_factor(z[4], self.slope as f32) as f64
    }

    /// The squared Mahalanobis distance of a sample under the calibrated σ, before the radius map.
    fn scaled_d2(&self, z: &[f32; 5]) -> f64 {
        let t = self.factor(z);
        scaled_mahalanobis_sq([z[0], z[1], z[2]], self.scale.map(|s| s * t))
    }

    /// The squared radius a sample's regions are measured in, once calibrated.
    fn d2(&self, z: &[f32; 5]) -> f64 {
        radial_d2(self.scaled_d2(z), self.power)
    }

    /// How much the calibration adds to a sample's NLL (nats).
    fn nll_shift(&self, z: &[f32; 5]) -> f64 {
        let t = self.factor(z);
        // σx, σy times a t, b t add ln(a b t²); the radius map changes the radial term.
        radial_nll(self.scaled_d2(z), self.power) - 0.5 * StepFit::of([1.0, 1.0]).d2(z) + (self.scale[0] * self.scale[1] * t * t).ln()
    }
}

/// The fraction of `z` (standardized offsets) inside `region` once calibrated by `fit`.
pub fn coverage_of(z: &[[f32; 5]], region: &Region, fit: StepFit) -> f64 {
    z.iter().filter(|z| fit.d2(z) <= region.d2).count() as f64 / z.len().max(1) as f64
}

/// The larger miss of the 1σ and 2σ ellipses' coverage from nominal under `fit`.
fn ellipse_miss(z: &[[f32; 5]], fit: StepFit) -> f64 {
    let [one, two] = [regions()[0], regions()[1]];
    (coverage_of(z, &one, fit) - one.nominal).abs().max((coverage_of(z, &two, fit) - two.nominal).abs())
}

/// The factors of one step by `method` (none without samples).
pub fn fit_step(z: &[[f32; 5]], method: Method) -> StepFit {
    if z.is_empty() {
        return StepFit::of([1.0, 1.0]);
    }
    let best = |candidates: &mut dyn Iterator<Item = StepFit>| {
        // Ties (coverage moves in steps of 1/n) go to the more nearly isotropic, less confidence-driven fit.
        candidates
            .map(|c| (c, ellipse_miss(z, c) + 1e-4 * ((c.scale[0] / c.scale[1]).ln().abs() + c.beta.abs())))
            .fold((StepFit::of([1.0, 1.0]), f64::INFINITY), |b, (c, m)| if m < b.1 { (c, m) } else { b })
            .0
    };
    // Log grids over 0.25..8 (coarse), then around the best (fine).
    let grid = |centre: f64, half: f64, n: usize| (0..=n).map(move |i| centre * (half * (2.0 * i as f64 / n as f64 - 1.0)).exp());
    let (centre, half) = (2f64.sqrt(), 32f64.sqrt().ln());
    let step = 2.0 * half / 60.0;
    match method {
        Method::Nll => {
            let d2 = z.iter().map(|z| StepFit::of([1.0, 1.0]).d2(z)).sum::<f64>() / z.len() as f64;
            StepFit::of([(d2 / 2.0).sqrt(); 2])
        }
        Method::Radius => {
            let [one, two] = [regions()[0], regions()[1]];
            let [r1, r2] = [one.nominal, two.nominal].map(|p| radius_holding(z, p));
            if !(r1 > 0.0 && r2 > r1) {
                return StepFit::of([1.0, 1.0]);
            }
            StepFit { power: (2f64.ln() / (r2 / r1).ln()).clamp(0.2, 5.0), ..StepFit::of([r2 / 2.0; 2]) }
        }
        Method::Coverage => {
            let coarse = best(&mut grid(centre, half, 400).map(|s| StepFit::of([s, s])));
            best(&mut grid(coarse.scale[0], 0.02, 200).map(|s| StepFit::of([s, s])))
        }
        Method::Axes => {
            let coarse = best(&mut grid(centre, half, 60).flat_map(|a| grid(centre, half, 60).map(move |b| StepFit::of([a, b]))));
            best(&mut grid(coarse.scale[0], step, 24).flat_map(|a| grid(coarse.scale[1], step, 24).map(move |b| StepFit::of([a, b]))))
        }
        Method::Confidence => {
            let betas = |centre: f64, half: f64, n: usize| (0..=n).map(move |i| centre + half * (2.0 * i as f64 / n as f64 - 1.0));
            let coarse = best(&mut grid(centre, half, 60).flat_map(|s| betas(0.0, 2.0, 40).map(move |beta| StepFit { beta, ..StepFit::of([s, s]) })));
            best(&mut grid(coarse.scale[0], step, 24).flat_map(|s| betas(coarse.beta, 0.1, 20).map(move |beta| StepFit { beta, ..StepFit::of([s, s]) })))
        }
        Method::Speed => {
            // Offsets as if σ were already multiplied by exp(γ v): the radius map fits the rest.
            let slope = speed_slope(z);
            let by_speed = StepFit { slope, ..StepFit::of([1.0, 1.0]) };
            let rescaled: Vec<[f32; 5]> = z
                .iter()
                .map(|z| {
                    let t = by_speed.factor(z) as f32;
                    [z[0] / t, z[1] / t, z[2], z[3], z[4]]
                })
                .collect();
            StepFit { slope, ..fit_step(&rescaled, Method::Radius) }
        }
    }
}

/// Speed bins of the `speed` fit: this many of equal count, each of at least [`SPEED_BIN_MIN`] samples.
pub const SPEED_BINS: usize = 8;

/// The fewest samples a speed bin of the `speed` fit holds.
pub const SPEED_BIN_MIN: usize = 50;

/// The slope γ (per m/s) of ln r against the samples' mean predicted speed v over
/// [`SPEED_BINS`] bins of equal count, r the radius that holds 86.5 % of a bin (least
/// squares, each bin weighted by its samples), within ±[`MAX_SPEED_SLOPE`]; 0 with under two bins.
pub fn speed_slope(z: &[[f32; 5]]) -> f64 {
    let mut sorted: Vec<[f32; 5]> = z.to_vec();
    sorted.sort_by(|a, b| a[4].total_cmp(&b[4]));
    let bins = SPEED_BINS.min(sorted.len() / SPEED_BIN_MIN);
    if bins < 2 {
        return 0.0;
    }
    let points: Vec<[f64; 3]> = (0..bins)
        .map(|b| {
            let bin = &sorted[b * sorted.len() / bins..(b + 1) * sorted.len() / bins];
            let v = bin.iter().map(|z| z[4] as f64).sum::<f64>() / bin.len() as f64;
            [v, radius_holding(bin, regions()[1].nominal).max(1e-6).ln(), bin.len() as f64]
        })
        .collect();
    let w: f64 = points.iter().map(|p| p[2]).sum();
    let (mv, mr) = (points.iter().map(|p| p[2] * p[0]).sum::<f64>() / w, points.iter().map(|p| p[2] * p[1]).sum::<f64>() / w);
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p[2] * (p[0] - mv) * (p[1] - mr), b + p[2] * (p[0] - mv).powi(2)));
    if sxx <= 0.0 {
        return 0.0;
    }
    let limit = MAX_SPEED_SLOPE as f64;
    (sxy / sxx).clamp(-limit, limit)
}

/// The raw Mahalanobis radius that holds the share `p` of the samples (their p-quantile).
pub fn radius_holding(z: &[[f32; 5]], p: f64) -> f64 {
    let mut d2: Vec<f64> = z.iter().map(|z| StepFit::of([1.0, 1.0]).d2(z)).collect();
    d2.sort_by(f64::total_cmp);
    d2.get(((d2.len().max(1) - 1) as f64 * p).round() as usize).map_or(f64::NAN, |x| x.sqrt())
}

/// The factors [σx, σy] of one step by `method`, as stored.
pub fn fit_scale(z: &[[f32; 5]], method: Method) -> [f32; 2] {
    fit_step(z, method).scale.map(|s| s as f32)
}

/// One network's calibration from its validation errors.
pub fn fit(errors: &Errors, method: Method) -> Calibration {
    let steps: Vec<StepFit> = (0..FUT_LEN).map(|k| fit_step(&errors.standardized[k], method)).collect();
    Calibration {
        sigma_scale: steps.iter().map(|f| f.scale.map(|s| s as f32)).collect(),
        confidence_power: (method == Method::Confidence).then(|| steps.iter().map(|f| f.beta as f32).collect()),
        radial_power: matches!(method, Method::Radius | Method::Speed).then(|| steps.iter().map(|f| f.power as f32).collect()),
        speed_slope: (method == Method::Speed).then(|| steps.iter().map(|f| f.slope as f32).collect()),
    }
}

impl StepFit {
    /// Step k of a stored calibration.
    pub fn of_calibration(c: &Calibration, k: usize) -> Self {
        StepFit {
            scale: c.sigma_scale[k].map(f64::from),
            beta: c.confidence_power.as_ref().map_or(0.0, |b| b[k] as f64),
            power: c.radial_power.as_ref().map_or(1.0, |b| b[k] as f64),
            slope: c.speed_slope.as_ref().map_or(0.0, |b| b[k] as f64),
        }
    }
}

/// `scenes` with the future of every agent not on the validation split removed.
pub fn validation_only(scenes: &[Scene]) -> Vec<Scene> {
    scenes
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s.agents.iter_mut().filter(|a| a.split != Some(Split::Val)).for_each(|a| a.fut.clear());
            s
        })
        .collect()
}

/// The ego-centric protocol of the fit (mfrbp and planning).
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// Passes over the split, each drawing egos anew.
    pub passes: usize,
    /// The ego's sensor range, feet.
    pub range_ft: f32,
    /// Seed of the egos' draw.
    pub seed: u64,
}

/// What was fitted, per network: the factors at each horizon and the coverage of every
/// region there before and after, on the validation samples.
#[derive(Debug, Clone, Serialize)]
pub struct NetworkReport {
    /// The network fitted.
    pub network: String,
    /// Validation samples with a 5 s truth.
    pub samples_5s: u64,
    /// Per horizon 1..5 s.
    pub horizons: Vec<HorizonReport>,
}

#[derive(Debug, Clone, Serialize)]
/// The fit at one horizon.
pub struct HorizonReport {
    /// Horizon, seconds (1..=5).
    pub horizon_s: usize,
    /// Factors of σx and σy.
    pub sigma_scale: [f32; 2],
    /// The confidence power β (0: none).
    pub confidence_power: f32,
    /// The radius map's power (1: none).
    pub radial_power: f32,
    /// The speed slope γ, per m/s (0: none).
    pub speed_slope: f32,
    /// Per region (1σ, 2σ, 50 %, 90 %, 95 %): raw and calibrated.
    pub raw: Vec<f64>,
    /// Coverage per region after the calibration.
    pub calibrated: Vec<f64>,
    /// The radii (in raw σ) that hold 39.3 % and 86.5 % of the samples: a Gaussian's are 1
    /// and 2, so their ratio against 2 says how far one factor can make both hold.
    pub radius_1s: f64,
    /// The radius (in raw σ) that holds 86.5 % of the samples.
    pub radius_2s: f64,
    /// Mean NLL (nats, metres) with the raw σ.
    pub nll_raw: f64,
    /// Mean NLL (nats, metres) with the calibrated σ.
    pub nll_calibrated: f64,
}

fn report(network: &str, e: &Errors, c: &Calibration) -> NetworkReport {
    let horizons = HORIZON_STEPS
        .iter()
        .enumerate()
        .map(|(h, &k)| {
            let z = &e.standardized[k];
            let (fit, raw) = (StepFit::of_calibration(c, k), StepFit::of([1.0, 1.0]));
            let nll_shift = z.iter().map(|z| fit.nll_shift(z)).sum::<f64>() / z.len().max(1) as f64;
            HorizonReport {
                horizon_s: h + 1,
                sigma_scale: c.sigma_scale[k],
                confidence_power: fit.beta as f32,
                radial_power: fit.power as f32,
                speed_slope: fit.slope as f32,
                raw: regions().iter().map(|r| coverage_of(z, r, raw)).collect(),
                calibrated: regions().iter().map(|r| coverage_of(z, r, fit)).collect(),
                radius_1s: radius_holding(z, regions()[0].nominal),
                radius_2s: radius_holding(z, regions()[1].nominal),
                nll_raw: e.mean_nll(k),
                nll_calibrated: e.mean_nll(k) + nll_shift,
            }
        })
        .collect();
    NetworkReport { network: network.into(), samples_5s: e.count[FUT_LEN - 1], horizons }
}

/// Fits `set`'s calibration on the validation split of `scenes` (`data` names them in the
/// record) by `method`: its raw networks' predictions, CSP at level 0, FC-CSP at level 1.
pub fn fit_set(set: &WeightSet, scenes: &[Scene], data: &str, method: Method, opts: &FitOptions) -> Result<(SetCalibration, Vec<NetworkReport>)> {
    let scenes = validation_only(scenes);
    let split = Some(Split::Val);
    let dev = candle_core::Device::Cpu;
    let cv = Cv::default();
    let csp = set.csp(&dev)?.with_calibration(None);
    let csp_errors = eval_policy(&scenes, split, &csp, &|| {})?;
    let csp_fit = fit(&csp_errors, method);
    let mut reports = vec![report("csp", &csp_errors, &csp_fit)];
    let mut protocol = "CSP on every target".to_string();
    let fccsp_fit = match set.fccsp(&dev)? {
        None => None,
        Some(fc) => {
            let fc = fc.with_calibration(None);
            let p = Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: None };
            let errors = match set.experiment {
                Experiment::Mfrbp | Experiment::Planning => {
                    let mut pooled = Errors::default();
                    for pass in 0..opts.passes {
                        let mut rng = Rng::new(opts.seed + pass as u64);
                        let planning = set.experiment == Experiment::Planning;
                        pooled.merge(&eval_ego_pass(&scenes, split, p, opts.range_ft, planning, 1, &mut rng, &|| {})?.errors[0]);
                    }
                    protocol += &format!(
                        "; FC-CSP at level 1, ego-centric, {} passes (seeds {}..), range {:.1} m",
                        opts.passes,
                        opts.seed,
                        opts.range_ft * crate::units::M_PER_FT
                    );
                    pooled
                }
                _ => {
                    protocol += "; FC-CSP at level 1 on every target";
                    eval_rbp(&scenes, split, p, 1, &|| {})?.remove(0)
                }
            };
            let c = fit(&errors, method);
            reports.push(report("fccsp", &errors, &c));
            Some(c)
        }
    };
    let method_name = match method {
        Method::Coverage => "coverage (per step, the factor on σ that brings the 1σ and 2σ ellipses closest to 39.3 % and 86.5 %)",
        Method::Axes => "axes (per step, the factors on σx and σy that bring the 1σ and 2σ ellipses closest to 39.3 % and 86.5 %)",
        Method::Confidence => {
            "confidence (per step, σ times c p^β, p the most likely mode's probability, c and β bringing the 1σ and 2σ ellipses closest to 39.3 % and 86.5 %)"
        }
        Method::Nll => "nll (per step, the maximum-likelihood factor on σ)",
        Method::Radius => {
            "radius (per step, σ scaled so that the 2σ ellipse holds 86.5 % and the radius d mapped to 2 (d/2)^β so that the 1σ region holds 39.3 %)"
        }
        Method::Speed => {
            "speed (per step, σ times exp(a + γ v), v the prediction's mean speed in m/s, γ from the 86.5 % radius over speed bins, a so that the 2σ ellipse holds 86.5 %, then the radius mapped as radius)"
        }
    };
    let fitted_on = format!(
        "validation split of {data} ({} CSP samples at 5 s), raw {} weights; {protocol}; method {method_name}",
        csp_errors.count[FUT_LEN - 1],
        set.experiment.name()
    );
    let report_json = serde_json::to_value(&reports).ok();
    Ok((SetCalibration { fitted_on, csp: csp_fit, fccsp: fccsp_fit, report: report_json }.checked()?, reports))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Standardized offsets of n draws from a Gaussian whose σx, σy are `too_narrow` times
    /// the predicted ones (ρ 0).
    fn draws(n: usize, too_narrow: [f64; 2]) -> Vec<[f32; 5]> {
        let mut rng = Rng::new(5);
        let mut normal = || {
            let (u, v) = (1.0 - rng.uniform() as f64, rng.uniform() as f64);
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        };
        (0..n).map(|_| [(normal() * too_narrow[0]) as f32, (normal() * too_narrow[1]) as f32, 0.0, 1.0, 0.0]).collect()
    }

    #[test]
    fn each_method_finds_the_factor_a_gaussian_too_narrow_needs() {
        for method in [Method::Coverage, Method::Axes, Method::Nll] {
            for truth in [2.0, 1.0] {
                let s = fit_scale(&draws(20_000, [truth; 2]), method);
                assert!(s.iter().all(|s| (*s as f64 - truth).abs() < 0.05 * truth), "{method:?}: {s:?} against {truth}");
            }
        }
        // Only a factor per axis fits a Gaussian too narrow along one axis alone.
        let s = fit_scale(&draws(20_000, [3.0, 1.0]), Method::Axes);
        assert!((s[0] - 3.0).abs() < 0.3 && (s[1] - 1.0).abs() < 0.1, "{s:?}");
        let z = draws(20_000, [3.0, 1.0]);
        assert!(ellipse_miss(&z, StepFit::of(s.map(f64::from))) < 0.01 && ellipse_miss(&z, fit_step(&z, Method::Coverage)) > 0.03);
        // Samples whose error is 3 times the predicted σ when the mode's probability is 0.1,
        // right when it is 1: only the confidence power finds it (β = ln 3 / ln 0.1).
        let mut z = draws(20_000, [1.0, 1.0]);
        z.iter_mut().step_by(3).for_each(|z| *z = [z[0] * 3.0, z[1] * 3.0, 0.0, 0.1, 0.0]);
        let f = fit_step(&z, Method::Confidence);
        assert!((f.beta - 3f64.ln() / 0.1f64.ln()).abs() < 0.1 && (f.scale[0] - 1.0).abs() < 0.05, "{f:?}");
        assert!(ellipse_miss(&z, f) < 0.01 && ellipse_miss(&z, fit_step(&z, Method::Coverage)) > 0.03);
        assert_eq!(fit_scale(&[], Method::Coverage), [1.0, 1.0]);
    }

    #[test]
    fn the_radius_map_holds_both_ellipses_where_no_factor_can() {
        // Heavy-tailed errors: 70 % as predicted, 30 % three times wider.
        let (near, far) = (draws(14_000, [1.0; 2]), draws(6_000, [3.0; 2]));
        let z: Vec<[f32; 5]> = near.into_iter().chain(far).collect();
        let f = fit_step(&z, Method::Radius);
        assert!(f.power < 0.9 && ellipse_miss(&z, f) < 0.005, "{f:?}: miss {}", ellipse_miss(&z, f));
        for method in [Method::Coverage, Method::Nll] {
            assert!(ellipse_miss(&z, fit_step(&z, method)) > 0.03, "{method:?} holds both");
        }
        // On a Gaussian's own errors it is the identity.
        let g = fit_step(&draws(20_000, [1.0; 2]), Method::Radius);
        assert!((g.power - 1.0).abs() < 0.05 && (g.scale[0] - 1.0).abs() < 0.03, "{g:?}");
        // Its NLL is the Kotz-type density's: lower than the Gaussian's maximum-likelihood one here.
        let nll = |f: StepFit| z.iter().map(|z| f.nll_shift(z)).sum::<f64>() / z.len() as f64;
        assert!(nll(f) < nll(fit_step(&z, Method::Nll)), "{} against {}", nll(f), nll(fit_step(&z, Method::Nll)));
        let c = fit(&Errors { standardized: vec![z; FUT_LEN], ..Default::default() }, Method::Radius).checked().unwrap();
        assert!(c.radial_power.is_some_and(|b| b.len() == FUT_LEN) && c.confidence_power.is_none());
    }

    #[test]
    fn the_speed_fit_finds_how_the_error_scale_falls_with_speed() {
        // Errors exp(-0.1 v) times the predicted σ at speeds 0..30 m/s: only the speed fit
        // holds both ellipses in the slow and the fast half alike.
        let z: Vec<[f32; 5]> = draws(40_000, [1.0; 2])
            .into_iter()
            .enumerate()
            .map(|(i, z)| {
                let v = 30.0 * (i % 300) as f32 / 300.0;
                let t = (-0.1 * v).exp();
                [z[0] * t, z[1] * t, 0.0, 1.0, v]
            })
            .collect();
        let f = fit_step(&z, Method::Speed);
        assert!((f.slope + 0.1).abs() < 0.01 && (f.power - 1.0).abs() < 0.05 && (f.scale[0] - 1.0).abs() < 0.05, "{f:?}");
        let (slow, fast): (Vec<[f32; 5]>, Vec<[f32; 5]>) = z.iter().partition(|z| z[4] < 15.0);
        let radius = fit_step(&z, Method::Radius);
        for half in [&slow, &fast] {
            assert!(ellipse_miss(half, f) < 0.01 && ellipse_miss(half, radius) > 0.05, "{} against {}", ellipse_miss(half, f), ellipse_miss(half, radius));
        }
        // Without a speed relation it is the radius map; too few samples for two bins, no slope.
        let g =
            fit_step(&draws(20_000, [1.0; 2]).into_iter().enumerate().map(|(i, z)| [z[0], z[1], 0.0, 1.0, (i % 30) as f32]).collect::<Vec<_>>(), Method::Speed);
        assert!(g.slope.abs() < 0.005 && (g.power - 1.0).abs() < 0.05, "{g:?}");
        assert_eq!(speed_slope(&z[..2 * SPEED_BIN_MIN - 1]), 0.0);
        let c = fit(&Errors { standardized: vec![z; FUT_LEN], ..Default::default() }, Method::Speed).checked().unwrap();
        assert!(c.speed_slope.as_ref().is_some_and(|b| b.len() == FUT_LEN) && c.radial_power.is_some());
        assert_eq!(StepFit::of_calibration(&c, 3).slope, c.speed_slope.as_ref().unwrap()[3] as f64);
    }

    fn synth_scenes() -> Vec<Scene> {
        let bytes = crate::synth::csv_bytes(&crate::synth::SynthConfig { lanes: 3, rows: 6_000, ..Default::default() });
        let (recs, _) = crate::ngsim::read_recordings(&bytes[..], "synth.csv", &Default::default()).unwrap();
        let p = crate::ngsim::prepare(recs.into_iter().next().unwrap());
        (0..p.scenes.len()).step_by(40).map(|k| p.scene(k)).collect()
    }

    /// `scenes` with the futures of the agents `pick` chooses moved 100 ft sideways.
    fn moved(scenes: &[Scene], pick: impl Fn(Option<Split>) -> bool) -> Vec<Scene> {
        let mut out = scenes.to_vec();
        out.iter_mut().flat_map(|s| s.agents.iter_mut()).filter(|a| pick(a.split)).for_each(|a| a.fut.iter_mut().for_each(|p| p[0] += 100.0));
        out
    }

    #[test]
    fn the_fit_reads_no_future_off_the_validation_split() {
        // Planning: an ego's future is its plan, so a test vehicle's future could reach the fit
        // through the ego-centric protocol were it not removed first.
        let set = WeightSet::embedded(Experiment::Planning).unwrap();
        let scenes = synth_scenes();
        let opts = FitOptions { passes: 1, range_ft: 200.0, seed: 1 };
        // The speed fit reads a feature of each sample too: the same holds for it.
        for method in [Method::Coverage, Method::Speed] {
            let fit = |scenes: &[Scene]| fit_set(&set, scenes, "synth", method, &opts).unwrap().0;
            let base = fit(&scenes);
            let others = fit(&moved(&scenes, |s| s != Some(Split::Val)));
            assert_eq!((&base.csp, &base.fccsp), (&others.csp, &others.fccsp), "{method:?}: test and training futures changed the fit");
            let val = fit(&moved(&scenes, |s| s == Some(Split::Val)));
            assert_ne!(base.csp, val.csp, "{method:?}: the validation futures are what it is fitted to");
            assert!(base.fitted_on.starts_with("validation split of synth"), "{}", base.fitted_on);
        }
    }

    #[test]
    fn validation_only_keeps_the_validation_futures_alone() {
        let scenes = synth_scenes();
        let kept = validation_only(&scenes);
        let with_future = |s: &[Scene], split| s.iter().flat_map(|s| &s.agents).filter(|a| a.split == split && !a.fut.is_empty()).count();
        assert!(with_future(&scenes, Some(Split::Test)) > 0 && with_future(&scenes, Some(Split::Val)) > 0);
        assert_eq!(with_future(&kept, Some(Split::Test)) + with_future(&kept, Some(Split::Train)), 0);
        assert_eq!(with_future(&kept, Some(Split::Val)), with_future(&scenes, Some(Split::Val)));
    }
}
