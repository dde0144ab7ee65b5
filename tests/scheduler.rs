#![cfg(not(target_arch = "wasm32"))] // native tests; tests/wasm.rs runs under wasm-pack
//! Algorithm 1: order of levels, conditioning on min(k_j, k - 1), grouping, configurations.

mod common;

use std::cell::RefCell;

use common::{cv_agent, traffic};
use mfrbp::ngsim::samples::EMPTY;
use mfrbp::ngsim::Scene;
use mfrbp::policy::cv::extrapolate;
use mfrbp::policy::{Cv, Gaussian, Policy, Prediction};
use mfrbp::scheduler::{is_peripheral, run, Assignment, Configuration, EgoRole, Policies};
use mfrbp::units::FUT_LEN;
use mfrbp::Result;

/// One call of a recorder: the targets' ids and, for every agent j, the (id, tag) of others[j].
type Call = (Vec<u32>, Vec<Option<(f32, f32)>>);

/// A policy that records its calls and tags each prediction with (agent id, its level tag).
struct Recorder {
    name: String,
    tag: f32,
    calls: RefCell<Vec<Call>>,
}

thread_local! {
    /// Every call of every recorder, in order (per test thread).
    static ORDER: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

impl Recorder {
    fn new(name: &str, tag: f32) -> Self {
        Recorder { name: name.into(), tag, calls: RefCell::new(Vec::new()) }
    }
}

fn tagged(id: u32, tag: f32) -> Prediction {
    let g = Gaussian { mean: [id as f32, tag], sigma_x: 1.0, sigma_y: 1.0, rho: 0.0 };
    Prediction::of_steps(vec![g; FUT_LEN])
}

impl Policy for Recorder {
    fn name(&self) -> &str {
        &self.name
    }
    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        let ids = targets.iter().map(|&i| scene.agents[i].id).collect();
        let seen = others.iter().map(|o| o.map(|p| (p.steps[0].mean[0], p.steps[0].mean[1]))).collect();
        self.calls.borrow_mut().push((ids, seen));
        ORDER.with(|l| l.borrow_mut().push(self.name.clone()));
        Ok(targets.iter().map(|&i| tagged(scene.agents[i].id, self.tag)).collect())
    }
}

fn small_scene() -> Scene {
    Scene::new(7, (0..4).map(|i| cv_agent(10 + i, 2, [18.0, 100.0 + 30.0 * i as f32], [0.0, 8.0])).collect()).unwrap()
}

#[test]
fn levels_run_in_order_and_condition_on_the_level_below() {
    ORDER.with(|l| l.borrow_mut().clear());
    let scene = small_scene();
    let pols: Vec<Recorder> = (0..4).map(|k| Recorder::new(&format!("P{k}"), k as f32)).collect();
    let out = run(&scene, |_, _| Assignment { level: 3, policies: pols.iter().map(|p| p as &dyn Policy).collect() }).unwrap();
    assert_eq!(ORDER.with(|l| l.borrow().clone()), ["P0", "P1", "P2", "P3"]);
    for (k, p) in pols.iter().enumerate() {
        let calls = p.calls.borrow();
        assert_eq!(calls.len(), 1, "one batched call per level");
        assert_eq!(calls[0].0, vec![10, 11, 12, 13]);
        for (j, seen) in calls[0].1.iter().enumerate() {
            let want = (k > 0).then(|| ((10 + j) as f32, (k - 1) as f32));
            assert_eq!(*seen, want, "level {k} sees agent {j}'s level {:?}", want.map(|w| w.1));
        }
    }
    for a in &out {
        assert_eq!(a.level, 3);
        assert_eq!(a.policies, ["P0", "P1", "P2", "P3"]);
        assert_eq!(a.predictions.len(), 4);
        assert_eq!(a.prediction().steps[0].mean, [a.id as f32, 3.0]);
    }
}

