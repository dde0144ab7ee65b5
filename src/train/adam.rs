//! Adam with global gradient-norm clipping, whose state can be saved and restored so that
//! a resumed run continues exactly as an uninterrupted one.

use std::collections::HashMap;

use candle_core::{backprop::GradStore, Result, Tensor, Var};
use rayon::prelude::*;

/// Adam (AdamW with a weight decay) over named variables in a fixed order.
pub struct Adam {
    vars: Vec<(String, Var)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Updates done (the bias corrections' exponent).
    pub step: u64,
    /// The learning rate.
    pub lr: f64,
    /// Decoupled weight decay (AdamW) of the weight matrices; biases are not decayed.
    pub weight_decay: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
}

impl Adam {
    /// `vars` in a fixed order (sorted by name by the caller).
    pub fn new(vars: Vec<(String, Var)>, lr: f64) -> Result<Self> {
        let zeros = |v: &Var| v.as_tensor().zeros_like();
        let m = vars.iter().map(|(_, v)| zeros(v)).collect::<Result<_>>()?;
        let v = vars.iter().map(|(_, v)| zeros(v)).collect::<Result<_>>()?;
        Ok(Adam { vars, m, v, step: 0, lr, weight_decay: 0.0, beta1: 0.9, beta2: 0.999, eps: 1e-8 })
    }

    /// One update from the gradients of a step's shards (summed in their order: the
    /// gradient of the shards' summed loss); they are scaled so that their global norm is at
    /// most `clip`. The variables are updated in parallel on `pool` (each on its own, so the
    /// result does not depend on the pool's size). Returns the norm before clipping.
    pub fn step(&mut self, shards: &[GradStore], clip: f64, pool: &rayon::ThreadPool) -> Result<f64> {
        let gs: Vec<Option<Tensor>> = pool.install(|| self.vars.par_iter().map(|(_, v)| summed(shards, v)).collect::<Result<_>>())?;
        let squares: Vec<f64> =
            pool.install(|| gs.par_iter().map(|g| g.as_ref().map_or(Ok(0.0), |g| Ok(g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64))).collect::<Result<_>>())?;
        let norm = squares.iter().sum::<f64>().sqrt();
        let scale = if norm > clip { clip / norm } else { 1.0 };
        self.step += 1;
        let (b1, b2, eps, lr, decay) = (self.beta1, self.beta2, self.eps, self.lr, self.weight_decay);
        let bc1 = 1.0 - b1.powi(self.step as i32);
        let bc2 = 1.0 - b2.powi(self.step as i32);
        let update = |(((name, var), m), v): (((&String, &Var), &mut Tensor), &mut Tensor), g: Option<Tensor>| -> Result<()> {
            let Some(g) = g else { return Ok(()) };
            // Detached: a gradient carries the graph that made it, and the moments would
            // otherwise chain every step's graph to the next (unbounded memory).
            let g = (g.detach() * scale)?;
            *m = ((&*m * b1)? + (&g * (1.0 - b1))?)?;
            *v = ((&*v * b2)? + (g.sqr()? * (1.0 - b2))?)?;
            let update = ((&*m / bc1)? / ((&*v / bc2)?.sqrt()? + eps)?)?;
            let mut w = var.as_tensor().clone();
            if decay > 0.0 && !name.ends_with(".bias") {
                w = (w * (1.0 - lr * decay))?;
            }
            var.set(&(w - (update * lr)?)?)
        };
        let vars: Vec<(&String, &Var)> = self.vars.iter().map(|(n, v)| (n, v)).collect();
        pool.install(|| {
            vars.into_par_iter().zip(self.m.par_iter_mut()).zip(self.v.par_iter_mut()).zip(gs.into_par_iter()).try_for_each(|(x, g)| update(x, g))
        })?;
        Ok(norm)
    }

    /// The shards' gradients summed, by variable, for the variables that have one.
    pub fn gradients(&self, shards: &[GradStore]) -> Result<Vec<(String, Tensor)>> {
        let mut out = Vec::new();
        for (name, var) in &self.vars {
            if let Some(g) = summed(shards, var)? {
                out.push((name.clone(), g));
            }
        }
        Ok(out)
    }

    /// The moments, named `m.{var}` / `v.{var}`.
    pub fn state(&self) -> HashMap<String, Tensor> {
        let mut out = HashMap::new();
        for (i, (name, _)) in self.vars.iter().enumerate() {
            out.insert(format!("m.{name}"), self.m[i].clone());
            out.insert(format!("v.{name}"), self.v[i].clone());
        }
        out
    }

    /// Restores the moments saved by [`Adam::state`] and the update count.
    pub fn load_state(&mut self, state: &HashMap<String, Tensor>, step: u64) -> Result<()> {
        for (i, (name, _)) in self.vars.iter().enumerate() {
            let get = |k: String| state.get(&k).cloned().ok_or_else(|| candle_core::Error::Msg(format!("optimizer state lacks {k}")));
            self.m[i] = get(format!("m.{name}"))?;
            self.v[i] = get(format!("v.{name}"))?;
        }
        self.step = step;
        Ok(())
    }
}

/// `var`'s gradient summed over the shards' stores in order (None: no shard has one).
fn summed(shards: &[GradStore], var: &Var) -> Result<Option<Tensor>> {
    let mut sum: Option<Tensor> = None;
    for g in shards.iter().filter_map(|s| s.get(var.as_tensor())) {
        sum = Some(match sum {
            None => g.clone(),
            Some(s) => (s + g)?,
        });
    }
    Ok(sum)
}
