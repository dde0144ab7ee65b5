//! Data-parallel steps: a batch's loss targets cut into contiguous shards, one per thread.
//!
//! Each shard runs its forward and backward on its own graph over the same variables; its
//! losses are sums divided by the whole batch's counts ([`BatchCount`]), so the shards'
//! losses add up to the batch's mean loss and their gradients, summed in shard order, to
//! its gradient. The cut depends on the thread count only, and the sum's order is fixed, so
//! a run repeats itself for a given count; across counts it differs by f32 summation alone.

use std::ops::Range;

use rayon::prelude::*;

use super::batch::PartData;
use crate::error::{Error, Result};
use crate::policy::nn::batch::Part;
use crate::units::FUT_LEN;

/// A contiguous run of a batch's targets (the parts' level-1 agents, in order): per piece,
/// the part and the range of its `level1` it takes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Shard(pub Vec<(usize, Range<usize>)>);

impl Shard {
    /// The pieces as model input: part `i` of the result is piece `i`.
    pub fn parts<'a>(&self, parts: &'a [PartData]) -> Vec<Part<'a>> {
        self.0.iter().map(|(p, r)| Part { scene: &parts[*p].scene, targets: &parts[*p].level1[r.clone()] }).collect()
    }

    /// The batch index of the shard's first target (targets numbered across all parts).
    pub fn first_target(&self, parts: &[PartData]) -> usize {
        self.0.first().map_or(0, |(p, r)| parts[..*p].iter().map(|q| q.level1.len()).sum::<usize>() + r.start)
    }
}

/// `parts`' targets cut into at most `n` contiguous shards of near-equal size (no empty one).
pub(super) fn shards(parts: &[PartData], n: usize) -> Vec<Shard> {
    let total: usize = parts.iter().map(|p| p.level1.len()).sum();
    let n = n.clamp(1, total.max(1));
    let mut out = Vec::with_capacity(n);
    let mut cur = Vec::new();
    let (mut done, mut s) = (0usize, 1usize);
    for (p, part) in parts.iter().enumerate() {
        let mut start = 0;
        while start < part.level1.len() {
            // Shard s - 1 ends at target s * total / n of the batch.
            let end_of_shard = s * total / n;
            let take = (end_of_shard - done).min(part.level1.len() - start);
            cur.push((p, start..start + take));
            (start, done) = (start + take, done + take);
            if done == end_of_shard {
                out.push(Shard(std::mem::take(&mut cur)));
                s += 1;
            }
        }
    }
    if !cur.is_empty() {
        out.push(Shard(cur));
    }
    out
}

/// The whole batch's counts that every shard's loss sums are divided by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct BatchCount {
    /// Ground-truth steps of the targets that count (the trajectory losses' denominator).
    pub steps: f64,
    /// Targets that count (the maneuver cross-entropies' denominator).
    pub targets: usize,
}

impl BatchCount {
    pub fn of(parts: &[PartData]) -> Self {
        let (mut steps, mut targets) = (0usize, 0usize);
        for part in parts {
            for (&a, _) in part.level1.iter().zip(&part.counts).filter(|(_, &c)| c) {
                targets += 1;
                steps += part.scene.agents[a].fut.len().min(FUT_LEN);
            }
        }
        // As the single-graph mean: at least 1, so an empty batch divides by 1.
        BatchCount { steps: steps.max(1) as f64, targets }
    }
}

/// Per part and agent: its index among the batch's targets, if it is one.
pub(super) fn target_index(parts: &[PartData]) -> Vec<Vec<Option<usize>>> {
    let mut next = 0;
    parts
        .iter()
        .map(|p| {
            let mut of = vec![None; p.scene.len()];
            for &a in &p.level1 {
                of[a] = Some(next);
                next += 1;
            }
            of
        })
        .collect()
}

/// A pool of `threads` workers for the steps, evaluation and sample preparation.
pub(super) fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("mfrbp-train-{i}"))
        .build()
        .map_err(|e| Error::invalid(format!("cannot start {threads} training threads: {e}")))
}

/// `f` of every item on `pool`, the results in the items' order.
pub(super) fn map_in_order<T: Sync, R: Send>(pool: &rayon::ThreadPool, items: &[T], f: impl Fn(&T) -> Result<R> + Sync + Send) -> Result<Vec<R>> {
    pool.install(|| items.par_iter().map(f).collect())
}

/// The thread count a run uses for a request: 0 is refused; more than the machine's cores
/// is clamped to them, with the note saying so.
pub fn thread_count(requested: usize) -> Result<(usize, Option<String>)> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match requested {
        0 => Err(Error::invalid(format!("--threads 0: give at least 1 (this machine has {cores} cores)"))),
        n if n > cores => Ok((cores, Some(format!("--threads {n}: this machine has {cores} cores; training on {cores} threads")))),
        n => Ok((n, None)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ngsim::{Agent, Scene};
    use crate::units::HIST_LEN;

    fn part(n: usize) -> PartData {
        let agents = (0..n)
            .map(|i| Agent {
                id: i as u32 + 1,
                lane: 1,
                length: 15.0,
                width: 6.0,
                hist: [[0.0, 20.0 * i as f32]; HIST_LEN],
                fut: Vec::new(),
                maneuver: None,
                split: None,
            })
            .collect();
        PartData { scene: Scene::new(0, agents).unwrap(), level1: (0..n).collect(), fixed: vec![None; n], counts: vec![true; n] }
    }

    #[test]
    fn shards_are_contiguous_near_equal_and_cover_every_target_once() {
        let parts = [part(5), part(1), part(7)];
        for n in 1..=16 {
            let s = shards(&parts, n);
            assert_eq!(s.len(), n.min(13), "{n} threads");
            let flat: Vec<(usize, usize)> = s.iter().flat_map(|sh| sh.0.iter().flat_map(|(p, r)| r.clone().map(move |k| (*p, k)))).collect();
            let all: Vec<(usize, usize)> = parts.iter().enumerate().flat_map(|(p, q)| (0..q.level1.len()).map(move |k| (p, k))).collect();
            assert_eq!(flat, all, "{n} threads: every target once, in order");
            let sizes: Vec<usize> = s.iter().map(|sh| sh.0.iter().map(|(_, r)| r.len()).sum()).collect();
            assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1, "{n} threads: {sizes:?}");
            let mut first = 0;
            for (sh, size) in s.iter().zip(&sizes) {
                assert_eq!(sh.first_target(&parts), first);
                first += size;
            }
        }
        assert!(shards(&[], 4).is_empty());
    }

    #[test]
    fn a_thread_count_of_zero_is_refused_and_too_many_clamped() {
        let cores = std::thread::available_parallelism().unwrap().get();
        assert!(thread_count(0).unwrap_err().to_string().contains("at least 1"));
        assert_eq!(thread_count(1).unwrap(), (1, None));
        let (n, note) = thread_count(cores + 7).unwrap();
        assert_eq!(n, cores);
        assert!(note.unwrap().contains(&format!("this machine has {cores} cores")));
    }
}
