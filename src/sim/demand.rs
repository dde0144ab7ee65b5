//! Who drives where: the vehicle types (sizes drawn like NGSIM's, driver parameters) and
//! the flows per route, as a SUMO route file.
//!
//! SUMO gives every vehicle of a type the same size, so sizes are drawn here: a
//! `vTypeDistribution` of many types, each with its own length and width (what SUMO's
//! `createVehTypeDistribution.py` does). SUMO draws a type per vehicle from it with its own
//! seeded generator.

use std::fmt::Write as _;

use super::network::Site;
use crate::rng::Rng;

/// NGSIM's v_Class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// v_Class 1.
    Motorcycle = 1,
    /// v_Class 2 (cars).
    Auto = 2,
    /// v_Class 3.
    Truck = 3,
}

/// One SUMO vehicle type and what the NGSIM writer needs of it.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleType {
    /// SUMO vType id.
    pub id: String,
    /// NGSIM class written.
    pub class: Class,
    /// Length, metres.
    pub length_m: f64,
    /// Width, metres.
    pub width_m: f64,
    /// SUMO's vClass `hov` (may use I-80's HOV lane); written as an auto.
    pub hov: bool,
    /// Desired time gap (Krauss' tau), s: drawn per type, as drivers differ.
    pub tau_s: f64,
    /// Chance that SUMO gives a vehicle this type.
    pub probability: f64,
}

/// Car-following (Krauss) parameters of one class.
#[derive(Debug, Clone, Copy)]
struct Driving {
    accel: f64,
    decel: f64,
    /// Mean and deviation of the desired time gap, s.
    tau: (f64, f64),
    min_gap_m: f64,
    /// Mean and deviation of the desired speed as a fraction of the limit.
    speed_factor: (f64, f64),
}

const CAR: Driving = Driving { accel: 1.5, decel: 4.0, tau: (1.25, 0.4), min_gap_m: 2.5, speed_factor: (1.0, 0.1) };
const TRUCK: Driving = Driving { accel: 0.9, decel: 4.0, tau: (1.7, 0.2), min_gap_m: 2.5, speed_factor: (0.95, 0.05) };
const MOTORCYCLE: Driving = Driving { accel: 2.3, decel: 4.8, tau: (1.1, 0.2), min_gap_m: 1.5, speed_factor: (1.05, 0.1) };

impl Class {
    fn driving(self) -> Driving {
        match self {
            Class::Auto => CAR,
            Class::Truck => TRUCK,
            Class::Motorcycle => MOTORCYCLE,
        }
    }
}

/// Krauss' driver imperfection (0 = perfect); US-101's and I-80's stop-and-go needs it.
const SIGMA: f64 = 0.5;
/// SL2015's lane-change eagerness. US rules: overtaking on the right is allowed (also
/// `--lanechange.overtake-right` on the sumo command line) and nobody keeps right. The
/// assertiveness (gaps accepted in dense traffic) sets the lane-change rate.
const LANE_CHANGE: &str =
    r#"laneChangeModel="SL2015" lcSpeedGain="2" lcSpeedGainRight="1" lcKeepRight="0" lcAssertive="3" latAlignment="center" maxSpeedLat="1""#;

/// Types drawn per class: enough that sizes look continuous.
const CAR_TYPES: usize = 40;
const TRUCK_TYPES: usize = 10;
const MOTORCYCLE_TYPES: usize = 3;

/// One route and its demand.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// SUMO flow id.
    pub id: &'static str,
    /// Section ids, in order.
    pub edges: &'static [&'static str],
    /// Vehicles per hour.
    pub veh_per_hour: f64,
    /// SUMO's departLane: `free` (the emptiest), `best` (the route's), or a lane index.
    pub depart_lane: &'static str,
}

/// A site's traffic: the flows and the drawn vehicle types.
#[derive(Debug, Clone, PartialEq)]
pub struct Demand {
    /// The routes and their demand.
    pub flows: Vec<Flow>,
    /// The vehicle types drawn.
    pub types: Vec<VehicleType>,
}

