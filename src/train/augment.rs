//! Augmentation and regularisation of training batches: left-right mirrored scenes and
//! dropout masks, both drawn from the run's seeded generator.

use candle_core::Tensor;

use crate::error::Result;
use crate::ngsim::Scene;
use crate::rng::Rng;

/// The scene mirrored left-right: lateral positions negated, lanes renumbered from the other
/// side, left and right lane changes swapped. Vehicle kinematics are symmetric; the road is
/// not quite (ramps are on the right), which is why this is measured, not assumed.
pub fn mirror(scene: &Scene) -> Result<Scene> {
    // lane -> lo + hi - lane keeps the scene's lane range, so mirroring twice is the identity.
    let lo = scene.agents.iter().map(|a| a.lane).min().unwrap_or(1);
    let hi = scene.agents.iter().map(|a| a.lane).max().unwrap_or(1);
    let flip = |p: &[f32; 2]| [-p[0], p[1]];
    let agents = scene
        .agents
        .iter()
        .map(|a| {
            let mut m = a.clone();
            m.lane = lo + hi - a.lane;
            m.hist = a.hist.map(|p| flip(&p));
            m.fut = a.fut.iter().map(flip).collect();
            m.maneuver = a.maneuver.map(|mut v| {
                v.lat = [0, 2, 1][v.lat as usize];
                v
            });
            m
        })
        .collect();
    Scene::new(scene.frame, agents)
}

/// Inverted dropout of a shard's rows (B, D): each value kept with probability 1 - p and
/// scaled by 1 / (1 - p). Row r's mask comes from a generator seeded by `seed` and its index
/// in the batch (`first_row + r`), so the masks do not depend on how the batch is cut into
/// shards, and a resumed run (the seed drawn from the run's generator) repeats them.
pub(super) fn dropout_mask(xs: &Tensor, p: f64, seed: u64, first_row: usize) -> Result<Tensor> {
    let keep = 1.0 / (1.0 - p) as f32;
    let (rows, width) = xs.dims2()?;
    let mut mask = Vec::with_capacity(rows * width);
    for r in 0..rows {
        let mut rng = Rng::new(seed ^ ((first_row + r) as u64).wrapping_mul(0xd6e8_feb8_6659_fd93));
        mask.extend((0..width).map(|_| if (rng.uniform() as f64) < p { 0.0 } else { keep }));
    }
    Ok((xs * Tensor::from_vec(mask, (rows, width), xs.device())?)?)
}
