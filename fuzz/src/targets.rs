//! The bodies of the fuzz targets: bytes in, and a panic for every finding that is not a crash
//! or a hang by itself (an error without a message, an output that breaks its own contract).
//! cargo-fuzz runs them under libFuzzer (fuzz/fuzz_targets/*.rs); tests/fuzz.rs replays the
//! committed seeds and past findings (tests/fuzz/) through the same code on stable.

use std::io::Write;
use std::sync::OnceLock;

use mfrbp::api::{self, limits, AgentInput, ConfigurationKind, Direction, Options, PlanInput, Predictor, ReadNgsimOptions, SceneInput};
use mfrbp::ngsim::{read_recordings, ReadOptions};
use mfrbp::units::{FUT_LEN, HIST_FRAMES, HIST_LEN};

/// The fuzzer's bytes, read front to back; past the end every read is 0.
pub struct Bytes<'a>(&'a [u8]);

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes(data)
    }
    pub fn byte(&mut self) -> u8 {
        let (&b, rest) = self.0.split_first().unwrap_or((&0, &[]));
        self.0 = rest;
        b
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
    /// 0..n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        if n <= 256 {
            self.byte() as usize % n
        } else {
            self.u32() as usize % n
        }
    }
    fn bit(&mut self) -> bool {
        self.byte() & 1 == 1
    }
    fn pick<T: Copy>(&mut self, from: &[T]) -> T {
        from[self.below(from.len())]
    }
    /// The bytes not read yet.
    fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.0)
    }
}

/// File names as the page and the CLI see them: they pick the .txt location guess and appear
/// in every message.
const NAMES: [&str; 4] = ["t.csv", "trajectories-0750am-0805am.txt", "i80.txt.gz", ""];

/// The file's bytes: the rest of the input, or that text gzip-compressed and cut short by
/// 0 to 15 bytes (a truncated download).
fn file_bytes(b: &mut Bytes) -> Vec<u8> {
    let (gzip, cut) = (b.bit(), b.below(16));
    let body = b.rest();
    if !gzip {
        return body.to_vec();
    }
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    z.write_all(body).expect("writing to memory");
    let mut out = z.finish().expect("writing to memory");
    out.truncate(out.len().saturating_sub(cut));
    out
}

/// Every error names the file it was reading (a message a user can act on).
fn check_error_names_file(e: &mfrbp::Error, name: &str) {
    let msg = e.to_string();
    assert!(!msg.trim().is_empty(), "an error without a message");
    assert!(msg.contains(name), "the error does not name the file {name:?}: {msg}");
}

/// The NGSIM reader (rows to recordings), CSV or .txt, plain or gzip, strict or lenient.
pub fn reader(data: &[u8]) {
    let mut b = Bytes::new(data);
    let name = b.pick(&NAMES);
    let location = b.pick(&[None, Some("us-101"), Some("I_80"), Some("")]).map(String::from);
    let opts = ReadOptions { lenient: b.bit(), location, max_text_bytes: b.pick(&[None, Some(64)]) };
    let bytes = file_bytes(&mut b);
    match read_recordings(bytes.as_slice(), name, &opts) {
        Ok((recordings, report)) => {
            let rows: u64 = recordings.iter().map(|r| r.rows).sum();
            assert_eq!(rows, report.rows, "every row read is in a recording");
            for r in &recordings {
                for t in &r.tracks {
                    assert!(!t.is_empty() && t.x.len() == t.y.len() && t.x.len() == t.lane.len(), "a track's columns differ in length");
                    assert!(t.lane.iter().all(|&l| l >= 1), "lane 0 in a track");
                }
            }
        }
        Err(e) => check_error_names_file(&e, name),
    }
}

/// `readNgsim` as the page calls it (`api::read_ngsim`: the replays of a file's bytes), and
/// the JSON the page would get.
pub fn read_ngsim(data: &[u8]) {
    let mut b = Bytes::new(data);
    let name = b.pick(&NAMES);
    let max_seconds = b.pick(&[None, Some(120.0), Some(0.1), Some(1.0), Some(0.0), Some(-1.0), Some(f32::NAN), Some(f32::INFINITY), Some(1e30)]);
    let location = b.pick(&[None, Some("us-101"), Some("i-80")]).map(String::from);
    let o = ReadNgsimOptions { max_seconds, lenient: b.bit(), location };
    let bytes = file_bytes(&mut b);
    match api::read_ngsim(&bytes, name, &o) {
        Ok(replays) => {
            assert!(!replays.is_empty(), "no replays and no error");
            for r in &replays {
                assert!(r.frames >= 1, "a replay of no frames");
                if let Some(s) = max_seconds {
                    assert!(r.frames <= ((s / 0.1).round() as u32).max(1), "a replay longer than maxSeconds");
                }
                for v in &r.vehicles {
                    assert!(v.x.len() == v.y.len() && v.x.len() == v.lane.len() && !v.x.is_empty(), "a vehicle's columns differ in length");
                    assert!(v.start as usize + v.x.len() <= r.frames as usize, "a vehicle beyond the replay's frames");
                }
            }
            serde_json::to_vec(&replays).expect("replays serialize");
        }
        Err(e) => assert!(!e.to_string().trim().is_empty(), "an error without a message"),
    }
}

