//! The held-out comparison: a seeded set of queries the trainer never sees,
//! and how each planner scores on it.
//!
//! The set is drawn from the training distribution of scenes (start and goal
//! `x` uniform, the obstacle count uniform in 0–[`HELD_OUT_MAX_OBSTACLES`], …)
//! with a seed the trainer never uses; half its personalities are the presets
//! (keep-right included, so mirroring is exercised), half are drawn uniformly
//! from the model card's weight ranges, each side equally often.
//!
//! The measures: regret `R_best − R` (mean, 95th percentile), `R_best` the
//! better of the optimiser's (seeded with the policy's path) and the policy's
//! reward; the captured share `Σ(R − R_straight) / Σ(R_best − R_straight)`;
//! and the collision rate of docs/model.md §8.3: over the queries with an
//! obstacle of danger ≥ [`COLLISION_DANGER`] that the best known path stays
//! clear of, the share whose path has a sample strictly inside one.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::planners::{PlanFn, optimum_paths, par_map};
use crate::distribution::{SceneDistribution, personality_from_ratios};
use crate::path::{FREE_NODES, Path, straight_free_nodes};
use crate::personality::{Personality, Preset, WalkingSide};
use crate::policy::observation::WeightRanges;
use crate::reward::{evaluate, total_reward};
use crate::scene::Scene;
use crate::sfm::{SfmParams, simulate};

/// The seed of the held-out set (never used by the trainer's configs).
pub const HELD_OUT_SEED: u64 = 0x4e1d_0e57;
pub use crate::polish::COLLISION_DANGER;

/// The most obstacles of a held-out scene (counts 0..=4 equally likely).
pub const HELD_OUT_MAX_OBSTACLES: usize = 4;

/// The share of the moving held-out set's obstacles that move.
pub const HELD_OUT_MOVING_PROBABILITY: f64 = 0.5;

/// The held-out queries: still scenes.
pub fn held_out_set(n: usize, seed: u64, ranges: &WeightRanges) -> Vec<(Scene, Personality)> {
    draw_held_out(n, seed, ranges, 0.0)
}

/// The moving held-out queries: the same distribution, each obstacle moving
/// with probability [`HELD_OUT_MOVING_PROBABILITY`] (crate::distribution),
/// drawn with another stream of the seed than [`held_out_set`].
pub fn held_out_moving_set(
    n: usize,
    seed: u64,
    ranges: &WeightRanges,
) -> Vec<(Scene, Personality)> {
    draw_held_out(n, seed ^ MOVING_STREAM, ranges, HELD_OUT_MOVING_PROBABILITY)
}

/// What the moving set's seed is mixed with.
const MOVING_STREAM: u64 = 0x6d6f_7669_6e67;

/// The obstacle counts of the crowded held-out set: more than the
/// network's four slots, up to the bundled card's `max_obstacles`.
pub const CROWDED_OBSTACLES: std::ops::RangeInclusive<usize> = 5..=8;

/// What the crowded set's seed is mixed with.
const CROWDED_STREAM: u64 = 0x0063_726f_7764_6564;

/// The crowded held-out queries, for a card with `obstacle_windows`
/// (docs/model.md §7.1, "More obstacles than slots"), each scene with
/// [`CROWDED_OBSTACLES`] obstacles (uniformly), from two more streams of
/// the seed: the first half drawn as the still set, the second as the
/// moving set.
pub fn held_out_crowded_set(
    n: usize,
    seed: u64,
    ranges: &WeightRanges,
) -> Vec<(Scene, Personality)> {
    let (s, p) = (seed ^ CROWDED_STREAM, HELD_OUT_MOVING_PROBABILITY);
    let mut queries = draw_counts(n / 2, s, ranges, 0.0, CROWDED_OBSTACLES);
    queries.extend(draw_counts(n - n / 2, s ^ 1, ranges, p, CROWDED_OBSTACLES));
    queries
}

fn draw_held_out(
    n: usize,
    seed: u64,
    ranges: &WeightRanges,
    moving_probability: f64,
) -> Vec<(Scene, Personality)> {
    let counts = 0..=HELD_OUT_MAX_OBSTACLES;
    draw_counts(n, seed, ranges, moving_probability, counts)
}

