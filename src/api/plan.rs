//! The planning ego's plan in the JS API: its JSON (points or a maneuver, in metres; the
//! page keeps it in its URL) and its conversion to the library's points.

use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
use serde::de::{Error as _, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use super::ft;
use crate::error::{Error, Result};
use crate::ngsim::Scene;
use crate::policy::maneuver::{LaneSpan, PlanSpec, Road, Side, LANE_CHANGE_S};
use crate::units::M_PER_FT;

/// Default deceleration of "brake" and acceleration of "speed up", m/s^2.
pub const BRAKE_DEFAULT_MPS2: f32 = 3.0;
/// Default acceleration of "speed up", m/s^2.
pub const SPEED_UP_DEFAULT_MPS2: f32 = 1.5;

/// The ego's plan, metres. JSON: an array of points (as `points`), or an object with `kind`:
/// `{"kind": "points", "points": [[x, y], ...]}` (1 to 25 points at 5 Hz from t + 0.2 s; a
/// shorter list is extended at the velocity of its last step, and the extension is flagged),
/// `{"kind": "recorded"}` (the ego's `future` in the scene, extended likewise),
/// `{"kind": "keepLane", "durationS"?: 3}`, `{"kind": "laneChange", "direction": "left" |
/// "right", "durationS"?: 4}`, `{"kind": "brake", "accelMps2"?: 3}` (0.5 to 8),
/// `{"kind": "speedUp", "accelMps2"?: 1.5}` (0.5 to 3), `{"kind": "drag", "end": [x, y],
/// "mid"?: [x, y]}` (the 5 s point and the 2.6 s point, the 13th, of a smooth path).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "camelCase", rename_all_fields = "camelCase", deny_unknown_fields)]
pub enum PlanInput {
    /// 1 to 25 points at 5 Hz from t + 0.2 s.
    Points {
        #[serde(deserialize_with = "super::limits::plan_points")]
        /// [x, y] metres.
        points: Vec<[f32; 2]>,
    },
    /// The ego's recorded `future` in the scene.
    Recorded,
    /// Hold the speed and settle on the lane centre.
    KeepLane {
        /// Seconds to the lane centre, 1 to 10 (default 3).
        duration_s: Option<f32>,
    },
    /// A lateral move to the centre of the adjacent lane, speed held.
    LaneChange {
        /// Towards which lane.
        direction: Direction,
        /// Seconds, 1 to 10 (default 4).
        duration_s: Option<f32>,
    },
    /// Constant deceleration down to a stop, lane kept.
    Brake {
        /// m/s^2, 0.5 to 8 (default 3).
        accel_mps2: Option<f32>,
    },
    /// Constant acceleration up to 40 m/s, lane kept.
    SpeedUp {
        /// m/s^2, 0.5 to 3 (default 1.5).
        accel_mps2: Option<f32>,
    },
    /// A smooth path to `end` through `mid` (the page's dragged path).
    Drag {
        /// [x, y] metres at t + 5 s.
        end: [f32; 2],
        /// [x, y] metres at t + 2.6 s (point 12 of 0..24).
        mid: Option<[f32; 2]>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
/// The side of a lane change.
pub enum Direction {
    /// To the lane of the next lower Lane_ID.
    Left,
    /// To the lane of the next higher Lane_ID.
    Right,
}

/// One lane of the road (a replay's `lanes` entry): NGSIM Lane_ID (1 = leftmost) and its
/// lateral extent, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaneInput {
    /// NGSIM Lane_ID, 1 = leftmost.
    pub id: u8,
    /// Left edge, metres.
    pub left: f32,
    /// Centre, metres.
    pub center: f32,
    /// Right edge, metres.
    pub right: f32,
}

impl PlanInput {
    /// A plan from its JSON: an array of points or an object with `kind`.
    pub fn from_json(value: serde_json::Value) -> Result<PlanInput> {
        PlanJson::deserialize(value).map(|p| p.0).map_err(|e| Error::invalid(e.to_string()))
    }
}

/// A plan as the JS API takes it: an array of points or an object with `kind`. Read straight
/// from the input (not through JSON values, which have no NaN), so that a JS NaN reaches the
/// check that names its point.
pub struct PlanJson(pub PlanInput);

impl<'de> Deserialize<'de> for PlanJson {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Either;
        impl<'de> Visitor<'de> for Either {
            type Value = PlanInput;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a plan: an array of [x, y] points or an object with `kind`")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<PlanInput, A::Error> {
                let points = super::limits::plan_points(SeqAccessDeserializer::new(seq))
                    .map_err(|e| A::Error::custom(format!("plan (an array of [x, y] points): {e}")))?;
                Ok(PlanInput::Points { points })
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> std::result::Result<PlanInput, A::Error> {
                PlanInput::deserialize(MapAccessDeserializer::new(map)).map_err(|e| A::Error::custom(format!("plan (a plan object): {e}")))
            }
        }
        d.deserialize_any(Either).map(PlanJson)
    }
}

/// `Options::plan`'s deserializer: [`PlanJson`].
pub(super) fn deserialize_plan<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Option<PlanInput>, D::Error> {
    Ok(Option::<PlanJson>::deserialize(d)?.map(|p| p.0))
}

/// The road of a JS scene: its lanes, else 12 ft lanes for the agents' lanes.
pub(super) fn road_of(input: &super::SceneInput, scene: &Scene) -> Result<Road> {
    match &input.lanes {
        Some(lanes) => {
            let f = 1.0 / M_PER_FT;
            Road::new(lanes.iter().map(|l| LaneSpan { id: l.id, left: l.left * f, center: l.center * f, right: l.right * f }).collect())
                .map_err(|e| Error::invalid(format!("scene lanes: {e}")))
        }
        None => {
            let lanes = scene.agents.iter().map(|a| a.lane);
            Ok(Road::of_lane_ids(lanes.clone().min().unwrap_or(1), lanes.max().unwrap_or(1)))
        }
    }
}

/// The plan's points (feet, y from `y0` metres) for the agent `ego` of `scene`.
pub(super) fn points_of(input: &PlanInput, scene: &Scene, ego: u32, road: &Road, y0: f64) -> Result<Vec<[f32; 2]>> {
    let agent = scene.index_of(ego).map(|i| &scene.agents[i]).ok_or_else(|| Error::invalid(format!("the plan's ego {ego} is not in the scene")))?;
    let spec = match *input {
        PlanInput::Points { ref points } => PlanSpec::Points(points.iter().map(|&p| ft(p, y0)).collect()),
        PlanInput::Recorded if agent.fut.is_empty() => {
            return Err(Error::invalid(format!("plan \"recorded\": agent {ego} has no recorded future in the scene (its `future`)")))
        }
        PlanInput::Recorded => PlanSpec::Points(agent.fut.clone()),
        PlanInput::KeepLane { duration_s } => PlanSpec::KeepLane { duration_s: duration_s.unwrap_or(crate::policy::maneuver::KEEP_LANE_S) },
        PlanInput::LaneChange { direction, duration_s } => {
            let side = if direction == Direction::Left { Side::Left } else { Side::Right };
            PlanSpec::LaneChange { side, duration_s: duration_s.unwrap_or(LANE_CHANGE_S) }
        }
        PlanInput::Brake { accel_mps2 } => PlanSpec::Brake { mps2: accel_mps2.unwrap_or(BRAKE_DEFAULT_MPS2) },
        PlanInput::SpeedUp { accel_mps2 } => PlanSpec::SpeedUp { mps2: accel_mps2.unwrap_or(SPEED_UP_DEFAULT_MPS2) },
        PlanInput::Drag { end, mid } => PlanSpec::Drag { end: ft(end, y0), mid: mid.map(|m| ft(m, y0)) },
    };
    spec.points(agent, road)
}
