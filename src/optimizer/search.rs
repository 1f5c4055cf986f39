//! The local searches that turn a start into a local optimum: the box-search
//! polish of phase 3 and the cross-entropy restarts of phase 4.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::chain::Chain;
use super::dp::Dp;
use super::{OptimizerConfig, clamp_x};
use crate::path::FREE_NODES;

/// The box-search polish of phase 3: returns a local optimum and its value.
pub(super) fn polish(
    chain: &Chain,
    work: &mut Dp,
    start: [f64; FREE_NODES],
    config: &OptimizerConfig,
) -> ([f64; FREE_NODES], f64) {
    const OFFSETS: [f64; 7] = [0.0, -1.0, 1.0, -2.0, 2.0, -4.0, 4.0];
    let mut u = start;
    let mut value = chain.value(&u);
    let mut h = config.polish_max_step_m;
    let mut cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| Vec::with_capacity(5));
    while h >= config.polish_min_step_m {
        for (k, c) in cands.iter_mut().enumerate() {
            c.clear();
            for off in OFFSETS {
                let x = clamp_x(u[k] + off * h);
                if !c.contains(&x) {
                    c.push(x);
                }
            }
        }
        work.exact_choice = h >= config.moving_exact_step_m;
        let (next, next_value) = work.solve(chain, &cands);
        if next_value > value + 1e-12 {
            u = next;
            value = next_value;
        } else {
            h *= 0.5;
        }
    }
    work.exact_choice = false;
    (u, value)
}

/// One cross-entropy restart around `mean` with per-node spread `sigma`.
pub(super) fn cem(
    chain: &Chain,
    mean: [f64; FREE_NODES],
    sigma: f64,
    config: &OptimizerConfig,
    rng: &mut ChaCha8Rng,
) -> [f64; FREE_NODES] {
    let mut mean = mean;
    let mut sigma = [sigma; FREE_NODES];
    let mut best = (mean, chain.value(&mean));
    let elite = config.elite.clamp(1, config.population.max(1));
    let mut pop: Vec<([f64; FREE_NODES], f64)> = Vec::with_capacity(config.population);
    for _ in 0..config.iterations {
        pop.clear();
        for _ in 0..config.population {
            let u: [f64; FREE_NODES] = std::array::from_fn(|k| {
                let z: f64 = StandardNormal.sample(rng);
                clamp_x(mean[k] + sigma[k] * z)
            });
            let v = chain.value(&u);
            if v > best.1 {
                best = (u, v);
            }
            pop.push((u, v));
        }
        if pop.is_empty() {
            break;
        }
        pop.sort_by(|a, b| b.1.total_cmp(&a.1));
        let top = &pop[..elite.min(pop.len())];
        for k in 0..FREE_NODES {
            let m = top.iter().map(|(u, _)| u[k]).sum::<f64>() / top.len() as f64;
            let v = top.iter().map(|(u, _)| (u[k] - m).powi(2)).sum::<f64>() / top.len() as f64;
            mean[k] = m;
            sigma[k] = v.sqrt().max(1e-4);
        }
    }
    best.0
}
