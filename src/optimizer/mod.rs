//! The `optimizer` planner: a per-request numerical optimiser of the total
//! reward over the ten free nodes `u_1..u_10` (docs/model.md §7), the reference optimum
//! that the policy is measured against.
//!
//! Design. The reward of docs/model.md §4 is a *chain*: every term depends on one
//! segment (R1, R3 and the samples of R4–R6 that lie on it, two neighbouring
//! nodes) or on one turn (R2, three neighbouring nodes). It has Heaviside steps
//! (wrong-side, boundary and direction-change counts, the obstacle's edge), so
//! it is optimised without gradients, in four phases:
//!
//! 1. **Global grid.** Dynamic programming over the chain finds the best path
//!    whose nodes lie on a grid across the corridor (`grid_step_m`), exactly,
//!    in `O(11·G³)` for `G` grid points.
//! 2. **Starts.** Beside that, the straight line S→G, the caller's seeds (e.g.
//!    the policy's path), detours passing each side of the obstacle, and the
//!    straight line pushed onto the preferred walking side.
//! 3. **Polish.** Each start is improved by a shrinking *box search*: the same
//!    dynamic programme over five candidates per node (`u_k + {0, ±h, ±2h}`),
//!    which moves any subset of nodes jointly; `h` halves whenever the box
//!    holds nothing better, down to `polish_min_step_m`. This walks along the
//!    Heaviside edges where the optimum usually sits.
//! 4. **Restarts.** The cross-entropy method restarted from the best distinct
//!    local optima (and from random paths, if asked), each result polished
//!    again.
//!
//! The search scores paths with an internal chain form of the reward whose
//! samples are bit-identical to docs/model.md §3; the reported total is recomputed by
//! [`total_reward`]. Deterministic for a given seed.
//!
//! Moving obstacles. A moving obstacle's terms on a segment depend on when the
//! walker gets there, so on the length walked before it. The chain scores a
//! path at its own times; the dynamic programme carries each state's walked
//! length as a label, and solves each grid twice, the second time favouring
//! prefixes that arrive later. In the box search's coarser steps, a state a
//! moving obstacle can reach takes the predecessor best at its own timing
//! ([`OptimizerConfig::moving_exact_step_m`]). Plain paths across the
//! corridor are polished beside the other starts, and the winner is searched
//! on the exact reward.
//!
//! Rooms: `chain.rs` holds the chain form of the reward (`mover.rs` a moving
//! obstacle's terms in it), `dp.rs` the dynamic programme over it (`dp/time.rs`
//! its labels of time, `dp/cache.rs` the box search's table kept from one
//! programme to the next), `starts.rs` phase 2's heuristic starts and `search.rs`
//! the polish and the CEM restarts; this file runs the four phases. `local.rs`
//! is not a phase: it climbs a still scene's policy answer on the chain, a node
//! at a time (the policy planner's last step, docs/model.md §7.1).

mod chain;
mod dp;
mod local;
mod mover;
mod rows;
mod search;
mod starts;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::path::{FREE_NODES, SEGMENT_COUNT};
use crate::personality::Personality;
use crate::reward::{ranking_reward, total_reward};
use crate::scene::{Scene, WALL_X_M};
use chain::Chain;
use dp::Dp;
pub use local::climb_still;
use search::{cem, polish};
use starts::heuristic_starts;

