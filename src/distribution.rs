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
//!
//! With `moving_probability > 0` each obstacle moves with that probability
//! (docs/model.md §13): the walker then leaves at a clock time in [0, 60] s
//! at a speed in [0.6, 1.8] m/s, and a moving obstacle is timed to meet it.
//! Its would-be meeting point is drawn as a still obstacle's centre; it
//! crosses it in a direction uniform over the circle, at a walker's 0.5–1.8
//! m/s (45 %), a cyclist's 2–6 (45 %) or a vehicle's 6–12 (10 %), when the
//! straight-line walker reaches that height, give or take 3 m along its
//! track. With `moving_probability = 0` no draw is added, so the scenes of a
//! seed are those of earlier versions.

use rand::Rng;

use crate::personality::{Personality, WalkingSide, Weights};
use crate::policy::observation::{OBS_DIM, WeightRanges, observe};
use crate::scene::{
    Clock, GOAL_Y_M, MAX_OBSTACLES, Obstacle, START_Y_M, Scene, Velocity, WALL_X_M,
};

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
    /// Probability that each obstacle moves (0: every scene is still).
    pub moving_probability: f64,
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
            moving_probability: 0.0,
        }
    }

    /// The same distribution with obstacles that move with probability `p`.
    pub fn with_moving(self, p: f64) -> Self {
        SceneDistribution {
            moving_probability: p,
            ..self
        }
    }

    /// The walker's clock: the default one for still scenes (no draw), a
    /// random departure and speed when obstacles may move.
    fn clock(&self, rng: &mut impl Rng) -> Clock {
        if self.moving_probability <= 0.0 {
            return Clock::default();
        }
        Clock {
            depart_s: rng.random_range(0.0..=60.0),
            speed_mps: rng.random_range(0.6..=1.8),
        }
    }

    /// Draws one moving obstacle timed to meet the straight-line walker
    /// from `xs` to `xg` on `clock` (the module docs' ranges).
    pub fn moving_obstacle(rng: &mut impl Rng, xs: f64, xg: f64, clock: Clock) -> Obstacle {
        let meet = Self::obstacle(rng);
        let class = rng.random::<f64>();
        let speed = if class < 0.45 {
            rng.random_range(0.5..=1.8)
        } else if class < 0.9 {
            rng.random_range(2.0..=6.0)
        } else {
            rng.random_range(6.0..=12.0)
        };
        let heading = rng.random_range(0.0..std::f64::consts::TAU);
        let dir = Velocity::new(heading.cos(), heading.sin());
        let along = rng.random_range(-3.0..=3.0);
        // When the straight-line walker reaches the meeting point's height.
        let (dx, dy) = (xg - xs, GOAL_Y_M - START_Y_M);
        let share = (meet.center.y - START_Y_M) / dy;
        let when = clock.depart_s + share * dx.hypot(dy) / clock.speed_mps;
        let at_meeting = meet.center + dir * along;
        let w = dir * speed;
        let c0 = at_meeting - w * when;
        Obstacle::moving(c0.x, c0.y, meet.radius_m, meet.danger, w.x, w.y)
            .expect("sampled inside the valid ranges")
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
            let clock = self.clock(rng);
            for o in &mut obstacles[..count] {
                *o = if self.moving_probability > 0.0 && rng.random_bool(self.moving_probability) {
                    Self::moving_obstacle(rng, xs, xg, clock)
                } else {
                    Self::obstacle(rng)
                };
            }
            // Start and goal cannot lie inside a still obstacle drawn from
            // these ranges; a moving one may be at the start at the
            // departure, and the scene is drawn again.
            if let Ok(s) = Scene::timed(xs, xg, &obstacles[..count], clock, "/obstacles", true) {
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

/// `n` scenes with four obstacles each and the default personality, the
/// walking sides alternating from keep-left: all four obstacles moving
/// ([`SceneDistribution::moving_obstacle`], timed to meet the walker), or
/// all still (centre `x` in [-4, 4], `y` in [-8, 6], radius in [0.5, 2],
/// danger in [0.05, 1]). The benchmarks' heavy case, seeded.
pub fn four_obstacle_scenes(n: usize, seed: u64, moving: bool) -> Vec<(Scene, Personality)> {
    obstacle_scenes(n, 4, seed, moving)
}

/// As [`four_obstacle_scenes`], with `count` obstacles each (the same
/// scenes for four).
pub fn obstacle_scenes(
    n: usize,
    count: usize,
    seed: u64,
    moving: bool,
) -> Vec<(Scene, Personality)> {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let (xs, xg) = (rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
        let clock = Clock::default();
        let obstacles: Vec<Obstacle> = (0..count)
            .map(|_| {
                if moving {
                    SceneDistribution::moving_obstacle(&mut rng, xs, xg, clock)
                } else {
                    Obstacle::new(
                        rng.random_range(-4.0..4.0),
                        rng.random_range(-8.0..6.0),
                        rng.random_range(0.5..2.0),
                        rng.random_range(0.05..1.0),
                    )
                    .expect("sampled inside the valid ranges")
                }
            })
            .collect();
        let Ok(scene) = Scene::timed(xs, xg, &obstacles, clock, "/obstacles", true) else {
            continue;
        };
        let side = if out.len() % 2 == 0 {
            WalkingSide::Left
        } else {
            WalkingSide::Right
        };
        out.push((scene, Personality::default().with_side(side)));
    }
    out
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