#[test]
fn mixed_levels_condition_on_min_of_own_level_and_k_minus_1() {
    let scene = small_scene();
    let levels = [0usize, 1, 3, 2];
    let pols: Vec<Recorder> = (0..4).map(|k| Recorder::new(&format!("P{k}"), k as f32)).collect();
    let out = run(&scene, |_, i| Assignment { level: levels[i], policies: pols[..=levels[i]].iter().map(|p| p as &dyn Policy).collect() }).unwrap();
    for (k, p) in pols.iter().enumerate() {
        let calls = p.calls.borrow();
        assert_eq!(calls.len(), 1);
        let expect_targets: Vec<u32> = (0..4).filter(|&i| levels[i] >= k).map(|i| 10 + i as u32).collect();
        assert_eq!(calls[0].0, expect_targets, "level {k} predicts the agents with k_i >= {k}");
        for (j, seen) in calls[0].1.iter().enumerate() {
            let want = (k > 0).then(|| ((10 + j) as f32, levels[j].min(k - 1) as f32));
            assert_eq!(*seen, want, "level {k}, agent {j}");
        }
    }
    for (i, a) in out.iter().enumerate() {
        assert_eq!(a.level, levels[i]);
        assert_eq!(a.predictions.len(), levels[i] + 1);
        assert_eq!(a.policy(), format!("P{}", levels[i]));
    }
}

#[test]
fn agents_sharing_a_policy_are_one_call_and_different_policies_are_separate() {
    let scene = small_scene();
    let (a, b) = (Recorder::new("A", 0.0), Recorder::new("B", 0.0));
    run(&scene, |_, i| Assignment { level: 0, policies: vec![if i % 2 == 0 { &a } else { &b }] }).unwrap();
    assert_eq!(a.calls.borrow().len(), 1);
    assert_eq!(a.calls.borrow()[0].0, vec![10, 12]);
    assert_eq!(b.calls.borrow()[0].0, vec![11, 13]);
}

#[test]
fn a_wrong_number_of_policies_is_an_error() {
    let scene = small_scene();
    let p = Recorder::new("A", 0.0);
    let err = run(&scene, |_, _| Assignment { level: 1, policies: vec![&p] }).unwrap_err().to_string();
    assert!(err.contains("agent 10") && err.contains("level 1 needs 2 policies"), "{err}");
}

fn paper_policies() -> (Recorder, Recorder, Recorder) {
    (Recorder::new("CV", 0.0), Recorder::new("CSP", 0.0), Recorder::new("FC-CSP", 1.0))
}

#[test]
fn rbp_is_csp_then_fccsp_for_everyone() {
    let scene = traffic(15);
    let (cv, csp, fc) = paper_policies();
    let out = Configuration::Rbp { max_level: 1 }.predict(&scene, Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: None }).unwrap();
    assert_eq!(out.agents.len(), 15);
    assert!(out.agents.iter().all(|a| a.level == 1 && a.policies == ["CSP", "FC-CSP"]));
    assert!(cv.calls.borrow().is_empty());
    let out = Configuration::Rbp { max_level: 2 }.predict(&scene, Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: None }).unwrap();
    assert!(out.agents.iter().all(|a| a.policies == ["CSP", "FC-CSP", "FC-CSP"]));
}

/// Ego at y = 1000 ft in lane 2; others in its lane 50, 100, 150 and 250 ft ahead.
fn ego_scene() -> Scene {
    let ys = [1000.0, 1050.0, 1100.0, 1150.0, 1250.0];
    Scene::new(0, ys.iter().enumerate().map(|(i, &y)| cv_agent(i as u32 + 1, 2, [18.0, y], [0.0, 8.0])).collect()).unwrap()
}

