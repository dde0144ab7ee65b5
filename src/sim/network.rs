//! The two NGSIM sites as SUMO plain-XML networks (nodes, edges, connections).
//!
//! The road is straight along SUMO's x axis, so NGSIM's road-following frame is the
//! network's own: Local_Y = x (the study area starts at x = 0) and Local_X = -y (the median
//! edge is y = 0; SUMO spreads an edge's lanes to the right of its line). netconvert runs with
//! `--offset.disable-normalization` so these coordinates survive into the simulation.
//!
//! Each [`Section`] is one edge. Lanes sit in *slots*, 12 ft wide, numbered from the median
//! (slot 1) to the right, and lanes of consecutive sections in the same slot are connected:
//! that rule is the whole topology. A lane whose slot the next section lacks ends there (an
//! acceleration lane), so its vehicles must change lanes before its end.

use std::fmt::Write as _;

use crate::error::{Error, Result};

/// NGSIM works in feet, SUMO in metres (f64: SUMO's coordinates).
pub const M_PER_FT: f64 = crate::units::M_PER_FT_F64;
/// NGSIM's lanes are about 12 ft wide; the project's API assumes 12 ft lanes from x = 0.
pub const LANE_WIDTH_M: f64 = crate::units::LANE_WIDTH_FT as f64 * M_PER_FT;

/// NGSIM's road-following frame of a SUMO position: (Local_X, Local_Y) in feet.
pub fn local_ft(x_m: f64, y_m: f64) -> (f64, f64) {
    (-y_m / M_PER_FT, x_m / M_PER_FT)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
/// The NGSIM sites `mfrbp simulate` can build.
pub enum Site {
    /// US-101 (Hollywood Freeway): five lanes, an on-ramp and an off-ramp joined by an
    /// auxiliary lane, 2,100 ft studied.
    Us101,
    /// I-80 (Emeryville): six lanes, the median one an HOV lane, and an on-ramp whose
    /// acceleration lane ends in the study area, 1,650 ft studied.
    I80,
}

impl Site {
    /// Both sites.
    pub const ALL: [Site; 2] = [Site::Us101, Site::I80];

    /// NGSIM's `Location` value.
    pub fn location(self) -> &'static str {
        match self {
            Site::Us101 => "us-101",
            Site::I80 => "i-80",
        }
    }

    /// `us101` / `i80`, as the command line and file names spell it.
    pub fn name(self) -> &'static str {
        match self {
            Site::Us101 => "us101",
            Site::I80 => "i80",
        }
    }

    /// The site named `s` (`us101`, `i80`; case, dashes and spaces ignored).
    pub fn parse(s: &str) -> Result<Site> {
        let key = s.trim().to_ascii_lowercase().replace(['-', '_', ' '], "");
        Site::ALL.into_iter().find(|site| site.name() == key).ok_or_else(|| Error::invalid(format!("unknown site {s:?}: expected us101 or i80")))
    }

    /// Epoch ms of frame 0: the start of the site's first NGSIM period (US-101 2005-06-15
    /// 07:50 PDT, I-80 2005-04-13 16:00 PDT), so clocks read like the real recordings'.
    pub fn start_ms(self) -> i64 {
        match self {
            Site::Us101 => 1_118_847_000_000,
            Site::I80 => 1_113_433_200_000,
        }
    }

    /// The site's road: its sections and study area.
    pub fn road(self) -> Road {
        match self {
            Site::Us101 => us101(),
            Site::I80 => i80(),
        }
    }
}

/// One edge of the network.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// SUMO edge id.
    pub id: &'static str,
    /// Extent along the road (Local_Y, metres).
    pub from_m: f64,
    /// End along the road (Local_Y, metres).
    pub to_m: f64,
    /// Slot of SUMO lane 0 (the rightmost); lane i is in slot `right_slot - i`.
    pub right_slot: u8,
    /// NGSIM Lane_ID of each lane, from SUMO index 0 (rightmost) leftwards.
    pub lanes: &'static [u8],
    /// Speed limit, m/s.
    pub speed_mps: f64,
    /// Inside the study area: its vehicles are written out.
    pub study: bool,
}

impl Section {
    /// The slot (12 ft wide, numbered from the median, slot 1) of SUMO lane `index`.
    pub fn slot(&self, index: usize) -> u8 {
        self.right_slot - index as u8
    }
    fn index_of_slot(&self, slot: u8) -> Option<usize> {
        (slot <= self.right_slot && (self.right_slot - slot) < self.lanes.len() as u8).then(|| (self.right_slot - slot) as usize)
    }
    fn left_slot(&self) -> u8 {
        self.slot(self.lanes.len() - 1)
    }
}

