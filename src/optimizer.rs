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

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::path::straight_free_nodes;
use crate::path::{
    FREE_NODES, NODE_COUNT, NODE_SPACING_M, SAMPLES_PER_SEGMENT, SEGMENT_COUNT, node_y,
};
use crate::personality::{Personality, WalkingSide};
use crate::reward::{
    BOUNDARY_X_M, DIRECTION_CHANGE_DEG, OUTSIDE_OBSTACLE_REWARD, segment_heaviside_counts,
    total_reward,
};
use crate::scene::{Scene, WALL_X_M};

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
        OptimizerConfig {
            seed,
            grid_step_m: 0.04 + 0.02 * jitter,
            polish_max_step_m: 1.0,
            polish_min_step_m: 1e-8,
            grids: 4,
            grid_growth: 0.5,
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
    let mut work = Dp::default();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);

    // Phase 1: the optima of the global grids.
    let mut starts: Vec<[f64; FREE_NODES]> = (0..config.grids.max(1))
        .take_while(|_| !stop())
        .map(|g| {
            let grid = grid_points(config.grid_step_m * (1.0 + config.grid_growth * g as f64));
            work.solve_grid(&chain, &grid, grid[1] - grid[0]).0
        })
        .collect();
    // Phase 2: the caller's seeds, and the best few heuristic starts.
    starts.extend(seeds.iter().map(|s| s.map(clamp_x)));
    let mut others: Vec<([f64; FREE_NODES], f64)> = heuristic_starts(scene, personality)
        .into_iter()
        .map(|u| (u, chain.value(&u)))
        .collect();
    others.sort_by(|a, b| b.1.total_cmp(&a.1));
    starts.extend(others.iter().take(config.polished_starts).map(|(u, _)| *u));

    // Phase 3: polish every distinct start.
    let mut optima: Vec<([f64; FREE_NODES], f64)> = Vec::new();
    for (i, u) in starts.iter().enumerate() {
        if starts[..i].iter().any(|o| same_path(o, u)) {
            continue;
        }
        if stop() && !optima.is_empty() {
            break;
        }
        optima.push(polish(&chain, &mut work, *u, config));
    }
    optima.sort_by(|a, b| b.1.total_cmp(&a.1));
    optima.dedup_by(|a, b| same_path(&a.0, &b.0));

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
        let found = cem(&chain, mean, sigma, config, &mut rng);
        optima.push(polish(&chain, &mut work, found, config));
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

/// The straight line; detours around each side of each obstacle that can
/// change the reward; with several obstacles, the detours that pass each of
/// the (up to [`COMBINED_OBSTACLES`]) obstacles nearest the straight line on
/// a chosen side, every combination of sides; the straight line pushed onto
/// the preferred side.
fn heuristic_starts(scene: &Scene, personality: &Personality) -> Vec<[f64; FREE_NODES]> {
    let straight = straight_free_nodes(scene);
    let mut out = vec![straight];
    // Near obstacle `o`, blend the straight line towards its passing line.
    let blend = |o: &crate::scene::Obstacle, side: f64, k: usize| -> Option<(f64, f64)> {
        let pass_x = o.center.x + side * (o.radius_m + 0.3);
        let dy = (node_y(k + 1) - o.center.y).abs();
        let reach = o.radius_m + 2.0;
        (dy < reach).then(|| {
            let w = 1.0 - dy / reach;
            (w, clamp_x(straight[k] + w * (pass_x - straight[k])))
        })
    };
    let counting: Vec<&crate::scene::Obstacle> = counting_obstacles(scene, personality).collect();
    for o in &counting {
        for side in [-1.0, 1.0] {
            out.push(std::array::from_fn(|k| {
                blend(o, side, k).map_or(straight[k], |(_, x)| x)
            }));
            out.push([clamp_x(o.center.x + side * (o.radius_m + 0.3)); FREE_NODES]);
        }
    }
    if counting.len() >= 2 {
        // The obstacles nearest the straight line (by clearance at its height).
        let line_x = |y: f64| {
            let (xs, xg) = (scene.start().x, scene.goal().x);
            xs + (xg - xs) * (y - crate::scene::START_Y_M)
                / (crate::scene::GOAL_Y_M - crate::scene::START_Y_M)
        };
        let mut near = counting.clone();
        near.sort_by(|a, b| {
            let c =
                |o: &crate::scene::Obstacle| (line_x(o.center.y) - o.center.x).abs() - o.radius_m;
            c(a).total_cmp(&c(b))
        });
        near.truncate(COMBINED_OBSTACLES);
        for mask in 0..1usize << near.len() {
            out.push(std::array::from_fn(|k| {
                // Each node follows the obstacle that pulls it most.
                near.iter()
                    .enumerate()
                    .filter_map(|(j, o)| {
                        let side = if mask >> j & 1 == 1 { 1.0 } else { -1.0 };
                        blend(o, side, k)
                    })
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(straight[k], |(_, x)| x)
            }));
        }
    }
    let keep = match personality.walking_side {
        WalkingSide::Left => |x: f64| x.min(-0.05),
        WalkingSide::Right => |x: f64| x.max(0.05),
    };
    out.push(straight.map(keep));
    out
}