#[test]
fn peripheral_agents_are_those_whose_grid_reaches_beyond_the_range() {
    // Grid corner distance sqrt(18^2 + (dy + 90)^2) against 200 ft:
    // dy = 100: sqrt(324 + 36100) = 190.9 -> inside; dy = 150: sqrt(324 + 57600) = 240.7 -> peripheral.
    assert!(!is_peripheral([18.0, 1100.0], [18.0, 1000.0], 200.0));
    assert!(is_peripheral([18.0, 1150.0], [18.0, 1000.0], 200.0));
    // Laterally: dx = 24 -> sqrt(42^2 + 90^2) = 99.3 against 99 and 100 ft.
    assert!(is_peripheral([42.0, 1000.0], [18.0, 1000.0], 99.0));
    assert!(!is_peripheral([42.0, 1000.0], [18.0, 1000.0], 100.0));
}

#[test]
fn mfrbp_keeps_agents_in_range_and_gives_the_periphery_cv() {
    let (cv, csp, fc) = paper_policies();
    let cfg = Configuration::Mfrbp { ego: 1, range_ft: 200.0, max_level: 1 };
    let out = cfg.predict(&ego_scene(), Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: None }).unwrap();
    let ids: Vec<u32> = out.scene.agents.iter().map(|a| a.id).collect();
    assert_eq!(ids, [1, 2, 3, 4], "agent 5 is 250 ft away, beyond the 200 ft range");
    let assigned: Vec<(u32, usize, &str)> = out.agents.iter().map(|a| (a.id, a.level, a.policy())).collect();
    assert_eq!(assigned, [(1, 1, "FC-CSP"), (2, 1, "FC-CSP"), (3, 1, "FC-CSP"), (4, 0, "CV")]);
    // FC-CSP saw CV's prediction of the peripheral agent 4 and CSP's of the others.
    let calls = fc.calls.borrow();
    assert_eq!(calls[0].1[3], Some((4.0, 0.0)));
    assert_eq!(calls[0].0, vec![1, 2, 3]);
}

#[test]
fn a_periphery_policy_above_level_0_gives_the_periphery_every_level_and_reads_the_level_below() {
    let (cv, csp, fc) = paper_policies();
    let above = Recorder::new("CV answering", 2.0);
    let cfg = Configuration::Mfrbp { ego: 1, range_ft: 200.0, max_level: 2 };
    let out = cfg.predict(&ego_scene(), Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: Some(&above) }).unwrap();
    let assigned: Vec<(u32, usize, Vec<String>)> = out.agents.iter().map(|a| (a.id, a.level, a.policies.clone())).collect();
    let (full, edge) = (vec!["CSP".to_string(), "FC-CSP".into(), "FC-CSP".into()], vec!["CV".to_string(), "CV answering".into(), "CV answering".into()]);
    assert_eq!(assigned, [(1, 2, full.clone()), (2, 2, full.clone()), (3, 2, full), (4, 2, edge)]);
    // The periphery's agent 4 at level k read the others' level k-1: CSP's (tag 0), then FC-CSP's (1).
    let calls = above.calls.borrow();
    assert_eq!(calls.len(), 2);
    assert_eq!((calls[0].0.clone(), calls[0].1[0], calls[1].1[0]), (vec![4], Some((1.0, 0.0)), Some((1.0, 1.0))));
    // And the agents in range read its level k-1: CV's at level 1, its answer at level 2.
    assert_eq!((fc.calls.borrow()[0].1[3], fc.calls.borrow()[1].1[3]), (Some((4.0, 0.0)), Some((4.0, 2.0))));
}

#[test]
fn planning_gives_the_ego_its_plan_at_level_0() {
    let (cv, csp, fc) = paper_policies();
    let plan: Vec<[f32; 2]> = (1..=10).map(|k| [18.0, 1000.0 + 9.0 * k as f32]).collect();
    let cfg = Configuration::Planning { ego: 1, range_ft: 200.0, max_level: 1, plan: plan.clone() };
    let out = cfg.predict(&ego_scene(), Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: None }).unwrap();
    let ego = &out.agents[0];
    assert_eq!((ego.level, ego.policy()), (0, "plan"));
    let means: Vec<[f32; 2]> = ego.prediction().means().collect();
    assert_eq!(&means[..10], &plan[..]);
    // Extended at the plan's last velocity (9 ft per step) to 25 points.
    assert_eq!(means.len(), FUT_LEN);
    assert!((means[24][1] - (1000.0 + 9.0 * 25.0)).abs() < 1e-3);
    // The others were conditioned on the plan.
    assert_eq!(fc.calls.borrow()[0].1[0].map(|t| t.0), Some(18.0));
    assert!(csp.calls.borrow()[0].0.iter().all(|&id| id != 1), "the ego is not predicted by CSP");
}

