//! The `optimizer` planner: a per-request numerical optimiser of the total
//! reward over the ten free nodes `u_1..u_10` (SPEC §6), the reference optimum
//! that the policy is measured against.
//!
//! The reward is piecewise smooth with Heaviside steps (direction changes,
//! wrong-side and boundary samples), so it is optimised without gradients: the
//! cross-entropy method with restarts from several starting paths (the straight
//! line, each side of the obstacle, and any seeds the caller gives, e.g. the
//! policy's path). Deterministic for a given seed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::path::{FREE_NODES, straight_free_nodes};
use crate::personality::Personality;
use crate::reward::total_reward;
use crate::scene::{Scene, WALL_X_M};

/// Settings of the optimiser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizerConfig {
    /// Seed of the random sampler.
    pub seed: u64,
    /// Candidates sampled per iteration.
    pub population: usize,
    /// Best candidates kept to refit the sampling distribution.
    pub elite: usize,
    /// Iterations per start.
    pub iterations: usize,
    /// Initial standard deviation of each node, metres.
    pub initial_sigma_m: f64,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        OptimizerConfig {
            seed: 0x5eed,
            population: 64,
            elite: 8,
            iterations: 60,
            initial_sigma_m: 1.0,
        }
    }
}

/// The best path found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optimum {
    pub free_nodes: [f64; FREE_NODES],
    pub total: f64,
    /// Reward evaluations spent.
    pub evaluations: usize,
}

/// Maximises the total reward of SPEC §4 for `scene` and `personality`.
/// `seeds` are extra starting paths (e.g. the policy's).
pub fn optimize(
    scene: &Scene,
    personality: &Personality,
    seeds: &[[f64; FREE_NODES]],
    config: &OptimizerConfig,
) -> Optimum {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut starts: Vec<[f64; FREE_NODES]> = vec![straight_free_nodes(scene)];
    starts.extend_from_slice(seeds);
    if let Some(o) = scene.obstacle() {
        for side in [-1.0, 1.0] {
            let x = (o.center.x + side * (o.radius_m + 0.5)).clamp(-WALL_X_M, WALL_X_M);
            starts.push([x; FREE_NODES]);
        }
    }
    let mut evaluations = 0;
    let mut best = Optimum {
        free_nodes: starts[0],
        total: f64::NEG_INFINITY,
        evaluations: 0,
    };
    let consider = |u: &[f64; FREE_NODES], best: &mut Optimum, evaluations: &mut usize| {
        let r = total_reward(scene, personality, u);
        *evaluations += 1;
        if r > best.total {
            best.total = r;
            best.free_nodes = *u;
        }
        r
    };
    for start in &starts {
        let mut mean = start.map(|x| x.clamp(-WALL_X_M, WALL_X_M));
        consider(&mean, &mut best, &mut evaluations);
        let mut sigma = [config.initial_sigma_m; FREE_NODES];
        let mut pop: Vec<([f64; FREE_NODES], f64)> = Vec::with_capacity(config.population);
        for _ in 0..config.iterations {
            pop.clear();
            for _ in 0..config.population {
                let u: [f64; FREE_NODES] = std::array::from_fn(|k| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    (mean[k] + sigma[k] * z).clamp(-WALL_X_M, WALL_X_M)
                });
                let r = consider(&u, &mut best, &mut evaluations);
                pop.push((u, r));
            }
            pop.sort_by(|a, b| b.1.total_cmp(&a.1));
            let elite = &pop[..config.elite.min(pop.len())];
            for k in 0..FREE_NODES {
                let m = elite.iter().map(|(u, _)| u[k]).sum::<f64>() / elite.len() as f64;
                let v =
                    elite.iter().map(|(u, _)| (u[k] - m).powi(2)).sum::<f64>() / elite.len() as f64;
                mean[k] = m;
                sigma[k] = v.sqrt().max(1e-4);
            }
        }
    }
    best.evaluations = evaluations;
    best
}