/// How many obstacles [`heuristic_starts`] combines the sides of.
const COMBINED_OBSTACLES: usize = 4;

/// The box-search polish of phase 3: returns a local optimum and its value.
fn polish(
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
        let (next, next_value) = work.solve(chain, &cands);
        if next_value > value + 1e-12 {
            u = next;
            value = next_value;
        } else {
            h *= 0.5;
        }
    }
    (u, value)
}

/// One cross-entropy restart around `mean` with per-node spread `sigma`.
fn cem(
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

/// `x.floor()` for the row arithmetic of [`Chain::one_obstacle`] (|x| far
/// below 2⁶³), without the libm call that x86-64's baseline makes of it.
#[inline]
fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// `x.ceil()`, as [`floor`].
#[inline]
fn ceil(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x { t + 1.0 } else { t }
}

/// `Σ δ(t/20)` over the rows `t = i1..=i2` of a segment, with
/// `δ(τ) = qa·τ² + qb·τ + c0`: a polynomial in the run's ends.
#[inline]
fn delta_sum(i1: f64, i2: f64, qa: f64, qb: f64, c0: f64) -> f64 {
    let n = SAMPLES_PER_SEGMENT as f64;
    let count = i2 - i1 + 1.0;
    let s1 = (i1 + i2) * count / 2.0;
    let sq = |k: f64| k * (k + 1.0) * (2.0 * k + 1.0) / 6.0;
    let s2 = sq(i2) - sq(i1 - 1.0);
    qa * s2 / (n * n) + qb * s1 / n + c0 * count
}

/// One obstacle that can change the reward, as the chain uses it.
#[derive(Debug, Clone, Copy)]
struct ChainObstacle {
    x: f64,
    y: f64,
    r: f64,
    r2: f64,
    d2: f64,
    /// Per segment, the rows (sample offsets `first..=last`) that can come
    /// within the radius in `y`; `None` where the obstacle cannot reach the
    /// segment (its R6 terms there are the constant `0.01·d²` each).
    rows: [Option<(usize, usize)>; SEGMENT_COUNT],
}

/// The reward of docs/model.md §4 as a chain of segment and turn terms, weighted.
struct Chain {
    start_x: f64,
    goal_x: f64,
    w: [f64; 6],
    side: WalkingSide,
    /// Each obstacle that can change the reward (danger > 0, obstacle weight
    /// > 0); the others add exactly 0.
    obstacles: Vec<ChainObstacle>,
    /// Per segment, the obstacles (indices into `obstacles`) that can reach
    /// it; every other obstacle adds a constant there.
    near: [Vec<usize>; SEGMENT_COUNT],
    /// Per segment, the weighted R6 terms of the obstacles that cannot reach it.
    far_constant: [f64; SEGMENT_COUNT],
    /// Terms that no node moves: `κ1·b` and the last sample `s_N = G`.
    constant: f64,
    /// `cos²(30°)` for the sqrt-free angle test.
    cos2_limit: f64,
    segment_evaluations: std::cell::Cell<usize>,
}

/// The obstacles of `scene` that can change the reward of `p`: danger > 0
/// and obstacle weight > 0 (any other adds exactly 0 to every path's reward).
pub(crate) fn counting_obstacles<'a>(
    scene: &'a Scene,
    p: &Personality,
) -> impl Iterator<Item = &'a crate::scene::Obstacle> + 'a {
    let counts = p.weights.as_array()[5] > 0.0;
    scene
        .obstacles()
        .iter()
        .filter(move |o| counts && o.danger > 0.0)
}

