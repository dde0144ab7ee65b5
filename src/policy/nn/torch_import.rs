//! PyTorch checkpoints of the reference CS-LSTM (`highwayNet` of nachiket92/conv-social-pooling,
//! MIT) as CSP weights: both formats of `torch.save`, read from bytes, checked tensor by tensor
//! against the reference architecture, renamed to our prefixes.
//!
//! - torch >= 1.6 writes a zip archive: `NAME/data.pkl` (the pickled object, tensors as
//!   persistent ids) and one entry `NAME/data/KEY` per storage.
//! - Before 1.6 (and with `_use_new_zipfile_serialization=False`) one stream: pickles of the
//!   magic number, the protocol version and the system info, the object, the sorted storage
//!   keys; then per key the storage's element count (i64, little-endian) and its raw bytes.
//!
//! Pickles are parsed by `candle_core::pickle` (no code runs); only tensors rebuilt by
//! `torch._utils._rebuild_tensor_v2` (or `_rebuild_parameter`) are read.

use std::collections::HashMap;
use std::io::{Cursor, Read};

use candle_core::pickle::{Object, Stack};
use candle_core::{DType, Device, Tensor};
use sha2::{Digest, Sha256};

use super::csp::CspConfig;
use super::social::POOLED_ROWS;
use super::weight_set::Tensors;
use super::NeighbourFrame;
use crate::error::{Error, Result};
use crate::units::MANEUVER_WIDTH;

/// The legacy format's magic number (torch/serialization.py `MAGIC_NUMBER`, 0x1950a86a20f9469cfc6c), little-endian.
const LEGACY_MAGIC: [u8; 10] = [0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19];
/// The legacy format's protocol version (`PROTOCOL_VERSION`).
const LEGACY_PROTOCOL: i64 = 1001;

/// How to turn a file torch cannot be read from here into one that can (run with torch).
pub const RESAVE_HINT: &str = "re-save it with torch >= 1.6: python -c \"import torch; torch.save(torch.load('IN', map_location='cpu', weights_only=False), 'OUT', _use_new_zipfile_serialization=True)\"";

/// Which of torch.save's formats a file is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// torch >= 1.6: a zip archive.
    Zip,
    /// The legacy pickle stream (torch < 1.6).
    Legacy,
}

impl Format {
    /// What the format is, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Format::Zip => "torch >= 1.6 zip archive",
            Format::Legacy => "legacy torch pickle (before 1.6)",
        }
    }
}

/// The tensors of a checkpoint's state dict, as f32 on the CPU, in the file's order.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// The file's format.
    pub format: Format,
    /// The key of the state dict in the saved dict (`state_dict`), None for a bare one.
    pub state_dict_key: Option<String>,
    /// The tensors, by their state-dict names.
    pub tensors: Vec<(String, Tensor)>,
    /// Entries of the state dict that are not tensors (e.g. `_metadata`), by name.
    pub skipped: Vec<String>,
}

/// Hex SHA-256 of bytes (the source of an imported weight set).
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Reads a `torch.save` file of either format holding a state dict, bare or under
/// `state_dict` / `model_state_dict`.
pub fn read_checkpoint(bytes: &[u8]) -> Result<Checkpoint> {
    if bytes.starts_with(b"PK\x03\x04") {
        read_zip(bytes)
    } else if legacy_magic_len(bytes).is_some() {
        read_legacy(bytes)
    } else if bytes.len() > 262 && &bytes[257..262] == b"ustar" {
        Err(Error::invalid(format!("a tar archive (torch <= 0.3's format) is not read here; {RESAVE_HINT}")))
    } else {
        Err(Error::invalid("not a PyTorch checkpoint: neither a torch >= 1.6 zip archive nor a legacy torch pickle (no magic number)"))
    }
}

