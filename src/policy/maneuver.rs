//! Plans a user can give the planning ego: its given (e.g. recorded) points, or a maneuver
//! from its current state: keep lane, change lane, brake, speed up, or a path dragged to an
//! end point (and optionally through a midpoint). Feet, the scene's frame, 5 Hz from t + 0.2 s.
//!
//! The ego's current state is its position and CV's velocity (the mean of its last second).
//! Lateral moves follow a quintic from the current lateral position and velocity to rest on
//! the target lane's centre; speeds stay within [0, MAX_SPEED].

use crate::error::{Error, Result};
use crate::ngsim::Agent;
use crate::units::{DT_S, FUT_LEN, LANE_WIDTH_FT, M_PER_FT};

/// Braking decelerations a user may ask for, m/s^2: gentle to an emergency stop on dry road (0.8 g).
pub const BRAKE_MPS2: (f32, f32) = (0.5, 8.0);
/// Accelerations of "speed up", m/s^2: gentle to a brisk car's at highway speed.
pub const SPEED_UP_MPS2: (f32, f32) = (0.5, 3.0);
/// Durations of a lateral move (lane change, settling on the lane centre), seconds.
pub const LATERAL_S: (f32, f32) = (1.0, 10.0);
/// No plan speeds up beyond this, m/s (144 km/h).
pub const MAX_SPEED_MPS: f32 = 40.0;
/// A plan's point may lie this far outside the road's outer lane edges (feet): a vehicle's
/// centre that close to the edge line is still on the road, lanes' edges being estimates.
pub const ROAD_MARGIN_FT: f32 = 3.0;
/// The training data's 99th percentile of braking averaged over 1 s (m/s^2): what `mfrbp stats`
/// prints for every file of `../shared/ngsim`, the shipped weights' data (a test checks it).
/// A plan braking harder asks the networks for something they never saw.
pub const DATA_DECEL_P99_MPS2: f32 = 2.0;

/// One line when `points` (the plan from `ego`'s position) brake harder, averaged over 1 s,
/// than the training data's 99th percentile; None otherwise.
pub fn plan_note(ego: &Agent, points: &[[f32; 2]]) -> Option<String> {
    let ys: Vec<f32> = std::iter::once(ego.position()[1]).chain(points.iter().map(|p| p[1])).collect();
    let strongest = crate::ngsim::stats::decelerations_1s(&ys, (1.0 / DT_S).round() as usize).fold(0.0f64, f64::max) as f32;
    (strongest > DATA_DECEL_P99_MPS2).then(|| {
        format!(
            "This plan brakes at {strongest:.1} m/s^2 (over 1 s); 99% of the training data brakes at most {DATA_DECEL_P99_MPS2:.1}: the others' answers there come from the reactive step's car following, not from anything the networks saw."
        )
    })
}

/// Default duration of a lane change, seconds.
pub const LANE_CHANGE_S: f32 = 4.0;
/// Over how long the in-lane maneuvers (brake, speed up) settle on the lane centre, seconds.
pub const KEEP_LANE_S: f32 = 3.0;
/// The point a dragged midpoint is: t + 2.6 s, the middle one of 25.
pub const MID_POINT: usize = FUT_LEN / 2;
/// The horizon of a plan, seconds.
pub const HORIZON_S: f32 = FUT_LEN as f32 * DT_S;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
/// A side of the ego's lane.
pub enum Side {
    /// Towards lower Lane_IDs.
    Left,
    /// Towards higher Lane_IDs.
    Right,
}

/// What the ego is to do.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanSpec {
    /// These points (1 to 25); a shorter list is extended at the velocity of its last step.
    Points(Vec<[f32; 2]>),
    /// Hold the speed and settle on the own lane's centre over `duration_s`.
    KeepLane {
        /// Seconds.
        duration_s: f32,
    },
    /// Move to the centre of the adjacent lane on `side` over `duration_s`, holding the speed.
    LaneChange {
        /// Towards which lane.
        side: Side,
        /// Seconds.
        duration_s: f32,
    },
    /// Constant deceleration (m/s^2, within [`BRAKE_MPS2`]) down to a stop, settling on the lane centre.
    Brake {
        /// Deceleration, m/s^2.
        mps2: f32,
    },
    /// Constant acceleration (m/s^2, within [`SPEED_UP_MPS2`]) up to [`MAX_SPEED_MPS`], as `Brake`.
    SpeedUp {
        /// Acceleration, m/s^2.
        mps2: f32,
    },
    /// A smooth path from the current state to `end` at t + 5 s (the last point), through `mid`
    /// at t + 2.6 s (point [`MID_POINT`]).
    Drag {
        /// The point at t + 5 s, feet.
        end: [f32; 2],
        /// The point at t + 2.6 s, feet.
        mid: Option<[f32; 2]>,
    },
}

