//! `mfrbp bench`: benchmarks that print figures. `train`: training samples/s, fused LSTM
//! against plain candle ops; `prepare`: sample preparation on input the size of the full
//! NGSIM data; `predict`: the latency of one prediction of a dense scene, native, on the
//! scene the Node benchmark (tests/bench/predict.sh) times in WebAssembly; `convention`: CSP
//! in our input convention against the reference's (imported weights).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use indicatif::ProgressBar;

use mfrbp::api::{self, AgentInput, Options, Predictor, SceneInput};
use mfrbp::ngsim::samples::EMPTY;
use mfrbp::ngsim::{self, ReadOptions, Split, Stats};
use mfrbp::train::{Experiment, Phase, TrainConfig, Trainer};
use mfrbp::units::{DT_S, FUT_LEN, HIST_LEN};

#[derive(clap::Subcommand)]
pub enum Bench {
    /// Training samples/s of CSP and of CSP + FC-CSP (L1-RBP) at each thread count (data-parallel
    /// steps), with each count's peak memory, and the scaling over one thread
    Train {
        /// Loss targets per batch
        #[arg(long, default_value_t = 128)]
        batch: usize,
        /// Timed steps per measurement (after one warm-up step). 100 (3-17 s each on 2
        /// cores): with 20 (0.8-3.5 s) the 2-thread rounds varied by up to 1.5x on a quiet machine
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// Thread counts to measure, each in a process of its own (for its peak memory), alternated over 5 rounds
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Also time the LSTMs as plain per-step candle ops (the fused recurrence's baseline)
        #[arg(long)]
        plain: bool,
        /// Samples of the epoch the projection is made for [default: 5.9 M, the training split
        /// of the full NGSIM data as the reference prepares it (the count given with issue 21)]
        #[arg(long, default_value_t = 5_900_000)]
        epoch_samples: u64,
        /// Measure this thread count in this process (used by the benchmark itself)
        #[arg(long, hide = true)]
        child: Option<usize>,
    },
    /// Sample preparation on input the size of the full NGSIM data, synthetic or simulated by SUMO (rows/s, samples/s, peak memory)
    Prepare {
        /// Rows in all (the six full NGSIM files hold about 11.8 M)
        #[arg(long, default_value_t = 11_800_000)]
        rows: u64,
        /// Number of files the rows are spread over
        #[arg(long, default_value_t = 6)]
        files: usize,
        /// Where the input files are written (reused when already there)
        #[arg(long, default_value = "target/bench-ngsim")]
        dir: PathBuf,
        /// synth (made in code, seconds) or sumo (`mfrbp simulate`'s US-101 traffic, minutes)
        #[arg(long, value_enum, default_value_t = Source::Synth)]
        source: Source,
    },
    /// Latency of one prediction (median, p90) of a dense scene under L1-RBP and L1-MFRBP, native;
    /// tests/bench/predict.sh times the same scene in WebAssembly (Node)
    Predict {
        #[arg(long, default_value_t = 40)]
        agents: usize,
        #[arg(long, default_value_t = 50)]
        runs: usize,
        /// Sensor range of L1-MFRBP, metres
        #[arg(long, default_value_t = 60.0)]
        range_m: f32,
        /// Also write the scene (the JS API's JSON) to this file
        #[arg(long, value_name = "FILE")]
        scene_out: Option<PathBuf>,
    },
    /// CSP's prediction of every agent of a dense scene in our input convention (each agent
    /// encoded once) against the reference's (one encoding per target-neighbour pair), same weights
    Convention {
        /// Agents in the scene (each target of CSP)
        #[arg(long, default_value_t = 40)]
        agents: usize,
        #[arg(long, default_value_t = 50)]
        runs: usize,
        /// Weight set whose CSP is timed (its sizes; the convention is switched)
        #[arg(long, default_value = "weights/imported-cslstm/csp")]
        weights: PathBuf,
    },
    /// Latency of a full planning-aware prediction and of a plan update (median, p90) of the
    /// dense scene at 60 m and 200 m, and the agents each recomputed; tests/bench/plan.sh runs
    /// the same in WebAssembly (Node)
    Plan {
        #[arg(long, default_value_t = 40)]
        agents: usize,
        #[arg(long, default_value_t = 50)]
        runs: usize,
        /// Maximum level
        #[arg(long, default_value_t = 1)]
        max_level: usize,
        /// Sensor ranges, metres
        #[arg(long, value_delimiter = ',', default_value = "60,200")]
        range_m: Vec<f32>,
    },
}

/// Where `bench prepare`'s input comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    /// Made in code (seconds to write).
    Synth,
    /// `mfrbp simulate`'s US-101 traffic (minutes).
    Sumo,
}

