//! The training environment (docs/model.md §1–§6, paper §4–§5) as a vectorised batch:
//! `num_envs` scenes with personalities, each stepped once per episode
//! (observe → ten node positions → reward, scored on rayon's pool), with the
//! paper's reset mechanism and the trainer's safety margin.
//!
//! Scenes and personalities are drawn from [`SceneDistribution`] (in
//! `crate::distribution`, shared with the held-out set of `pedplan eval`):
//! with probability `obstacle_probability` a scene holds `1..=max_obstacles`
//! obstacles (the `default` config: 0.85 and up to 4; `paper`: the authors'
//! 0.5 and one), and keep-left personalities with weight ratios drawn from
//! the declared ranges.
//!
//! Reset mechanism (paper §4): a scene where any of its `samples_per_scene`
//! attempts of a step entered an obstacle is kept for another step, up to
//! `max_attempts`, before it is replaced; any other scene is replaced after
//! its episode.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::path::{FREE_NODES, N, NODE_COUNT, sample_of};
use crate::reward::total_reward_and_distances;
use crate::scene::{Obstacle, Point, Scene};

pub use crate::distribution::{SceneDistribution, Task, personality_from_ratios};

/// Whether any sample of the path with free nodes `u` lies strictly inside
/// an obstacle of danger > 0 (its clearance `< 0`).
pub fn enters_obstacle(scene: &Scene, u: &[f64; FREE_NODES]) -> bool {
    scene
        .obstacles()
        .iter()
        .any(|o| o.danger > 0.0 && min_distance2(scene, o, u) < o.radius_m * o.radius_m)
}

/// The smallest squared distance from a sample of the path to the
/// obstacle's centre, in space and time (docs/model.md §13).
fn min_distance2(scene: &Scene, o: &Obstacle, u: &[f64; FREE_NODES]) -> f64 {
    let mut nodes = [Point::new(0.0, 0.0); NODE_COUNT];
    nodes[0] = scene.start();
    nodes[NODE_COUNT - 1] = scene.goal();
    for k in 0..FREE_NODES {
        nodes[k + 1] = Point::new(u[k], crate::path::node_y(k + 1));
    }
    let times = crate::reward::sample_times(&nodes, scene.clock());
    (0..=N)
        .map(|j| (sample_of(&nodes, j) - o.center_at(times[j])).norm_squared())
        .fold(f64::INFINITY, f64::min)
}

/// The trainer's safety margin (not part of docs/model.md's reward): while training,
/// a path whose samples come within `margin_m` of an obstacle's edge loses
/// `coef · w_obstacle · danger² · depth`, `depth` the deepest intrusion into
/// the obstacle grown by `margin_m` (metres). The reward rewards hugging the
/// edge, so a policy that is a few centimetres off grazes the obstacle; the
/// margin makes it aim that much wide. It scales with the obstacle term's
/// weight and danger², as R6 does, so a harmless obstacle (danger 0) or a
/// walker who ignores obstacles is unaffected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyMargin {
    pub margin_m: f64,
    pub coef: f64,
}

impl SafetyMargin {
    /// The shaping penalty (≥ 0) of a path whose samples come `dist2[o]`
    /// (squared) near each obstacle's centre at the closest.
    pub fn penalty_from(&self, task: &Task, dist2: &[f64]) -> f64 {
        if self.coef <= 0.0 {
            return 0.0;
        }
        task.scene
            .obstacles()
            .iter()
            .zip(dist2)
            .filter(|(o, _)| o.danger > 0.0)
            .map(|(o, d2)| {
                let depth = o.radius_m + self.margin_m - d2.sqrt();
                self.coef * task.personality.weights.obstacle * o.danger * o.danger * depth.max(0.0)
            })
            .sum()
    }

    /// The shaping penalty (≥ 0) of the path with free nodes `u`.
    pub fn penalty(&self, task: &Task, u: &[f64; FREE_NODES]) -> f64 {
        if self.coef <= 0.0 {
            return 0.0;
        }
        task.scene
            .obstacles()
            .iter()
            .filter(|o| o.danger > 0.0)
            .map(|o| {
                let depth = o.radius_m + self.margin_m - min_distance2(&task.scene, o, u).sqrt();
                self.coef * task.personality.weights.obstacle * o.danger * o.danger * depth.max(0.0)
            })
            .sum()
    }
}

