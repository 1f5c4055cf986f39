//! Seeded random optimiser problems shared by `tests/optimizer.rs` and
//! `examples/optimizer_check.rs`: start/goal `x` uniform in [-5, 5];
//! obstacles with centre `x ∈ [-5, 5]`, `y ∈ [-10, 8]`, `r ∈ [0.5, 2]`,
//! `d ∈ [0, 1]` ([`problems`]: one with probability 0.5;
//! [`several_obstacle_problems`]: problem `i` holds `i mod (max + 1)` of them);
//! a random preset with random weight overrides.

use pedplan::optimizer::{OptimizerConfig, Optimum, optimize};
use pedplan::personality::{Personality, Preset, Weights};
use pedplan::scene::{Obstacle, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_obstacle(rng: &mut ChaCha8Rng) -> Obstacle {
    Obstacle::new(
        rng.random_range(-5.0..=5.0),
        rng.random_range(-10.0..=8.0),
        rng.random_range(0.5..=2.0),
        rng.random_range(0.0..=1.0),
    )
    .unwrap()
}

/// A random preset, half the time with 1–3 weights scaled by 10^U(-1,1) or
/// (one in ten) set to 0.
fn random_personality(rng: &mut ChaCha8Rng) -> Personality {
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
    Personality::new(p.weights, p.bias, p.walking_side).unwrap()
}

/// `count` problems with at most one obstacle (probability 0.5).
pub fn problems(count: usize, seed: u64) -> Vec<(Scene, Personality)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let obstacle = rng.random_bool(0.5).then(|| random_obstacle(&mut rng));
        let Ok(scene) = Scene::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-5.0..=5.0),
            obstacle.as_slice(),
        ) else {
            continue;
        };
        out.push((scene, random_personality(&mut rng)));
    }
    out
}

/// `count` problems, problem `i` with `i mod (max_obstacles + 1)` obstacles
/// (so every count from 0 to `max_obstacles` is represented evenly). A draw
/// whose start or goal falls inside an obstacle is drawn again.
pub fn several_obstacle_problems(
    count: usize,
    seed: u64,
    max_obstacles: usize,
) -> Vec<(Scene, Personality)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let k = out.len() % (max_obstacles + 1);
        let obstacles: Vec<Obstacle> = (0..k).map(|_| random_obstacle(&mut rng)).collect();
        let Ok(scene) = Scene::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-5.0..=5.0),
            &obstacles,
        ) else {
            continue;
        };
        out.push((scene, random_personality(&mut rng)));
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

/// `count` problems with moving obstacles: problem `i` holds `1 + i mod max`
/// obstacles, each moving with probability 0.7 (a walker's, a cyclist's or a
/// vehicle's speed, at any heading, timed to cross the straight line near
/// when the walker gets there), walkers' speeds in [0.8, 1.8] m/s and
/// departures at 0 or in [0, 600] s.
pub fn moving_obstacle_problems(count: usize, seed: u64, max: usize) -> Vec<(Scene, Personality)> {
    use pedplan::scene::Clock;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let (sx, gx) = (rng.random_range(-5.0..=5.0), rng.random_range(-5.0..=5.0));
        let clock = Clock {
            depart_s: [0.0, rng.random_range(0.0..600.0)][rng.random_range(0..2)],
            speed_mps: rng.random_range(0.8..1.8),
        };
        let obstacles: Vec<Obstacle> = (0..1 + out.len() % max)
            .map(|_| {
                if !rng.random_bool(0.7) {
                    return random_obstacle(&mut rng);
                }
                let speed = [
                    rng.random_range(0.5..1.8),
                    rng.random_range(2.0..6.0),
                    rng.random_range(6.0..12.0),
                ][rng.random_range(0..3)];
                let heading = rng.random_range(0.0..std::f64::consts::TAU);
                let (vx, vy) = (speed * heading.cos(), speed * heading.sin());
                let y = rng.random_range(-10.0..8.0);
                let x = sx + (gx - sx) * (y + 12.0) / 22.0 + rng.random_range(-1.0..1.0);
                let meet =
                    clock.depart_s + (y + 12.0) / clock.speed_mps + rng.random_range(-1.0..1.0);
                Obstacle::moving(
                    x - meet * vx,
                    y - meet * vy,
                    rng.random_range(0.5..=2.0),
                    rng.random_range(0.3..=1.0),
                    vx,
                    vy,
                )
                .unwrap()
            })
            .collect();
        let Ok(scene) = Scene::timed(sx, gx, &obstacles, clock, "/obstacles", true) else {
            continue;
        };
        out.push((scene, random_personality(&mut rng)));
    }
    out
}