/// Length of the magic-number pickle the legacy format starts with, if it does.
fn legacy_magic_len(bytes: &[u8]) -> Option<usize> {
    // [PROTO n] LONG1 10 <10 bytes> STOP
    let start = if bytes.first() == Some(&0x80) { 2 } else { 0 };
    let b = bytes.get(start..start + 13)?;
    (b[0] == 0x8a && b[1] == 10 && b[2..12] == LEGACY_MAGIC && b[12] == b'.').then_some(start + 13)
}

fn pickle_error(what: &str, e: candle_core::Error) -> Error {
    Error::invalid(format!("{what}: unreadable pickle ({e}); {RESAVE_HINT}"))
}

/// One pickle from `r`.
fn unpickle<R: std::io::BufRead>(r: &mut R, what: &str) -> Result<Object> {
    let mut stack = Stack::empty();
    stack.read_loop(r).map_err(|e| pickle_error(what, e))?;
    stack.finalize().map_err(|e| pickle_error(what, e))
}

fn read_zip(bytes: &[u8]) -> Result<Checkpoint> {
    let bad = |e: zip::result::ZipError| Error::invalid(format!("torch zip archive: {e}"));
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(bad)?;
    let names: Vec<String> = zip.file_names().map(|n| n.map(|n| n.into_owned())).collect::<std::result::Result<_, _>>().map_err(bad)?;
    let pkls: Vec<String> = names.into_iter().filter(|n| n.ends_with("data.pkl")).collect();
    let pkl = match pkls.as_slice() {
        [one] => one.clone(),
        [] => return Err(Error::invalid("torch zip archive without data.pkl: not a torch.save file")),
        _ => return Err(Error::invalid(format!("torch zip archive with {} data.pkl entries ({}): expected one", pkls.len(), pkls.join(", ")))),
    };
    let dir = pkl.strip_suffix("data.pkl").unwrap_or_default().to_string();
    if let Ok(mut f) = zip.by_name(&format!("{dir}byteorder")) {
        let mut order = String::new();
        f.read_to_string(&mut order).map_err(|e| Error::invalid(format!("{dir}byteorder: {e}")))?;
        if order.trim() != "little" {
            return Err(Error::invalid(format!("{dir}byteorder says {:?}: only little-endian checkpoints are read", order.trim())));
        }
    }
    let mut raw = Vec::new();
    zip.by_name(&pkl).map_err(bad)?.read_to_end(&mut raw).map_err(|e| Error::invalid(format!("{pkl}: {e}")))?;
    let obj = unpickle(&mut Cursor::new(raw), &pkl)?;
    let (key, entries) = state_dict(obj)?;
    let mut storages = HashMap::new();
    for (_, t) in entries.iter().filter_map(|(n, e)| e.as_ref().map(|t| (n, t))) {
        if storages.contains_key(&t.storage.key) {
            continue;
        }
        let name = format!("{dir}data/{}", t.storage.key);
        let mut data = Vec::new();
        zip.by_name(&name)
            .map_err(|e| Error::invalid(format!("storage {name}: {e}")))?
            .read_to_end(&mut data)
            .map_err(|e| Error::invalid(format!("{name}: {e}")))?;
        storages.insert(t.storage.key.clone(), data);
    }
    build(Format::Zip, key, entries, &storages)
}

