//! The largest input the API accepts, and how it is read so that no input makes it allocate
//! beyond these bounds: a sequence is refused at its first element over the limit (before
//! the rest is read), and every error names the field where it happened (`agents[3].history`).
//! The README's Reliability section lists the limits; tests/limits.rs checks each one.

use serde::de::{Deserialize, DeserializeOwned, Deserializer, SeqAccess, Visitor};

use super::Options;
use crate::error::{Error, Result};
pub use crate::scheduler::MAX_LEVEL;
use crate::units::{FUT_LEN, HIST_FRAMES};

/// Agents in one scene. Real NGSIM frames hold under 400 vehicles; a prediction costs about
/// 1 ms per agent and level natively (`mfrbp bench predict --agents 1000`).
pub const MAX_AGENTS: usize = 1000;
/// Points of a history: 16 at 5 Hz or 31 at 10 Hz (3 s), nothing longer.
pub const MAX_HISTORY: usize = HIST_FRAMES + 1;
/// Sensor range, metres (the scheduler's bound).
pub const MAX_RANGE_M: f32 = 1000.0;
/// Points of a plan (5 Hz from t + 0.2 s): the 5 s horizon.
pub const MAX_PLAN: usize = FUT_LEN;
/// Bytes of a file given to `readNgsim` (checked before they are copied into wasm memory).
/// A 15-minute NGSIM .txt file is under 200 MB; larger exports are cut up natively with
/// `mfrbp export-scenes`.
pub const MAX_NGSIM_BYTES: usize = 512 << 20;
/// Characters of a JS argument's JSON text (predict's scene and options, readNgsim's
/// options): the largest accepted scene, 1000 agents of 31 points, takes under 2 MB.
pub const MAX_JSON_CHARS: usize = 8 << 20;
/// Bytes of text `readNgsim` decompresses from a gzip file: the rows it keeps grow with it.
pub const MAX_NGSIM_TEXT_BYTES: u64 = 1 << 30;

/// `T` from any serde deserializer (serde_json, serde_wasm_bindgen), an error naming `what`
/// and the path inside it where the input went wrong.
pub fn deserialize<'de, T: DeserializeOwned, D: Deserializer<'de>>(input: D, what: &str) -> Result<T> {
    serde_path_to_error::deserialize(input).map_err(|e| {
        let path = e.path().to_string();
        let at = match path.as_str() {
            "." => what.to_string(),
            p if p.starts_with('[') => format!("{what}{p}"),
            p => format!("{what}.{p}"),
        };
        Error::invalid(format!("{at}: {}", e.into_inner()))
    })
}

/// A scene a Rust caller built itself (JS and JSON scenes are bounded as they are read).
pub fn check_scene(agents: usize) -> Result<()> {
    if agents > MAX_AGENTS {
        return Err(Error::invalid(format!("the scene has {agents} agents: at most {MAX_AGENTS} are accepted")));
    }
    Ok(())
}

/// The numbers of predict's options, each error naming its JS field: `rangeM` in (0, 1000]
/// metres, `maxLevel` at most [`MAX_LEVEL`] (a plan is checked as it is read: `api::PlanInput`).
pub fn check_options(o: &Options) -> Result<()> {
    if let Some(r) = o.range_m.filter(|r| !(r.is_finite() && *r > 0.0 && *r <= MAX_RANGE_M)) {
        return Err(Error::invalid(format!("rangeM must be more than 0 and at most {MAX_RANGE_M} metres, got {r}")));
    }
    if let Some(l) = o.max_level.filter(|&l| l > MAX_LEVEL) {
        return Err(Error::invalid(format!("maxLevel must be at most {MAX_LEVEL}, got {l}")));
    }
    Ok(())
}

/// A `readNgsim` input of `len` bytes (the file `name`): refused above [`MAX_NGSIM_BYTES`].
pub fn check_ngsim_bytes(len: usize, name: &str) -> Result<()> {
    if len > MAX_NGSIM_BYTES {
        return Err(Error::invalid(format!(
            "{name}: the file is {:.1} MB; readNgsim takes at most {} MB (read it natively, e.g. `mfrbp export-scenes`)",
            len as f64 / (1u64 << 20) as f64,
            MAX_NGSIM_BYTES >> 20
        )));
    }
    Ok(())
}

/// A sequence of at most `max` elements, refused at element `max + 1`.
struct Bounded<T> {
    max: usize,
    what: &'static str,
    element: std::marker::PhantomData<T>,
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for Bounded<T> {
    type Value = Vec<T>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a sequence of at most {} {}", self.max, self.what)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Vec<T>, A::Error> {
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(self.max));
        while let Some(x) = seq.next_element()? {
            if out.len() == self.max {
                return Err(serde::de::Error::custom(format!("more than {} {}: at most {} are accepted", self.max, self.what, self.max)));
            }
            out.push(x);
        }
        Ok(out)
    }
}