fn predictor() -> &'static Predictor {
    static P: OnceLock<Predictor> = OnceLock::new();
    P.get_or_init(|| Predictor::embedded().expect("the embedded weights load"))
}

/// Values that break arithmetic: NaN, infinities, signed zero, the largest and smallest f32.
const SPECIAL: [f32; 12] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, f32::MAX, f32::MIN, f32::MIN_POSITIVE, 1e-45, 1e30, -1e30, 1e6];

/// Agent counts: none, one, a few, the largest accepted and past it.
const AGENTS: [usize; 12] = [0, 1, 1, 2, 3, 5, 8, 12, 20, 40, limits::MAX_AGENTS + 1, 10_000];

/// A real-looking scene: `n` vehicles on 5 lanes of 3.66 m at 8 to 35 m/s, 15 m apart.
fn synthetic_scene(b: &mut Bytes, n: usize) -> SceneInput {
    let agents = (0..n)
        .map(|i| {
            let lane = (i % 5) as u8 + 1;
            let x = 3.66 * lane as f32 - 1.83;
            let y = 100.0 + 15.0 * (i / 5) as f32 + (b.byte() as f32 - 128.0) / 32.0;
            let speed = 8.0 + b.below(28) as f32;
            let dx = (b.byte() as f32 - 128.0) / 2000.0;
            let ten_hz = b.below(4) == 0;
            let (len, dt) = if ten_hz { (HIST_FRAMES + 1, 0.1) } else { (HIST_LEN, 0.2) };
            let back = |k: usize| (len - 1 - k) as f32 * dt;
            let history = (0..len).map(|k| [x - dx * back(k), y - speed * back(k)]).collect();
            AgentInput { id: i as u32 + 1, history, lane: b.bit().then_some(lane), length: Some(4.5), width: Some(1.8), future: None }
        })
        .collect();
    SceneInput { agents, frame: 0, lanes: None }
}

/// Mutates the scene in place; false when the result is no longer a real-looking scene.
fn mutate(b: &mut Bytes, scene: &mut SceneInput) -> bool {
    let n = scene.agents.len();
    if n == 0 {
        return true;
    }
    let k = b.below(n);
    let a = &mut scene.agents[k];
    let op = b.below(9);
    match op {
        0 => {
            let (i, c) = (b.below(a.history.len().max(1)), b.below(2));
            if let Some(p) = a.history.get_mut(i) {
                p[c] = b.pick(&SPECIAL);
            }
        }
        1 => {
            let id = scene.agents[b.below(n)].id;
            scene.agents[k].id = id;
        }
        2 => a.lane = Some(b.byte()),
        3 => a.length = Some(b.pick(&SPECIAL)),
        4 => a.width = Some(b.pick(&SPECIAL)),
        5 => a.id = b.u32(),
        6 => a.history.iter_mut().for_each(|p| p[0] += 1e5), // far off the road
        7 => {
            let len = b.below(2 * HIST_FRAMES + 4);
            let last = a.history.last().copied().unwrap_or([0.0, 0.0]);
            a.history.resize(len, last);
        }
        _ => scene.frame = b.u32(),
    }
    matches!(op, 1 | 5 | 6) // a duplicated id, a random id and an agent far off the road still look real
}