impl Chain {
    fn new(scene: &Scene, p: &Personality) -> Self {
        let w = p.weights.as_array();
        let obstacles: Vec<ChainObstacle> = counting_obstacles(scene, p)
            .map(|o| {
                let (oy, r) = (o.center.y, o.radius_m);
                ChainObstacle {
                    x: o.center.x,
                    y: oy,
                    r,
                    r2: r * r,
                    d2: o.danger * o.danger,
                    rows: std::array::from_fn(|i| Self::obstacle_rows(i, oy, r)),
                }
            })
            .collect();
        let near: [Vec<usize>; SEGMENT_COUNT] = std::array::from_fn(|i| {
            (0..obstacles.len())
                .filter(|&k| obstacles[k].rows[i].is_some())
                .collect()
        });
        let far_constant = std::array::from_fn(|i| {
            let far: f64 = obstacles
                .iter()
                .filter(|o| o.rows[i].is_none())
                .map(|o| SAMPLES_PER_SEGMENT as f64 * OUTSIDE_OBSTACLE_REWARD * o.d2)
                .sum();
            w[5] * far
        });
        let mut chain = Chain {
            start_x: scene.start().x,
            goal_x: scene.goal().x,
            w,
            side: p.walking_side,
            obstacles,
            near,
            far_constant,
            constant: 0.0,
            cos2_limit: DIRECTION_CHANGE_DEG.to_radians().cos().powi(2),
            segment_evaluations: std::cell::Cell::new(0),
        };
        let g = scene.goal();
        chain.constant = w[0] * p.bias + chain.sample_value(g.x, g.y);
        chain
    }

    /// Weighted R4, R5, R6 terms of one sample.
    #[inline]
    fn sample_value(&self, x: f64, y: f64) -> f64 {
        let wrong = match self.side {
            WalkingSide::Left => x >= 0.0,
            WalkingSide::Right => -x >= 0.0,
        };
        let mut v = 0.0;
        if wrong {
            v -= self.w[3];
        }
        if x.abs() - BOUNDARY_X_M >= 0.0 {
            v -= self.w[4];
        }
        for o in &self.obstacles {
            let (dx, dy) = (x - o.x, y - o.y);
            let delta = dx * dx + dy * dy - o.r2;
            if delta < 0.0 {
                v += self.w[5] * (delta / o.r2 * o.d2);
            } else if delta > 0.0 {
                v += self.w[5] * (OUTSIDE_OBSTACLE_REWARD * o.d2);
            }
        }
        v
    }

    /// Segment `i` from `x = a` to `x = b`: R1 and R3 of it and R4–R6 of its
    /// samples `20i..20i+19`, computed exactly as docs/model.md §3 places them.
    fn segment(&self, i: usize, a: f64, b: f64) -> f64 {
        self.segment_base(a, b) + self.segment_obstacle(i, a, b)
    }

    /// The part of [`Chain::segment`] that does not depend on `i` (every
    /// segment spans `Δy = 2`): R1, R3, and R4–R5 of the samples.
    fn segment_base(&self, a: f64, b: f64) -> f64 {
        self.segment_evaluations
            .set(self.segment_evaluations.get() + 1);
        let dx = b - a;
        let dy = NODE_SPACING_M;
        let v = -self.w[0] * (dx * dx + dy * dy) - self.w[2] * dx.abs();
        // The sample terms, counted without visiting every sample: a sample's
        // x is monotone in its index, so each Heaviside count is found by
        // bisection on the exact sample formula of docs/model.md §3.
        let (wrong, boundary) = segment_heaviside_counts(a, dx, self.side);
        v - (self.w[3] * wrong as f64 + self.w[4] * boundary as f64)
    }

    /// The rows (sample offsets in segment `i`) that can come within an
    /// obstacle at `y = o_y` of radius `r` in `y`.
    fn obstacle_rows(i: usize, oy: f64, r: f64) -> Option<(usize, usize)> {
        let (y0, n) = (node_y(i), SAMPLES_PER_SEGMENT as f64);
        let first = (((oy - r - y0) / NODE_SPACING_M * n).floor() - 1.0).max(0.0);
        let last = (((oy + r - y0) / NODE_SPACING_M * n).ceil() + 1.0).min(n - 1.0);
        (first <= last).then_some((first as usize, last as usize))
    }

    /// The R6 terms of segment `i`'s samples, weighted, summed over the
    /// obstacles: those that cannot reach the segment add their constant,
    /// the others are computed only on the rows where the segment can enter
    /// them.
    #[inline]
    fn segment_obstacle(&self, i: usize, a: f64, b: f64) -> f64 {
        let mut total = 0.0;
        for &k in &self.near[i] {
            total += Self::one_obstacle(i, a, b, &self.obstacles[k]);
        }
        self.far_constant[i] + self.w[5] * total
    }