/// The outcome of one batched step.
#[derive(Debug, Clone, Default)]
pub struct StepOutcome {
    pub rewards: Vec<f64>,
    /// Whether each path entered an obstacle of danger > 0.
    pub collided: Vec<bool>,
    /// The safety margin's shaping penalty of each path (0 when it is off).
    pub penalties: Vec<f64>,
}

/// `num_envs` environments stepped together.
#[derive(Debug)]
pub struct BatchEnv {
    dist: SceneDistribution,
    tasks: Vec<Task>,
    attempts: Vec<usize>,
    reset_on_success: bool,
    max_attempts: usize,
    threads: usize,
    safety: Option<SafetyMargin>,
    rng: ChaCha8Rng,
}

impl BatchEnv {
    pub fn new(
        dist: SceneDistribution,
        num_envs: usize,
        reset_on_success: bool,
        max_attempts: usize,
        threads: usize,
        seed: u64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let tasks = (0..num_envs).map(|_| dist.sample(&mut rng)).collect();
        BatchEnv {
            dist,
            tasks,
            attempts: vec![1; num_envs],
            reset_on_success,
            max_attempts,
            threads: threads.max(1),
            safety: None,
            rng,
        }
    }

    /// Also compute the safety margin's penalties in [`BatchEnv::step`].
    pub fn with_safety(mut self, safety: SafetyMargin) -> Self {
        self.safety = (safety.coef > 0.0).then_some(safety);
        self
    }

    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// Scores `actions` (free nodes; `k` consecutive actions per environment,
    /// `k` attempts at the same scene in one step), then resets the
    /// environments that are done: those where no attempt entered the
    /// obstacle, and those out of attempts.
    pub fn step(&mut self, actions: &[[f64; FREE_NODES]]) -> StepOutcome {
        let k = actions.len() / self.tasks.len().max(1);
        assert_eq!(
            actions.len(),
            self.tasks.len() * k,
            "k actions per environment"
        );
        let (rewards, collided, penalties) =
            score_parallel(&self.tasks, actions, self.threads, self.safety.as_ref());
        for i in 0..self.tasks.len() {
            let hit = collided[i * k..(i + 1) * k].iter().any(|c| *c);
            let keep = self.reset_on_success && hit && self.attempts[i] < self.max_attempts;
            if keep {
                self.attempts[i] += 1;
            } else {
                self.tasks[i] = self.dist.sample(&mut self.rng);
                self.attempts[i] = 1;
            }
        }
        StepOutcome {
            rewards,
            collided,
            penalties,
        }
    }
}