fn bounded<'de, T: Deserialize<'de>, D: Deserializer<'de>>(d: D, max: usize, what: &'static str) -> std::result::Result<Vec<T>, D::Error> {
    d.deserialize_seq(Bounded { max, what, element: std::marker::PhantomData })
}

/// `#[serde(deserialize_with)]` of a scene's agents.
pub fn agents<'de, T: Deserialize<'de>, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<T>, D::Error> {
    bounded(d, MAX_AGENTS, "agents")
}

/// `#[serde(deserialize_with)]` of an agent's history.
pub fn history<'de, T: Deserialize<'de>, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<T>, D::Error> {
    bounded(d, MAX_HISTORY, "history points")
}

/// `#[serde(deserialize_with)]` of a plan's points.
pub fn plan_points<'de, T: Deserialize<'de>, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<T>, D::Error> {
    bounded(d, MAX_PLAN, "plan points")
}

/// Reading the JS API's arguments (wasm only).
#[cfg(target_arch = "wasm32")]
pub mod js {
    use wasm_bindgen::prelude::wasm_bindgen;
    use wasm_bindgen::{JsCast, JsValue};

    use super::*;

    // JSON.stringify, with NaN and the infinities written as strings ("NaN") rather than
    // null, so that they are refused where they stand instead of reading as absent, and
    // BigInts as strings ("10n") rather than a TypeError that names no field.
    #[wasm_bindgen(
        inline_js = "export function to_json(v) { return JSON.stringify(v, (k, x) => (typeof x === 'number' && !Number.isFinite(x)) ? String(x) : typeof x === 'bigint' ? `${x}n` : x); }"
    )]
    extern "C" {
        #[wasm_bindgen(catch)]
        fn to_json(value: &JsValue) -> std::result::Result<JsValue, JsValue>;
    }

    /// `T` from a JS value by way of its JSON text. `JSON.stringify` runs the value's getters,
    /// proxies and `toJSON` where their exceptions are caught (serde_wasm_bindgen would let one
    /// unwind through the Rust frames reading it, leaking what they held), and serde_json,
    /// unlike serde_wasm_bindgen, refuses fields the type does not have.
    pub fn from_js<T: DeserializeOwned>(value: JsValue, what: &str) -> Result<T> {
        let text = to_json(&value).map_err(|e| {
            let why = e.dyn_ref::<js_sys::Error>().map_or_else(|| format!("{e:?}"), |e| String::from(e.message()));
            Error::invalid(format!("{what}: cannot be read as JSON: {why}"))
        })?;
        let Some(len) = text.dyn_ref::<js_sys::JsString>().map(|t| t.length() as usize) else {
            return Err(Error::invalid(format!("{what}: expected an object, got {}", value.js_typeof().as_string().unwrap_or_default())));
        };
        if len > MAX_JSON_CHARS {
            // Too large to copy in: reading it bounded says which part is over its limit.
            deserialize::<T, _>(serde_wasm_bindgen::Deserializer::from(value), what)?;
            return Err(Error::invalid(format!("{what}: {} MB as JSON; at most {} MB are read", len >> 20, MAX_JSON_CHARS >> 20)));
        }
        let text = text.as_string().unwrap_or_default();
        deserialize(&mut serde_json::Deserializer::from_str(&text), what).map_err(|e| {
            // Where in a JSON text the caller never saw is no help: the path says where.
            let msg = e.to_string();
            Error::invalid(msg.rsplit_once(" at line ").map_or(msg.as_str(), |(m, _)| m).to_string())
        })
    }

    /// The bytes of a JS `Uint8Array` (a Node `Buffer` too) or `ArrayBuffer`, refused above
    /// [`MAX_NGSIM_BYTES`] before they are copied into wasm memory.
    pub fn ngsim_bytes(value: &JsValue, name: &str) -> Result<Vec<u8>> {
        let array = match (value.dyn_ref::<js_sys::Uint8Array>(), value.dyn_ref::<js_sys::ArrayBuffer>()) {
            (Some(a), _) => a.clone(),
            (None, Some(b)) => js_sys::Uint8Array::new(b),
            _ => return Err(Error::invalid("bytes: expected the file's bytes as a Uint8Array, Buffer or ArrayBuffer")),
        };
        check_ngsim_bytes(array.length() as usize, name)?;
        Ok(array.to_vec())
    }
}
