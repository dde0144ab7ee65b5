//! `mfrbp eval-reactions`: the reaction benchmark (`mfrbp::eval::reactions`) on a split: the
//! others' predicted answers to scripted plans of the ego, per column and gap bin.

use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::data::{count_bar, DataArgs};
use crate::eval::SplitArg;
use mfrbp::eval::reactions::{evaluate, ReactionOptions};
use mfrbp::policy::nn::WeightSet;
use mfrbp::policy::{Cv, ReactionConfig};
use mfrbp::scheduler::Policies;
use mfrbp::units::M_PER_FT;

#[derive(clap::Args)]
pub struct ReactionArgs {
    #[command(flatten)]
    data: DataArgs,
    /// The split whose vehicles are the egos
    #[arg(long, value_enum, default_value_t = SplitArg::Test)]
    split: SplitArg,
    /// Weights of planning-aware MFRBP (csp.safetensors, fccsp.safetensors, config.json)
    #[arg(long, default_value = "weights/planning")]
    weights: PathBuf,
    /// Only use files whose name contains this (repeatable) [the dense file: commonroad]
    #[arg(long, default_values_t = vec!["commonroad".to_string()])]
    only: Vec<String>,
    /// Sensor range of planning-aware MFRBP, metres
    #[arg(long, default_value_t = 100.0)]
    range_m: f32,
    /// Levels 1..=K are measured
    #[arg(long, default_value_t = 3)]
    max_level: usize,
    /// Every N-th scene (10 Hz frames) is used
    #[arg(long, default_value_t = 2)]
    stride: usize,
    /// The reactive step's parameters as JSON, over the defaults, e.g. '{"timeGapS": 1.5, "reactionS": 0.5}'
    /// (keys: timeGapS, minGapM, accelMps2, comfortDecelMps2, maxDecelMps2, maxJerkMps3, reactionS, anticipationS, unsafeGapS, unsafeGapM, cutInGapS, answerGapS, answerLeadS, brakeCueMps2, answerCueMps2, ownTimeGap, multiAnticipation (off, braking, always), leadersAnswer (off, given, all), leadersDepth (1-4), leadersLevel (below, same, fresh), periphery (path, lane, entered, off), sideTouchM, answerAgainst (ahead, askers), ownGapTo (entering, lane), triggerTimeGapS, triggerFrom (planOrAnswer, answer), planCutIn (whenUnsafe, easeOff), reachAheadM, reachBehindM)
    #[arg(long, value_name = "JSON")]
    reaction: Option<String>,
    /// Resamples of the bootstrap over egos for the collision rates' intervals
    #[arg(long, default_value_t = 1000)]
    bootstrap: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write every figure to this JSON file
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// `defaults` with the fields of `json` (camelCase) replaced.
pub fn reaction_config(json: Option<&str>) -> Result<ReactionConfig> {
    let mut value = serde_json::to_value(ReactionConfig::default())?;
    if let Some(text) = json {
        let over: serde_json::Map<String, serde_json::Value> = serde_json::from_str(text).context("--reaction must be a JSON object")?;
        let fields = value.as_object_mut().expect("a struct serialises to an object");
        for (k, v) in over {
            anyhow::ensure!(
                fields.contains_key(&k),
                "--reaction: unknown key {k:?}; expected one of {}",
                fields.keys().cloned().collect::<Vec<_>>().join(", ")
            );
            fields.insert(k, v);
        }
    }
    let config: ReactionConfig = serde_json::from_value(value).context("--reaction")?;
    config.check()?;
    Ok(config)
}

pub fn eval_reactions(args: &ReactionArgs) -> Result<()> {
    let split = args.split.split();
    anyhow::ensure!((1..=mfrbp::scheduler::MAX_LEVEL).contains(&args.max_level), "--max-level {} must be 1 to {}", args.max_level, mfrbp::scheduler::MAX_LEVEL);
    let (files, scenes) = crate::eval::split_scenes(&args.data, &args.only, split)?;
    let set = WeightSet::load(&args.weights)?;
    let dev = candle_core::Device::Cpu;
    let (cv, csp) = (Cv::default(), set.csp(&dev)?);
    let fccsp = set.fccsp(&dev)?.with_context(|| format!("{} has no FC-CSP: give the weights of planning-aware MFRBP", args.weights.display()))?;
    let opts = ReactionOptions {
        range_ft: args.range_m / M_PER_FT,
        max_level: args.max_level,
        stride: args.stride,
        reaction: reaction_config(args.reaction.as_deref())?,
        bootstrap: args.bootstrap,
        seed: args.seed,
        ..ReactionOptions::default()
    };
    let bar = count_bar(scenes.len().div_ceil(args.stride.max(1)) as u64, "reactions [{bar:30}] {pos}/{len} scenes eta {eta}");
    let held = cv.clone().holding_lane();
    let report = evaluate(&scenes, split, Policies { cv: &cv, csp: &csp, fccsp: &fccsp, periphery: None }, &held, &opts, &|| bar.inc(1))?;
    bar.finish_and_clear();
    println!(
        "Reactions to the ego's plan on the {} split ({} scenes, {}; {} egos), planning-aware MFRBP at {} m, weights {}",
        args.split.name(),
        scenes.len(),
        match args.stride {
            0 | 1 => "every one".to_string(),
            2 => "every 2nd".to_string(),
            3 => "every 3rd".to_string(),
            n => format!("every {n}th"),
        },
        report.egos,
        args.range_m,
        args.weights.display()
    );
    println!("reactive step: {}", serde_json::to_string(&opts.reaction)?);
    println!("collision: the answering vehicle's predicted mean footprint meets the plan's at any of the 25 steps; rec: the same column under the recorded plan; scene: any two predicted agents meet; response: its 5 s point's displacement back from the recorded plan's; decel: its strongest (m/s^2, median); 2nd, 3rd: the median response of the vehicles behind it where the IDM reference must brake");
    print!("{}", report.text());
    if let Some(path) = &args.json {
        let doc = serde_json::json!({"split": args.split.name(), "files": files, "weights": args.weights, "weights_sha256": set.hash(), "range_m": args.range_m, "stride": args.stride, "reaction": opts.reaction, "reference": opts.reference, "reference_desired_mps": opts.desired_mps, "report": report});
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)?;
    }
    Ok(())
}
