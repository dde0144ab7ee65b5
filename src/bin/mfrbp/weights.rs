//! `mfrbp store`: a weight set in another storage (f32, f16, q8).

use std::path::Path;

use anyhow::{Context, Result};

use mfrbp::policy::nn::weights::Storage;
use mfrbp::policy::nn::WeightSet;

/// Copies the weight set in `input` to `out` stored as `storage`.
pub fn store(input: &Path, out: &Path, storage: Storage) -> Result<()> {
    let set = WeightSet::load(input).with_context(|| format!("reading the weights in {}", input.display()))?;
    set.stored_as(storage)?.save(out)?;
    let set = WeightSet::load(out)?;
    let (csp, fccsp) = set.sizes();
    println!("{}: {csp} bytes", out.join(mfrbp::policy::nn::weight_set::CSP_FILE).display());
    if let Some(n) = fccsp {
        println!("{}: {n} bytes", out.join(mfrbp::policy::nn::weight_set::FCCSP_FILE).display());
    }
    Ok(())
}