/// Rewards, collisions and (with `safety`) shaping penalties of `actions`
/// on `tasks` (`k` consecutive actions per task), on rayon's pool unless
/// `threads` is 1 (order kept); one pass over each path's samples gives all
/// three.
pub fn score_parallel(
    tasks: &[Task],
    actions: &[[f64; FREE_NODES]],
    threads: usize,
    safety: Option<&SafetyMargin>,
) -> (Vec<f64>, Vec<bool>, Vec<f64>) {
    use rayon::prelude::*;
    let k = (actions.len() / tasks.len().max(1)).max(1);
    let n = actions.len();
    let score = |i: usize| -> (f64, bool, f64) {
        let task = &tasks[i / k];
        let (reward, dist2) =
            total_reward_and_distances(&task.scene, &task.personality, &actions[i]);
        let collided = task
            .scene
            .obstacles()
            .iter()
            .zip(&dist2)
            .any(|(o, d2)| o.danger > 0.0 && *d2 < o.radius_m * o.radius_m);
        let penalty = safety.map_or(0.0, |s| s.penalty_from(task, &dist2));
        (reward, collided, penalty)
    };
    let scored: Vec<(f64, bool, f64)> = if threads <= 1 || n < 256 {
        (0..n).map(score).collect()
    } else {
        (0..n).into_par_iter().with_min_len(64).map(score).collect()
    };
    let mut rewards = Vec::with_capacity(n);
    let mut collided = Vec::with_capacity(n);
    let mut penalties = Vec::with_capacity(if safety.is_some() { n } else { 0 });
    for (r, c, p) in scored {
        rewards.push(r);
        collided.push(c);
        if safety.is_some() {
            penalties.push(p);
        }
    }
    (rewards, collided, penalties)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::Preset;
    use crate::reward::evaluate;
    use crate::train::config::default_weight_ranges;
    use rand::Rng;

    fn dist() -> SceneDistribution {
        SceneDistribution {
            obstacle_probability: 1.0,
            max_obstacles: 1,
            default_ratio_probability: 0.0,
            weight_ranges: default_weight_ranges(),
            moving_probability: 0.0,
        }
    }

    #[test]
    fn unit_ratios_give_the_default_personality() {
        assert_eq!(
            personality_from_ratios(&[1.0; 5]),
            Preset::Default.personality()
        );
    }

    #[test]
    fn enters_obstacle_agrees_with_the_negative_clearance_metric() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let t = dist().sample(&mut rng);
            let u: [f64; 10] = std::array::from_fn(|_| rng.random_range(-5.0..5.0));
            let path = crate::path::Path::from_free_nodes(&t.scene, &u).unwrap();
            let m = evaluate(&t.scene, &t.personality, &path).metrics;
            assert_eq!(
                enters_obstacle(&t.scene, &u),
                m.min_clearance_m.unwrap() < 0.0
            );
        }
    }

    #[test]
    fn a_conflicting_scene_is_kept_until_the_attempt_bound() {
        let mut env = BatchEnv::new(dist(), 1, true, 3, 1, 7);
        // Walk straight through the obstacle's centre every time.
        let through = |env: &BatchEnv| [env.tasks()[0].scene.obstacles()[0].center.x; 10];
        let first = env.tasks()[0];
        for _ in 0..2 {
            let a = through(&env);
            assert!(env.step(&[a]).collided[0]);
            assert_eq!(env.tasks()[0], first);
        }
        let a = through(&env);
        env.step(&[a]);
        assert_ne!(env.tasks()[0], first, "replaced after max_attempts");
    }

    #[test]
    fn a_scene_is_kept_when_any_of_its_attempts_conflicts() {
        let mut env = BatchEnv::new(dist(), 1, true, 3, 1, 7);
        let first = env.tasks()[0];
        let o = first.scene.obstacles()[0];
        let away = [if o.center.x > 0.0 { -5.0 } else { 5.0 }; 10];
        let out = env.step(&[away, [o.center.x; 10]]);
        assert_eq!(out.collided, [false, true]);
        assert_eq!(env.tasks()[0], first);
    }

    #[test]
    fn without_the_reset_mechanism_every_scene_is_replaced() {
        let mut env = BatchEnv::new(dist(), 1, false, 3, 1, 7);
        let first = env.tasks()[0];
        let a = [first.scene.obstacles()[0].center.x; 10];
        env.step(&[a]);
        assert_ne!(env.tasks()[0], first);
    }

    #[test]
    fn parallel_and_serial_scoring_agree() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let tasks: Vec<Task> = (0..600).map(|_| dist().sample(&mut rng)).collect();
        let actions: Vec<[f64; 10]> = (0..600)
            .map(|_| std::array::from_fn(|_| rng.random_range(-5.0..5.0)))
            .collect();
        assert_eq!(
            score_parallel(&tasks, &actions, 1, None),
            score_parallel(&tasks, &actions, 2, None)
        );
        // With the safety margin: the same penalties as one path at a time.
        let safety = SafetyMargin {
            margin_m: 0.15,
            coef: 20.0,
        };
        let (_, _, p1) = score_parallel(&tasks, &actions, 1, Some(&safety));
        let (_, _, p2) = score_parallel(&tasks, &actions, 2, Some(&safety));
        assert_eq!(p1, p2);
        for (i, (t, a)) in tasks.iter().zip(&actions).enumerate() {
            assert!((p1[i] - safety.penalty(t, a)).abs() < 1e-12);
        }
        assert!(p1.iter().any(|p| *p > 0.0));
    }
}