/// A site's road: its sections and the study area they cover.
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    /// The site it is.
    pub site: Site,
    /// Length of the study area (Local_Y from 0), metres.
    pub study_m: f64,
    /// The sections (SUMO edges).
    pub sections: Vec<Section>,
    /// Slot-1 lanes only HOV vehicles and motorcycles may use (I-80's median lane).
    pub hov_median: bool,
}

impl Road {
    /// The section with SUMO edge id `id`.
    pub fn section(&self, id: &str) -> Option<&Section> {
        self.sections.iter().find(|s| s.id == id)
    }

    /// Whether a vehicle on `sumo_lane` with its front at `x_m` is inside the study area.
    pub fn in_study(&self, sumo_lane: &str, x_m: f64) -> bool {
        let edge = sumo_lane.rsplit_once('_').map_or(sumo_lane, |(e, _)| e);
        self.section(edge).is_some_and(|s| s.study) && (0.0..=self.study_m).contains(&x_m)
    }

    /// NGSIM Lane_ID of a SUMO lane id (`edge_index`, index 0 = the rightmost lane).
    pub fn ngsim_lane(&self, sumo_lane: &str) -> Result<u8> {
        let bad = || Error::invalid(format!("lane {sumo_lane:?} is not a lane of the generated {} road", self.site.name()));
        let (edge, index) = sumo_lane.rsplit_once('_').ok_or_else(bad)?;
        let index: usize = index.parse().map_err(|_| bad())?;
        self.section(edge).and_then(|s| s.lanes.get(index)).copied().ok_or_else(bad)
    }

    /// The study-area edges, one `edge:ID` a line, as SUMO's `--fcd-output.filter-edges.input-file` reads them.
    pub fn study_edges(&self) -> String {
        self.sections.iter().filter(|s| s.study).map(|s| format!("edge:{}\n", s.id)).collect()
    }

    /// Distinct section ends along the road, each one node.
    fn node_xs(&self) -> Vec<f64> {
        let mut xs: Vec<f64> = self.sections.iter().flat_map(|s| [s.from_m, s.to_m]).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        xs
    }

