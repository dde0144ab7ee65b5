//! FCD steps -> the NGSIM CSV export (the 25 columns of [`crate::units::CSV_HEADER`]).
//!
//! Only vehicles in the study area are written, as NGSIM's cameras saw it. Frames are 10 Hz
//! from 1 at the end of the warm-up; Vehicle_IDs count from 1 in order of appearance; rows are
//! sorted by Vehicle_ID, then Frame_ID, as in the real files. Preceding, Following and the
//! headways are found per frame among the written vehicles of the same Lane_ID, as NGSIM
//! defines them (front bumper to front bumper; Time_Headway 9999.99 for a stopped follower).

use std::collections::HashMap;
use std::io::Write;

use super::demand::VehicleType;
use super::fcd::Step;
use super::network::{local_ft, Road, M_PER_FT};
use crate::error::{Error, Result};
use crate::units::CSV_HEADER;

/// NGSIM's value of Time_Headway when the follower stands still.
const STOPPED_HEADWAY_S: f32 = 9999.99;

#[derive(Debug, Clone, Copy)]
struct Out {
    frame: u32,
    /// Local_X, Local_Y, feet.
    x: f32,
    y: f32,
    speed: f32,
    acc: f32,
    lane: u8,
    preceding: u32,
    following: u32,
    space: f32,
    time: f32,
}

/// Collects steps and writes them as NGSIM rows.
pub struct NgsimWriter<'a> {
    road: &'a Road,
    types: HashMap<&'a str, &'a VehicleType>,
    /// Simulation time of frame 1.
    first_s: f64,
    ids: HashMap<String, u32>,
    /// Per Vehicle_ID - 1: its type and rows, in frame order.
    tracks: Vec<(&'a VehicleType, Vec<Out>)>,
    frames: u32,
}

impl<'a> NgsimWriter<'a> {
    /// Steps before `first_s` (the warm-up) are dropped.
    pub fn new(road: &'a Road, types: &'a [VehicleType], first_s: f64) -> Self {
        NgsimWriter { road, types: types.iter().map(|t| (t.id.as_str(), t)).collect(), first_s, ids: HashMap::new(), tracks: Vec::new(), frames: 0 }
    }

    /// Vehicles seen so far.
    pub fn vehicles(&self) -> usize {
        self.tracks.len()
    }
    /// Rows (vehicle frames) collected so far.
    pub fn rows(&self) -> u64 {
        self.tracks.iter().map(|(_, t)| t.len() as u64).sum()
    }
    /// Frames written so far (the last Frame_ID).
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Adds one step (steps must come in time order, 0.1 s apart).
    pub fn push(&mut self, step: &Step) -> Result<()> {
        let k = ((step.time - self.first_s) * 10.0).round();
        if k < 0.0 {
            return Ok(());
        }
        let frame = k as u32 + 1;
        if frame <= self.frames {
            return Err(Error::invalid(format!("FCD step at {:.2} s gives frame {frame} again: SUMO must run with --step-length 0.1", step.time)));
        }
        self.frames = frame;
        // (vehicle index, row) of this frame, for the neighbour search.
        let mut now: Vec<(usize, Out)> = Vec::with_capacity(step.vehicles.len());
        for v in step.vehicles.iter().filter(|v| self.road.in_study(&v.lane, v.x)) {
            let lane = self.road.ngsim_lane(&v.lane)?;
            let (x, y) = local_ft(v.x, v.y);
            let id = match self.ids.get(&v.id) {
                Some(&id) => id,
                None => {
                    let t = self
                        .types
                        .get(v.vehicle_type.as_str())
                        .ok_or_else(|| Error::invalid(format!("vehicle {}: type {:?} is not one of the generated types", v.id, v.vehicle_type)))?;
                    self.tracks.push((t, Vec::new()));
                    self.ids.insert(v.id.clone(), self.tracks.len() as u32);
                    self.tracks.len() as u32
                }
            };
            let row = Out {
                frame,
                x: x as f32,
                y: y as f32,
                speed: (v.speed / M_PER_FT) as f32,
                acc: (v.acceleration / M_PER_FT) as f32,
                lane,
                preceding: 0,
                following: 0,
                space: 0.0,
                time: 0.0,
            };
            now.push((id as usize - 1, row));
        }
        // Per lane, front to back: each vehicle's preceding is the one before it.
        now.sort_by(|a, b| a.1.lane.cmp(&b.1.lane).then(b.1.y.total_cmp(&a.1.y)));
        for i in 1..now.len() {
            let (lead, follow) = (now[i - 1], now[i]);
            if lead.1.lane != follow.1.lane {
                continue;
            }
            let space = lead.1.y - follow.1.y;
            let f = &mut now[i].1;
            f.preceding = lead.0 as u32 + 1;
            f.space = space;
            f.time = if f.speed > 0.0 { space / f.speed } else { STOPPED_HEADWAY_S };
            now[i - 1].1.following = follow.0 as u32 + 1;
        }
        for (v, row) in now {
            self.tracks[v].1.push(row);
        }
        Ok(())
    }

    /// Writes the header and every row; returns the rows written.
    pub fn write_csv(&self, mut out: impl Write) -> std::io::Result<u64> {
        let location = self.road.site.location();
        let start_ms = self.road.site.start_ms();
        writeln!(out, "{CSV_HEADER}")?;
        let mut rows = 0u64;
        for (v, (t, track)) in self.tracks.iter().enumerate() {
            let id = v + 1;
            let (length, width, class) = (t.length_m / M_PER_FT, t.width_m / M_PER_FT, t.class as u8);
            for r in track {
                // Global_X/Y: the network's own coordinates, in feet.
                writeln!(
                    out,
                    "{id},{},{},{},{:.3},{:.3},{:.3},{:.3},{length:.1},{width:.1},{class},{:.2},{:.2},{},,,,,,,{},{},{:.2},{:.2},{location}",
                    r.frame,
                    track.len(),
                    start_ms + 100 * r.frame as i64,
                    r.x,
                    r.y,
                    r.y,
                    -r.x,
                    r.speed,
                    r.acc,
                    r.lane,
                    r.preceding,
                    r.following,
                    r.space,
                    r.time,
                )?;
            }
            rows += track.len() as u64;
        }
        Ok(rows)
    }
}