fn read_legacy(bytes: &[u8]) -> Result<Checkpoint> {
    let mut r = Cursor::new(bytes);
    r.set_position(legacy_magic_len(bytes).unwrap_or_default() as u64);
    match unpickle(&mut r, "legacy header")?.int_or_long() {
        Ok(LEGACY_PROTOCOL) => {}
        other => return Err(Error::invalid(format!("legacy torch file with protocol version {other:?}; expected {LEGACY_PROTOCOL}; {RESAVE_HINT}"))),
    }
    let info = unpickle(&mut r, "legacy system info")?;
    if let Ok(d) = info.dict() {
        if d.iter().any(|(k, v)| *k == Object::Unicode("little_endian".into()) && *v == Object::Bool(false)) {
            return Err(Error::invalid("legacy torch file saved on a big-endian machine: not read here"));
        }
    }
    let obj = unpickle(&mut r, "legacy object")?;
    // Element sizes of every storage the object refers to (the optimiser's too: their bytes
    // sit between the model's and must be stepped over).
    let mut elem = HashMap::new();
    collect_storages(&obj, &mut elem)?;
    let keys = unpickle(&mut r, "legacy storage keys")?;
    let keys: Vec<String> = match keys {
        Object::List(k) => {
            k.into_iter().map(|k| k.unicode().map_err(|o| Error::invalid(format!("legacy storage key {o:?} is not a string")))).collect::<Result<_>>()?
        }
        other => return Err(Error::invalid(format!("legacy storage keys: expected a list, found {other:?}"))),
    };
    let (key, entries) = state_dict(obj)?;
    let mut storages = HashMap::new();
    let mut pos = r.position() as usize;
    for k in &keys {
        let size = *elem.get(k).ok_or_else(|| Error::invalid(format!("legacy storage {k} is listed but no object refers to it")))?;
        let n = bytes.get(pos..pos + 8).ok_or_else(|| Error::invalid(format!("legacy storage {k}: the file ends before its size")))?;
        let n = i64::from_le_bytes(n.try_into().unwrap_or_default());
        let len = usize::try_from(n).ok().and_then(|n| n.checked_mul(size)).ok_or_else(|| Error::invalid(format!("legacy storage {k}: bad size {n}")))?;
        let data = bytes
            .get(pos + 8..pos + 8 + len)
            .ok_or_else(|| Error::invalid(format!("legacy storage {k}: {n} elements of {size} bytes; the file ends first")))?;
        storages.insert(k.clone(), data.to_vec());
        pos += 8 + len;
    }
    if pos != bytes.len() {
        return Err(Error::invalid(format!("legacy torch file: {} bytes after the last storage; {RESAVE_HINT}", bytes.len() - pos)));
    }
    build(Format::Legacy, key, entries, &storages)
}

/// A storage a tensor views: its key, element type and element count.
#[derive(Debug, Clone)]
struct StorageRef {
    key: String,
    dtype: DType,
}

/// A tensor of the state dict before its data is read.
#[derive(Debug, Clone)]
struct TensorRef {
    storage: StorageRef,
    offset: usize,
    shape: Vec<usize>,
    stride: Vec<usize>,
}

fn storage_dtype(class: &str) -> Option<DType> {
    Some(match class {
        "FloatStorage" => DType::F32,
        "DoubleStorage" => DType::F64,
        "HalfStorage" => DType::F16,
        "BFloat16Storage" => DType::BF16,
        "LongStorage" => DType::I64,
        "ByteStorage" | "BoolStorage" => DType::U8,
        _ => return None,
    })
}

/// ('storage', torch.XStorage, key, location, size[, view_metadata]) -> the storage.
fn storage_ref(pid: &Object) -> Result<StorageRef> {
    let bad = || Error::invalid(format!("unexpected storage reference {pid:?}"));
    let Object::Tuple(t) = pid else { return Err(bad()) };
    match t.as_slice() {
        [Object::Unicode(kind), Object::Class { class_name, .. }, Object::Unicode(key), _, _, rest @ ..] if kind == "storage" => {
            if rest.first().is_some_and(|v| *v != Object::None) {
                return Err(Error::invalid(format!("storage {key} is a view of another storage (torch < 0.4); {RESAVE_HINT}")));
            }
            let dtype = storage_dtype(class_name).ok_or_else(|| Error::invalid(format!("storage {key}: unsupported type torch.{class_name}")))?;
            Ok(StorageRef { key: key.clone(), dtype })
        }
        _ => Err(bad()),
    }
}

fn collect_storages(obj: &Object, out: &mut HashMap<String, usize>) -> Result<()> {
    match obj {
        Object::PersistentLoad(pid) => {
            let s = storage_ref(pid)?;
            out.insert(s.key, s.dtype.size_in_bytes());
        }
        Object::Tuple(v) | Object::List(v) => v.iter().try_for_each(|o| collect_storages(o, out))?,
        Object::Dict(kv) => kv.iter().try_for_each(|(k, v)| collect_storages(k, out).and(collect_storages(v, out)))?,
        Object::Reduce { callable, args } | Object::Build { callable, args } => {
            collect_storages(callable, out)?;
            collect_storages(args, out)?;
        }
        _ => {}
    }
    Ok(())
}