/// Settings of the optimiser. [`OptimizerConfig::default`] answers one query
/// in a few milliseconds; [`OptimizerConfig::thorough`] spends far more for
/// reference optima.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizerConfig {
    /// Seed of the random sampler (CEM restarts and random starts).
    pub seed: u64,
    /// Spacing of the global grid, metres (0.06 → 168 points across the corridor).
    pub grid_step_m: f64,
    /// Largest step of the box-search polish, metres.
    pub polish_max_step_m: f64,
    /// The polish stops once its step falls below this, metres.
    pub polish_min_step_m: f64,
    /// Global grids: grid `g` (from 0) has spacing
    /// `grid_step_m·(1 + grid_growth·g)`.
    /// Their optima differ where the best path hangs on a Heaviside edge, so
    /// each is polished.
    pub grids: usize,
    /// See [`OptimizerConfig::grids`].
    pub grid_growth: f64,
    /// Global grids when an obstacle moves, each solved twice: with the
    /// best prefix at every state and favouring later arrivals. Grid `g`
    /// has spacing `moving_grid_step_m·(1 + grid_growth·g)`.
    pub moving_grids: usize,
    /// Spacing of the first grid when an obstacle moves, metres: there the
    /// grids find the timing, which is coarse, and the polish the edges.
    pub moving_grid_step_m: f64,
    /// When an obstacle moves, the starts are polished down to 1 mm and
    /// only the best this many on down to `polish_min_step_m`.
    pub moving_fine_polishes: usize,
    /// How much the second solve of a moving scene's grid favours a prefix
    /// that arrives later, per metre walked (reward units).
    pub lateness_per_m: f64,
    /// When an obstacle moves, the box-search polish's programme scores
    /// each predecessor of a state that a moving obstacle can reach at its
    /// own timing while the box's step is at least this, metres (`∞`:
    /// never): where to be when decides there, and the best prefix before
    /// the segment's terms is often too early or too late for them.
    pub moving_exact_step_m: f64,
    /// When an obstacle moves, plain paths across the corridor are polished
    /// beside the other starts, at every `x` from −4 m to 4 m this far
    /// apart, metres.
    pub moving_plain_spacing_m: f64,
    /// Heuristic starts polished besides the grid optima and the caller's
    /// seeds (best first).
    pub polished_starts: usize,
    /// CEM restarts from the best distinct local optima.
    pub restarts: usize,
    /// Extra CEM restarts from uniformly random paths.
    pub random_restarts: usize,
    /// Candidates sampled per CEM iteration.
    pub population: usize,
    /// Best candidates kept to refit the CEM sampling distribution.
    pub elite: usize,
    /// Iterations per CEM restart.
    pub iterations: usize,
    /// Initial standard deviation of each node in a CEM restart, metres.
    pub initial_sigma_m: f64,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        OptimizerConfig {
            seed: 0x5eed,
            grid_step_m: 0.06,
            polish_max_step_m: 0.5,
            polish_min_step_m: 1e-6,
            grids: 6,
            grid_growth: 0.37,
            moving_grids: 2,
            moving_grid_step_m: 0.12,
            moving_fine_polishes: 3,
            lateness_per_m: 0.02,
            moving_exact_step_m: 0.1,
            moving_plain_spacing_m: 4.0,
            polished_starts: 2,
            restarts: 2,
            random_restarts: 0,
            population: 24,
            elite: 6,
            iterations: 15,
            initial_sigma_m: 0.5,
        }
    }
}