/// One lane's lateral extent (feet).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneSpan {
    /// NGSIM Lane_ID, 1 = leftmost.
    pub id: u8,
    /// Left edge, feet.
    pub left: f32,
    /// Centre, feet.
    pub center: f32,
    /// Right edge, feet.
    pub right: f32,
}

/// The road's lanes, left to right.
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    lanes: Vec<LaneSpan>,
}

impl Road {
    /// Checks the lanes (at least one, finite, left <= center <= right, unique ids) and sorts them left to right.
    pub fn new(mut lanes: Vec<LaneSpan>) -> Result<Road> {
        if lanes.is_empty() {
            return Err(Error::invalid("the road has no lanes"));
        }
        for l in &lanes {
            if !(l.left.is_finite() && l.center.is_finite() && l.right.is_finite() && l.left <= l.center && l.center <= l.right) {
                return Err(Error::invalid(format!(
                    "lane {}: expected finite left <= center <= right, got {:.2}, {:.2}, {:.2} m",
                    l.id,
                    l.left * M_PER_FT,
                    l.center * M_PER_FT,
                    l.right * M_PER_FT
                )));
            }
        }
        lanes.sort_by(|a, b| a.center.total_cmp(&b.center));
        let mut ids: Vec<u8> = lanes.iter().map(|l| l.id).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::invalid(format!("lane {} is given twice", w[0])));
        }
        Ok(Road { lanes })
    }

    /// NGSIM's 12 ft lanes from x = 0, for the lane ids `lo..=hi` (where no lanes are known).
    pub fn of_lane_ids(lo: u8, hi: u8) -> Road {
        let lanes = (lo.max(1)..=hi.max(lo.max(1)))
            .map(|id| {
                let left = (id - 1) as f32 * LANE_WIDTH_FT;
                LaneSpan { id, left, center: left + LANE_WIDTH_FT / 2.0, right: left + LANE_WIDTH_FT }
            })
            .collect();
        Road { lanes }
    }

    /// The lanes, left to right.
    pub fn lanes(&self) -> &[LaneSpan] {
        &self.lanes
    }

    /// The lane with NGSIM Lane_ID `id`.
    pub fn lane(&self, id: u8) -> Option<&LaneSpan> {
        self.lanes.iter().find(|l| l.id == id)
    }

    /// Whether a lateral position (feet) lies on the road, give or take [`ROAD_MARGIN_FT`].
    pub fn holds(&self, x: f32) -> bool {
        (self.lanes[0].left - ROAD_MARGIN_FT..=self.lanes[self.lanes.len() - 1].right + ROAD_MARGIN_FT).contains(&x)
    }

    /// "the road spans a to b m".
    fn extent(&self) -> String {
        format!("the road spans {:.2} to {:.2} m", self.lanes[0].left * M_PER_FT, self.lanes[self.lanes.len() - 1].right * M_PER_FT)
    }

    /// An error naming the first point (of a plan of agent `id`) off the road.
    pub fn check(&self, id: u32, points: &[[f32; 2]]) -> Result<()> {
        match points.iter().position(|p| !self.holds(p[0])) {
            Some(k) => Err(Error::invalid(format!(
                "plan of agent {id}: point {k} (t + {:.1} s) is off the road: x = {:.2} m, {}",
                (k + 1) as f32 * DT_S,
                points[k][0] * M_PER_FT,
                self.extent()
            ))),
            None => Ok(()),
        }
    }
}

/// Time of future step k (0-based): t + 0.2 s, ...
fn time(k: usize) -> f32 {
    (k + 1) as f32 * DT_S
}

/// A quintic from (x0, velocity v0, no acceleration) to rest at x1 after `duration` s; x1 beyond.
fn quintic(x0: f32, v0: f32, x1: f32, duration: f32) -> impl Fn(f32) -> f32 {
    let d = f64::from(duration);
    let c = polynomial(&[(0.0, 0, f64::from(x0)), (0.0, 1, f64::from(v0)), (0.0, 2, 0.0), (d, 0, f64::from(x1)), (d, 1, 0.0), (d, 2, 0.0)]);
    move |t| if t >= duration { x1 } else { eval_poly(&c, f64::from(t)) as f32 }
}

/// Positions along the road under a constant acceleration (ft/s^2) with the speed kept in [0, max].
fn longitudinal(y0: f32, v0: f32, accel: f32, max_speed: f32) -> impl Fn(f32) -> f32 {
    let v0 = v0.clamp(0.0, max_speed.max(v0));
    let limit = if accel > 0.0 { max_speed.max(v0) } else { 0.0 };
    let t_limit = if accel == 0.0 { f32::INFINITY } else { ((limit - v0) / accel).max(0.0) };
    move |t| {
        let tt = t.min(t_limit);
        y0 + v0 * tt + 0.5 * accel * tt * tt + limit * (t - tt)
    }
}