fn usizes(o: &Object, what: &str, name: &str) -> Result<Vec<usize>> {
    let bad = || Error::invalid(format!("tensor {name}: bad {what} {o:?}"));
    match o {
        Object::Tuple(v) => v.iter().map(|x| x.clone().int_or_long().ok().and_then(|i| usize::try_from(i).ok()).ok_or_else(bad)).collect(),
        _ => Err(bad()),
    }
}

/// The tensor an entry rebuilds, None where it is not a tensor.
fn tensor_ref(name: &str, obj: &Object) -> Result<Option<TensorRef>> {
    let Object::Reduce { callable, args } = obj else { return Ok(None) };
    let Object::Class { module_name, class_name } = callable.as_ref() else { return Ok(None) };
    match (module_name.as_str(), class_name.as_str()) {
        ("torch._utils", "_rebuild_parameter") | ("torch._utils", "_rebuild_parameter_with_state") => match args.as_ref() {
            Object::Tuple(a) if !a.is_empty() => tensor_ref(name, &a[0]),
            _ => Err(Error::invalid(format!("tensor {name}: unexpected parameter arguments"))),
        },
        ("torch._utils", "_rebuild_tensor_v2") | ("torch._utils", "_rebuild_tensor") => {
            let Object::Tuple(a) = args.as_ref() else { return Err(Error::invalid(format!("tensor {name}: unexpected arguments"))) };
            let [Object::PersistentLoad(pid), offset, shape, stride, ..] = a.as_slice() else {
                return Err(Error::invalid(format!("tensor {name}: unexpected arguments {a:?}")));
            };
            let offset =
                offset.clone().int_or_long().ok().and_then(|o| usize::try_from(o).ok()).ok_or_else(|| Error::invalid(format!("tensor {name}: bad offset")))?;
            Ok(Some(TensorRef { storage: storage_ref(pid)?, offset, shape: usizes(shape, "shape", name)?, stride: usizes(stride, "stride", name)? }))
        }
        (m, c) => Err(Error::invalid(format!("entry {name} is a {m}.{c}, not a tensor this reader knows (torch._utils._rebuild_tensor_v2)"))),
    }
}

/// The state dict of a saved object: its entries (name, tensor or None) and its key.
type Entries = Vec<(String, Option<TensorRef>)>;

fn state_dict(obj: Object) -> Result<(Option<String>, Entries)> {
    let entries = |kv: Vec<(Object, Object)>| -> Result<Entries> {
        kv.into_iter()
            .map(|(k, v)| {
                let name = k.unicode().map_err(|k| Error::invalid(format!("state dict key {k:?} is not a string")))?;
                let t = tensor_ref(&name, &v)?;
                Ok((name, t))
            })
            .collect()
    };
    let kv = match obj {
        Object::Dict(kv) => kv,
        Object::Reduce { callable, .. } | Object::Build { callable, .. } => {
            let class = match callable.as_ref() {
                Object::Class { module_name, class_name } => format!("{module_name}.{class_name}"),
                Object::Reduce { callable, .. } => format!("{callable:?}"),
                _ => "an object".into(),
            };
            return Err(Error::invalid(format!(
                "the file holds a pickled object ({class}), not a state dict: save model.state_dict() instead (torch.save(torch.load('IN', weights_only=False).state_dict(), 'OUT'))"
            )));
        }
        other => return Err(Error::invalid(format!("the file holds {other:?}, not a state dict"))),
    };
    let is_tensor = |v: &Object| matches!(tensor_ref("", v), Ok(Some(_)));
    if kv.iter().any(|(_, v)| is_tensor(v)) {
        return Ok((None, entries(kv)?));
    }
    let names: Vec<String> = kv.iter().filter_map(|(k, _)| k.clone().unicode().ok()).collect();
    for key in ["state_dict", "model_state_dict"] {
        if let Some((_, Object::Dict(inner))) = kv.iter().find(|(k, _)| *k == Object::Unicode(key.into())) {
            return Ok((Some(key.into()), entries(inner.clone())?));
        }
    }
    Err(Error::invalid(format!("a dict without tensors or a state_dict entry (keys: {})", names.join(", "))))
}

