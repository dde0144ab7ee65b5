//! A plan's risk, as the page's risk panel shows it: against the others' predicted means
//! (in a planning-aware prediction, their answers to the plan), the smallest predicted gap
//! between the ego's footprint and another's, the smallest time to collision, and every
//! overlap. Footprints are length x width from the front centre (NGSIM's convention), as the
//! reactive step's overlaps ([`crate::policy::reactive::footprints_overlap`]); metres, the
//! scene's road-following frame.

use serde::{Deserialize, Serialize};

use super::{OverlapOutput, SceneInput};
use crate::error::{Error, Result};
use crate::policy::reactive::{footprints_overlap, DEFAULT_LENGTH_FT, DEFAULT_WIDTH_FT};
use crate::units::{DT_S, FUT_LEN, M_PER_FT};

/// One agent's predicted mean, as `predict` returns it (other fields are ignored).
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct RiskAgent {
    /// The agent's vehicle id.
    pub id: u32,
    /// Up to 25 points at 5 Hz from t + 0.2 s, metres.
    pub mean: Vec<[f64; 2]>,
}

/// The ego's risk against the others (see the module's documentation).
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct RiskOutput {
    /// The smallest gap (m, bumper to bumper along the road) to a vehicle whose footprint
    /// shares the ego's lane corridor (they overlap laterally) at that time; 0 where they
    /// overlap; None when no vehicle ever shares it.
    pub min_gap_m: Option<f32>,
    /// With whom the smallest gap is.
    pub min_gap_with: Option<u32>,
    /// When it is (s after now).
    pub min_gap_t_s: Option<f32>,
    /// The smallest time to collision (s): at each step, that gap over the speed at which it
    /// closes (from the two means' last step); None when no gap ever closes.
    pub ttc_s: Option<f32>,
    /// With whom the smallest time to collision is.
    pub ttc_with: Option<u32>,
    /// When it is (s after now).
    pub ttc_t_s: Option<f32>,
    /// The others whose footprint meets the ego's, first when (pairs overlapping already now
    /// are left out, as in `overlaps`).
    pub overlaps: Vec<OverlapOutput>,
}

