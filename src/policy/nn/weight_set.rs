//! A weight set: the trained models of one experiment, as `mfrbp train` writes them into a
//! directory: `config.json` (the experiment, the model sizes and whatever trained them),
//! `csp.safetensors` and, except for the CSP baseline, `fccsp.safetensors`. The one type
//! that knows this layout: the CLI, training, evaluation, the API and wasm all go through it.

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};

use super::weights::{self, Storage};
use super::{Csp, CspConfig, FcCsp, SetCalibration};

use crate::error::{Error, Result};

/// Named tensors of one network.
pub type Tensors = HashMap<String, Tensor>;

/// A weight set's configuration file.
pub const CONFIG_FILE: &str = "config.json";
/// CSP's weights in a weight set.
pub const CSP_FILE: &str = "csp.safetensors";
/// FC-CSP's weights in a weight set (experiments other than csp).
pub const FCCSP_FILE: &str = "fccsp.safetensors";

/// What a weight set was trained for: one column of the paper's Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Experiment {
    /// CSP alone, the reference CS-LSTM (the baseline column of Table 1).
    Csp,
    /// L1-RBP: every agent level 1, CSP then FC-CSP.
    Rbp,
    /// L1-MFRBP: ego-centric, CV at the periphery of the sensor range.
    Mfrbp,
    /// Planning-aware L1-MFRBP: the ego's plan replaces its level-0 prediction.
    Planning,
}

impl Experiment {
    /// The name in files and on the command line: csp, rbp, mfrbp, planning.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Csp => "csp",
            Experiment::Rbp => "rbp",
            Experiment::Mfrbp => "mfrbp",
            Experiment::Planning => "planning",
        }
    }

    /// Whether its set holds an FC-CSP (all but the CSP baseline).
    pub fn has_fccsp(self) -> bool {
        self != Experiment::Csp
    }
}

/// The part of `config.json` every weight set has.
#[derive(Deserialize)]
struct Header {
    experiment: Experiment,
    model: CspConfig,
    #[serde(default)]
    calibration: Option<SetCalibration>,
}

/// One experiment's weights, kept as the stored bytes (so that hashes name the files).
#[derive(Debug, Clone)]
pub struct WeightSet {
    /// What it was trained for.
    pub experiment: Experiment,
    /// The networks' sizes.
    pub model: CspConfig,
    /// The σ calibration the networks apply (`mfrbp calibrate`); None: raw output.
    pub calibration: Option<SetCalibration>,
    /// `config.json` as stored (for a trained set, the training configuration).
    config_json: String,
    csp: Vec<u8>,
    fccsp: Option<Vec<u8>>,
}

impl WeightSet {
    /// From `config.json` text and the safetensors bytes (FC-CSP's: None for the csp
    /// experiment), checking that they belong together.
    pub fn from_bytes(config_json: &str, csp: Vec<u8>, fccsp: Option<Vec<u8>>) -> Result<Self> {
        let header: Header = serde_json::from_str(config_json).map_err(|e| Error::invalid(format!("weights {CONFIG_FILE}: {e}")))?;
        match (header.experiment.has_fccsp(), fccsp.is_some()) {
            (true, false) => return Err(Error::invalid(format!("weights of experiment {} need {FCCSP_FILE}", header.experiment.name()))),
            (false, true) => return Err(Error::invalid(format!("weights of experiment csp have no {FCCSP_FILE}"))),
            _ => {}
        }
        let calibration = header.calibration.map(SetCalibration::checked).transpose()?;
        if let Some(c) = &calibration {
            if c.fccsp.is_some() != header.experiment.has_fccsp() {
                return Err(Error::invalid(format!("weights {CONFIG_FILE}: the calibration's networks are not experiment {}'s", header.experiment.name())));
            }
        }
        Ok(WeightSet { experiment: header.experiment, model: header.model, calibration, config_json: config_json.to_string(), csp, fccsp })
    }

    /// `config.json` read as `T` (e.g. the training configuration).
    pub fn config<T: serde::de::DeserializeOwned>(&self) -> Result<T> {
        serde_json::from_str(&self.config_json).map_err(|e| Error::invalid(format!("weights {CONFIG_FILE}: {e}")))
    }

    /// From f32 tensors (a training run's variables) and the configuration to record.
    pub fn from_tensors(config: &impl Serialize, csp: &Tensors, fccsp: Option<&Tensors>) -> Result<Self> {
        let json = serde_json::to_string_pretty(config).map_err(|e| Error::invalid(format!("weights config: {e}")))? + "\n";
        Self::from_bytes(&json, safetensors_bytes(csp)?, fccsp.map(safetensors_bytes).transpose()?)
    }

    /// The shipped 8-bit copies embedded in the library (`weights/embedded/`; the csp
    /// baseline is not shipped).
    pub fn embedded(experiment: Experiment) -> Result<Self> {
        macro_rules! embedded {
            ($exp:literal) => {
                Self::from_bytes(
                    include_str!(concat!("../../../weights/embedded/", $exp, "/config.json")),
                    include_bytes!(concat!("../../../weights/embedded/", $exp, "/csp.safetensors")).to_vec(),
                    Some(include_bytes!(concat!("../../../weights/embedded/", $exp, "/fccsp.safetensors")).to_vec()),
                )
            };
        }
        match experiment {
            Experiment::Rbp => embedded!("rbp"),
            Experiment::Mfrbp => embedded!("mfrbp"),
            Experiment::Planning => embedded!("planning"),
            Experiment::Csp => Err(Error::invalid("the csp baseline's weights are not embedded")),
        }
    }