#[test]
fn bad_egos_and_ranges_are_clear_errors() {
    let (cv, csp, fc) = paper_policies();
    let p = Policies { cv: &cv, csp: &csp, fccsp: &fc, periphery: None };
    let err = |cfg: Configuration| cfg.predict(&ego_scene(), p).unwrap_err().to_string();
    assert!(err(Configuration::Mfrbp { ego: 99, range_ft: 200.0, max_level: 1 }).contains("ego 99 is not in the scene"));
    for r in [-5.0, 0.0, f32::NAN, f32::INFINITY, 20_000.0] {
        let e = err(Configuration::Mfrbp { ego: 1, range_ft: r, max_level: 1 });
        assert!(e.contains("sensor range"), "{r}: {e}");
    }
    let e = err(Configuration::Rbp { max_level: 9 });
    assert!(e.contains("maximum level 9 is too high: at most 8"), "{e}");
    let e = err(Configuration::Planning { ego: 1, range_ft: 200.0, max_level: 1, plan: vec![] });
    assert!(e.contains("plan of agent 1 has 0 points"), "{e}");
}

/// A social test policy: each target's prediction is its CV extrapolation moved by a tenth of
/// its grid neighbours' mean predicted 5 s positions (relative to them), so it depends on
/// exactly what FC-CSP sees.
struct Social;

impl Policy for Social {
    fn name(&self) -> &str {
        "FC-CSP"
    }
    fn predict(&self, scene: &Scene, targets: &[usize], others: &[Option<&Prediction>]) -> Result<Vec<Prediction>> {
        Ok(targets
            .iter()
            .map(|&i| {
                let mut shift = [0.0f32; 2];
                for &n in scene.grid(i).iter().filter(|&&n| n != EMPTY) {
                    let (p, o) = (others[n as usize].expect("a lower-level prediction").steps[FUT_LEN - 1].mean, scene.agents[n as usize].position());
                    shift = [shift[0] + 0.1 * (p[0] - o[0]), shift[1] + 0.1 * (p[1] - o[1])];
                }
                let steps = extrapolate(&scene.agents[i])
                    .iter()
                    .map(|m| Gaussian { mean: [m[0] + shift[0], m[1] + shift[1]], sigma_x: 1.0, sigma_y: 1.0, rho: 0.0 })
                    .collect();
                Prediction::of_steps(steps)
            })
            .collect())
    }
}

/// The agents a change of `ego`'s level-0 prediction reaches at each level 1..=max (the
/// k-hop neighbourhood through the grids, among the full agents).
fn reached(scene: &Scene, roles: &[EgoRole], ego: usize, max_level: usize) -> Vec<Vec<usize>> {
    let mut changed = vec![ego];
    let mut out = vec![vec![ego]];
    for _ in 1..=max_level {
        let level: Vec<usize> =
            (0..scene.len()).filter(|&i| roles[i] == EgoRole::Full && scene.grid(i).iter().any(|&n| n != EMPTY && changed.contains(&(n as usize)))).collect();
        changed = level.clone();
        changed.push(ego);
        out.push(level);
    }
    out
}