    /// The nodes file: one node per section end, its shape a line across the lanes that
    /// meet there, so that edges end exactly at it (no junction area to jump over).
    pub fn nodes_xml(&self) -> String {
        let mut out = String::from("<nodes>\n");
        for (i, x) in self.node_xs().into_iter().enumerate() {
            let slots = self.sections.iter().filter(|s| s.from_m == x || s.to_m == x).map(|s| s.right_slot).max().unwrap_or(1);
            let bottom = -(slots as f64) * LANE_WIDTH_M;
            writeln!(out, r#"  <node id="n{i}" x="{x:.2}" y="0.00" shape="{x:.2},0.00 {x:.2},{bottom:.2}"/>"#).unwrap();
        }
        out.push_str("</nodes>\n");
        out
    }

    fn node_id(&self, x: f64) -> String {
        let i = self.node_xs().iter().position(|&n| n == x).expect("every section end is a node");
        format!("n{i}")
    }

    /// The edges file. An edge whose lanes do not start at the median (a ramp) gets an
    /// explicit shape: SUMO's edge line is the left border of its leftmost lane.
    pub fn edges_xml(&self) -> String {
        let mut out = String::from("<edges>\n");
        for s in &self.sections {
            write!(
                out,
                r#"  <edge id="{}" from="{}" to="{}" numLanes="{}" speed="{:.2}" width="{LANE_WIDTH_M:.4}""#,
                s.id,
                self.node_id(s.from_m),
                self.node_id(s.to_m),
                s.lanes.len(),
                s.speed_mps
            )
            .unwrap();
            let left = s.left_slot();
            if left != 1 {
                let y = -((left - 1) as f64) * LANE_WIDTH_M;
                write!(out, r#" shape="{:.2},{y:.2} {:.2},{y:.2}""#, s.from_m, s.to_m).unwrap();
            }
            match s.index_of_slot(1).filter(|_| self.hov_median) {
                Some(i) => write!(out, ">\n    <lane index=\"{i}\" allow=\"hov motorcycle\"/>\n  </edge>\n").unwrap(),
                None => out.push_str("/>\n"),
            }
        }
        out.push_str("</edges>\n");
        out
    }

    /// The connections file: same-slot lanes of consecutive sections. netconvert adds
    /// none of its own between edges that share a node but no slot (the main road and a
    /// ramp beside it), as the SUMO tests check.
    pub fn connections_xml(&self) -> String {
        let mut out = String::from("<connections>\n");
        for a in &self.sections {
            for b in self.sections.iter().filter(|b| b.from_m == a.to_m) {
                for i in 0..a.lanes.len() {
                    if let Some(j) = b.index_of_slot(a.slot(i)) {
                        writeln!(out, r#"  <connection from="{}" to="{}" fromLane="{i}" toLane="{j}"/>"#, a.id, b.id).unwrap();
                    }
                }
            }
        }
        out.push_str("</connections>\n");
        out
    }
}

/// Metres of road before the study area, where vehicles enter and settle.
const APPROACH_M: f64 = 400.0;
/// Free-flow speed limit, 65 mph.
const FREEWAY_MPS: f64 = 29.06;

fn section(id: &'static str, from_m: f64, to_m: f64, right_slot: u8, lanes: &'static [u8], speed_mps: f64, study: bool) -> Section {
    Section { id, from_m, to_m, right_slot, lanes, speed_mps, study }
}

/// US-101 as NGSIM's lane map has it: lanes 1-5; right of lane 5 the on-ramp (7) to Local_Y
/// 620.8 ft, the auxiliary lane (6) to 1,325.3 ft, the off-ramp (8) after it.
///
/// Beyond the study area the traffic meets a bottleneck (the real site's downstream
/// congestion): a slower stretch whose queue spills back into the study area. The median
/// lane splits off there as a slower branch of its own, so that lane 1 queues on its own
/// and is the slowest lane, as in the 07:50 data.
fn us101() -> Road {
    const MAIN: &[u8] = &[5, 4, 3, 2, 1];
    const WEAVE: &[u8] = &[6, 5, 4, 3, 2, 1];
    let (merge, diverge, end) = (189.2, 404.0, 640.0);
    Road {
        site: Site::Us101,
        study_m: end,
        hov_median: false,
        sections: vec![
            section("approach", -APPROACH_M, 0.0, 5, MAIN, FREEWAY_MPS, false),
            section("ramp_approach", -APPROACH_M, 0.0, 6, &[7], 20.0, false),
            section("main_up", 0.0, merge, 5, MAIN, FREEWAY_MPS, true),
            section("onramp", 0.0, merge, 6, &[7], 20.0, true),
            section("weave", merge, diverge, 6, WEAVE, FREEWAY_MPS, true),
            section("main_down", diverge, end, 5, MAIN, FREEWAY_MPS, true),
            section("offramp", diverge, end, 6, &[8], 20.0, true),
            section("downstream", end, 700.0, 5, MAIN, FREEWAY_MPS, false),
            section("offramp_exit", end, 900.0, 6, &[8], 20.0, false),
            section("bottleneck", 700.0, 1000.0, 5, &[5, 4, 3, 2], 13.0, false),
            section("left_branch", 700.0, 1000.0, 1, &[1], 6.0, false),
            section("exit", 1000.0, 1300.0, 5, &[5, 4, 3, 2], FREEWAY_MPS, false),
        ],
    }
}

/// I-80 as NGSIM's lane map has it: lanes 1 (HOV) to 6, and the on-ramp (7) right of lane 6
/// that runs beside the freeway, then becomes an acceleration lane and ends. A slower
/// stretch downstream makes the queue; the HOV lane, with fewer vehicles, moves faster.
fn i80() -> Road {
    const MAIN: &[u8] = &[6, 5, 4, 3, 2, 1];
    const MERGE: &[u8] = &[7, 6, 5, 4, 3, 2, 1];
    let (joins, ends, end) = (130.0, 250.0, 500.0);
    Road {
        site: Site::I80,
        study_m: end,
        hov_median: true,
        sections: vec![
            section("approach", -APPROACH_M, 0.0, 6, MAIN, FREEWAY_MPS, false),
            section("ramp_approach", -APPROACH_M, 0.0, 7, &[7], 15.0, false),
            section("main_up", 0.0, joins, 6, MAIN, FREEWAY_MPS, true),
            section("onramp", 0.0, joins, 7, &[7], 15.0, true),
            section("merge", joins, ends, 7, MERGE, FREEWAY_MPS, true),
            section("main_down", ends, end, 6, MAIN, FREEWAY_MPS, true),
            section("downstream", end, 560.0, 6, MAIN, FREEWAY_MPS, false),
            section("bottleneck", 560.0, 860.0, 6, MAIN, 7.0, false),
            section("exit", 860.0, 1160.0, 6, MAIN, FREEWAY_MPS, false),
        ],
    }
}