/// Shares of the fleet (the rest are autos). NGSIM US-101 07:50: 3.8 % trucks.
const TRUCK_SHARE: f64 = 0.038;
const MOTORCYCLE_SHARE: f64 = 0.005;
/// Share of I-80's autos with two or more occupants, allowed in its HOV lane: enough that
/// the HOV lane carries a queue of its own, slower than free flow, as in the real data.
/// Tuned on the lane speeds of the I-80 follower tracks here (3 min, seed 1; real lane 1 /
/// 2 / 3: 13.19 / 7.59 / 8.16 m/s): 0.3 gave 10.53 / 8.73 / 8.94, 0.2 gave 20.17 (free
/// flow) / 8.14 / 7.87, 0.25 gives 13.09 / 8.45 / 8.33.
pub const I80_HOV_SHARE: f64 = 0.25;

/// The mainline flows are above what the downstream bottleneck passes, so its queue reaches
/// back through the study area to the entry, where the demand waits (and is dropped after
/// `--max-depart-delay`): the study area sits in the queue.
fn us101_flows() -> Vec<Flow> {
    const THROUGH: &[&str] = &["approach", "main_up", "weave", "main_down", "downstream", "bottleneck", "exit"];
    const EXIT: &[&str] = &["approach", "main_up", "weave", "offramp", "offramp_exit"];
    const ENTER: &[&str] = &["ramp_approach", "onramp", "weave", "main_down", "downstream", "bottleneck", "exit"];
    const RAMP_TO_RAMP: &[&str] = &["ramp_approach", "onramp", "weave", "offramp", "offramp_exit"];
    const LEFT: &[&str] = &["approach", "main_up", "weave", "main_down", "downstream", "left_branch"];
    vec![
        Flow { id: "through", edges: THROUGH, veh_per_hour: 7600.0, depart_lane: "free" },
        // Bound for the slow left branch: they start in lane 1 (SUMO index 4) and stay.
        Flow { id: "left", edges: LEFT, veh_per_hour: 1800.0, depart_lane: "4" },
        Flow { id: "exit", edges: EXIT, veh_per_hour: 300.0, depart_lane: "free" },
        Flow { id: "enter", edges: ENTER, veh_per_hour: 300.0, depart_lane: "best" },
        Flow { id: "ramp_to_ramp", edges: RAMP_TO_RAMP, veh_per_hour: 100.0, depart_lane: "best" },
    ]
}

fn i80_flows() -> Vec<Flow> {
    const THROUGH: &[&str] = &["approach", "main_up", "merge", "main_down", "downstream", "bottleneck", "exit"];
    const ENTER: &[&str] = &["ramp_approach", "onramp", "merge", "main_down", "downstream", "bottleneck", "exit"];
    vec![
        Flow { id: "through", edges: THROUGH, veh_per_hour: 11000.0, depart_lane: "free" },
        Flow { id: "enter", edges: ENTER, veh_per_hour: 700.0, depart_lane: "best" },
    ]
}

/// A desired time gap around the class' mean (half to twice it): the spread of drivers
/// gives the long tail of real time headways.
fn tau(rng: &mut Rng, class: Class) -> f64 {
    let (mean, sd) = class.driving().tau;
    normal(rng, mean, sd, 0.5 * mean, 2.0 * mean)
}

/// A normal draw (Box-Muller), clamped to `lo..=hi` and rounded to 0.01 as the route file
/// writes it, so that the NGSIM writer's sizes are SUMO's.
fn normal(rng: &mut Rng, mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
    let u1 = 1.0 - rng.uniform() as f64; // in (0, 1]
    let u2 = rng.uniform() as f64;
    let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
    ((mean + sd * z).clamp(lo, hi) * 100.0).round() / 100.0
}