#[test]
fn a_new_plan_recomputes_the_k_hop_neighbourhood_and_equals_a_full_run() {
    let scene = traffic(40);
    let (cv, csp) = (Recorder::new("CV", 0.0), Cv::default());
    let p = Policies { cv: &cv, csp: &csp, fccsp: &Social, periphery: None };
    let ego = scene.agents[17].id;
    let plan = |s: f32| -> Vec<[f32; 2]> {
        (1..=FUT_LEN).map(|k| [scene.agents[17].position()[0] + s * k as f32, scene.agents[17].position()[1] + 9.0 * k as f32]).collect()
    };
    for max_level in 1..=3 {
        let cfg = |s: f32| Configuration::Planning { ego, range_ft: 300.0, max_level, plan: plan(s) };
        let mut session = cfg(0.0).predict(&scene, p).unwrap();
        for s in [0.4, -0.3, 0.1] {
            let recomputed = session.replan(plan(s), p).unwrap();
            let full = cfg(s).predict(&scene, p).unwrap();
            let ego_at = session.ego_at().unwrap();
            assert_eq!(recomputed, reached(&session.scene, &session.roles, ego_at, max_level), "max level {max_level}");
            assert!(recomputed[max_level].len() > 3 && recomputed[max_level].len() < session.scene.len(), "{recomputed:?}");
            for (a, b) in session.agents.iter().zip(&full.agents) {
                assert_eq!(a.predictions, b.predictions, "agent {} at max level {max_level}", a.id);
            }
        }
        // The plan reached its neighbours: their predictions differ from those of the first plan.
        let first = cfg(0.0).predict(&scene, p).unwrap();
        let moved = session.agents.iter().zip(&first.agents).filter(|(a, b)| a.prediction() != b.prediction()).count();
        assert!(moved > 3, "{moved} agents moved");
    }
}

#[test]
fn replanning_refuses_bad_plans_and_keeps_its_predictions() {
    let scene = traffic(20);
    let (cv, csp) = (Cv::default(), Cv::default());
    let p = Policies { cv: &cv, csp: &csp, fccsp: &Social, periphery: None };
    let ego = scene.agents[7].id;
    let plan: Vec<[f32; 2]> = (1..=FUT_LEN).map(|k| [30.0, scene.agents[7].position()[1] + 9.0 * k as f32]).collect();
    let mut session = Configuration::Planning { ego, range_ft: 300.0, max_level: 2, plan: plan.clone() }.predict(&scene, p).unwrap();
    let before = session.agents.clone();
    let mut nan = plan.clone();
    nan[3][1] = f32::NAN;
    assert!(session.replan(nan, p).unwrap_err().to_string().contains("point 3 is not finite"));
    assert!(session.replan(vec![[0.0, 0.0]; 26], p).unwrap_err().to_string().contains("has 26 points"));
    assert_eq!(session.agents.iter().map(|a| &a.predictions).collect::<Vec<_>>(), before.iter().map(|a| &a.predictions).collect::<Vec<_>>());
    let mut mfrbp = Configuration::Mfrbp { ego, range_ft: 300.0, max_level: 1 }.predict(&scene, p).unwrap();
    assert!(mfrbp.replan(plan, p).unwrap_err().to_string().contains("only a planning-aware prediction"));
}

/// The dense NGSIM file of `NGSIM_DIR` (else ../shared/ngsim), if it is there.
fn dense_ngsim() -> Option<mfrbp::ngsim::Prepared> {
    let dir = std::env::var_os("NGSIM_DIR").map(std::path::PathBuf::from).unwrap_or_else(|| "../shared/ngsim".into());
    let path = dir.join("us101-0750-0805-commonroad.csv.gz");
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!("skipped: {} is not there (set NGSIM_DIR to the NGSIM files)", path.display());
        return None;
    };
    let (recs, _) = mfrbp::ngsim::read_recordings(&bytes[..], "us101-0750-0805-commonroad.csv.gz", &Default::default()).unwrap();
    Some(mfrbp::ngsim::prepare(recs.into_iter().next().unwrap()))
}