/// Options of every configuration, with the ego present, absent or missing, ranges and plans
/// in and out of bounds; the flag says whether they are all ordinary.
fn options(b: &mut Bytes, scene: &SceneInput) -> (Options, bool) {
    let configuration = b.pick(&[ConfigurationKind::Rbp, ConfigurationKind::Mfrbp, ConfigurationKind::Planning]);
    let ids: Vec<u32> = scene.agents.iter().map(|a| a.id).collect();
    let ego = match b.below(6) {
        0 => None,
        1 => Some(u32::MAX),
        _ if !ids.is_empty() => Some(ids[b.below(ids.len())]),
        _ => Some(1),
    };
    let range_m = b.pick(&[
        Some(60.0),
        Some(30.0),
        Some(100.0),
        Some(1000.0),
        None,
        Some(f32::NAN),
        Some(-1.0),
        Some(0.0),
        Some(1e-30),
        Some(1000.5),
        Some(f32::INFINITY),
    ]);
    let ego_at = ego.and_then(|e| scene.agents.iter().find(|a| a.id == e)).and_then(|a| a.history.last().copied()).unwrap_or([5.49, 100.0]);
    let points = |points: Vec<[f32; 2]>| Some(PlanInput::Points { points });
    let plan = match b.below(6) {
        0 => None,
        1 => points((0..b.below(FUT_LEN + 3)).map(|_| [b.pick(&SPECIAL), b.pick(&SPECIAL)]).collect()),
        2 => Some(match b.below(6) {
            0 => PlanInput::Recorded,
            1 => PlanInput::KeepLane { duration_s: Some(b.pick(&SPECIAL)) },
            2 => PlanInput::LaneChange { direction: b.pick(&[Direction::Left, Direction::Right]), duration_s: b.bit().then(|| b.pick(&SPECIAL)) },
            3 => PlanInput::Brake { accel_mps2: b.bit().then(|| b.pick(&SPECIAL)) },
            4 => PlanInput::SpeedUp { accel_mps2: b.bit().then(|| b.pick(&SPECIAL)) },
            _ => PlanInput::Drag { end: [b.pick(&SPECIAL), b.pick(&SPECIAL)], mid: b.bit().then(|| [ego_at[0], ego_at[1] + 30.0]) },
        }),
        _ => {
            let (len, off_road) = (1 + b.below(FUT_LEN + 2), b.below(4) == 0);
            points((1..=len).map(|k| [ego_at[0] + if off_road { 1e4 } else { 0.0 }, ego_at[1] + 4.0 * k as f32]).collect())
        }
    };
    let max_level = b.pick(&[None, Some(1), Some(0), Some(2), Some(3), Some(8), Some(9), Some(usize::MAX)]);
    let all_modes = b.bit();
    let ordinary = range_m.is_some_and(|r| (30.0..=100.0).contains(&r)) && max_level.is_none_or(|l| l <= 2);
    // uncalibrated only rescales σ after the networks: not drawn, so the corpus' inputs keep their meaning.
    (
        Options {
            configuration,
            ego,
            range_m,
            plan,
            max_level,
            all_modes,
            all_levels: b.bit(),
            reactive: b.pick(&[None, Some(true), Some(false)]),
            uncalibrated: false,
        },
        ordinary,
    )
}

/// What `predict` promises of a result: outputs for agents of the scene, 25 points each,
/// every agent for RBP, the ego as "plan" for planning, and finite numbers for an ordinary
/// real-looking scene.
fn check_prediction(scene: &SceneInput, o: &Options, out: &[api::AgentOutput], finite: bool) {
    assert!(out.len() <= scene.agents.len());
    if o.configuration == ConfigurationKind::Rbp {
        assert_eq!(out.len(), scene.agents.len(), "RBP predicts every agent");
    }
    for a in out {
        assert!(scene.agents.iter().any(|s| s.id == a.id), "an output for agent {} not in the scene", a.id);
        assert_eq!((a.mean.len(), a.sigma.len()), (FUT_LEN, FUT_LEN), "25 points per agent");
        let is_plan = a.role == mfrbp::scheduler::EgoRole::Plan;
        assert_eq!(is_plan, o.configuration == ConfigurationKind::Planning && Some(a.id) == o.ego, "the plan role is the planning ego's");
        if finite {
            let numbers = a.mean.iter().flatten().copied().chain(a.sigma.iter().flatten().map(|&s| f64::from(s)));
            assert!(numbers.into_iter().all(f64::is_finite), "agent {}: a non-finite prediction of an ordinary scene", a.id);
        }
    }
}

/// `predict`: half the inputs are JSON text (scene, a 0 byte, options) read as the JS API
/// reads its arguments; the other half build a real-looking scene and options from the bytes
/// and mutate them (special numbers, duplicate ids, 0 to 10,000 agents, histories of every
/// length, an absent ego, plans off the road).
pub fn predict(data: &[u8]) {
    let mut b = Bytes::new(data);
    if b.bit() {
        let text = b.rest();
        let (scene, options) = text.split_at(text.iter().position(|&c| c == 0).unwrap_or(text.len()));
        let scene: mfrbp::Result<SceneInput> = limits::deserialize(&mut serde_json::Deserializer::from_slice(scene), "scene");
        let options: mfrbp::Result<Options> = limits::deserialize(&mut serde_json::Deserializer::from_slice(options.get(1..).unwrap_or(&[])), "options");
        match (scene, options) {
            (Ok(s), Ok(o)) => match predictor().predict(&s, &o) {
                Ok(out) => check_prediction(&s, &o, &out, false),
                Err(e) => assert!(!e.to_string().trim().is_empty()),
            },
            (Err(e), _) | (_, Err(e)) => {
                let msg = e.to_string();
                assert!(msg.starts_with("scene") || msg.starts_with("options"), "a message that names no argument: {msg}");
            }
        }
        return;
    }
    let n = b.pick(&AGENTS);
    let mut scene = synthetic_scene(&mut b, n);
    let mut real = true;
    for _ in 0..b.below(4) {
        real &= mutate(&mut b, &mut scene);
    }
    let (o, ordinary) = options(&mut b, &scene);
    match predictor().predict(&scene, &o) {
        Ok(out) => check_prediction(&scene, &o, &out, real && ordinary),
        Err(e) => assert!(!e.to_string().trim().is_empty(), "an error without a message"),
    }
}