    /// The R6 terms of segment `i`'s samples for one obstacle, unweighted.
    ///
    /// The samples' `δ(τ) = ‖(a + dx·τ, y_i + 2τ) - o‖² - r²` is a quadratic
    /// in `τ = t/20` with positive leading coefficient, so the rows where it
    /// falls below a margin `m` form one interval, found from its roots.
    /// Rows outside that interval (widened by one row for rounding) have
    /// `δ ≥ m > 0` and add `0.01·d²`; the rows inside are computed exactly.
    #[inline]
    fn one_obstacle(i: usize, a: f64, b: f64, o: &ChainObstacle) -> f64 {
        const MARGIN_M2: f64 = 1e-9;
        let n = SAMPLES_PER_SEGMENT;
        let outside = OUTSIDE_OBSTACLE_REWARD * o.d2;
        let all_outside = n as f64 * outside;
        let Some((first, last)) = o.rows[i] else {
            return all_outside;
        };
        // The samples of rows `first..=last` lie between these x (the
        // segment is straight): none can enter if they all miss the
        // obstacle's x-range.
        let (dx, y0) = (b - a, node_y(i));
        let (xf, xl) = (
            a + dx * (first as f64 / n as f64),
            a + dx * (last as f64 / n as f64),
        );
        let (lo, hi) = if xf < xl { (xf, xl) } else { (xl, xf) };
        if lo > o.x + o.r + 1e-9 || hi < o.x - o.r - 1e-9 {
            return all_outside;
        }
        let (p, q) = (a - o.x, y0 - o.y);
        let qa = dx * dx + NODE_SPACING_M * NODE_SPACING_M;
        let qb = 2.0 * (p * dx + NODE_SPACING_M * q);
        let qc = p * p + q * q - o.r2 - MARGIN_M2;
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return all_outside;
        }
        let s = disc.sqrt();
        // Roots in rows: t·n = (-qb ± s)·n / (2·qa).
        let scale = n as f64 * 0.5 / qa;
        let from = floor((-qb - s) * scale) - 1.0;
        let to = ceil((-qb + s) * scale) + 1.0;
        let from = if from > first as f64 {
            from as usize
        } else {
            first
        };
        let to = if to < last as f64 {
            if to < 0.0 {
                return all_outside;
            }
            to as usize
        } else {
            last
        };
        if from > to {
            return all_outside;
        }
        let mut obstacle = (n - (to - from + 1)) as f64 * outside;
        // Rows where δ < -m for certain (inside the inner roots, less one
        // row for rounding) are summed in closed form: Σ δ(t/20) over a run
        // of t is a polynomial in the run's ends.
        let (mut inner_from, mut inner_to) = (to + 1, to);
        let disc_in = disc - 8.0 * qa * MARGIN_M2;
        if disc_in > 0.0 {
            let s_in = disc_in.sqrt();
            let u1 = ceil((-qb - s_in) * scale) + 1.0;
            let u2 = floor((-qb + s_in) * scale) - 1.0;
            let (u1, u2) = (u1.max(from as f64), u2.min(to as f64));
            if u1 <= u2 {
                (inner_from, inner_to) = (u1 as usize, u2 as usize);
                let c0 = p * p + q * q - o.r2;
                let sum = delta_sum(inner_from as f64, inner_to as f64, qa, qb, c0);
                obstacle += sum / o.r2 * o.d2;
            }
        }
        for t in (from..inner_from.min(to + 1)).chain(inner_to.max(from) + 1..=to) {
            let t = t as f64 / n as f64;
            let (ex, ey) = (a + dx * t - o.x, y0 + NODE_SPACING_M * t - o.y);
            let delta = ex * ex + ey * ey - o.r2;
            if delta < 0.0 {
                obstacle += delta / o.r2 * o.d2;
            } else if delta > 0.0 {
                obstacle += outside;
            }
        }
        obstacle
    }

    /// [`Chain::one_obstacle`] for the grids of phase 1, which only pick
    /// the starts of the exact polish: every row strictly between the roots
    /// of `δ(τ) = 0` counts as inside, summed in closed form, without
    /// [`Chain::one_obstacle`]'s exact treatment of the rows next to the
    /// obstacle's edge. It differs from the exact terms only where a sample
    /// lies within rounding (about 1e-15) of an obstacle's edge.
    #[inline]
    fn one_obstacle_grid(i: usize, a: f64, b: f64, o: &ChainObstacle) -> f64 {
        let n = SAMPLES_PER_SEGMENT as f64;
        let outside = OUTSIDE_OBSTACLE_REWARD * o.d2;
        let all_outside = n * outside;
        let Some((first, last)) = o.rows[i] else {
            return all_outside;
        };
        let (dx, y0) = (b - a, node_y(i));
        let (p, q) = (a - o.x, y0 - o.y);
        let qa = dx * dx + NODE_SPACING_M * NODE_SPACING_M;
        let qb = 2.0 * (p * dx + NODE_SPACING_M * q);
        let c0 = p * p + q * q - o.r2;
        let disc = qb * qb - 4.0 * qa * c0;
        if disc <= 0.0 {
            return all_outside;
        }
        let s = disc.sqrt();
        let scale = n * 0.5 / qa;
        let i1 = ceil((-qb - s) * scale).max(first as f64);
        let i2 = floor((-qb + s) * scale).min(last as f64);
        if i1 > i2 {
            return all_outside;
        }
        let sum = delta_sum(i1, i2, qa, qb, c0);
        (n - (i2 - i1 + 1.0)) * outside + sum / o.r2 * o.d2
    }

    /// `-κ2` if the turn at the middle node exceeds 30°, else 0 (R2).
    #[inline]
    fn turn(&self, i: usize, a: f64, b: f64, c: f64) -> f64 {
        let d1 = b - a;
        let d2 = c - b;
        let (e1, e2) = (node_y(i + 1) - node_y(i), node_y(i + 2) - node_y(i + 1));
        let dot = d1 * d2 + e1 * e2;
        // angle ≥ 30° ⟺ cos ≤ cos 30°.
        let bent =
            dot <= 0.0 || dot * dot <= self.cos2_limit * (d1 * d1 + e1 * e1) * (d2 * d2 + e2 * e2);
        if bent { -self.w[1] } else { 0.0 }
    }

    fn nodes(&self, u: &[f64; FREE_NODES]) -> [f64; NODE_COUNT] {
        std::array::from_fn(|k| match k {
            0 => self.start_x,
            k if k == NODE_COUNT - 1 => self.goal_x,
            k => u[k - 1],
        })
    }

    /// The total reward of `u` (equal to [`total_reward`] up to rounding).
    fn value(&self, u: &[f64; FREE_NODES]) -> f64 {
        let x = self.nodes(u);
        let mut v = self.constant;
        for i in 0..SEGMENT_COUNT {
            v += self.segment(i, x[i], x[i + 1]);
        }
        for i in 0..SEGMENT_COUNT - 1 {
            v += self.turn(i, x[i], x[i + 1], x[i + 2]);
        }
        v
    }
}