/// Reads each tensor from its storage bytes, as f32.
fn build(format: Format, state_dict_key: Option<String>, entries: Entries, storages: &HashMap<String, Vec<u8>>) -> Result<Checkpoint> {
    let mut tensors = Vec::new();
    let mut skipped = Vec::new();
    let mut decoded: HashMap<String, Vec<f32>> = HashMap::new();
    for (name, t) in entries {
        let Some(t) = t else {
            skipped.push(name);
            continue;
        };
        let key = t.storage.key.clone();
        let raw = storages.get(&key).ok_or_else(|| Error::invalid(format!("tensor {name}: storage {key} is missing from the file")))?;
        if !decoded.contains_key(&key) {
            let size = t.storage.dtype.size_in_bytes();
            if raw.len() % size != 0 {
                return Err(Error::invalid(format!("tensor {name}: storage {key} has {} bytes, not a whole number of elements", raw.len())));
            }
            let all = Tensor::from_raw_buffer(raw, t.storage.dtype, &[raw.len() / size], &Device::Cpu)?.to_dtype(DType::F32)?.to_vec1::<f32>()?;
            decoded.insert(key.clone(), all);
        }
        let data = &decoded[&key];
        if t.stride.len() != t.shape.len() {
            return Err(Error::invalid(format!("tensor {name}: shape {:?} with strides {:?}", t.shape, t.stride)));
        }
        let numel: usize = t.shape.iter().product();
        // The strided view, element by element (row-major over the shape).
        let mut out = Vec::with_capacity(numel);
        let mut index = vec![0usize; t.shape.len()];
        for _ in 0..numel {
            let at = t.offset + index.iter().zip(&t.stride).map(|(i, s)| i * s).sum::<usize>();
            out.push(
                *data
                    .get(at)
                    .ok_or_else(|| Error::invalid(format!("tensor {name}: element {at} is past the end of storage {key} ({} elements)", data.len())))?,
            );
            for d in (0..index.len()).rev() {
                index[d] += 1;
                if index[d] < t.shape[d] {
                    break;
                }
                index[d] = 0;
            }
        }
        tensors.push((name, Tensor::from_vec(out, t.shape.as_slice(), &Device::Cpu)?));
    }
    Ok(Checkpoint { format, state_dict_key, tensors, skipped })
}

/// What importing a highwayNet state dict did besides renaming.
#[derive(Debug, Clone, Default)]
pub struct ImportNotes {
    /// (found, used) names of known aliases.
    pub aliases: Vec<(String, String)>,
    /// Tensors in the file that the imported model does not use, with why.
    pub dropped: Vec<String>,
    /// Whether the decoder takes the maneuver encoding (its input 117 rather than 112).
    pub maneuvers: bool,
    /// Scalar parameters in the tensors used.
    pub parameters: usize,
}

/// Known other names of the reference's layers in forks (found -> the reference's).
const ALIASES: [(&str, &str); 1] = [("soc_conv_3x1.", "conv_3x1.")];

/// The reference's layer -> ours (CSP's VarBuilder prefixes).
const PREFIXES: [(&str, &str); 9] = [
    ("ip_emb.", "enc.ip_emb."),
    ("enc_lstm.", "enc.lstm."),
    ("dyn_emb.", "dyn_emb."),
    ("soc_conv.", "soc.conv."),
    ("conv_3x1.", "soc.conv_3x1."),
    ("dec_lstm.", "dec.lstm."),
    ("op_lat.", "dec.op_lat."),
    ("op_lon.", "dec.op_lon."),
    ("op.", "dec.op."),
];