#[test]
fn on_real_scenes_a_plan_update_equals_a_full_prediction_at_levels_1_to_3() {
    use mfrbp::api::Models;
    use mfrbp::policy::memo::{Encodings, Memoised};
    use mfrbp::policy::nn::{Experiment, WeightSet};
    let Some(data) = dense_ngsim() else { return };
    let models = Models::of(&WeightSet::embedded(Experiment::Planning).unwrap()).unwrap();
    let cv = Cv::default();
    let full_policies = Policies { cv: &cv, csp: &models.csp, fccsp: &models.fccsp, periphery: None };
    let mut rng = mfrbp::rng::Rng::new(13);
    // Busy scenes spread over the recording.
    let mut order: Vec<usize> = (0..data.scenes.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(data.scenes[k].len));
    let (mut compared, mut worst, mut moved) = (0usize, 0f32, 0usize);
    for &k in order.iter().step_by(97).take(4) {
        // y from the scene's middle, as the JS API measures it: f32 resolves 0.1 mm at 2000 ft.
        let mut scene = data.scene(k);
        let y0 = scene.agents[scene.len() / 2].position()[1].round();
        for a in &mut scene.agents {
            a.hist.iter_mut().chain(a.fut.iter_mut()).for_each(|p| p[1] -= y0);
        }
        let scene = Scene::new(scene.frame, scene.agents).unwrap();
        let e = rng.below(scene.len());
        let (ego, p0, v) = (scene.agents[e].id, scene.agents[e].position(), mfrbp::policy::cv::velocity_per_step(&scene.agents[e].hist));
        // A random plan: the ego's CV path bent sideways (up to a lane) and sped up or slowed.
        let mut random_plan = || -> Vec<[f32; 2]> {
            let (lat, lon) = (24.0 * (rng.uniform() - 0.5), 0.4 * (rng.uniform() - 0.5));
            (1..=FUT_LEN)
                .map(|s| s as f32 / FUT_LEN as f32)
                .map(|s| [p0[0] + v[0] * 25.0 * s + lat * s * s, p0[1] + v[1] * 25.0 * s * (1.0 + lon * s)])
                .collect()
        };
        for max_level in 1..=3 {
            let cfg = |plan: Vec<[f32; 2]>| Configuration::Planning { ego, range_ft: 60.0 / mfrbp::units::M_PER_FT, max_level, plan };
            let memo = std::cell::RefCell::new(Encodings::default());
            let fc = Memoised { net: &models.fccsp, memo: &memo };
            let session_policies = Policies { cv: &cv, csp: &models.csp, fccsp: &fc, periphery: None };
            let mut session = cfg(random_plan()).predict(&scene, session_policies).unwrap();
            for _ in 0..3 {
                let plan = random_plan();
                let before: Vec<Prediction> = session.agents.iter().map(|a| a.prediction().clone()).collect();
                let recomputed = session.replan(plan.clone(), session_policies).unwrap();
                let full = cfg(plan).predict(&scene, full_policies).unwrap();
                assert_eq!(recomputed, reached(&session.scene, &session.roles, session.ego_at().unwrap(), max_level));
                for (a, b) in session.agents.iter().zip(&full.agents) {
                    assert_eq!(a.predictions.len(), b.predictions.len());
                    for (pa, pb) in a.predictions.iter().zip(&b.predictions) {
                        for (ga, gb) in pa.steps.iter().zip(&pb.steps) {
                            let d = (ga.mean[0] - gb.mean[0]).hypot(ga.mean[1] - gb.mean[1]) * mfrbp::units::M_PER_FT;
                            worst = worst.max(d);
                            assert!(d < 1e-5, "frame {}, ego {ego}, max level {max_level}, agent {}: {d} m apart", scene.frame, a.id);
                        }
                    }
                }
                moved += session.agents.iter().zip(&before).filter(|(a, b)| a.prediction() != *b).count();
                compared += 1;
            }
        }
    }
    eprintln!("{compared} plan updates compared with full predictions; largest difference {worst:e} m; {moved} agent predictions moved");
    assert!(compared >= 12 && moved > compared, "{compared} compared, {moved} moved");
}