impl Source {
    fn name(self) -> &'static str {
        match self {
            Source::Synth => "synth",
            Source::Sumo => "sumo",
        }
    }
}

pub fn run(bench: Bench) -> Result<()> {
    match bench {
        Bench::Train { batch, steps, threads, plain, epoch_samples, child } => train(batch, steps, &threads, plain, epoch_samples, child),
        Bench::Prepare { rows, files, dir, source } => prepare(rows, files, &dir, source),
        Bench::Predict { agents, runs, range_m, scene_out } => predict(agents, runs, range_m, scene_out.as_deref()),
        Bench::Convention { agents, runs, weights } => convention(agents, runs, &weights),
        Bench::Plan { agents, runs, max_level, range_m } => plan(agents, runs, max_level, &range_m),
    }
}

/// A synthetic scene of `n` training agents with futures (about 10 neighbours each).
fn bench_scenes(n: usize) -> Result<Vec<ngsim::Scene>> {
    use mfrbp::synth::{csv_bytes, SynthConfig};
    let bytes = csv_bytes(&SynthConfig { rows: 200_000, headway_frames: 10, ..Default::default() });
    let (recs, _) = ngsim::read_recordings(&bytes[..], "synthetic.csv", &ReadOptions::default())?;
    let p = ngsim::prepare(recs.into_iter().next().context("synthetic recording")?);
    let k = (0..p.scenes.len()).max_by_key(|&k| p.scenes[k].len).context("a scene")?;
    let scene = p.scene(k);
    let mut agents: Vec<ngsim::Agent> = scene.agents.into_iter().filter(|a| a.fut.len() == FUT_LEN).collect();
    agents.truncate(n);
    for a in &mut agents {
        a.split = Some(Split::Train);
    }
    Ok(vec![ngsim::Scene::new(scene.frame, agents)?])
}
/// The line a measuring child ends with: CSP's and L1-RBP's samples/s (fused LSTM), its
/// peak memory in MiB.
const TRAIN_FIGURES: &str = "figures:";

/// Rounds of the training benchmark: each alternates the thread counts, one process each.
const TRAIN_ROUNDS: usize = 5;

