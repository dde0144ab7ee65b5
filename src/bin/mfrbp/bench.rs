//! `mfrbp bench predict`: the latency of one prediction of a dense scene, native, on the
//! scene the Node benchmark (tests/bench/predict.sh) times in WebAssembly.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use mfrbp::api::{self, embedded_models, AgentInput, Options, SceneInput};
use mfrbp::ngsim::samples::EMPTY;
use mfrbp::policy::Cv;

/// `n` vehicles on 4 lanes at 10 m spacing (lanes staggered by 5 m), 25-30 m/s with slight
/// lateral drift: about 10 neighbours each in the 3-lane x 55 m grid.
pub fn dense_scene(n: usize) -> SceneInput {
    let per_lane = n.div_ceil(4);
    let agents = (0..n)
        .map(|i| {
            let (lane, k) = (i % 4, i / 4);
            let v = 25.0 + 5.0 * ((i * 7919) % 100) as f32 / 100.0;
            let drift = 0.05 * (((i * 104_729) % 100) as f32 / 100.0 - 0.5);
            let (x0, y0) = (1.83 + 3.66 * lane as f32, 10.0 * (per_lane - k) as f32 + 5.0 * (lane % 2) as f32);
            let history = (0..16).map(|t| {
                let back = (15 - t) as f32 * 0.2;
                [x0 - drift * back, y0 - v * back]
            });
            AgentInput { id: i as u32 + 1, history: history.collect(), lane: Some(lane as u8 + 1), length: Some(4.5), width: Some(1.8) }
        })
        .collect();
    SceneInput { agents, frame: 0 }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

pub fn bench_predict(agents: usize, runs: usize, range_m: f32, scene_out: Option<&Path>) -> Result<()> {
    let scene = dense_scene(agents);
    let lib = api::scene_of(&scene)?;
    let nbrs = (0..lib.len()).map(|i| lib.grid(i).iter().filter(|&&c| c != EMPTY).count()).sum::<usize>() as f64 / lib.len() as f64;
    if let Some(p) = scene_out {
        std::fs::write(p, serde_json::to_vec(&scene)?)?;
    }
    let cv = Cv::default();
    let models = embedded_models()?;
    let ego = agents as u32 / 2;
    println!("native (threads: RAYON_NUM_THREADS={}), {agents} agents, {nbrs:.1} neighbours each on average, {runs} runs", std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into()));
    println!("{:<28} {:>10} {:>10} {:>8}", "configuration", "median ms", "p90 ms", "agents");
    for (name, options) in [
        ("rbp", r#"{"configuration":"rbp"}"#.to_string()),
        ("mfrbp", format!(r#"{{"configuration":"mfrbp","ego":{ego},"rangeM":{range_m}}}"#)),
    ] {
        let options: Options = serde_json::from_str(&options)?;
        let (_, ms) = models.iter().find(|(n, _)| *n == name).expect("embedded");
        let mut out = api::predict(&cv, ms, &scene, &options)?;
        let mut times: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                out = api::predict(&cv, ms, &scene, &options).expect("the bench scene predicts");
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let label = if name == "rbp" { "L1-RBP".to_string() } else { format!("L1-MFRBP {range_m} m") };
        println!("{label:<28} {:>10.1} {:>10.1} {:>8}", percentile(&times, 0.5), percentile(&times, 0.9), out.len());
    }
    Ok(())
}