/// Solves the polynomial of degree n - 1 through the conditions (time, derivative order 0..=2, value).
fn polynomial(conditions: &[(f64, u32, f64)]) -> Vec<f64> {
    let n = conditions.len();
    let mut a = vec![vec![0.0f64; n + 1]; n];
    for (row, &(t, d, v)) in a.iter_mut().zip(conditions) {
        for (j, c) in row.iter_mut().take(n).enumerate() {
            let j = j as u32;
            *c = if j < d { 0.0 } else { (j - d + 1..=j).map(f64::from).product::<f64>() * t.powi((j - d) as i32) };
        }
        row[n] = v;
    }
    // Gaussian elimination with partial pivoting; the conditions are independent by construction.
    for col in 0..n {
        let p = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap_or(col);
        a.swap(col, p);
        let pivot = a[col].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot[col];
                row.iter_mut().zip(&pivot).skip(col).for_each(|(x, &q)| *x -= f * q);
            }
        }
    }
    (0..n).map(|i| a[i][n] / a[i][i]).collect()
}

fn eval_poly(c: &[f64], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * t + k)
}

impl PlanSpec {
    /// The plan's points for `ego` on `road` (1 to 25; only `Points` gives fewer), checked:
    /// finite, on the road, lanes that exist, accelerations within bounds, a dragged path that
    /// does not go backwards.
    pub fn points(&self, ego: &Agent, road: &Road) -> Result<Vec<[f32; 2]>> {
        let id = ego.id;
        let bad = |what: String| Error::invalid(format!("plan of agent {id}: {what}"));
        let p = ego.position();
        let v = super::cv::velocity_per_step(&ego.hist).map(|c| c / DT_S); // ft/s
        let max_speed = MAX_SPEED_MPS / M_PER_FT;
        let in_bounds = |name: &str, x: f32, (lo, hi): (f32, f32), unit: &str| {
            if x.is_finite() && (lo..=hi).contains(&x) {
                Ok(())
            } else {
                Err(bad(format!("{name} {x} {unit} is outside {lo} to {hi} {unit}")))
            }
        };
        let own_lane = || road.lane(ego.lane).ok_or_else(|| bad(format!("its lane {} is not on the road (lanes {})", ego.lane, lane_ids(road))));
        let lateral = |target: f32, duration: f32| quintic(p[0], v[0], target, duration);
        let pts: Vec<[f32; 2]> = match *self {
            PlanSpec::Points(ref pts) => {
                if pts.is_empty() || pts.len() > FUT_LEN {
                    return Err(bad(format!("{} points; expected 1 to {FUT_LEN}", pts.len())));
                }
                if let Some(k) = pts.iter().position(|q| !q[0].is_finite() || !q[1].is_finite()) {
                    return Err(bad(format!("point {k} is not finite")));
                }
                pts.clone()
            }
            PlanSpec::KeepLane { duration_s } => {
                in_bounds("duration", duration_s, LATERAL_S, "s")?;
                let x = lateral(own_lane()?.center, duration_s);
                let y = longitudinal(p[1], v[1], 0.0, max_speed);
                (0..FUT_LEN).map(|k| [x(time(k)), y(time(k))]).collect()
            }
            PlanSpec::LaneChange { side, duration_s } => {
                in_bounds("duration", duration_s, LATERAL_S, "s")?;
                let own = own_lane()?;
                let (target, word) = match side {
                    Side::Left => (own.id.checked_sub(1), "left"),
                    Side::Right => (own.id.checked_add(1), "right"),
                };
                let lane = target.and_then(|t| road.lane(t)).ok_or_else(|| {
                    bad(format!("there is no lane to the {word} of lane {} (lanes {}): a lane change {word} is not possible", own.id, lane_ids(road)))
                })?;
                let x = lateral(lane.center, duration_s);
                let y = longitudinal(p[1], v[1], 0.0, max_speed);
                (0..FUT_LEN).map(|k| [x(time(k)), y(time(k))]).collect()
            }
            PlanSpec::Brake { mps2 } | PlanSpec::SpeedUp { mps2 } => {
                let (name, bounds, sign) = match self {
                    PlanSpec::Brake { .. } => ("braking deceleration", BRAKE_MPS2, -1.0),
                    _ => ("acceleration", SPEED_UP_MPS2, 1.0),
                };
                in_bounds(name, mps2, bounds, "m/s^2")?;
                let x = lateral(own_lane()?.center, KEEP_LANE_S);
                let y = longitudinal(p[1], v[1], sign * mps2 / M_PER_FT, max_speed);
                (0..FUT_LEN).map(|k| [x(time(k)), y(time(k))]).collect()
            }
            PlanSpec::Drag { end, mid } => {
                for (name, q) in [("end", Some(end)), ("midpoint", mid)] {
                    if let Some(q) = q {
                        if !q[0].is_finite() || !q[1].is_finite() {
                            return Err(bad(format!("the dragged {name} is not finite")));
                        }
                        if !road.holds(q[0]) {
                            return Err(bad(format!("the dragged {name} is off the road: x = {:.2} m, {}", q[0] * M_PER_FT, road.extent())));
                        }
                    }
                }
                let axis = |c: usize| {
                    let mut cond = vec![(0.0, 0, f64::from(p[c])), (0.0, 1, f64::from(v[c])), (0.0, 2, 0.0), (f64::from(HORIZON_S), 0, f64::from(end[c]))];
                    cond.push((f64::from(HORIZON_S), 2, 0.0));
                    if let Some(m) = mid {
                        cond.push((f64::from(time(MID_POINT)), 0, f64::from(m[c])));
                    }
                    polynomial(&cond)
                };
                let (cx, cy) = (axis(0), axis(1));
                let pts: Vec<[f32; 2]> = (0..FUT_LEN).map(|k| [eval_poly(&cx, f64::from(time(k))) as f32, eval_poly(&cy, f64::from(time(k))) as f32]).collect();
                let mut prev = p[1];
                for (k, q) in pts.iter().enumerate() {
                    if q[1] < prev - 0.5 {
                        return Err(bad(format!("the dragged path goes backwards at point {k} (t + {:.1} s): drag the end further ahead", time(k))));
                    }
                    prev = q[1];
                }
                pts
            }
        };
        road.check(id, &pts)?;
        Ok(pts)
    }
}