fn train(batch: usize, steps: usize, threads: &[usize], plain: bool, epoch_samples: u64, child: Option<usize>) -> Result<()> {
    if let Some(t) = child {
        return train_rates(batch, steps, t, plain);
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "training benchmark: batch {batch}, {steps} timed steps, NLL phase (the costlier), samples/s: the median of {TRAIN_ROUNDS} rounds, each running every thread count in a process of its own; load average {}",
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    let mut counts = Vec::new();
    for &asked in threads {
        let (n, note) = mfrbp::train::thread_count(asked)?;
        if let Some(note) = note {
            println!("  {note}");
        }
        counts.push(n);
    }
    let mut figures: Vec<Vec<[f64; 3]>> = vec![Vec::new(); counts.len()];
    let mut rows: Vec<Vec<String>> = vec![Vec::new(); counts.len()];
    let bar = ProgressBar::new((TRAIN_ROUNDS * counts.len()) as u64).with_message("training steps");
    for _ in 0..TRAIN_ROUNDS {
        for (k, &t) in counts.iter().enumerate() {
            let mut args: Vec<String> = ["bench", "train", "--batch", &batch.to_string(), "--steps", &steps.to_string(), "--child", &t.to_string()]
                .iter()
                .map(|s| s.to_string())
                .collect();
            if plain {
                args.push("--plain".into());
            }
            // Candle's own operations on one thread: the shards are the parallelism.
            let out = std::process::Command::new(std::env::current_exe()?).args(&args).env("RAYON_NUM_THREADS", "1").output()?;
            if !out.status.success() {
                bail!("benchmark run with {t} threads failed: {}", String::from_utf8_lossy(&out.stderr));
            }
            let mut lines = Vec::new();
            for line in String::from_utf8_lossy(&out.stdout).lines() {
                match line.strip_prefix(TRAIN_FIGURES) {
                    Some(f) => {
                        let v: Vec<f64> = f.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                        let [csp, rbp, mib] = v[..] else { bail!("benchmark run with {t} threads printed {line:?}") };
                        figures[k].push([csp, rbp, mib]);
                    }
                    None => lines.push(line.to_string()),
                }
            }
            rows[k] = lines;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let median = |k: usize, i: usize| {
        let mut v: Vec<f64> = figures[k].iter().map(|f| f[i]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for (k, &t) in counts.iter().enumerate() {
        let rounds = |i: usize| figures[k].iter().map(|f| format!("{:.0}", f[i])).collect::<Vec<_>>().join(", ");
        println!("  {t} thread(s)  CSP                     fused LSTM: {:>6.0}   (rounds: {})", median(k, 0), rounds(0));
        println!("  {t} thread(s)  CSP + FC-CSP (L1-RBP)   fused LSTM: {:>6.0}   (rounds: {})", median(k, 1), rounds(1));
        println!("  {t} thread(s)  peak memory {:.0} MiB (one process, both models)", figures[k].iter().map(|f| f[2]).fold(0.0, f64::max));
        if plain {
            // The last round's plain-LSTM row, as the child printed it.
            rows[k].iter().for_each(|l| println!("{l}"));
        }
    }
    if let (Some(one), Some((most, t))) = (counts.iter().position(|&t| t == 1), counts.iter().enumerate().filter(|(_, &t)| t > 1).max_by_key(|(_, &t)| t)) {
        let t = *t;
        println!("scaling: CSP {:.2}x, L1-RBP {:.2}x at {t} threads", median(most, 0) / median(one, 0), median(most, 1) / median(one, 1));
        println!("projection, from these figures (not measured): an epoch of {:.1} M samples (full NGSIM's training split)", epoch_samples as f64 / 1e6);
        for (i, name) in [(0, "CSP"), (1, "L1-RBP")] {
            let (r1, speedup) = (median(one, i), median(most, i) / median(one, i));
            // Amdahl: the serial share that gives this speedup at t threads (0 when it is t or more).
            let serial = ((t as f64 / speedup - 1.0) / (t as f64 - 1.0)).clamp(0.0, 1.0);
            let minutes = |cores: f64| epoch_samples as f64 / (r1 * cores / (1.0 + serial * (cores - 1.0))) / 60.0;
            println!(
                "  {name:<6}  1 core {:>6.0} min; 8 cores {:>5.0} min; 16 cores {:>5.0} min (serial share {:.1} % implied by the {t}-thread scaling)",
                minutes(1.0),
                minutes(8.0),
                minutes(16.0),
                100.0 * serial
            );
        }
    }
    Ok(())
}

/// One thread count's samples/s of CSP and L1-RBP, and this process's peak memory.
fn train_rates(batch: usize, steps: usize, threads: usize, plain: bool) -> Result<()> {
    let scenes = bench_scenes(batch)?;
    let nbrs: usize = (0..scenes[0].len()).map(|i| scenes[0].grid(i).iter().filter(|&&n| n != EMPTY).count()).sum();
    let mean_nbrs = nbrs as f64 / scenes[0].len() as f64;
    let mut fused_rates = Vec::new();
    for (name, experiment) in [("CSP", Experiment::Csp), ("CSP + FC-CSP (L1-RBP)", Experiment::Rbp)] {
        let mut row = format!("  {threads} thread(s)  {name:<22}");
        for fused in if plain { vec![true, false] } else { vec![true] } {
            let mut t = Trainer::new(TrainConfig { experiment, batch_size: batch, ..Default::default() })?;
            t.set_threads(threads)?;
            t.use_fused_recurrence(fused);
            t.step(&scenes, Phase::Nll)?; // warm-up
            let start = Instant::now();
            let mut n = 0;
            for _ in 0..steps {
                n += t.step(&scenes, Phase::Nll)?.1;
            }
            let sps = n as f64 / start.elapsed().as_secs_f64();
            if fused {
                fused_rates.push(sps);
            }
            row += &format!("  {}: {sps:>6.0}", if fused { "fused LSTM" } else { "plain candle LSTM" });
        }
        println!("{row}   ({} targets, {mean_nbrs:.1} neighbours each)", scenes[0].len());
    }
    println!("{TRAIN_FIGURES} {} {} {}", fused_rates[0], fused_rates[1], peak_rss_mib().unwrap_or(f64::NAN));
    Ok(())
}

/// Peak resident memory of this process (Linux), in MiB.
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Rows per simulated minute of `mfrbp simulate --site us101` (measured: 214 k rows in 3 min).
const SIM_ROWS_PER_MINUTE: f64 = 71_000.0;

fn prepare(rows: u64, n_files: usize, dir: &Path, source: Source) -> Result<()> {
    use mfrbp::synth::{write_csv, SynthConfig};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let per_file = rows.div_ceil(n_files.max(1) as u64);
    let mut files = Vec::new();
    let gen_bar = ProgressBar::new(n_files as u64).with_message(format!("writing {} input", source.name()));
    for i in 0..n_files {
        let path = match source {
            Source::Synth => dir.join(format!("synthetic-{i}-{per_file}.csv")),
            Source::Sumo => dir.join(format!("us101-simulated-{i}-{per_file}.csv")),
        };
        if !path.exists() {
            if source == Source::Sumo {
                // SUMO writes a .partial of its own and renames it at the end.
                let minutes = per_file as f64 / SIM_ROWS_PER_MINUTE;
                mfrbp::sim::simulate(&mfrbp::sim::SimOptions::new(mfrbp::sim::Site::Us101, minutes, i as u64 + 1, &path), &|_| {})?;
            } else {
                let tmp = path.with_extension("partial");
                let w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&tmp)?);
                let cfg = SynthConfig { rows: per_file, seed: i as u64 + 1, location: "us-101".into(), ..Default::default() };
                write_csv(w, &cfg)?;
                std::fs::rename(&tmp, &path)?;
            }
        }
        gen_bar.inc(1);
        files.push(path);
    }
    gen_bar.finish_and_clear();
    let args = crate::data::DataArgs { data: None, lenient: false, location: None };
    let start = Instant::now();
    let loaded = crate::data::load(&files, &args)?;
    let secs = start.elapsed().as_secs_f64();
    let mut total = Stats::default();
    let mut all_samples = 0usize;
    for f in &loaded {
        for p in &f.recordings {
            total.add(&Stats::of(p));
            all_samples += p.samples.len();
        }
    }
    let bytes: u64 = files.iter().map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0)).sum();
    println!(
        "prepare benchmark ({} input): {} files, {} rows, {:.0} MB of CSV, {} threads",
        source.name(),
        n_files,
        total.rows,
        bytes as f64 / 1e6,
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
    );
    println!("  wall time        {secs:.2} s (read, tracks, samples, grids, labels, split)");
    println!("  rows/s           {:.2} M", total.rows as f64 / secs / 1e6);
    println!(
        "  samples/s        {:.2} M ({} samples with a 3 s history, {} with a future)",
        all_samples as f64 / secs / 1e6,
        all_samples,
        total.total_samples()
    );
    if let Some(mib) = peak_rss_mib() {
        println!("  peak memory      {mib:.0} MiB");
    }
    Ok(())
}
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
            let history = (0..HIST_LEN).map(|t| {
                let back = (15 - t) as f32 * DT_S;
                [x0 - drift * back, y0 - v * back]
            });
            AgentInput { id: i as u32 + 1, history: history.collect(), lane: Some(lane as u8 + 1), length: Some(4.5), width: Some(1.8), future: None }
        })
        .collect();
    SceneInput { agents, frame: 0, lanes: None }
}