impl Demand {
    /// The site's demand with vehicle sizes drawn from `seed`: NGSIM US-101's autos are
    /// 15.9 +- 2.1 ft long and 6.5 +- 1.0 ft wide, its trucks 35 +- 14 ft by 8.3 ft.
    pub fn of(site: Site, seed: u64) -> Demand {
        let (flows, hov_share) = match site {
            Site::Us101 => (us101_flows(), 0.0),
            Site::I80 => (i80_flows(), I80_HOV_SHARE),
        };
        let mut rng = Rng::new(seed);
        let mut types = Vec::new();
        let autos = 1.0 - TRUCK_SHARE - MOTORCYCLE_SHARE;
        for k in 0..CAR_TYPES {
            let (length_m, width_m) = (normal(&mut rng, 4.85, 0.64, 3.5, 6.5), normal(&mut rng, 1.98, 0.3, 1.5, 2.5));
            // With an HOV lane every other auto type is an HOV type, so sizes do not depend
            // on occupancy.
            let hov = hov_share > 0.0 && k % 2 == 1;
            let share = match (hov_share > 0.0, hov) {
                (false, _) => 1.0 / CAR_TYPES as f64,
                (true, true) => hov_share / (CAR_TYPES / 2) as f64,
                (true, false) => (1.0 - hov_share) / (CAR_TYPES / 2) as f64,
            };
            let tau_s = tau(&mut rng, Class::Auto);
            types.push(VehicleType { id: format!("auto{k}"), class: Class::Auto, length_m, width_m, hov, tau_s, probability: autos * share });
        }
        for k in 0..TRUCK_TYPES {
            let (length_m, width_m) = (normal(&mut rng, 10.8, 4.1, 6.5, 20.0), normal(&mut rng, 2.5, 0.1, 2.3, 2.6));
            let (tau_s, probability) = (tau(&mut rng, Class::Truck), TRUCK_SHARE / TRUCK_TYPES as f64);
            types.push(VehicleType { id: format!("truck{k}"), class: Class::Truck, length_m, width_m, hov: false, tau_s, probability });
        }
        for k in 0..MOTORCYCLE_TYPES {
            let (length_m, width_m) = (normal(&mut rng, 2.2, 0.2, 1.8, 2.6), normal(&mut rng, 0.8, 0.1, 0.6, 1.0));
            let (tau_s, probability) = (tau(&mut rng, Class::Motorcycle), MOTORCYCLE_SHARE / MOTORCYCLE_TYPES as f64);
            let id = format!("motorcycle{k}");
            types.push(VehicleType { id, class: Class::Motorcycle, length_m, width_m, hov: false, tau_s, probability });
        }
        Demand { flows, types }
    }

    /// The route file: the type distribution, one route and one flow per [`Flow`], from 0
    /// to `end_s`.
    pub fn routes_xml(&self, end_s: f64) -> String {
        let mut out = String::from("<routes>\n  <vTypeDistribution id=\"fleet\">\n");
        for t in &self.types {
            let d = t.class.driving();
            let vclass = match t.class {
                Class::Auto if t.hov => "hov",
                Class::Auto => "passenger",
                Class::Truck => "truck",
                Class::Motorcycle => "motorcycle",
            };
            writeln!(
                out,
                r#"    <vType id="{}" vClass="{vclass}" probability="{:.6}" length="{:.2}" width="{:.2}" carFollowModel="Krauss" minGap="{}" accel="{}" decel="{}" sigma="{SIGMA}" tau="{:.2}" speedFactor="normc({},{},0.6,1.4)" {LANE_CHANGE}/>"#,
                t.id,
                t.probability,
                t.length_m,
                t.width_m,
                d.min_gap_m,
                d.accel,
                d.decel,
                t.tau_s,
                d.speed_factor.0,
                d.speed_factor.1,
            )
            .unwrap();
        }
        out.push_str("  </vTypeDistribution>\n");
        for f in &self.flows {
            writeln!(out, r#"  <route id="{}" edges="{}"/>"#, f.id, f.edges.join(" ")).unwrap();
        }
        for f in &self.flows {
            writeln!(
                out,
                r#"  <flow id="{0}" route="{0}" type="fleet" begin="0" end="{end_s:.1}" vehsPerHour="{1}" departLane="{2}" departSpeed="max"/>"#,
                f.id, f.veh_per_hour, f.depart_lane
            )
            .unwrap();
        }
        out.push_str("</routes>\n");
        out
    }
}
