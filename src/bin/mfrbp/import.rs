//! `mfrbp import-torch`: a PyTorch checkpoint of the reference CS-LSTM (`highwayNet`) as a
//! weight directory whose `csp/` the evaluation, the CLI and the library load like ours.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use mfrbp::policy::nn::torch_import;
use mfrbp::policy::nn::weight_set::CSP_FILE;
use mfrbp::policy::nn::WeightSet;

#[derive(clap::Args)]
pub struct ImportArgs {
    /// The checkpoint: torch.save of a highwayNet state dict (bare or under state_dict), torch >= 1.6 zip or legacy format
    file: PathBuf,
    /// Weights directory to write; the set goes into its csp/ (so `mfrbp eval --weights DIR` shows it as the CSP column)
    #[arg(long)]
    out: PathBuf,
    /// Licence file(s) of the checkpoint's source, copied into csp/LICENSE (keep them with derived weights)
    #[arg(long, value_name = "FILE")]
    license: Vec<PathBuf>,
    /// A caveat recorded in config.json and printed with every evaluation of these weights
    #[arg(long)]
    note: Option<String>,
    /// Also write DIR/rbp/: the CSP with an FC-CSP over it whose future branch contributes
    /// nothing until trained (level 1 = level 0), for the configurations that need an FC-CSP
    #[arg(long)]
    with_fccsp: bool,
}

pub fn import_torch(args: &ImportArgs) -> Result<()> {
    let bytes = std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let name = args.file.file_name().unwrap_or_default().to_string_lossy().into_owned();
    let license = (!args.license.is_empty()).then(|| "LICENSE".to_string());
    let (set, config) =
        torch_import::import_highway_net(&bytes, &name, args.note.clone(), license).with_context(|| format!("importing {}", args.file.display()))?;
    let dir = args.out.join("csp");
    save(&set, &dir, &args.license)?;
    if args.with_fccsp {
        let (rbp, _) = torch_import::import_highway_net_rbp(&bytes, &name, args.note.clone(), Some("LICENSE".into()).filter(|_| !args.license.is_empty()))?;
        save(&rbp, &args.out.join("rbp"), &args.license)?;
        println!("  wrote {} (CSP + an FC-CSP equal to it until trained)", args.out.join("rbp").display());
    }
    let src = &config.imported_from;
    let m = &config.model;
    println!(
        "{}: {}, {}",
        args.file.display(),
        src.format,
        src.state_dict_key.as_ref().map_or("a bare state dict".into(), |k| format!("state dict under {k:?}"))
    );
    println!("  sha256 {}", src.sha256);
    println!(
        "  highwayNet {} maneuvers: {} parameters; embedding {}, encoder {}, dyn {}, soc_conv {}, conv_3x1 {}, decoder {}",
        if m.maneuvers { "with" } else { "without" },
        src.parameters,
        m.input_embedding,
        m.encoder,
        m.dyn_embedding,
        m.soc_conv,
        m.conv_3x1,
        m.decoder
    );
    for (from, to) in &src.aliases {
        println!("  alias: {from} -> {to}");
    }
    for d in &src.dropped {
        println!("  dropped: {d}");
    }
    println!("  wrote {} ({} bytes) and config.json", dir.join(CSP_FILE).display(), set.sizes().0);
    if args.license.is_empty() {
        println!("  no --license given: keep the licence of the checkpoint's source with these weights");
    }
    Ok(())
}

/// Writes a weight set with its licence and checks that it loads back.
fn save(set: &WeightSet, dir: &Path, license: &[PathBuf]) -> Result<()> {
    set.save(dir)?;
    if !license.is_empty() {
        write_license(license, &dir.join("LICENSE"))?;
    }
    let back = WeightSet::load(dir)?;
    back.csp(&candle_core::Device::Cpu).context("loading the imported weights back")?;
    back.fccsp(&candle_core::Device::Cpu)?;
    Ok(())
}

/// The licence files, concatenated with a header naming each.
fn write_license(files: &[PathBuf], out: &Path) -> Result<()> {
    let mut text = String::new();
    for f in files {
        let body = std::fs::read_to_string(f).with_context(|| format!("reading the licence {}", f.display()))?;
        if files.len() > 1 {
            text += &format!("==> {} <==\n", f.file_name().unwrap_or_default().to_string_lossy());
        }
        text += &body;
        if !text.ends_with('\n') {
            text.push('\n');
        }
    }
    std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))
}