/// The CSP configuration and tensors (our names) of a reference highwayNet state dict.
///
/// Layer sizes are read from the tensors and every tensor's shape is checked against them;
/// a missing or unexpected tensor, a wrong shape or another grid is an error naming the
/// tensor. The model gets the reference's input convention (neighbours relative to the
/// target, no position scale, no constant-velocity residual).
pub fn highway_net(tensors: &[(String, Tensor)]) -> Result<(CspConfig, Tensors, ImportNotes)> {
    let mut notes = ImportNotes::default();
    // DataParallel saves every name under `module.`.
    let strip_module = !tensors.is_empty() && tensors.iter().all(|(n, _)| n.starts_with("module."));
    let mut by_name: HashMap<String, Tensor> = HashMap::new();
    for (name, t) in tensors {
        let mut n = if strip_module { name["module.".len()..].to_string() } else { name.clone() };
        for (alias, real) in ALIASES {
            if let Some(rest) = n.strip_prefix(alias) {
                let renamed = format!("{real}{rest}");
                notes.aliases.push((n.clone(), renamed.clone()));
                n = renamed;
            }
        }
        if by_name.insert(n.clone(), t.clone()).is_some() {
            return Err(Error::invalid(format!("tensor {n} appears twice (under an alias too?)")));
        }
    }
    let expected_names: Vec<String> = PREFIXES
        .iter()
        .flat_map(|(p, _)| {
            let suffixes: &[&str] = if p.ends_with("lstm.") { &["weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0"] } else { &["weight", "bias"] };
            suffixes.iter().map(move |s| format!("{p}{s}"))
        })
        .collect();
    let mut names: Vec<&String> = by_name.keys().collect();
    names.sort();
    if let Some(n) = names.iter().find(|n| !expected_names.contains(n)) {
        return Err(Error::invalid(format!(
            "unexpected tensor {n} (shape {:?}): not a layer of the reference highwayNet (ip_emb, enc_lstm, dyn_emb, soc_conv, conv_3x1, dec_lstm, op, op_lat, op_lon); another architecture?",
            by_name[*n].dims()
        )));
    }
    if let Some(n) = expected_names.iter().find(|n| !by_name.contains_key(*n)) {
        return Err(Error::invalid(format!("missing tensor {n}: a highwayNet state dict has all of {}", expected_names.join(", "))));
    }
    let dims = |n: &str| by_name[n].dims().to_vec();
    let dim = |n: &str, rank: usize, i: usize| -> Result<usize> {
        let d = dims(n);
        if d.len() != rank {
            return Err(Error::invalid(format!("tensor {n} has shape {d:?}; expected rank {rank}")));
        }
        Ok(d[i])
    };
    let input_embedding = dim("ip_emb.weight", 2, 0)?;
    let encoder = dim("enc_lstm.weight_hh_l0", 2, 1)?;
    let dyn_embedding = dim("dyn_emb.weight", 2, 0)?;
    let soc_conv = dim("soc_conv.weight", 4, 0)?;
    let conv_3x1 = dim("conv_3x1.weight", 4, 0)?;
    let decoder = dim("dec_lstm.weight_hh_l0", 2, 1)?;
    let context = conv_3x1 * POOLED_ROWS + dyn_embedding;
    let dec_in = dim("dec_lstm.weight_ih_l0", 2, 1)?;
    notes.maneuvers = if dec_in == context + MANEUVER_WIDTH {
        true
    } else if dec_in == context {
        false
    } else {
        return Err(Error::invalid(format!(
            "tensor dec_lstm.weight_ih_l0 has input width {dec_in}; a highwayNet on the 13 x 3 grid with conv_3x1 depth {conv_3x1} and dyn_emb {dyn_embedding} has {} (with maneuvers) or {context} (without)",
            context + MANEUVER_WIDTH
        )));
    };
    let lstm = |p: &str, i: usize, h: usize| {
        [
            (format!("{p}weight_ih_l0"), vec![4 * h, i]),
            (format!("{p}weight_hh_l0"), vec![4 * h, h]),
            (format!("{p}bias_ih_l0"), vec![4 * h]),
            (format!("{p}bias_hh_l0"), vec![4 * h]),
        ]
    };
    let linear = |p: &str, i: usize, o: usize| [(format!("{p}weight"), vec![o, i]), (format!("{p}bias"), vec![o])];
    let conv = |p: &str, i: usize, o: usize, kw: usize| [(format!("{p}weight"), vec![o, i, 3, kw]), (format!("{p}bias"), vec![o])];
    let mut shapes: Vec<(String, Vec<usize>)> = Vec::new();
    shapes.extend(linear("ip_emb.", 2, input_embedding));
    shapes.extend(lstm("enc_lstm.", input_embedding, encoder));
    shapes.extend(linear("dyn_emb.", encoder, dyn_embedding));
    shapes.extend(conv("soc_conv.", encoder, soc_conv, 3));
    shapes.extend(conv("conv_3x1.", soc_conv, conv_3x1, 1));
    shapes.extend(lstm("dec_lstm.", dec_in, decoder));
    shapes.extend(linear("op.", decoder, 5));
    shapes.extend(linear("op_lat.", context, crate::units::LAT_MODES));
    shapes.extend(linear("op_lon.", context, crate::units::LON_MODES));
    for (n, want) in &shapes {
        if dims(n) != *want {
            return Err(Error::invalid(format!("tensor {n} has shape {:?}; expected {want:?} (sizes read from the other layers)", dims(n))));
        }
    }
    let mut out = Tensors::new();
    for (n, t) in by_name {
        if !notes.maneuvers && (n.starts_with("op_lat.") || n.starts_with("op_lon.")) {
            notes.dropped.push(format!("{n} (the reference builds the maneuver heads always; without maneuvers its forward never uses them)"));
            continue;
        }
        let (from, to) = PREFIXES.iter().find(|(p, _)| n.starts_with(p)).ok_or_else(|| Error::invalid(format!("tensor {n}: no layer")))?;
        notes.parameters += t.elem_count();
        out.insert(format!("{to}{}", &n[from.len()..]), t);
    }
    notes.dropped.sort();
    let cfg = CspConfig {
        input_embedding,
        encoder,
        dyn_embedding,
        soc_conv,
        conv_3x1,
        decoder,
        leaky_slope: 0.1,
        pos_scale: 1.0,
        cv_residual: false,
        neighbour_frame: NeighbourFrame::Target,
        maneuvers: notes.maneuvers,
    };
    Ok((cfg, out, notes))
}

