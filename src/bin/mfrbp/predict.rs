//! `mfrbp predict`: the JS API's predict, natively, as JSON on stdout.

use std::path::Path;

use anyhow::{Context, Result};

use mfrbp::api::{Options, Predictor, SceneInput};

/// Predicts the scene in `scene` (the JS API's JSON) under `options` with the embedded weights.
pub fn predict(scene: &Path, options: &str) -> Result<()> {
    let text = std::fs::read_to_string(scene).with_context(|| format!("reading {}", scene.display()))?;
    let scene: SceneInput = serde_json::from_str(&text).with_context(|| format!("{}: not a scene", scene.display()))?;
    let options: Options = serde_json::from_str(options).context("--options: not valid options")?;
    println!("{}", serde_json::to_string(&Predictor::embedded()?.predict(&scene, &options)?)?);
    Ok(())
}