    /// The CSP network, calibrated where the set has a calibration.
    pub fn csp(&self, device: &Device) -> Result<Csp> {
        Ok(Csp::from_safetensors(&self.model, &self.csp, device)?.with_calibration(self.calibration.as_ref().map(|c| c.csp.clone())))
    }

    /// The FC-CSP network (None for the csp experiment), calibrated as [`WeightSet::csp`].
    pub fn fccsp(&self, device: &Device) -> Result<Option<FcCsp>> {
        let calibration = self.calibration.as_ref().and_then(|c| c.fccsp.clone());
        self.fccsp.as_ref().map(|b| Ok(FcCsp::from_safetensors(&self.model, b, device)?.with_calibration(calibration.clone()))).transpose()
    }

    /// The same set with `calibration` (None: none) recorded in its `config.json`.
    pub fn with_calibration(&self, calibration: Option<SetCalibration>) -> Result<Self> {
        let invalid = |e: serde_json::Error| Error::invalid(format!("weights {CONFIG_FILE}: {e}"));
        let mut config: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&self.config_json).map_err(invalid)?;
        match &calibration {
            Some(c) => config.insert("calibration".into(), serde_json::to_value(c).map_err(invalid)?),
            None => config.remove("calibration"),
        };
        let json = serde_json::to_string_pretty(&config).map_err(invalid)? + "\n";
        Self::from_bytes(&json, self.csp.clone(), self.fccsp.clone())
    }

    /// CSP's and FC-CSP's tensors as f32, whatever their storage.
    pub fn tensors(&self) -> Result<(Tensors, Option<Tensors>)> {
        let load = |b: &[u8]| weights::load_bytes(b, &Device::Cpu);
        Ok((load(&self.csp)?, self.fccsp.as_deref().map(load).transpose()?))
    }

    /// The same weights stored as `storage` (f32, f16 or 8-bit).
    pub fn stored_as(&self, storage: Storage) -> Result<Self> {
        let (csp, fccsp) = self.tensors()?;
        let (csp, fccsp) = (weights::store(&csp, storage)?, fccsp.map(|t| weights::store(&t, storage)).transpose()?);
        Ok(WeightSet { csp: safetensors_bytes(&csp)?, fccsp: fccsp.as_ref().map(safetensors_bytes).transpose()?, ..self.clone() })
    }

    /// How the matrices are stored (by CSP's; FC-CSP's are stored alike).
    pub fn storage(&self) -> Result<Storage> {
        let tensors = candle_core::safetensors::load_buffer(&self.csp, &Device::Cpu)?;
        Ok(match tensors.values().find(|t| t.rank() >= 2).map(Tensor::dtype) {
            Some(DType::U8) => Storage::Q8,
            Some(DType::F16) => Storage::F16,
            _ => Storage::F32,
        })
    }

    /// FNV-1a 64 of each file's bytes: enough to trace which weights gave a figure.
    pub fn hash(&self) -> String {
        let mut h = format!("csp {:016x}", fnv1a(&self.csp));
        if let Some(fc) = &self.fccsp {
            h += &format!(", fccsp {:016x}", fnv1a(fc));
        }
        h
    }

    /// The stored size in bytes of each file: (csp, fccsp).
    pub fn sizes(&self) -> (usize, Option<usize>) {
        (self.csp.len(), self.fccsp.as_ref().map(Vec::len))
    }
}

fn safetensors_bytes(tensors: &Tensors) -> Result<Vec<u8>> {
    safetensors::tensor::serialize(tensors.iter(), None).map_err(|e| Error::invalid(format!("serialising weights: {e}")))
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

#[cfg(not(target_arch = "wasm32"))]
mod dir {
    use std::path::Path;

    use super::*;

    impl WeightSet {
        /// Whether `dir` holds a weight set (its `config.json`).
        pub fn exists(dir: &Path) -> bool {
            dir.join(CONFIG_FILE).is_file()
        }

        /// The weight set in `dir`, stored in any of f32, f16 or q8.
        pub fn load(dir: &Path) -> Result<Self> {
            let read = |name: &str| std::fs::read(dir.join(name)).map_err(|e| Error::io(&dir.join(name), e));
            let config = String::from_utf8(read(CONFIG_FILE)?).map_err(|_| Error::invalid(format!("{}: not UTF-8 text", dir.join(CONFIG_FILE).display())))?;
            let fccsp_path = dir.join(FCCSP_FILE);
            let fccsp = if fccsp_path.exists() { Some(read(FCCSP_FILE)?) } else { None };
            Self::from_bytes(&config, read(CSP_FILE)?, fccsp).map_err(|e| Error::invalid(format!("{}: {e}", dir.display())))
        }

        /// Writes `config.json` and the safetensors files into `dir` (created if needed).
        pub fn save(&self, dir: &Path) -> Result<()> {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).map_err(|e| Error::io(&dir.join(name), e));
            write(CONFIG_FILE, self.config_json.as_bytes())?;
            write(CSP_FILE, &self.csp)?;
            match &self.fccsp {
                Some(fc) => write(FCCSP_FILE, fc),
                None => Ok(()),
            }
        }
    }
}
