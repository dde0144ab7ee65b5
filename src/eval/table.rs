//! The paper's Table 1 for a weights directory: the columns CV, CSP, L1-RBP, L1-MFRBP and
//! planning-aware L1-MFRBP (those whose weights exist), RMSE and NLL per horizon, the
//! goals' RMSE ratios with bootstrap intervals, the uncertainty block (coverage, NLL,
//! ADE/FDE, minADE/minFDE, miss rate), and the JSON document of `mfrbp eval --json`.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

use serde::Serialize;

use super::uncertainty::{regions, MISS_M, REGIONS};
use super::{bootstrap_coverage, bootstrap_ratio, eval_ego_pass, eval_policy, eval_rbp, mean_std, Errors, Interval, HORIZON_STEPS};
use crate::error::Result;
use crate::ngsim::{Scene, Split};
use crate::policy::nn::{Experiment, WeightSet};
use crate::policy::{Cv, Modes};
use crate::rng::Rng;
use crate::scheduler::Policies;

/// Each experiment's column: the CSP baseline (trained alone, the paper's CSP*), L1-RBP,
/// L1-MFRBP and planning-aware L1-MFRBP.
pub const COLUMNS: [(Experiment, &str); 4] =
    [(Experiment::Csp, "CSP"), (Experiment::Rbp, "L1-RBP"), (Experiment::Mfrbp, "L1-MFRBP"), (Experiment::Planning, "L1-MFRBP (planning)")];

/// The paper's goals as RMSE ratios (numerator column, denominator column): each below 1.
pub const GOALS: [(&str, &str); 4] = [("CSP", "CV"), ("L1-RBP", "CSP"), ("L1-MFRBP", "CSP"), ("L1-MFRBP (planning)", "L1-MFRBP")];

/// How the table is evaluated.
#[derive(Debug, Clone)]
pub struct TableOptions {
    /// Passes of the ego-centric protocol.
    pub passes: usize,
    /// Sensor range of the ego-centric columns (feet).
    pub range_ft: f32,
    /// Seeds the ego draws (pass p: seed + p) and the bootstrap.
    pub seed: u64,
    /// Bootstrap resamples of each ratio's interval (0: none).
    pub bootstrap: usize,
    /// The highest level of the RBP and MFRBP columns: each of levels 1..=it gets a column
    /// (L1-RBP, L2-RBP, ...), evaluated in one run on the same egos.
    pub max_level: usize,
    /// The reactive step at the levels above 0 (as the library predicts by default); None: FC-CSP as learned.
    pub reaction: Option<crate::policy::ReactionConfig>,
    /// The networks' raw Gaussians, without the weights' calibration.
    pub raw: bool,
}

/// The column of `name` (an L1 column of [`COLUMNS`]) at `level`: "L1-RBP" -> "L2-RBP".
pub fn level_column(name: &str, level: usize) -> String {
    name.replacen("L1-", &format!("L{level}-"), 1)
}

/// What evaluating a table reports as it goes.
pub trait Progress {
    /// A column's pass starts, over `scenes` scenes.
    fn pass(&self, column: &str, pass: usize, passes: usize, scenes: usize);
    /// A scene is done.
    fn scene(&self);
}

/// No reporting.
impl Progress for () {
    fn pass(&self, _: &str, _: usize, _: usize, _: usize) {}
    fn scene(&self) {}
}

/// One column: its errors per pass (one pass but for the ego-centric columns).
#[derive(Debug, Clone)]
pub struct Column {
    /// Its name ("CV", "CSP", "L1-RBP", ...).
    pub name: String,
    /// Its errors, one per pass.
    pub passes: Vec<Errors>,
}

impl Column {
    /// The passes pooled (the bootstrap resamples the vehicles of all passes).
    pub fn pooled(&self) -> Errors {
        let mut e = Errors::default();
        self.passes.iter().for_each(|p| e.merge(p));
        e
    }
}

