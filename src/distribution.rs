//! Where scenes and personalities are drawn from: the training environment's
//! distribution (`train`) and the held-out set's (`eval`) alike. Pure: a
//! seeded RNG in, validated scenes out.
//!
//! A scene is drawn as in the authors' code, extended to several obstacles:
//! start and goal `x` uniform in [-5, 5]; with probability
//! `obstacle_probability` the scene has obstacles, their count uniform in
//! `1..=max_obstacles`, each with centre `x` in [-5, 5], `y` in [-10, 8],
//! radius in [0.5, 2] and danger in [0, 1], drawn independently (so they may
//! overlap each other and the walls, as docs/model.md §1 allows).
//! Personalities are keep-left (keep-right is served by mirroring) with
//! weight ratios drawn from the declared ranges.

use rand::Rng;

use crate::personality::{Personality, WalkingSide, Weights};
use crate::policy::observation::{OBS_DIM, WeightRanges, observe};
use crate::scene::{MAX_OBSTACLES, Obstacle, Scene, WALL_X_M};

/// Where scenes and personalities are drawn from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneDistribution {
    /// Probability that a scene has any obstacle.
    pub obstacle_probability: f64,
    /// A scene with obstacles has `1..=max_obstacles` of them, uniformly.
    pub max_obstacles: usize,
    /// Probability that each weight ratio is exactly the default (1).
    pub default_ratio_probability: f64,
    pub weight_ranges: WeightRanges,
}

/// One scene with its personality and the observation the policy sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Task {
    pub scene: Scene,
    pub personality: Personality,
    pub rho: [f64; 5],
    pub obs: [f32; OBS_DIM],
}

impl SceneDistribution {
    /// The held-out distribution of `pedplan eval`: every obstacle count in
    /// `0..=max_obstacles` equally likely.
    pub fn uniform_counts(max_obstacles: usize, weight_ranges: WeightRanges) -> Self {
        SceneDistribution {
            obstacle_probability: max_obstacles as f64 / (max_obstacles as f64 + 1.0),
            max_obstacles,
            default_ratio_probability: 0.0,
            weight_ranges,
        }
    }

    /// Draws one obstacle from the ranges of the module docs.
    pub fn obstacle(rng: &mut impl Rng) -> Obstacle {
        let ox = rng.random_range(-WALL_X_M..=WALL_X_M);
        let oy = rng.random_range(-10.0..=8.0);
        let r = rng.random_range(0.5..=2.0);
        let d = rng.random_range(0.0..=1.0);
        Obstacle::new(ox, oy, r, d).expect("sampled inside the valid ranges")
    }

    /// Draws one keep-left scene and personality.
    pub fn sample(&self, rng: &mut impl Rng) -> Task {
        let scene = loop {
            let xs = rng.random_range(-WALL_X_M..=WALL_X_M);
            let xg = rng.random_range(-WALL_X_M..=WALL_X_M);
            let count = if self.max_obstacles > 0 && rng.random_bool(self.obstacle_probability) {
                rng.random_range(1..=self.max_obstacles.min(MAX_OBSTACLES))
            } else {
                0
            };
            let mut obstacles = [Obstacle {
                center: crate::scene::Point::new(0.0, 0.0),
                radius_m: 1.0,
                danger: 0.0,
                velocity: crate::scene::Velocity::zeros(),
            }; MAX_OBSTACLES];
            for o in &mut obstacles[..count] {
                *o = Self::obstacle(rng);
            }
            // Start and goal cannot lie inside an obstacle drawn from these
            // ranges; the loop only guards the invariant.
            if let Ok(s) = Scene::new(xs, xg, &obstacles[..count]) {
                break s;
            }
        };
        let ranges = self.weight_ranges.as_array();
        let rho: [f64; 5] = std::array::from_fn(|i| {
            let r = ranges[i];
            if (r.min..=r.max).contains(&1.0) && rng.random_bool(self.default_ratio_probability) {
                1.0
            } else {
                rng.random_range(r.min..=r.max)
            }
        });
        Task::new(scene, rho)
    }
}

impl Task {
    /// The keep-left task for `scene` with weight ratios `rho`.
    pub fn new(scene: Scene, rho: [f64; 5]) -> Self {
        Task {
            scene,
            personality: personality_from_ratios(&rho),
            rho,
            obs: observe(&scene, &rho),
        }
    }
}

/// The keep-left personality with the default `shortest_path` weight and bias
/// whose ratios are `rho` (1 = the default personality's).
pub fn personality_from_ratios(rho: &[f64; 5]) -> Personality {
    let d = Weights::DEFAULT.as_array();
    let mut w = d;
    for i in 0..5 {
        w[i + 1] = d[i + 1] * rho[i];
    }
    Personality {
        weights: Weights::from_array(w),
        bias: 40.0,
        walking_side: WalkingSide::Left,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn uniform_counts_draw_every_count_about_equally() {
        let ranges = crate::train::config::default_weight_ranges();
        let dist = SceneDistribution::uniform_counts(4, ranges);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut seen = [0usize; 5];
        for _ in 0..5000 {
            seen[dist.sample(&mut rng).scene.obstacles().len()] += 1;
        }
        for n in seen {
            assert!((850..1150).contains(&n), "{seen:?}");
        }
    }
}