/// `n` held-out queries whose scenes hold `counts` obstacles: drawn with
/// obstacle counts uniform in 0 to its end, a scene outside it drawn again.
fn draw_counts(
    n: usize,
    seed: u64,
    ranges: &WeightRanges,
    moving_probability: f64,
    counts: std::ops::RangeInclusive<usize>,
) -> Vec<(Scene, Personality)> {
    let dist =
        SceneDistribution::uniform_counts(*counts.end(), *ranges).with_moving(moving_probability);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let task = loop {
                let task = dist.sample(&mut rng);
                if counts.contains(&task.scene.obstacles().len()) {
                    break task;
                }
            };
            let personality = if i % 2 == 0 {
                Preset::ALL[rng.random_range(0..Preset::ALL.len())].personality()
            } else {
                let side = if rng.random_bool(0.5) {
                    WalkingSide::Left
                } else {
                    WalkingSide::Right
                };
                personality_from_ratios(&task.rho).with_side(side)
            };
            (task.scene, personality)
        })
        .collect()
}

/// The per-query numbers of one planner.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub reward: f64,
    /// Each obstacle's clearance (`‖s_j − o‖ − r` at its closest sample).
    pub clearances: Vec<f64>,
}

/// Summary of one planner over the held-out set (or one part of it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub mean_reward: f64,
    pub mean_regret: f64,
    pub p95_regret: f64,
    /// `Σ(R − R_straight) / Σ(R_opt − R_straight)`.
    pub captured_share: f64,
    /// Share of the queries with an avoidable dangerous obstacle whose path
    /// collides with one (docs/model.md §8.3).
    pub collision_rate: f64,
}

/// One planner's summary over every query, per obstacle count and by motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Summaries {
    pub all: Summary,
    /// Index = obstacle count.
    pub by_count: Vec<Summary>,
    /// The scenes whose obstacles all stand still (index 0) and those with
    /// a moving obstacle (index 1).
    pub by_motion: [Summary; 2],
}

/// The whole held-out comparison.
#[derive(Debug, Clone)]
pub struct HeldOut {
    pub queries: usize,
    /// Queries with an avoidable dangerous obstacle (where collisions count).
    pub dangerous_scenes: usize,
    /// Queries per obstacle count, and of those with an avoidable dangerous obstacle.
    pub by_count: Vec<(usize, usize)>,
    /// The same for still scenes and for scenes with a moving obstacle.
    pub by_motion: [(usize, usize); 2],
    pub policy: Summaries,
    pub optimizer: Summaries,
    pub straight: Summaries,
    pub sfm: Summaries,
}