/// Table 1 of one weights directory.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// The columns, in order.
    pub columns: Vec<Column>,
    /// Per experiment evaluated: its weights' hash.
    pub hashes: BTreeMap<String, String>,
    /// Experiments without weights in the directory (their columns are left out).
    pub missing: Vec<Experiment>,
}

impl Table {
    /// Evaluates the weight sets found under `weights` (`csp/`, `rbp/`, `mfrbp/`,
    /// `planning/`) on `scenes`; the CV column only `with_cv`.
    pub fn evaluate(weights: &Path, scenes: &[Scene], split: Option<Split>, opts: &TableOptions, with_cv: bool, progress: &dyn Progress) -> Result<Table> {
        let cv = Cv::default();
        let dev = candle_core::Device::Cpu;
        let mut table = Table::default();
        let tick = || progress.scene();
        // Evaluates `passes` passes of one or more columns (one per level) at once.
        let run = |table: &mut Table, names: Vec<String>, passes: usize, f: &mut dyn FnMut(usize) -> Result<Vec<Errors>>| -> Result<()> {
            let mut columns: Vec<Column> = names.into_iter().map(|name| Column { name, passes: Vec::new() }).collect();
            for p in 0..passes {
                progress.pass(&columns[0].name, p, passes, scenes.len());
                for (c, e) in columns.iter_mut().zip(f(p)?) {
                    c.passes.push(e);
                }
            }
            table.columns.extend(columns);
            Ok(())
        };
        if with_cv {
            run(&mut table, vec!["CV".into()], 1, &mut |_| Ok(vec![eval_policy(scenes, split, &cv, &tick)?]))?;
        }
        let max_level = opts.max_level.max(1);
        for (experiment, name) in COLUMNS {
            let dir = weights.join(experiment.name());
            if !WeightSet::exists(&dir) {
                table.missing.push(experiment);
                continue;
            }
            let set = WeightSet::load(&dir)?;
            table.hashes.insert(experiment.name().into(), set.hash());
            // All 6 modes for minADE / minFDE and the mixture (the most likely one is the same).
            let raw = |c: Option<crate::policy::nn::Calibration>| if opts.raw { None } else { c };
            let csp = set.csp(&dev)?.with_modes(Modes::All);
            let csp = csp.clone().with_calibration(raw(csp.calibration().cloned()));
            let fc = set.fccsp(&dev)?.map(|fc| {
                let fc = fc.with_modes(Modes::All);
                fc.clone().with_calibration(raw(fc.calibration().cloned()))
            });
            let Some(fc) = fc else {
                run(&mut table, vec![name.into()], 1, &mut |_| Ok(vec![eval_policy(scenes, split, &csp, &tick)?]))?;
                continue;
            };
            // The periphery as the library has it: with the reactive step its CV holds its lane.
            let periphery = if opts.reaction.is_some() { cv.clone().holding_lane() } else { cv.clone() };
            let reactive = opts.reaction.map(|c| crate::policy::ReactiveLevels::new(&periphery, &fc, c, None)).transpose()?;
            let p = Policies::levels(&periphery, &csp, &fc, reactive.as_ref());
            let names: Vec<String> = (1..=max_level).map(|k| level_column(name, k)).collect();
            match experiment {
                Experiment::Mfrbp | Experiment::Planning => {
                    let planning = experiment == Experiment::Planning;
                    run(&mut table, names, opts.passes, &mut |pass| {
                        let mut rng = Rng::new(opts.seed + pass as u64);
                        Ok(eval_ego_pass(scenes, split, p, opts.range_ft, planning, max_level, &mut rng, &tick)?.errors)
                    })?;
                }
                _ => run(&mut table, names, 1, &mut |_| eval_rbp(scenes, split, p, max_level, &tick))?,
            }
        }
        Ok(table)
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The table as `mfrbp eval` prints it: a row per horizon (RMSE in metres; the
    /// ego-centric columns mean +- std over passes) with the samples, then NLL at 5 s.
    pub fn text(&self) -> String {
        let mut s = format!("{:>8}", "horizon");
        for c in &self.columns {
            let _ = write!(s, " {:>20}", c.name);
        }
        let _ = writeln!(s, " {:>8}", "samples");
        for (h, &k) in HORIZON_STEPS.iter().enumerate() {
            let _ = write!(s, "{:>7}s", h + 1);
            for c in &self.columns {
                let (m, sd) = mean_std(&c.passes.iter().map(|e| e.rmse_m(k)).collect::<Vec<_>>());
                let _ = if c.passes.len() > 1 { write!(s, " {m:>13.3} +- {sd:.3}") } else { write!(s, " {m:>20.3}") };
            }
            let _ = writeln!(s, " {:>8}", self.columns.first().map_or(0, |c| c.passes[0].count[k]));
        }
        let _ = write!(s, "{:>8}", "NLL 5s");
        for c in &self.columns {
            let (m, _) = mean_std(&c.passes.iter().map(|e| e.mean_nll(24)).collect::<Vec<_>>());
            let _ = write!(s, " {m:>20.3}");
        }
        s.push('\n');
        if self.columns.iter().any(|c| c.pooled().shifts > 0) {
            // How far each level moved the predictions from the level below, at 5 s.
            let _ = write!(s, "{:>8}", "shift 5s");
            for c in &self.columns {
                let _ = match c.pooled().mean_shift_m() {
                    Some(v) => write!(s, " {v:>20.3}"),
                    None => write!(s, " {:>20}", "-"),
                };
            }
            s.push('\n');
        }
        s
    }

    /// The uncertainty block of `mfrbp eval`: per column and horizon (passes pooled) the
    /// coverage of each region against its nominal value, the NLL of the most likely mode and
    /// of the mixture, ADE, FDE, minADE and minFDE (metres) and the miss rate.
    pub fn uncertainty_text(&self) -> String {
        let mut s = String::from("Coverage of the predicted Gaussian (most likely mode; % of truths inside, nominal in brackets), NLL (nats, metres), displacements (m; min over the 6 modes), passes pooled:\n");
        let _ = write!(s, "{:>20} {:>3}", "column", "h");
        for r in regions() {
            let _ = write!(s, " {:>12}", format!("{} ({:.1})", r.name, 100.0 * r.nominal));
        }
        let _ = writeln!(s, " {:>7} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6}", "NLL", "NLLmix", "ADE", "FDE", "minADE", "minFDE", format!("miss{MISS_M:.0}m"));
        for c in &self.columns {
            let e = c.pooled();
            for (h, &k) in HORIZON_STEPS.iter().enumerate() {
                let _ = write!(s, "{:>20} {:>2}s", c.name, h + 1);
                for j in 0..REGIONS {
                    let _ = write!(s, " {:>12.1}", 100.0 * e.coverage(k, j));
                }
                let _ = write!(s, " {:>7.3} {:>7.3}", e.mean_nll(k), e.mean_nll_mixture(k));
                for which in 0..4 {
                    let _ = write!(s, " {:>6.3}", e.mean_displacement(k, which));
                }
                let _ = writeln!(s, " {:>6.3}", e.miss_rate(k));
            }
        }
        s
    }

    /// Per column, the coverage of each region at 5 s with its 95% interval (bootstrap over vehicles).
    pub fn coverage_intervals(&self, resamples: usize, seed: u64) -> Vec<(String, Vec<Option<Interval>>)> {
        self.columns
            .iter()
            .map(|c| {
                let e = c.pooled();
                let mut rng = Rng::new(seed);
                (c.name.clone(), (0..REGIONS).map(|j| bootstrap_coverage(&e, HORIZON_STEPS[4], j, resamples, &mut rng)).collect())
            })
            .collect()
    }

    /// Per horizon, each column's RMSE (mean and std over passes), mean NLL and count.
    pub fn rows_json(&self) -> Vec<serde_json::Value> {
        HORIZON_STEPS
            .iter()
            .enumerate()
            .map(|(h, &k)| {
                let row: serde_json::Map<String, serde_json::Value> = self
                    .columns
                    .iter()
                    .map(|c| {
                        let (m, sd) = mean_std(&c.passes.iter().map(|e| e.rmse_m(k)).collect::<Vec<_>>());
                        let nll = mean_std(&c.passes.iter().map(|e| e.mean_nll(k)).collect::<Vec<_>>()).0;
                        let e = c.pooled();
                        let shift = e.mean_shift_m();
                        let coverage: serde_json::Map<String, serde_json::Value> = regions()
                            .iter()
                            .enumerate()
                            .map(|(j, r)| (r.name.to_string(), serde_json::json!({"observed": e.coverage(k, j), "nominal": r.nominal})))
                            .collect();
                        let [ade, fde, min_ade, min_fde] = std::array::from_fn(|w| e.mean_displacement(k, w));
                        (
                            c.name.clone(),
                            serde_json::json!({"rmse_m": m, "rmse_std": sd, "nll": nll, "count": c.passes[0].count[k], "shift_5s_m": shift,
                                "coverage": coverage, "nll_pooled": e.mean_nll(k), "nll_mixture": e.mean_nll_mixture(k),
                                "ade_m": ade, "fde_m": fde, "min_ade_m": min_ade, "min_fde_m": min_fde, "miss_rate": e.miss_rate(k)}),
                        )
                    })
                    .collect();
                serde_json::json!({"horizon_s": h + 1, "columns": row})
            })
            .collect()
    }

    /// The paper's goals that both columns of this table allow, with their intervals.
    pub fn goal_ratios(&self, resamples: usize, seed: u64) -> Vec<Ratio> {
        let pairs: Vec<_> =
            GOALS.iter().filter_map(|&(a, b)| Some((a.to_string(), b.to_string(), self.column(a)?.pooled(), self.column(b)?.pooled()))).collect();
        ratios(&pairs, resamples, seed)
    }

    /// Each level's column over the same experiment's column one level below (L2-RBP /
    /// L1-RBP, ...), on the same vehicles and egos.
    pub fn level_ratios(&self, resamples: usize, seed: u64) -> Vec<Ratio> {
        let mut pairs = Vec::new();
        for (_, name) in COLUMNS.iter().filter(|(_, name)| name.starts_with("L1-")) {
            for k in 2.. {
                let (Some(a), Some(b)) = (self.column(&level_column(name, k)), self.column(&level_column(name, k - 1))) else { break };
                pairs.push((a.name.clone(), b.name.clone(), a.pooled(), b.pooled()));
            }
        }
        ratios(&pairs, resamples, seed)
    }

    /// Each column of `other` (another weights directory, on the same vehicles and egos)
    /// over the same column here.
    pub fn ratios_against(&self, other: &Table, resamples: usize, seed: u64) -> Vec<Ratio> {
        let pairs: Vec<_> = other.columns.iter().filter_map(|c| Some((c.name.clone(), c.name.clone(), c.pooled(), self.column(&c.name)?.pooled()))).collect();
        ratios(&pairs, resamples, seed)
    }
}

/// RMSE(numerator) / RMSE(denominator) per horizon with its 95% interval.
#[derive(Debug, Clone, Serialize)]
pub struct Ratio {
    /// The column above the line.
    pub numerator: String,
    /// The column below the line.
    pub denominator: String,
    /// The ratio and its interval per horizon 1..5 s; None where it cannot be formed.
    pub by_horizon: Vec<Option<Interval>>,
}

/// The ratios of (numerator name, denominator name, its errors, its errors) pairs; each
/// pair's bootstrap starts from `seed`.
pub fn ratios(pairs: &[(String, String, Errors, Errors)], resamples: usize, seed: u64) -> Vec<Ratio> {
    pairs
        .iter()
        .map(|(num, den, a, b)| {
            let mut rng = Rng::new(seed);
            let by_horizon = HORIZON_STEPS.iter().map(|&k| bootstrap_ratio(a, b, k, resamples, &mut rng)).collect();
            Ratio { numerator: num.clone(), denominator: den.clone(), by_horizon }
        })
        .collect()
}

/// The coverage intervals at 5 s as `mfrbp eval` prints them.
pub fn coverage_intervals_text(rows: &[(String, Vec<Option<Interval>>)], resamples: usize) -> String {
    let mut s = String::new();
    let Some(n) = rows.iter().flat_map(|r| r.1.iter().flatten()).map(|i| i.clusters).max() else { return s };
    let _ = writeln!(s, "Coverage at 5 s (%) with 95% intervals (bootstrap over the {n} vehicles, {resamples} resamples; passes pooled):");
    let _ = write!(s, "{:>20}", "column");
    for r in regions() {
        let _ = write!(s, " {:>19}", format!("{} ({:.1})", r.name, 100.0 * r.nominal));
    }
    s.push('\n');
    for (name, intervals) in rows {
        let _ = write!(s, "{name:>20}");
        for i in intervals {
            let _ = match i {
                Some(i) => write!(s, " {:>19}", format!("{:.1} [{:.1}, {:.1}]", 100.0 * i.value, 100.0 * i.low, 100.0 * i.high)),
                None => write!(s, " {:>19}", "-"),
            };
        }
        s.push('\n');
    }
    s
}

/// Ratios as `mfrbp eval` prints them under `title`: value [low, high] per horizon.
pub fn ratios_text(title: &str, rows: &[Ratio], resamples: usize) -> String {
    let mut s = String::new();
    if rows.is_empty() {
        return s;
    }
    let n = rows[0].by_horizon.iter().flatten().map(|i| i.clusters).max().unwrap_or(0);
    let _ = writeln!(s, "{title} with 95% intervals (paired bootstrap over the {n} vehicles, {resamples} resamples; passes pooled):");
    let _ = write!(s, "{:>30}", "ratio");
    (1..=HORIZON_STEPS.len()).for_each(|h| {
        let _ = write!(s, "  {:>21}", format!("{h}s"));
    });
    s.push('\n');
    for r in rows {
        let label = if r.numerator == r.denominator { r.numerator.clone() } else { format!("{} / {}", r.numerator, r.denominator) };
        let _ = write!(s, "{label:>30}");
        for i in &r.by_horizon {
            let _ = match i {
                Some(i) => write!(s, "  {:.3} [{:.3}, {:.3}]", i.value, i.low, i.high),
                None => write!(s, "  {:>21}", "-"),
            };
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::FUT_LEN;

    /// Errors of `vehicles` vehicles with squared error `sq` (feet^2) at every step.
    fn errors(vehicles: u32, sq: f64) -> Errors {
        let mut e = Errors::default();
        for id in 0..vehicles {
            let v = e.by_vehicle.entry(id).or_default();
            for k in 0..FUT_LEN {
                v.sq[k] += sq;
                v.count[k] += 1;
                e.sq[k] += sq;
                e.count[k] += 1;
            }
        }
        e
    }

    fn table() -> Table {
        Table {
            columns: vec![
                Column { name: "CV".into(), passes: vec![errors(10, 4.0)] },
                Column { name: "CSP".into(), passes: vec![errors(10, 1.0)] },
                Column { name: "L1-MFRBP".into(), passes: vec![errors(10, 1.0), errors(10, 4.0)] },
            ],
            ..Default::default()
        }
    }

    #[test]
    fn text_has_a_row_per_horizon_and_mean_std_for_several_passes() {
        let text = table().text();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1 + 5 + 1, "{text}");
        assert!(lines[0].contains("horizon") && lines[0].contains("CV") && lines[0].contains("L1-MFRBP") && lines[0].ends_with("samples"));
        // RMSE sqrt(4) ft = 0.6096 m, sqrt(1) ft = 0.3048 m; passes 0.305 and 0.610: mean 0.457 +- 0.152.
        assert_eq!(lines[1].split_whitespace().collect::<Vec<_>>(), ["1s", "0.610", "0.305", "0.457", "+-", "0.152", "10"]);
        assert!(lines[6].starts_with("  NLL 5s"));
    }

    #[test]
    fn goal_ratios_cover_the_goals_whose_columns_exist() {
        let r = table().goal_ratios(200, 1);
        // CSP / CV only: there is no L1-RBP column, and L1-MFRBP / CSP needs CSP (present).
        let names: Vec<_> = r.iter().map(|r| (r.numerator.as_str(), r.denominator.as_str())).collect();
        assert_eq!(names, [("CSP", "CV"), ("L1-MFRBP", "CSP")]);
        let csp_cv = r[0].by_horizon[0].unwrap();
        assert!((csp_cv.value - 0.5).abs() < 1e-12 && csp_cv.low == csp_cv.value && csp_cv.high == csp_cv.value, "{csp_cv:?}");
        // L1-MFRBP pools its passes: (1 + 4) / 2 over 1, a ratio of sqrt(2.5).
        assert!((r[1].by_horizon[4].unwrap().value - 2.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn ratios_against_pairs_columns_by_name() {
        let mine = table();
        let mut theirs = table();
        theirs.columns.retain(|c| c.name != "CV");
        theirs.columns[0].passes = vec![errors(10, 4.0)];
        let r = mine.ratios_against(&theirs, 100, 1);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].numerator.as_str(), r[0].denominator.as_str()), ("CSP", "CSP"));
        assert!((r[0].by_horizon[2].unwrap().value - 2.0).abs() < 1e-12);
        assert!((r[1].by_horizon[2].unwrap().value - 1.0).abs() < 1e-12);
        let text = ratios_text("RMSE of a / RMSE of b", &r, 100);
        assert!(text.starts_with("RMSE of a / RMSE of b with 95% intervals (paired bootstrap over the 10 vehicles, 100 resamples"), "{text}");
        assert!(text.lines().nth(2).unwrap().trim_start().starts_with("CSP  2.000 [2.000, 2.000]"), "{text}");
    }

    #[test]
    fn each_level_is_compared_with_the_level_below_and_its_shift_printed() {
        let mut t = table();
        for (k, sq) in [(1, 1.0), (2, 4.0), (3, 4.0)] {
            let mut e = errors(10, sq);
            e.shift_m = 3.0 * k as f64;
            e.shifts = 3;
            t.columns.push(Column { name: level_column("L1-RBP", k), passes: vec![e] });
        }
        let r = t.level_ratios(100, 1);
        let names: Vec<_> = r.iter().map(|r| (r.numerator.as_str(), r.denominator.as_str())).collect();
        assert_eq!(names, [("L2-RBP", "L1-RBP"), ("L3-RBP", "L2-RBP")], "CSP and CV have no levels");
        assert!((r[0].by_horizon[0].unwrap().value - 2.0).abs() < 1e-12 && (r[1].by_horizon[0].unwrap().value - 1.0).abs() < 1e-12);
        let text = t.text();
        let shift = text.lines().last().unwrap().split_whitespace().collect::<Vec<_>>();
        assert_eq!(shift, ["shift", "5s", "-", "-", "-", "1.000", "2.000", "3.000"], "{text}");
    }

    #[test]
    fn rows_json_holds_every_column_per_horizon() {
        let rows = table().rows_json();
        assert_eq!(rows.len(), 5);
        assert_eq!(rows[0]["horizon_s"], 1);
        assert_eq!(rows[0]["columns"]["CSP"]["count"], 10);
        assert!((rows[4]["columns"]["L1-MFRBP"]["rmse_std"].as_f64().unwrap() - 0.1524).abs() < 1e-6);
    }
}