fn lane_ids(road: &Road) -> String {
    road.lanes().iter().map(|l| l.id.to_string()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quintic_meets_its_boundary_conditions() {
        let (x0, v0, x1, d) = (2.0, 1.5, 14.0, 4.0);
        let f = quintic(x0, v0, x1, d);
        let h = 1e-3;
        assert!((f(0.0) - x0).abs() < 1e-5);
        assert!(((f(h) - f(0.0)) / h - v0).abs() < 1e-2);
        assert!((f(d) - x1).abs() < 1e-4 && (f(d - h) - x1).abs() < 1e-3);
        assert_eq!(f(d + 1.0), x1);
    }

    #[test]
    fn the_polynomial_meets_its_conditions() {
        let c = polynomial(&[(0.0, 0, 1.0), (0.0, 1, 2.0), (0.0, 2, 0.0), (5.0, 0, 30.0), (5.0, 2, 0.0), (2.5, 0, 12.0)]);
        assert!((eval_poly(&c, 0.0) - 1.0).abs() < 1e-9);
        assert!((eval_poly(&c, 5.0) - 30.0).abs() < 1e-9);
        assert!((eval_poly(&c, 2.5) - 12.0).abs() < 1e-9);
        assert!((c[1] - 2.0).abs() < 1e-9 && c[2].abs() < 1e-9);
    }

    #[test]
    fn a_plan_braking_beyond_the_data_gets_a_note() {
        let v = 20.0 / M_PER_FT * DT_S;
        let ego = Agent {
            id: 1,
            lane: 1,
            length: 15.0,
            width: 6.0,
            hist: std::array::from_fn(|k| [6.0, v * k as f32]),
            fut: Vec::new(),
            maneuver: None,
            split: None,
        };
        let road = Road::of_lane_ids(1, 2);
        let hard = PlanSpec::Brake { mps2: 6.0 }.points(&ego, &road).unwrap();
        let note = plan_note(&ego, &hard).expect("6 m/s^2 is beyond the data");
        assert!(note.contains("brakes at 6.0 m/s^2") && note.contains("at most 2.0"), "{note}");
        assert_eq!(plan_note(&ego, &PlanSpec::Brake { mps2: 1.5 }.points(&ego, &road).unwrap()), None);
        assert_eq!(plan_note(&ego, &PlanSpec::KeepLane { duration_s: 3.0 }.points(&ego, &road).unwrap()), None);
    }

    #[test]
    fn braking_stops_and_speeding_up_is_capped() {
        let y = longitudinal(0.0, 10.0, -5.0, 100.0);
        assert!((y(2.0) - 10.0).abs() < 1e-4 && (y(5.0) - 10.0).abs() < 1e-4, "stops after 2 s at 10 ft");
        let y = longitudinal(0.0, 90.0, 10.0, 100.0);
        assert!((y(1.0) - 95.0).abs() < 1e-3 && (y(3.0) - 295.0).abs() < 1e-3, "100 ft/s from 1 s on");
    }
}