fn outcome(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> Outcome {
    let path = Path::from_free_nodes_unchecked(scene, u);
    Outcome {
        reward: total_reward(scene, p, u),
        clearances: evaluate(scene, p, &path).metrics.obstacle_clearances_m,
    }
}

/// The obstacles of `scene` where a collision counts (docs/model.md §8.3):
/// danger ≥ 0.3 and the best known path (`best`) stays clear of it.
pub fn avoidable_dangerous(scene: &Scene, best: &Outcome) -> Vec<usize> {
    scene
        .obstacles()
        .iter()
        .zip(&best.clearances)
        .enumerate()
        .filter(|(_, (o, c))| o.danger >= COLLISION_DANGER && **c >= 0.0)
        .map(|(i, _)| i)
        .collect()
}

/// Whether `o` collides with one of the obstacles `avoidable`.
fn collides(o: &Outcome, avoidable: &[usize]) -> bool {
    avoidable.iter().any(|&i| o.clearances[i] < 0.0)
}

/// Summarises the queries `idx` of one planner.
fn summarise(
    idx: &[usize],
    outcomes: &[Outcome],
    optimum: &[f64],
    straight: &[f64],
    avoidable: &[Vec<usize>],
) -> Summary {
    if idx.is_empty() {
        return Summary {
            mean_reward: f64::NAN,
            mean_regret: f64::NAN,
            p95_regret: f64::NAN,
            captured_share: f64::NAN,
            collision_rate: f64::NAN,
        };
    }
    let n = idx.len() as f64;
    let mut regrets: Vec<f64> = idx
        .iter()
        .map(|&i| optimum[i] - outcomes[i].reward)
        .collect();
    regrets.sort_by(f64::total_cmp);
    let p95 = regrets[((regrets.len() as f64 * 0.95).ceil() as usize).clamp(1, regrets.len()) - 1];
    let gain: f64 = idx.iter().map(|&i| outcomes[i].reward - straight[i]).sum();
    let best_gain: f64 = idx.iter().map(|&i| optimum[i] - straight[i]).sum();
    let dangerous: Vec<usize> = idx
        .iter()
        .copied()
        .filter(|&i| !avoidable[i].is_empty())
        .collect();
    let collided = dangerous
        .iter()
        .filter(|&&i| collides(&outcomes[i], &avoidable[i]))
        .count();
    Summary {
        mean_reward: idx.iter().map(|&i| outcomes[i].reward).sum::<f64>() / n,
        mean_regret: regrets.iter().sum::<f64>() / n,
        p95_regret: p95,
        // Without anything to gain (e.g. every straight line optimal) the
        // share is 1.
        captured_share: if best_gain > 0.0 {
            gain / best_gain
        } else {
            1.0
        },
        collision_rate: collided as f64 / dangerous.len().max(1) as f64,
    }
}

/// Compares `policy` with the optimiser (seeded by the policy's path), the
/// straight line and the SFM on `queries`.
pub fn compare(queries: &[(Scene, Personality)], policy: &PlanFn) -> anyhow::Result<HeldOut> {
    let policy_u = policy(queries)?;
    let optimum_u = optimum_paths(queries, &policy_u);
    let sfm_u = sfm_paths(queries);
    let of = |us: &[[f64; FREE_NODES]]| -> Vec<Outcome> {
        queries
            .iter()
            .zip(us)
            .map(|((s, p), u)| outcome(s, p, u))
            .collect()
    };
    let straight_u: Vec<[f64; FREE_NODES]> = queries
        .iter()
        .map(|(s, _)| straight_free_nodes(s))
        .collect();
    let (pol, opt, st, sfm) = (of(&policy_u), of(&optimum_u), of(&straight_u), of(&sfm_u));
    // The best known path of each query: the optimiser's, or the policy's
    // where it is better (docs/model.md §8.3).
    let best: Vec<&Outcome> = opt
        .iter()
        .zip(&pol)
        .map(|(o, p)| if p.reward > o.reward { p } else { o })
        .collect();
    let optimum: Vec<f64> = best.iter().map(|o| o.reward).collect();
    let straight: Vec<f64> = st.iter().map(|o| o.reward).collect();
    let avoidable: Vec<Vec<usize>> = queries
        .iter()
        .zip(&best)
        .map(|((s, _), b)| avoidable_dangerous(s, b))
        .collect();
    let all: Vec<usize> = (0..queries.len()).collect();
    let groups = by_obstacle_count(queries);
    let motion = by_motion(queries);
    let summaries = |outcomes: &[Outcome]| {
        let of = |g: &Vec<usize>| summarise(g, outcomes, &optimum, &straight, &avoidable);
        Summaries {
            all: of(&all),
            by_count: groups.iter().map(of).collect(),
            by_motion: [of(&motion[0]), of(&motion[1])],
        }
    };
    let sizes = |g: &Vec<usize>| {
        (
            g.len(),
            g.iter().filter(|&&i| !avoidable[i].is_empty()).count(),
        )
    };
    Ok(HeldOut {
        queries: queries.len(),
        dangerous_scenes: avoidable.iter().filter(|a| !a.is_empty()).count(),
        by_count: groups.iter().map(sizes).collect(),
        by_motion: [sizes(&motion[0]), sizes(&motion[1])],
        policy: summaries(&pol),
        optimizer: summaries(&opt),
        straight: summaries(&st),
        sfm: summaries(&sfm),
    })
}

/// The SFM's path for each query, over all cores.
fn sfm_paths(queries: &[(Scene, Personality)]) -> Vec<[f64; FREE_NODES]> {
    par_map(queries, |scene, p, _| {
        simulate(scene, p.walking_side, &SfmParams::default())
            .path
            .free_nodes()
    })
}

/// The queries' indices of still scenes and of scenes with a moving obstacle.
fn by_motion(queries: &[(Scene, Personality)]) -> [Vec<usize>; 2] {
    let (moving, still): (Vec<usize>, Vec<usize>) =
        (0..queries.len()).partition(|&i| queries[i].0.has_moving_obstacles());
    [still, moving]
}

/// The queries' indices grouped by obstacle count (index = count, from 0 to
/// the largest count in `queries`; a count no query has is an empty group).
fn by_obstacle_count(queries: &[(Scene, Personality)]) -> Vec<Vec<usize>> {
    let max_count = queries
        .iter()
        .map(|(s, _)| s.obstacles().len())
        .max()
        .unwrap_or(0);
    (0..=max_count)
        .map(|c| {
            (0..queries.len())
                .filter(|&i| queries[i].0.obstacles().len() == c)
                .collect()
        })
        .collect()
}