/// The risk of agent `ego`'s predicted mean against every other agent of `predictions`,
/// with the sizes and current positions of `scene`'s agents.
pub fn risk(scene: &SceneInput, predictions: &[RiskAgent], ego: u32) -> Result<RiskOutput> {
    let size = |id: u32| -> Result<((f32, f32), [f32; 2])> {
        let a = scene.agents.iter().find(|a| a.id == id).ok_or_else(|| Error::invalid(format!("risk: agent {id} is not in the scene")))?;
        let or = |v: Option<f32>, d: f32| v.filter(|v| *v > 0.0).unwrap_or(d * M_PER_FT);
        let now = *a.history.last().ok_or_else(|| Error::invalid(format!("risk: agent {id} has no history")))?;
        Ok(((or(a.length, DEFAULT_LENGTH_FT), or(a.width, DEFAULT_WIDTH_FT)), now))
    };
    let path = |p: &RiskAgent| -> Result<Vec<[f32; 2]>> {
        if p.mean.is_empty() || p.mean.len() > FUT_LEN || p.mean.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid(format!("risk: agent {}'s mean must be 1 to {FUT_LEN} finite points", p.id)));
        }
        Ok(p.mean.iter().map(|&[x, y]| [x as f32, y as f32]).collect())
    };
    let e = predictions.iter().find(|p| p.id == ego).ok_or_else(|| Error::invalid(format!("risk: no prediction of the ego {ego}")))?;
    let (es, e_now) = size(ego)?;
    let ep = path(e)?;
    let mut out = RiskOutput { min_gap_m: None, min_gap_with: None, min_gap_t_s: None, ttc_s: None, ttc_with: None, ttc_t_s: None, overlaps: Vec::new() };
    for o in predictions.iter().filter(|p| p.id != ego) {
        let (os, o_now) = size(o.id)?;
        let op = path(o)?;
        let n = ep.len().min(op.len());
        let overlapping_now = footprints_overlap(e_now, es, o_now, os);
        let mut met = false;
        for k in 0..n {
            let (a, b) = (ep[k], op[k]);
            let t_s = (k + 1) as f32 * DT_S;
            if !overlapping_now && !met && footprints_overlap(a, es, b, os) {
                met = true;
                out.overlaps.push(OverlapOutput { with: o.id, t_s });
            }
            if (a[0] - b[0]).abs() >= (es.1 + os.1) / 2.0 {
                continue; // not in the ego's lane corridor at this time
            }
            // Along the road: the other's rear to the ego's front (ahead), or the ego's rear to its front (behind).
            let ahead = b[1] >= a[1];
            let gap = if ahead { (b[1] - os.0) - a[1] } else { (a[1] - es.0) - b[1] }.max(0.0);
            if out.min_gap_m.is_none_or(|g| gap < g) {
                (out.min_gap_m, out.min_gap_with, out.min_gap_t_s) = (Some(gap), Some(o.id), Some(t_s));
            }
            // The speed at which the gap closes, over the last step (from now at the first).
            let (pa, pb) = if k == 0 { (e_now, o_now) } else { (ep[k - 1], op[k - 1]) };
            let closing = if ahead { (a[1] - pa[1]) - (b[1] - pb[1]) } else { (b[1] - pb[1]) - (a[1] - pa[1]) } / DT_S;
            if closing > 1e-3 {
                let ttc = gap / closing;
                if out.ttc_s.is_none_or(|t| ttc < t) {
                    (out.ttc_s, out.ttc_with, out.ttc_t_s) = (Some(ttc), Some(o.id), Some(t_s));
                }
            }
        }
    }
    out.overlaps.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::AgentInput;

    fn agent(id: u32, x: f32, y: f32) -> AgentInput {
        AgentInput { id, history: vec![[x, y]; 16], lane: None, length: Some(4.5), width: Some(1.8), future: None }
    }

    /// A straight path from `y` at `v` m/s, 25 points.
    fn line(id: u32, x: f64, y: f64, v: f64) -> RiskAgent {
        RiskAgent { id, mean: (1..=25).map(|k| [x, y + v * 0.2 * k as f64]).collect() }
    }

    #[test]
    fn gap_and_time_to_collision_against_the_vehicle_ahead() {
        // The ego at 20 m/s, 30 m behind one at 10 m/s in its lane; one beside it at its speed.
        let scene = SceneInput { agents: vec![agent(1, 0.0, 0.0), agent(2, 0.0, 30.0), agent(3, 3.7, 0.0)], frame: 0, lanes: None };
        let preds = [line(1, 0.0, 0.0, 20.0), line(2, 0.0, 30.0, 10.0), line(3, 3.7, 0.0, 20.0)];
        let r = risk(&scene, &preds, 1).unwrap();
        // The gap closes 2 m per step from 30 - 4.5 + 2 (the first step): 23.5 m at 0.2 s, 0 by 2.6 s.
        assert_eq!(r.min_gap_with, Some(2));
        assert_eq!(r.min_gap_m, Some(0.0));
        let first = r.overlaps.first().expect("they meet");
        assert_eq!(first.with, 2);
        assert!((first.t_s - 2.6).abs() < 1e-5, "{first:?}");
        // At 0.2 s: 23.5 m closing at 10 m/s.
        assert_eq!(r.ttc_with, Some(2));
        assert!(r.ttc_s.unwrap() < 0.05, "the time to collision falls to 0 as they meet: {r:?}");
        assert!(r.overlaps.iter().all(|o| o.with != 3), "the vehicle beside never meets the ego");
    }

    #[test]
    fn no_vehicle_in_the_corridor_and_no_closing() {
        let scene = SceneInput { agents: vec![agent(1, 0.0, 0.0), agent(2, 0.0, 30.0), agent(3, 3.7, 5.0)], frame: 0, lanes: None };
        // The one ahead pulls away; the one beside stays beside.
        let preds = [line(1, 0.0, 0.0, 20.0), line(2, 0.0, 30.0, 25.0), line(3, 3.7, 5.0, 20.0)];
        let r = risk(&scene, &preds, 1).unwrap();
        assert_eq!(r.min_gap_with, Some(2));
        let gap = r.min_gap_m.unwrap();
        assert!((gap - (30.0 - 4.5 + 1.0)).abs() < 1e-4, "the smallest gap is the first step's: {gap}");
        assert_eq!((r.ttc_s, r.ttc_with), (None, None), "a gap that opens has no time to collision");
        assert!(r.overlaps.is_empty());
        let lone = risk(&scene, &preds[..1], 1).unwrap();
        assert_eq!((lone.min_gap_m, lone.ttc_s), (None, None));
        assert!(risk(&scene, &preds, 9).is_err(), "an ego without a prediction is refused");
    }
}
