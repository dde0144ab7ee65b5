//! Stored weights: safetensors in f32, f16 or 8-bit ("q8"), all loaded as f32.
//!
//! q8 keeps every matrix (2-D and above: linear, LSTM and convolution weights) as one byte
//! per value with an f32 scale per output row: `w = (q - 128) * scale`, `scale = max |w_row|
//! / 127`, stored as `NAME` (u8) and `NAME.q8_scale` (f32, one per row). Vectors (biases)
//! stay f32. It quarters the embedded weights of the wasm package; the model card says what
//! it costs in RMSE.

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;

use crate::error::{Error, Result};

const SCALE_SUFFIX: &str = ".q8_scale";

/// How weights are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// 32-bit floats.
    F32,
    /// 16-bit floats (half the size).
    F16,
    /// 8 bits per matrix value with an f32 scale per row, biases f32 (a quarter of the size).
    Q8,
}

impl std::str::FromStr for Storage {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "f32" => Ok(Storage::F32),
            "f16" => Ok(Storage::F16),
            "q8" => Ok(Storage::Q8),
            _ => Err(Error::invalid(format!("unknown weight storage {s:?}: expected f32, f16 or q8"))),
        }
    }
}

/// The tensors of one model stored as `storage`.
pub fn store(tensors: &HashMap<String, Tensor>, storage: Storage) -> Result<HashMap<String, Tensor>> {
    let mut out = HashMap::new();
    for (name, t) in tensors {
        let t = t.to_dtype(DType::F32)?;
        match storage {
            Storage::F32 => {
                out.insert(name.clone(), t);
            }
            Storage::F16 => {
                out.insert(name.clone(), t.to_dtype(DType::F16)?);
            }
            Storage::Q8 if t.rank() < 2 => {
                out.insert(name.clone(), t);
            }
            Storage::Q8 => {
                let rows = t.dim(0)?;
                let flat: Vec<Vec<f32>> = t.reshape((rows, ()))?.to_vec2()?;
                let mut scales = Vec::with_capacity(rows);
                let mut q = Vec::with_capacity(t.elem_count());
                for row in &flat {
                    let max = row.iter().fold(0f32, |m, v| m.max(v.abs()));
                    let scale = if max > 0.0 { max / 127.0 } else { 1.0 };
                    scales.push(scale);
                    q.extend(row.iter().map(|v| ((v / scale).round().clamp(-127.0, 127.0) + 128.0) as u8));
                }
                out.insert(name.clone(), Tensor::from_vec(q, t.shape(), t.device())?);
                out.insert(format!("{name}{SCALE_SUFFIX}"), Tensor::from_vec(scales, rows, t.device())?);
            }
        }
    }
    Ok(out)
}

/// f32 tensors of stored ones (any of the three storages).
pub fn load(tensors: HashMap<String, Tensor>) -> Result<HashMap<String, Tensor>> {
    let mut out = HashMap::new();
    for (name, t) in &tensors {
        if name.ends_with(SCALE_SUFFIX) {
            continue;
        }
        let t = if t.dtype() == DType::U8 {
            let scale = tensors
                .get(&format!("{name}{SCALE_SUFFIX}"))
                .ok_or_else(|| Error::invalid(format!("weights: 8-bit tensor {name} has no {name}{SCALE_SUFFIX}")))?;
            let rows = t.dim(0)?;
            if scale.dims() != [rows] {
                return Err(Error::invalid(format!("weights: {name}{SCALE_SUFFIX} has shape {:?}; expected [{rows}]", scale.dims())));
            }
            let q = (t.to_dtype(DType::F32)? - 128.0)?.reshape((rows, ()))?;
            q.broadcast_mul(&scale.to_dtype(DType::F32)?.unsqueeze(1)?)?.reshape(t.shape())?
        } else {
            t.to_dtype(DType::F32)?
        };
        out.insert(name.clone(), t);
    }
    Ok(out)
}

/// f32 tensors of safetensors bytes stored in any of the three storages.
pub fn load_bytes(bytes: &[u8], device: &Device) -> Result<HashMap<String, Tensor>> {
    load(candle_core::safetensors::load_buffer(bytes, device)?)
}

/// A VarBuilder over safetensors bytes stored in any of the three storages.
pub fn var_builder(bytes: &[u8], device: &Device) -> Result<VarBuilder<'static>> {
    Ok(VarBuilder::from_tensors(load_bytes(bytes, device)?, DType::F32, device))
}