/// Dynamic programming over the chain: the best path whose node `k` takes one
/// of `cands[k]`. Buffers are kept between calls.
#[derive(Default)]
struct Dp {
    /// Segment terms per stage, `[i][a][b]`, flattened.
    seg: Vec<f64>,
    /// The stage-independent part of the middle stages' segment terms.
    base: Vec<f64>,
    value: Vec<f64>,
    next: Vec<f64>,
    back: Vec<u16>,
    /// Per second-segment grid offset, the interval of unbent first offsets.
    unbent: Vec<(i64, i64)>,
    /// The sliding window of one grid stage (indices of `a`).
    window: Vec<usize>,
}

impl Dp {
    /// The best path with every node on one uniform grid of spacing `step`
    /// (e.g. [`grid_points`]), in `O(11·G²)`.
    fn solve_grid(&mut self, chain: &Chain, grid: &[f64], step: f64) -> ([f64; FREE_NODES], f64) {
        let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| grid.to_vec());
        let g = grid.len();
        // Turn k is not bent iff the first segment's grid offset n lies in
        // [lo, hi] of the second's offset m (an interval around n = m).
        self.unbent.clear();
        for m in -(g as i64 - 1)..=(g as i64 - 1) {
            let d2 = m as f64 * step;
            let ok = |n: i64| chain.turn(0, 0.0, n as f64 * step, n as f64 * step + d2) == 0.0;
            let (mut lo, mut hi) = (m, m);
            while lo > -(g as i64 - 1) && ok(lo - 1) {
                lo -= 1;
            }
            while hi < g as i64 - 1 && ok(hi + 1) {
                hi += 1;
            }
            self.unbent.push((lo, hi));
        }
        // What the sliding window of `grid_stage` relies on.
        debug_assert!(
            self.unbent
                .windows(2)
                .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1)
        );
        self.solve_inner(chain, &cands, Some(step))
    }

    /// The best path whose node `k` takes one of `cands[k]`, in `O(11·G³)`.
    fn solve(&mut self, chain: &Chain, cands: &[Vec<f64>; FREE_NODES]) -> ([f64; FREE_NODES], f64) {
        self.solve_inner(chain, cands, None)
    }

    /// One middle stage on a uniform grid: for each `(b, c)` the best `a` is
    /// the better of the best unbent `a` (a maximum over the interval of
    /// [`Dp::unbent`]) and the best `a` overall less `κ2`. The interval's
    /// ends never decrease as `c` falls (a turn's unbent range follows the
    /// second segment's direction), so a sliding-window maximum finds every
    /// `(b, c)`'s in `O(G)` per `b`. Ties go to the smallest `a`.
    fn grid_stage(&mut self, chain: &Chain, k: usize, g: usize, _step: f64) {
        let gg = g * g;
        let penalty = -chain.w[1];
        self.window.resize(g, 0);
        for ib in 0..g {
            let value = |ia: usize| self.value[ia * g + ib];
            let mut overall = (f64::NEG_INFINITY, 0u16);
            for ia in 0..g {
                if value(ia) > overall.0 {
                    overall = (value(ia), ia as u16);
                }
            }
            // The window's candidates, values strictly falling from front to back.
            let (mut head, mut tail) = (0usize, 0usize);
            let mut pushed = 0usize;
            for ic in (0..g).rev() {
                let m = ic as i64 - ib as i64;
                let (lo, hi) = self.unbent[(m + g as i64 - 1) as usize];
                // a = b - n for n in [lo, hi], inside the grid.
                let a_lo = (ib as i64 - hi).max(0);
                let a_hi = (ib as i64 - lo).min(g as i64 - 1);
                let mut best = (overall.0 + penalty, overall.1);
                if a_lo <= a_hi {
                    let (a_lo, a_hi) = (a_lo as usize, a_hi as usize);
                    while pushed <= a_hi {
                        let v = value(pushed);
                        while tail > head && value(self.window[tail - 1]) < v {
                            tail -= 1;
                        }
                        self.window[tail] = pushed;
                        tail += 1;
                        pushed += 1;
                    }
                    while self.window[head] < a_lo {
                        head += 1;
                    }
                    let ia = self.window[head];
                    if value(ia) >= best.0 {
                        best = (value(ia), ia as u16);
                    }
                }
                self.next[ib * g + ic] = best.0 + self.seg[k * gg + ib * g + ic];
                self.back[k * gg + ib * g + ic] = best.1;
            }
        }
    }

    /// The segment table of middle stage `i` on one uniform grid `grid` of
    /// spacing `step`: the shared R1–R5 terms plus every obstacle's R6
    /// terms, each obstacle visiting only the pairs `(a, b)` whose samples
    /// in its rows can reach its x-range (the others add its constant).
    fn grid_segment(&mut self, chain: &Chain, i: usize, g: usize, step: f64, grid: &[f64]) {
        let n = SAMPLES_PER_SEGMENT as f64;
        let gg = g * g;
        let w6 = chain.w[5];
        let near = &chain.near[i];
        let outside: f64 = chain.far_constant[i]
            + w6 * near
                .iter()
                .map(|&k| n * OUTSIDE_OBSTACLE_REWARD * chain.obstacles[k].d2)
                .sum::<f64>();
        let table = &mut self.seg[i * gg..(i + 1) * gg];
        for (t, b) in table.iter_mut().zip(&self.base[..gg]) {
            *t = b + outside;
        }
        let index = |x: f64| (x + WALL_X_M) / step;
        for &k in near {
            let o = &chain.obstacles[k];
            let all_outside = n * OUTSIDE_OBSTACLE_REWARD * o.d2;
            let Some((first, last)) = o.rows[i] else {
                continue;
            };
            let (xl, xr) = (o.x - o.r - 1e-6, o.x + o.r + 1e-6);
            let taus = [first as f64 / n, last as f64 / n];
            for (ia, &a) in grid.iter().enumerate() {
                // The b whose samples at the rows' ends, a + (b − a)·τ,
                // reach past xl at either end and below xr at either end.
                let (mut b_lo, mut b_hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for tau in taus {
                    if tau > 0.0 {
                        b_lo = b_lo.min(a + (xl - a) / tau);
                        b_hi = b_hi.max(a + (xr - a) / tau);
                    } else {
                        if a >= xl {
                            b_lo = f64::NEG_INFINITY;
                        }
                        if a <= xr {
                            b_hi = f64::INFINITY;
                        }
                    }
                }
                let lo = (floor(index(b_lo).max(-2.0)) - 1.0).max(0.0) as usize;
                let hi = ceil(index(b_hi).min(g as f64 + 1.0)) + 1.0;
                if hi < 0.0 {
                    continue;
                }
                let hi = (hi as usize).min(g - 1);
                for ib in lo..=hi {
                    let v = Chain::one_obstacle_grid(i, a, grid[ib], o);
                    if v != all_outside {
                        table[ia * g + ib] += w6 * (v - all_outside);
                    }
                }
            }
        }
    }

    fn solve_inner(
        &mut self,
        chain: &Chain,
        cands: &[Vec<f64>; FREE_NODES],
        uniform: Option<f64>,
    ) -> ([f64; FREE_NODES], f64) {
        let g = cands.iter().map(|c| c.len()).max().unwrap_or(1).max(1);
        let start = [chain.start_x];
        let goal = [chain.goal_x];
        let layer = |k: usize| -> &[f64] {
            match k {
                0 => &start,
                k if k == NODE_COUNT - 1 => &goal,
                k => &cands[k - 1],
            }
        };
        // Segment tables, stage i between layers i and i+1, stride g.
        let gg = g * g;
        self.seg.clear();
        self.seg.resize(SEGMENT_COUNT * gg, 0.0);
        // On one grid the middle stages share their R1–R5 terms: compute them
        // once, then add each stage's R6 terms (a constant away from the
        // obstacle's rows).
        let shared = uniform.is_some() && (1..SEGMENT_COUNT - 1).all(|i| layer(i).len() == g);
        if shared {
            let grid = layer(1);
            self.base.resize(gg, 0.0);
            for (ia, &a) in grid.iter().enumerate() {
                for (ib, &b) in grid.iter().enumerate() {
                    self.base[ia * g + ib] = chain.segment_base(a, b);
                }
            }
        }
        for i in 0..SEGMENT_COUNT {
            let (la, lb) = (layer(i), layer(i + 1));
            if let Some(step) = uniform.filter(|_| shared && (1..SEGMENT_COUNT - 1).contains(&i)) {
                self.grid_segment(chain, i, g, step, la);
                continue;
            }
            for (ia, &a) in la.iter().enumerate() {
                for (ib, &b) in lb.iter().enumerate() {
                    self.seg[i * gg + ia * g + ib] = chain.segment(i, a, b);
                }
            }
        }
        // value[a][b]: best prefix ending with nodes (k-1, k) = (a, b).
        self.value.clear();
        self.value.resize(gg, f64::NEG_INFINITY);
        for ib in 0..layer(1).len() {
            self.value[ib] = self.seg[ib];
        }
        self.back.clear();
        self.back.resize(NODE_COUNT * gg, 0);
        for k in 1..NODE_COUNT - 1 {
            // From states (k-1, k) to (k, k+1), adding turn k-1 and segment k.
            let (la, lb, lc) = (layer(k - 1), layer(k), layer(k + 1));
            self.next.clear();
            self.next.resize(gg, f64::NEG_INFINITY);
            if let Some(step) = uniform.filter(|_| la.len() == g && lc.len() == g) {
                self.grid_stage(chain, k, g, step);
            } else {
                for (ib, &b) in lb.iter().enumerate() {
                    for (ic, &c) in lc.iter().enumerate() {
                        let mut best = f64::NEG_INFINITY;
                        let mut arg = 0u16;
                        for (ia, &a) in la.iter().enumerate() {
                            let v = self.value[ia * g + ib] + chain.turn(k - 1, a, b, c);
                            if v > best {
                                best = v;
                                arg = ia as u16;
                            }
                        }
                        self.next[ib * g + ic] = best + self.seg[k * gg + ib * g + ic];
                        self.back[k * gg + ib * g + ic] = arg;
                    }
                }
            }
            std::mem::swap(&mut self.value, &mut self.next);
        }
        // The last state is (10, 11) with node 11 = G (index 0).
        let mut best = f64::NEG_INFINITY;
        let mut last = 0usize;
        for ib in 0..layer(NODE_COUNT - 2).len() {
            let v = self.value[ib * g];
            if v > best {
                best = v;
                last = ib;
            }
        }
        // Walk the back pointers: state (k, k+1) = (idx[k], idx[k+1]).
        let mut idx = [0usize; NODE_COUNT];
        idx[NODE_COUNT - 2] = last;
        for k in (1..NODE_COUNT - 1).rev() {
            idx[k - 1] = self.back[k * gg + idx[k] * g + idx[k + 1]] as usize;
        }
        let u = std::array::from_fn(|k| cands[k][idx[k + 1]]);
        (u, best + chain.constant)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::{Preset, Weights};
    use crate::scene::Obstacle;

    fn scenes() -> Vec<Scene> {
        vec![
            Scene::new(-1.0, -2.0, &[]).unwrap(),
            Scene::new(-1.0, -2.0, &[Obstacle::new(-1.2, 0.0, 1.0, 0.8).unwrap()]).unwrap(),
            Scene::new(3.0, 4.5, &[Obstacle::new(4.0, -3.0, 2.0, 1.0).unwrap()]).unwrap(),
        ]
    }

    #[test]
    fn the_chain_form_equals_the_reward_of_spec_section_4() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for scene in scenes() {
            for preset in Preset::ALL {
                let p = preset.personality();
                let chain = Chain::new(&scene, &p);
                for _ in 0..50 {
                    let u: [f64; FREE_NODES] = std::array::from_fn(|_| {
                        if rng.random_bool(0.2) {
                            [0.0, 4.5, -4.5, 5.0, -5.0][rng.random_range(0..5)]
                        } else {
                            rng.random_range(-5.0..=5.0)
                        }
                    });
                    let (a, b) = (chain.value(&u), total_reward(&scene, &p, &u));
                    assert!((a - b).abs() < 1e-12, "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn the_grid_tables_equal_the_segment_terms() {
        // Every grid pair of every stage, with several obstacles (some
        // overlapping, on the walls, covering part of a segment). The grid
        // terms may differ from the exact ones only where a sample lies on
        // an obstacle's edge (δ = 0 adds 0, the grid may count it outside,
        // and a δ within rounding of 0 may fall on either side): by about
        // one such sample's 0.01·d² each, in few pairs.
        let scene = Scene::new(
            -1.0,
            2.0,
            &[
                Obstacle::new(-1.2, -6.3, 1.0, 0.8).unwrap(),
                Obstacle::new(-3.0, 0.0, 1.2, 0.6).unwrap(),
                Obstacle::new(0.5, 0.5, 1.5, 1.0).unwrap(),
                Obstacle::new(5.0, 5.1, 0.5, 0.3).unwrap(),
                Obstacle::new(-4.4, 7.9, 2.0, 1.0).unwrap(),
            ],
        )
        .unwrap();
        let p = Preset::Default.personality();
        let chain = Chain::new(&scene, &p);
        let edge = p.weights.obstacle * OUTSIDE_OBSTACLE_REWARD;
        for step in [0.06, 0.171, 0.5] {
            let grid = grid_points(step);
            let g = grid.len();
            let mut dp = Dp::default();
            dp.solve_grid(&chain, &grid, grid[1] - grid[0]);
            let mut on_edge = 0;
            for i in 1..SEGMENT_COUNT - 1 {
                for (ia, &a) in grid.iter().enumerate() {
                    for (ib, &b) in grid.iter().enumerate() {
                        let table = dp.seg[i * g * g + ia * g + ib];
                        let direct = chain.segment(i, a, b);
                        let gap = table - direct;
                        if gap.abs() > 1e-12 {
                            on_edge += 1;
                            assert!(
                                gap.abs() <= 2.0 * edge + 1e-12,
                                "segment {i} from {a} to {b}: {table} vs {direct}"
                            );
                        }
                    }
                }
            }
            assert!(
                on_edge * 100 <= g * g * (SEGMENT_COUNT - 2),
                "{on_edge} pairs differ"
            );
        }
    }

    #[test]
    fn the_grid_programme_finds_the_best_grid_path() {
        // Three candidates per node: compare with all 3^10 combinations.
        let scene = scenes()[1];
        let p = Preset::Cautious.personality();
        let chain = Chain::new(&scene, &p);
        let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| vec![-2.5, -1.0, 0.5]);
        let (u, v) = Dp::default().solve(&chain, &cands);
        let mut best = f64::NEG_INFINITY;
        for code in 0..3usize.pow(10) {
            let mut c = code;
            let w: [f64; FREE_NODES] = std::array::from_fn(|_| {
                let x = cands[0][c % 3];
                c /= 3;
                x
            });
            best = best.max(chain.value(&w));
        }
        assert!((v - best).abs() < 1e-12, "{v} vs {best}");
        assert!((chain.value(&u) - v).abs() < 1e-12);
    }

    #[test]
    fn the_range_maximum_grid_programme_agrees_with_the_cubic_one() {
        for (scene, preset) in
            scenes()
                .into_iter()
                .zip([Preset::Hurried, Preset::Default, Preset::LawAbiding])
        {
            let chain = Chain::new(&scene, &preset.personality());
            let grid = grid_points(0.5);
            let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| grid.clone());
            let (_, cubic) = Dp::default().solve(&chain, &cands);
            let (u, fast) = Dp::default().solve_grid(&chain, &grid, 0.5);
            assert!((cubic - fast).abs() < 1e-12, "{cubic} vs {fast}");
            assert!((chain.value(&u) - fast).abs() < 1e-12);
        }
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
}
