//! Seeded random optimiser problems shared by `tests/optimizer.rs` and
//! `examples/optimizer_check.rs`: start/goal `x` uniform in [-5, 5]; with
//! probability 0.5 an obstacle with centre `x ∈ [-5, 5]`, `y ∈ [-10, 8]`,
//! `r ∈ [0.5, 2]`, `d ∈ [0, 1]`; a random preset with random weight overrides.

use pedplan::optimizer::{OptimizerConfig, Optimum, optimize};
use pedplan::personality::{Personality, Preset, Weights};
use pedplan::scene::{Obstacle, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn problems(count: usize, seed: u64) -> Vec<(Scene, Personality)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let obstacle = rng.random_bool(0.5).then(|| {
            Obstacle::new(
                rng.random_range(-5.0..=5.0),
                rng.random_range(-10.0..=8.0),
                rng.random_range(0.5..=2.0),
                rng.random_range(0.0..=1.0),
            )
            .unwrap()
        });
        let Ok(scene) = Scene::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-5.0..=5.0),
            obstacle.as_slice(),
        ) else {
            continue;
        };
        let mut p = Preset::ALL[rng.random_range(0..Preset::ALL.len())].personality();
        if rng.random_bool(0.5) {
            let mut w = p.weights.as_array();
            for _ in 0..rng.random_range(1..=3) {
                let k = rng.random_range(0..6);
                w[k] = if rng.random_bool(0.1) {
                    0.0
                } else {
                    w[k] * 10f64.powf(rng.random_range(-1.0..=1.0))
                };
            }
            p.weights = Weights::from_array(w);
        }
        out.push((
            scene,
            Personality::new(p.weights, p.bias, p.walking_side).unwrap(),
        ));
    }
    out
}

/// The acceptance criterion: within 0.5 % of |best| or 1e-4, whichever is larger.
pub fn tolerance(best: f64) -> f64 {
    (0.005 * best.abs()).max(1e-4)
}

/// The best of `runs` thorough optimisations with different seeds.
pub fn reference(scene: &Scene, p: &Personality, runs: u64) -> Optimum {
    (0..runs)
        .map(|i| optimize(scene, p, &[], &OptimizerConfig::thorough(1000 + i)))
        .max_by(|a, b| a.total.total_cmp(&b.total))
        .unwrap()
}