/// The input convention imported weights record in their `config.json`.
pub const REFERENCE_CONVENTION: &str = "reference (nachiket92/conv-social-pooling utils.py): positions in feet relative to the target's current position, \
neighbour histories relative to the target's (not their own) current position, so one encoding per target-neighbour pair; no position scale, no constant-velocity residual";

/// Where imported weights came from, as `config.json` records it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Source {
    /// The checkpoint's file name.
    pub file: String,
    /// SHA-256 of the checkpoint file, hex.
    pub sha256: String,
    /// Its format, in words ([`Format::describe`]).
    pub format: String,
    /// The key of the state dict in the saved dict; None for a bare state dict.
    pub state_dict_key: Option<String>,
    /// (found, used) names of aliased layers.
    pub aliases: Vec<(String, String)>,
    /// Tensors of the file the model does not use, with why.
    pub dropped: Vec<String>,
    /// Scalar parameters imported.
    pub parameters: usize,
}

/// `config.json` of an imported weight set: what [`super::WeightSet`] needs (experiment csp,
/// the model) plus the source, the input convention, a caveat and the licence file.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ImportedConfig {
    /// The experiment (csp, or rbp with an FC-CSP trained over it).
    pub experiment: super::Experiment,
    /// The model's sizes.
    pub model: CspConfig,
    /// The input convention the weights expect ([`REFERENCE_CONVENTION`]).
    pub input_convention: String,
    /// The checkpoint imported.
    pub imported_from: Source,
    /// What a reader of figures made with these weights must know (e.g. not held out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// The licence file kept next to the weights, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub license: Option<String>,
}