impl OptimizerConfig {
    /// A much longer search (finer grid, every start polished, many CEM
    /// restarts, random ones too) for reference optima and checks.
    pub fn thorough(seed: u64) -> Self {
        // Each seed gets its own grid (167–250 intervals), so runs differ in
        // their grid optimum as well as in their random restarts.
        let jitter = (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
        let grid_step_m = 0.04 + 0.02 * jitter;
        OptimizerConfig {
            seed,
            grid_step_m,
            polish_max_step_m: 1.0,
            polish_min_step_m: 1e-8,
            grids: 4,
            grid_growth: 0.5,
            moving_grids: 4,
            moving_grid_step_m: grid_step_m,
            moving_fine_polishes: usize::MAX,
            lateness_per_m: 0.02,
            moving_exact_step_m: f64::INFINITY,
            moving_plain_spacing_m: 2.0,
            polished_starts: usize::MAX,
            restarts: 8,
            random_restarts: 8,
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
    /// Its total reward, [`total_reward`] of `free_nodes`.
    pub total: f64,
    /// Work spent, in whole-path reward evaluations (segment evaluations / 11).
    pub evaluations: usize,
}

/// Maximises the total reward of docs/model.md §4 for `scene` and `personality`.
/// `seeds` are extra starting paths (e.g. the policy's); values outside the
/// corridor are clamped into it.
pub fn optimize(
    scene: &Scene,
    personality: &Personality,
    seeds: &[[f64; FREE_NODES]],
    config: &OptimizerConfig,
) -> Optimum {
    optimize_until(scene, personality, seeds, config, &|| false)
}

/// As [`optimize`], asking `stop` between the grids, the polishes and the
/// restarts (each well under a millisecond at the default settings) and
/// returning the best path so far once it says yes: a server stops the
/// work of a request nobody waits for any more.
pub fn optimize_until(
    scene: &Scene,
    personality: &Personality,
    seeds: &[[f64; FREE_NODES]],
    config: &OptimizerConfig,
    stop: &dyn Fn() -> bool,
) -> Optimum {
    let chain = Chain::new(scene, personality);
    let mut seeds = seeds.to_vec();
    if !chain.movers.is_empty() {
        seeds.extend(plain_paths(scene, config.moving_plain_spacing_m));
    }
    let mut best = run_phases(&chain, scene, personality, &seeds, config, stop);
    if !chain.movers.is_empty() {
        // The chain scores a path at its own times, but its programmes keep
        // one prefix per state: a search on the exact reward has the last word.
        exact_polish(scene, personality, &mut best, EXACT_MIN_STEP_M);
    }
    best
}

/// The optimum of one global grid with spacing about `step_m` across the
/// corridor, solved as a moving scene's second solve is (favouring
/// prefixes that arrive later, [`OptimizerConfig::lateness_per_m`]),
/// unpolished: where a path passes each obstacle, ahead of it or behind,
/// around it or between, in about a millisecond at a coarse `step_m`.
pub fn grid_path(scene: &Scene, personality: &Personality, step_m: f64) -> [f64; FREE_NODES] {
    let chain = Chain::new(scene, personality);
    let mut work = Dp::default();
    work.lateness = OptimizerConfig::default().lateness_per_m;
    let grid = grid_points(step_m);
    work.solve_grid(&chain, &grid, grid[1] - grid[0]).0
}

/// The finest step of the search on the exact reward, metres: each try
/// costs about a microsecond, so it goes on well past the box search's
/// finest step.
const EXACT_MIN_STEP_M: f64 = 1e-9;

/// Plain paths across the corridor, at each `x` from −4 m to 4 m every
/// `spacing_m`: all along it, across early and then back to the straight
/// line, and the reverse. Where to be when is what a moving scene is
/// about, and these pass a moving obstacle early, late and on either side.
fn plain_paths(scene: &Scene, spacing_m: f64) -> Vec<[f64; FREE_NODES]> {
    let straight = crate::path::straight_free_nodes(scene);
    let half = FREE_NODES / 2;
    let count = (2.0 * PLAIN_X_M / spacing_m.max(0.1)).floor() as usize + 1;
    (0..count)
        .map(|i| -PLAIN_X_M + spacing_m * i as f64)
        .flat_map(|x| {
            [
                std::array::from_fn(|_| x),
                std::array::from_fn(|k| if k < half { x } else { straight[k] }),
                std::array::from_fn(|k| if k < half { straight[k] } else { x }),
            ]
        })
        .collect()
}

/// Coordinate search on the reward from `best`: each node in turn tries a
/// step either way, kept when the total rises; the step halves whenever no
/// node moves, from 0.25 m down to `min_step`: single nodes moved on the
/// exact reward, where the box search's programme, keeping one prefix per
/// state, may not follow a change of timing. The tries are ranked by [`ranking_reward`] (the exact reward to about 1e-15
/// relative, a moving obstacle checked only where samples can reach it);
/// the path found is scored with [`total_reward`], and kept only if that
/// is no lower than `best`'s.
fn exact_polish(scene: &Scene, personality: &Personality, best: &mut Optimum, min_step: f64) {
    let mut step = 0.25;
    let mut evaluations = 0;
    let mut u_best = best.free_nodes;
    let mut r_best = ranking_reward(scene, personality, &u_best);
    while step >= min_step {
        let mut moved = false;
        for k in 0..FREE_NODES {
            for dir in [-1.0, 1.0] {
                let mut u = u_best;
                u[k] = (u[k] + dir * step).clamp(-WALL_X_M, WALL_X_M);
                let r = ranking_reward(scene, personality, &u);
                evaluations += 1;
                if r > r_best {
                    (u_best, r_best) = (u, r);
                    moved = true;
                }
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    best.evaluations += evaluations;
    if u_best != best.free_nodes {
        let total = total_reward(scene, personality, &u_best);
        if total >= best.total {
            (best.free_nodes, best.total) = (u_best, total);
        }
    }
}

/// How far from the centre line the plain starts of a moving scene go, metres.
const PLAIN_X_M: f64 = 4.0;

/// The four phases on `chain`, the winner scored exactly.
fn run_phases(
    chain: &Chain,
    scene: &Scene,
    personality: &Personality,
    seeds: &[[f64; FREE_NODES]],
    config: &OptimizerConfig,
    stop: &dyn Fn() -> bool,
) -> Optimum {
    let mut work = Dp::default();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);

    // Phase 1: the optima of the global grids.
    let mut starts = grid_optima(chain, &mut work, config, stop);
    // Phase 2: the caller's seeds, and the best few heuristic starts.
    starts.extend(seeds.iter().map(|s| s.map(clamp_x)));
    let mut others: Vec<([f64; FREE_NODES], f64)> = heuristic_starts(scene, personality)
        .into_iter()
        .map(|u| (u, chain.value(&u)))
        .collect();
    others.sort_by(|a, b| b.1.total_cmp(&a.1));
    starts.extend(others.iter().take(config.polished_starts).map(|(u, _)| *u));

    // Phase 3: polish every distinct start.
    let mut optima = polish_starts(chain, &mut work, &starts, config, stop);

    // Phase 4: CEM restarts from the best local optima and random paths.
    let mut restarts: Vec<([f64; FREE_NODES], f64)> = optima
        .iter()
        .cycle()
        .take(config.restarts.min(optima.len() * 2))
        .map(|o| (o.0, config.initial_sigma_m))
        .collect();
    for _ in 0..config.random_restarts {
        let u: [f64; FREE_NODES] = std::array::from_fn(|_| rng.random_range(-WALL_X_M..=WALL_X_M));
        restarts.push((u, 2.0 * config.initial_sigma_m));
    }
    for (mean, sigma) in restarts {
        if stop() {
            break;
        }
        let found = cem(chain, mean, sigma, config, &mut rng);
        optima.push(polish(chain, &mut work, found, config));
    }

    // The winner, scored exactly.
    let mut best = Optimum {
        free_nodes: optima[0].0,
        total: f64::NEG_INFINITY,
        evaluations: 0,
    };
    for (u, _) in &optima {
        let total = total_reward(scene, personality, u);
        if total > best.total {
            best.total = total;
            best.free_nodes = *u;
        }
    }
    best.evaluations = (chain.segment_evaluations.get() + 10 * optima.len()) / SEGMENT_COUNT;
    best
}

/// Phase 3: each distinct start polished, best first. When an obstacle
/// moves and there are more starts than
/// [`OptimizerConfig::moving_fine_polishes`], each is polished down to
/// [`MOVING_COARSE_STEP_M`] only, and the best that many on down to the
/// config's finest step.
fn polish_starts(
    chain: &Chain,
    work: &mut Dp,
    starts: &[[f64; FREE_NODES]],
    config: &OptimizerConfig,
    stop: &dyn Fn() -> bool,
) -> Vec<([f64; FREE_NODES], f64)> {
    let two_level = !chain.movers.is_empty() && starts.len() > config.moving_fine_polishes;
    let coarse = OptimizerConfig {
        polish_min_step_m: config.polish_min_step_m.max(MOVING_COARSE_STEP_M),
        ..*config
    };
    let first = if two_level { &coarse } else { config };
    let mut optima: Vec<([f64; FREE_NODES], f64)> = Vec::new();
    for (i, u) in starts.iter().enumerate() {
        if starts[..i].iter().any(|o| same_path(o, u)) {
            continue;
        }
        if stop() && !optima.is_empty() {
            break;
        }
        optima.push(polish(chain, work, *u, first));
    }
    optima.sort_by(|a, b| b.1.total_cmp(&a.1));
    optima.dedup_by(|a, b| same_path(&a.0, &b.0));
    if two_level {
        let fine = OptimizerConfig {
            polish_max_step_m: 2.0 * MOVING_COARSE_STEP_M,
            ..*config
        };
        for o in optima.iter_mut().take(config.moving_fine_polishes) {
            *o = polish(chain, work, o.0, &fine);
        }
        optima.sort_by(|a, b| b.1.total_cmp(&a.1));
        optima.dedup_by(|a, b| same_path(&a.0, &b.0));
    }
    optima
}

/// The finest step of the first polish of a moving scene's starts, metres.
const MOVING_COARSE_STEP_M: f64 = 1e-3;

/// Phase 1: the optimum of each global grid. When an obstacle moves, the
/// first [`OptimizerConfig::moving_grids`] grids are each solved twice: with
/// each state's predecessor the best prefix, and with it favouring later
/// arrivals by [`OptimizerConfig::lateness_per_m`] (`dp/time.rs`), since
/// the best prefix up to a node is often too early for what follows.
fn grid_optima(
    chain: &Chain,
    work: &mut Dp,
    config: &OptimizerConfig,
    stop: &dyn Fn() -> bool,
) -> Vec<[f64; FREE_NODES]> {
    let grid = |step: f64, g: usize| grid_points(step * (1.0 + config.grid_growth * g as f64));
    if chain.movers.is_empty() {
        return (0..config.grids.max(1))
            .take_while(|_| !stop())
            .map(|g| {
                let grid = grid(config.grid_step_m, g);
                work.solve_grid(chain, &grid, grid[1] - grid[0]).0
            })
            .collect();
    }
    let mut out = Vec::new();
    for lateness in [0.0, config.lateness_per_m] {
        work.lateness = lateness;
        for g in 0..config.moving_grids.max(1) {
            if stop() && !out.is_empty() {
                break;
            }
            let grid = grid(config.moving_grid_step_m, g);
            out.push(work.solve_grid(chain, &grid, grid[1] - grid[0]).0);
        }
    }
    work.lateness = 0.0;
    out
}

fn clamp_x(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-WALL_X_M, WALL_X_M)
    }
}

fn same_path(a: &[f64; FREE_NODES], b: &[f64; FREE_NODES]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
}

/// Grid points from -5 to 5 with spacing about `step` (both walls included).
fn grid_points(step: f64) -> Vec<f64> {
    let n = ((2.0 * WALL_X_M / step.max(1e-3)).round() as usize).max(2);
    (0..=n)
        .map(|i| -WALL_X_M + 2.0 * WALL_X_M * i as f64 / n as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::path::straight_free_nodes;
    use crate::personality::{Preset, Weights};
    use crate::scene::{Clock, Obstacle};

    /// Scenes without, with one and with a wall-side obstacle.
    pub(super) fn scenes() -> Vec<Scene> {
        vec![
            Scene::new(-1.0, -2.0, &[]).unwrap(),
            Scene::new(-1.0, -2.0, &[Obstacle::new(-1.2, 0.0, 1.0, 0.8).unwrap()]).unwrap(),
            Scene::new(3.0, 4.5, &[Obstacle::new(4.0, -3.0, 2.0, 1.0).unwrap()]).unwrap(),
        ]
    }

    #[test]
    fn without_an_obstacle_the_default_walker_keeps_left_on_a_straight_line() {
        let scene = scenes()[0];
        let best = optimize(
            &scene,
            &Preset::Default.personality(),
            &[],
            &OptimizerConfig::default(),
        );
        // Start and goal on the left: the straight line is optimal.
        let straight = straight_free_nodes(&scene);
        for (a, b) in best.free_nodes.iter().zip(straight) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        assert_eq!(
            best.total,
            total_reward(&scene, &Preset::Default.personality(), &best.free_nodes)
        );
    }

    #[test]
    fn a_dangerous_obstacle_on_the_line_is_avoided() {
        let scene = scenes()[1];
        let p = Personality {
            weights: Weights {
                obstacle: 0.3,
                ..Weights::DEFAULT
            },
            ..Preset::Default.personality()
        };
        let best = optimize(&scene, &p, &[], &OptimizerConfig::default());
        let path = crate::path::Path::from_free_nodes(&scene, &best.free_nodes).unwrap();
        let e = crate::reward::evaluate(&scene, &p, &path);
        assert!(e.metrics.min_clearance_m.unwrap() >= 0.0);
        assert!(best.total > total_reward(&scene, &p, &straight_free_nodes(&scene)) + 0.1);
    }

    #[test]
    fn seeds_outside_the_corridor_are_clamped() {
        let scene = scenes()[0];
        let best = optimize(
            &scene,
            &Preset::Default.personality(),
            &[[f64::NAN, 9.0, -9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
            &OptimizerConfig::default(),
        );
        assert!(best.free_nodes.iter().all(|x| x.abs() <= 5.0));
        assert!(best.total.is_finite());
    }

    /// A walker leaving at 3 s at 1.2 m/s past a cyclist crossing, a
    /// walker coming down, one overtaking and a still obstacle.
    pub(super) fn moving_scene() -> Scene {
        let obstacles = [
            Obstacle::moving(-13.0, 0.0, 1.0, 0.9, 4.0, 0.0).unwrap(),
            Obstacle::moving(-1.0, 16.0, 0.8, 0.7, 0.0, -1.0).unwrap(),
            Obstacle::moving(0.5, -20.0, 1.5, 0.6, 0.2, 2.5).unwrap(),
            Obstacle::new(2.0, 3.0, 1.2, 0.5).unwrap(),
        ];
        let clock = Clock {
            depart_s: 3.0,
            speed_mps: 1.2,
        };
        Scene::timed(-1.0, 1.5, &obstacles, clock, "/obstacles", true).unwrap()
    }

    #[test]
    fn the_chain_scores_a_path_at_its_own_times_as_the_reward_does() {
        let scene = moving_scene();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for preset in Preset::ALL {
            let p = preset.personality();
            let chain = Chain::new(&scene, &p);
            for _ in 0..200 {
                let u: [f64; FREE_NODES] = std::array::from_fn(|_| rng.random_range(-5.0..=5.0));
                let (a, b) = (chain.value(&u), total_reward(&scene, &p, &u));
                assert!((a - b).abs() < 1e-12, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn the_grid_programme_scores_its_path_at_that_paths_own_times() {
        // Each state's label is the length its own prefix walked, so the
        // value the programme reports for its path is the path's value
        // (the grid's closed form differs only at an edge, by rounding).
        let scene = moving_scene();
        let p = Preset::Cautious.personality();
        let chain = Chain::new(&scene, &p);
        for (step, lateness) in [(0.25, 0.0), (0.13, 0.0), (0.25, 0.05)] {
            let grid = grid_points(step);
            let mut dp = Dp::default();
            dp.lateness = lateness;
            let (u, v) = dp.solve_grid(&chain, &grid, grid[1] - grid[0]);
            assert!(
                (chain.value(&u) - v).abs() < 1e-9,
                "{} vs {v}",
                chain.value(&u)
            );
            let (_, cubic) = Dp::default().solve(&chain, &std::array::from_fn(|k| vec![u[k]]));
            assert!((cubic - v).abs() < 1e-9, "{cubic} vs {v}");
        }
    }
}