fn convention(agents: usize, runs: usize, weights: &Path) -> Result<()> {
    use mfrbp::policy::nn::batch::{Inputs, Part};
    use mfrbp::policy::nn::{Csp, NeighbourFrame, WeightSet};
    use mfrbp::policy::Policy;
    let set = WeightSet::load(weights).with_context(|| format!("reading the weights in {}", weights.display()))?;
    let (tensors, _) = set.tensors()?;
    let dev = candle_core::Device::Cpu;
    let scene = api::scene_of(&dense_scene(agents))?;
    let targets: Vec<usize> = (0..scene.len()).collect();
    let parts = [Part { scene: &scene, targets: &targets }];
    println!(
        "CSP on every agent of a dense scene ({agents} agents), {runs} runs, threads: RAYON_NUM_THREADS={}; weights {}",
        std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into()),
        weights.display()
    );
    println!("{:<44} {:>14} {:>10} {:>10}", "input convention", "encoded rows", "median ms", "p90 ms");
    let mut medians = Vec::new();
    for (name, frame) in [("ours (each agent once)", NeighbourFrame::Own), ("reference (each target-neighbour pair)", NeighbourFrame::Target)] {
        let cfg = mfrbp::policy::nn::CspConfig { neighbour_frame: frame, ..set.model.clone() };
        let csp = Csp::new(&cfg, candle_nn::VarBuilder::from_tensors(tensors.clone(), candle_core::DType::F32, &dev))?;
        let rows = Inputs::in_frame(&parts, frame, &dev)?.rows.len();
        let (median, p90) = timed(runs, || Ok(csp.predict(&scene, &targets, &[]).map(|_| ())?))?;
        println!("{name:<44} {rows:>14} {median:>10.2} {p90:>10.2}");
        medians.push(median);
    }
    println!("reference / ours (median): {:.2}x", medians[1] / medians[0]);
    Ok(())
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn predict(agents: usize, runs: usize, range_m: f32, scene_out: Option<&Path>) -> Result<()> {
    let scene = dense_scene(agents);
    let lib = api::scene_of(&scene)?;
    let nbrs = (0..lib.len()).map(|i| lib.grid(i).iter().filter(|&&c| c != EMPTY).count()).sum::<usize>() as f64 / lib.len() as f64;
    if let Some(p) = scene_out {
        std::fs::write(p, serde_json::to_vec(&scene)?)?;
    }
    let predictor = Predictor::embedded()?;
    let ego = agents as u32 / 2;
    println!(
        "native (threads: RAYON_NUM_THREADS={}), {agents} agents, {nbrs:.1} neighbours each on average, {runs} runs",
        std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into())
    );
    println!("{:<28} {:>10} {:>10} {:>8}", "configuration", "median ms", "p90 ms", "agents");
    for (name, options) in
        [("rbp", r#"{"configuration":"rbp"}"#.to_string()), ("mfrbp", format!(r#"{{"configuration":"mfrbp","ego":{ego},"rangeM":{range_m}}}"#))]
    {
        let options: Options = serde_json::from_str(&options)?;
        let mut out = predictor.predict(&scene, &options)?;
        let mut times: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                out = predictor.predict(&scene, &options).expect("the bench scene predicts");
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let label = if name == "rbp" { "L1-RBP".to_string() } else { format!("L1-MFRBP {range_m} m") };
        println!("{label:<28} {:>10.1} {:>10.1} {:>8}", percentile(&times, 0.5), percentile(&times, 0.9), out.len());
    }
    Ok(())
}

/// Median and p90 (ms) of `runs` calls of `f` after one warm-up call.
fn timed(runs: usize, mut f: impl FnMut() -> Result<()>) -> Result<(f64, f64)> {
    f()?;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t = Instant::now();
        f()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok((percentile(&times, 0.5), percentile(&times, 0.9)))
}

/// The plans a plan benchmark alternates between (the JS API's JSON): each update changes the
/// plan, and none repeats (k-th update: a lane change over 3 + k/100 s, or braking at
/// 2 + k/100 m/s^2), so that no cache of an earlier plan's predictions serves it.
pub const BENCH_PLANS: [&str; 2] = [r#"{"kind":"laneChange","direction":"left","durationS":3+k/100}"#, r#"{"kind":"brake","accelMps2":2+k/100}"#];

/// The k-th plan of a plan benchmark (see [`BENCH_PLANS`]).
fn bench_plan(k: usize) -> Result<api::PlanInput> {
    let step = (k % 400) as f32 / 100.0;
    let json = if k % 2 == 0 {
        format!(r#"{{"kind":"laneChange","direction":"left","durationS":{}}}"#, 3.0 + step)
    } else {
        format!(r#"{{"kind":"brake","accelMps2":{}}}"#, 2.0 + step)
    };
    Ok(api::PlanInput::from_json(serde_json::from_str(&json)?)?)
}

fn plan(agents: usize, runs: usize, max_level: usize, ranges: &[f32]) -> Result<()> {
    let scene = dense_scene(agents);
    let predictor = Predictor::embedded()?;
    let ego = agents as u32 / 2;
    println!(
        "native (threads: RAYON_NUM_THREADS={}), planning-aware L{max_level}-MFRBP, {agents} agents, ego {ego}, {runs} runs; updates alternate {}",
        std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into()),
        BENCH_PLANS.join(" / ")
    );
    println!(
        "{:<10} {:<9} {:>8} {:>14} {:>11} {:>16} {:>13} {:>22}",
        "range", "levels", "agents", "full median ms", "full p90 ms", "update median ms", "update p90 ms", "recomputed per level"
    );
    for &range_m in ranges {
        // The library's default (the reactive step) and FC-CSP as learned, side by side.
        for reactive in [true, false] {
            let options: Options = serde_json::from_str(&format!(
                r#"{{"configuration":"planning","ego":{ego},"rangeM":{range_m},"maxLevel":{max_level},"reactive":{reactive},"plan":{{"kind":"laneChange","direction":"left","durationS":4}}}}"#
            ))?;
            let mut n = 0;
            let (full, full_p90) = timed(runs, || {
                n = predictor.predict(&scene, &options)?.len();
                Ok(())
            })?;
            let mut session = predictor.prepare(&scene, &options)?;
            let mut recomputed = Vec::new();
            let mut k = 0;
            let (update, update_p90) = timed(runs, || {
                k += 1;
                recomputed = session.update_plan(&bench_plan(k)?)?.recomputed;
                Ok(())
            })?;
            let per_level: Vec<String> = recomputed.iter().map(|l| l.len().to_string()).collect();
            let kind = if reactive { "reactive" } else { "learned" };
            println!(
                "{:<10} {kind:<9} {n:>8} {full:>14.2} {full_p90:>11.2} {update:>16.2} {update_p90:>13.2} {:>22}",
                format!("{range_m} m"),
                per_level.join(" + ")
            );
        }
    }
    println!("(full: every agent in range at every level up to its own; recomputed per level: level 0 is the ego's plan; reactive: the library's default, learned: \"reactive\": false)");
    Ok(())
}