/// The note of an imported L1-RBP set until its FC-CSP is trained.
pub const UNTRAINED_FCCSP: &str = "its FC-CSP is untrained (built by fccsp_from_csp): level 1 predicts as level 0";

/// A CSP weight set (experiment csp, f32) of a reference highwayNet checkpoint's bytes.
pub fn import_highway_net(bytes: &[u8], file: &str, note: Option<String>, license: Option<String>) -> Result<(super::WeightSet, ImportedConfig)> {
    let (config, tensors) = imported(bytes, file, note, license)?;
    Ok((super::WeightSet::from_tensors(&config, &tensors, None)?, config))
}

/// The same as an L1-RBP weight set: the imported CSP and an FC-CSP over it that predicts as
/// it does until trained ([`fccsp_from_csp`]), for the configurations that need an FC-CSP.
pub fn import_highway_net_rbp(bytes: &[u8], file: &str, note: Option<String>, license: Option<String>) -> Result<(super::WeightSet, ImportedConfig)> {
    let (mut config, tensors) = imported(bytes, file, note, license)?;
    if !config.model.maneuvers {
        return Err(Error::invalid("an FC-CSP over a CSP without maneuvers is not built (FC-CSP decodes maneuver modes)"));
    }
    config.experiment = super::Experiment::Rbp;
    config.note = Some(config.note.map_or(UNTRAINED_FCCSP.to_string(), |n| format!("{n}; {UNTRAINED_FCCSP}")));
    let fccsp = fccsp_from_csp(&config.model, &tensors)?;
    Ok((super::WeightSet::from_tensors(&config, &tensors, Some(&fccsp))?, config))
}

fn imported(bytes: &[u8], file: &str, note: Option<String>, license: Option<String>) -> Result<(ImportedConfig, Tensors)> {
    let ckpt = read_checkpoint(bytes)?;
    let (model, tensors, notes) = highway_net(&ckpt.tensors)?;
    let config = ImportedConfig {
        experiment: super::Experiment::Csp,
        model,
        input_convention: REFERENCE_CONVENTION.into(),
        imported_from: Source {
            file: file.into(),
            sha256: sha256_hex(bytes),
            format: ckpt.format.describe().into(),
            state_dict_key: ckpt.state_dict_key,
            aliases: notes.aliases,
            dropped: notes.dropped,
            parameters: notes.parameters,
        },
        note,
        license,
    };
    Ok((config, tensors))
}

/// An FC-CSP whose predictions equal `csp`'s (level 1 over the imported level 0, before any
/// training): the future branch's encoder and pooling start as copies of the history
/// branch's, and the decoder and maneuver heads get zero weights for its features, so it
/// contributes nothing until trained.
pub fn fccsp_from_csp(cfg: &CspConfig, csp: &Tensors) -> Result<Tensors> {
    let social = cfg.social_dim();
    let context = social + cfg.dyn_embedding; // FC-CSP's decoder input: [social, dyn, future social, maneuvers]
    let mut out = Tensors::new();
    for (name, t) in csp {
        let widened = match name.as_str() {
            "dec.lstm.weight_ih_l0" | "dec.op_lat.weight" | "dec.op_lon.weight" => {
                let rows = t.dim(0)?;
                let zeros = Tensor::zeros((rows, social), t.dtype(), t.device())?;
                let rest = t.dim(1)? - context;
                Tensor::cat(&[&t.narrow(1, 0, context)?, &zeros, &t.narrow(1, context, rest)?], 1)?
            }
            _ => t.clone(),
        };
        out.insert(name.clone(), widened);
        for (from, to) in [("enc.", "fut_enc."), ("soc.", "fut_soc.")] {
            if let Some(rest) = name.strip_prefix(from) {
                out.insert(format!("{to}{rest}"), t.clone());
            }
        }
    }
    Ok(out)
}
