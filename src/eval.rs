//! `pedplan eval`: the trained policy against the optimiser, the straight line
//! and the SFM on a fixed, seeded held-out set, and the behaviours of docs/model.md §8
//! (paper Figure 4) as pass/fail checks.
//!
//! The held-out set is drawn from the training distribution of scenes (start
//! and goal `x` uniform, an obstacle with probability 0.5, …) with a seed the
//! trainer never uses; half its personalities are the presets (keep-right
//! included, so mirroring is exercised), half are drawn uniformly from the
//! model card's weight ranges, each side equally often.
//!
//! The measures: regret `R_opt − R_policy` (mean, 95th percentile), the
//! captured share `Σ(R_policy − R_straight) / Σ(R_opt − R_straight)` and the
//! rate of paths entering obstacles of danger ≥ 0.3 (any sample strictly
//! inside, `min_clearance_m < 0`). The optimiser is seeded with the policy's
//! path, so it is never worse than the policy.
//!
//! The planners are passed in as functions, so this module knows nothing of
//! ONNX Runtime and the trainer can evaluate its own network directly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::distribution::{SceneDistribution, personality_from_ratios};
use crate::optimizer::{OptimizerConfig, optimize};
use crate::path::{FREE_NODES, Path, straight_free_nodes};
use crate::personality::{Personality, Preset, WalkingSide};
use crate::policy::observation::WeightRanges;
use crate::reward::{evaluate, total_reward};
use crate::scene::{Obstacle, Scene};
use crate::sfm::{SfmParams, simulate};

/// The seed of the held-out set (never used by the trainer's configs).
pub const HELD_OUT_SEED: u64 = 0x4e1d_0e57;
/// Danger from which a collision counts.
pub const COLLISION_DANGER: f64 = 0.3;

/// A batch planner: free nodes for each (scene, personality).
pub type PlanFn<'a> =
    dyn Fn(&[(Scene, Personality)]) -> anyhow::Result<Vec<[f64; FREE_NODES]>> + 'a;

/// The most obstacles of a held-out scene (counts 0..=4 equally likely).
pub const HELD_OUT_MAX_OBSTACLES: usize = 4;

/// The held-out queries.
pub fn held_out_set(n: usize, seed: u64, ranges: &WeightRanges) -> Vec<(Scene, Personality)> {
    let dist = SceneDistribution::uniform_counts(HELD_OUT_MAX_OBSTACLES, *ranges);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let task = dist.sample(&mut rng);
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

/// One planner's summary over every query and per obstacle count.
#[derive(Debug, Clone, PartialEq)]
pub struct Summaries {
    pub all: Summary,
    /// Index = obstacle count.
    pub by_count: Vec<Summary>,
}

/// The whole held-out comparison.
#[derive(Debug, Clone)]
pub struct HeldOut {
    pub queries: usize,
    /// Queries with an avoidable dangerous obstacle (where collisions count).
    pub dangerous_scenes: usize,
    /// Queries per obstacle count, and of those with an avoidable dangerous obstacle.
    pub by_count: Vec<(usize, usize)>,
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

/// Runs `f` on every query over all cores (rayon; results in the queries' order).
fn par_map<T: Send>(
    queries: &[(Scene, Personality)],
    f: impl Fn(&Scene, &Personality, usize) -> T + Sync,
) -> Vec<T> {
    use rayon::prelude::*;
    (0..queries.len())
        .into_par_iter()
        .map(|i| f(&queries[i].0, &queries[i].1, i))
        .collect()
}

/// The optimiser's paths for `queries`, each seeded with `seeds[i]` (the
/// policy's path, so the optimum is never worse than it), over all cores.
pub fn optimum_paths(
    queries: &[(Scene, Personality)],
    seeds: &[[f64; FREE_NODES]],
) -> Vec<[f64; FREE_NODES]> {
    let config = OptimizerConfig::default();
    par_map(queries, |scene, p, i| {
        optimize(scene, p, &[seeds[i]], &config).free_nodes
    })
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
    let sfm_u: Vec<[f64; FREE_NODES]> = par_map(queries, |scene, p, _| {
        simulate(scene, p.walking_side, &SfmParams::default())
            .path
            .free_nodes()
    });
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
    let max_count = queries
        .iter()
        .map(|(s, _)| s.obstacles().len())
        .max()
        .unwrap_or(0);
    let all: Vec<usize> = (0..queries.len()).collect();
    let groups: Vec<Vec<usize>> = (0..=max_count)
        .map(|c| {
            (0..queries.len())
                .filter(|&i| queries[i].0.obstacles().len() == c)
                .collect()
        })
        .collect();
    let summaries = |outcomes: &[Outcome]| Summaries {
        all: summarise(&all, outcomes, &optimum, &straight, &avoidable),
        by_count: groups
            .iter()
            .map(|g| summarise(g, outcomes, &optimum, &straight, &avoidable))
            .collect(),
    };
    Ok(HeldOut {
        queries: queries.len(),
        dangerous_scenes: avoidable.iter().filter(|a| !a.is_empty()).count(),
        by_count: groups
            .iter()
            .map(|g| {
                (
                    g.len(),
                    g.iter().filter(|&&i| !avoidable[i].is_empty()).count(),
                )
            })
            .collect(),
        policy: summaries(&pol),
        optimizer: summaries(&opt),
        straight: summaries(&st),
        sfm: summaries(&sfm),
    })
}

/// One behaviour of docs/model.md §8 and whether it held.
#[derive(Debug, Clone, PartialEq)]
pub struct Behaviour {
    pub name: &'static str,
    pub passed: bool,
    /// The numbers the verdict rests on.
    pub detail: String,
}

/// The scenes of docs/model.md §8 / paper Figure 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureScenes {
    /// (a) no obstacle, start and goal on the left half.
    pub a: Scene,
    /// (b) an obstacle well away from (a)'s path.
    pub b: Scene,
    /// (c) an obstacle on (a)'s path, danger 0.1.
    pub c: Scene,
    /// (d) the same obstacle, danger 1.
    pub d: Scene,
}

/// Start and goal of (a), and the obstacle radius and height of (c)/(d).
const FIG_START_X: f64 = -1.5;
const FIG_GOAL_X: f64 = -2.5;
const FIG_OBSTACLE_Y: f64 = 0.0;
const FIG_RADIUS_M: f64 = 1.0;

impl FigureScenes {
    /// The scenes, the (c)/(d) obstacle centred on (a)'s path `a_path`.
    pub fn new(a_path: &[f64; FREE_NODES]) -> Self {
        let a = Scene::new(FIG_START_X, FIG_GOAL_X, &[]).expect("valid");
        let b = a
            .with_obstacles(&[Obstacle::new(3.0, 2.0, 1.0, 0.8).expect("valid")])
            .expect("valid");
        let x = path_x_at(&a, a_path, FIG_OBSTACLE_Y);
        let on = |d| {
            a.with_obstacles(&[Obstacle::new(x, FIG_OBSTACLE_Y, FIG_RADIUS_M, d).expect("valid")])
                .expect("valid")
        };
        FigureScenes {
            a,
            b,
            c: on(0.1),
            d: on(1.0),
        }
    }

    /// The (c)/(d) scene at another danger.
    pub fn at_danger(&self, danger: f64) -> Scene {
        let o = self.c.obstacles()[0];
        self.c
            .with_obstacles(&[
                Obstacle::new(o.center.x, o.center.y, o.radius_m, danger).expect("valid")
            ])
            .expect("valid")
    }
}

/// Two obstacles of the "among others" check, off (a)'s path: one behind
/// the swept obstacle on the far side, one ahead near the other wall.
fn among_others(fig: &FigureScenes) -> [Obstacle; 2] {
    let o = fig.c.obstacles()[0];
    let far = if o.center.x < 0.0 { 3.2 } else { -3.2 };
    [
        Obstacle::new(far, -6.0, 1.0, 0.6).expect("valid"),
        Obstacle::new(far * 0.9, 6.0, 0.8, 0.9).expect("valid"),
    ]
}

/// `scene` with `others` added after its own obstacles.
fn with_others(scene: &Scene, others: &[Obstacle]) -> Scene {
    let mut all = scene.obstacles().to_vec();
    all.extend_from_slice(others);
    scene.with_obstacles(&all).expect("valid")
}

/// The several-obstacle panels of the report: a scene with two obstacles
/// and one with three, each drawn with the policy, optimiser and SFM paths.
fn multi_obstacle_scenes() -> [(&'static str, &'static str, Scene); 2] {
    let o = |x, y, r, d| Obstacle::new(x, y, r, d).expect("valid");
    [
        (
            "e",
            "(e) two obstacles: a bin and a puddle",
            Scene::new(
                -1.0,
                -1.5,
                &[o(-1.2, -4.0, 1.0, 0.9), o(-2.5, 4.0, 1.5, 0.4)],
            )
            .expect("valid"),
        ),
        (
            "f",
            "(f) three obstacles: two pillars and a scooter",
            Scene::new(
                -2.0,
                -1.0,
                &[
                    o(-2.0, -6.0, 0.8, 1.0),
                    o(-0.5, 0.0, 1.2, 0.7),
                    o(-3.5, 5.0, 1.0, 0.5),
                ],
            )
            .expect("valid"),
        ),
    ]
}

/// Draws the several-obstacle panels into `fig_dir`, three images a panel
/// (policy, optimiser, SFM); returns `(title, [files])`.
pub fn draw_multi_panels(
    fig_dir: &std::path::Path,
    policy: &PlanFn,
) -> anyhow::Result<Vec<(&'static str, [String; 3])>> {
    use crate::plot::{OPTIMIZER_COLOR, POLICY_COLOR};
    std::fs::create_dir_all(fig_dir)?;
    let p = Preset::Default.personality();
    let panels = multi_obstacle_scenes();
    let queries: Vec<(Scene, Personality)> = panels.iter().map(|(_, _, s)| (*s, p)).collect();
    let pol = policy(&queries)?;
    let opt = optimum_paths(&queries, &pol);
    let mut out = Vec::new();
    for (((key, title, scene), pu), ou) in panels.iter().zip(&pol).zip(&opt) {
        let mut files = Vec::new();
        for (who, u, color) in [
            ("policy", pu, POLICY_COLOR),
            ("optimizer", ou, OPTIMIZER_COLOR),
        ] {
            let file = format!("multi_{key}_{who}.png");
            draw_planned(fig_dir, &file, scene, &p, who, color, u, title)?;
            files.push(file);
        }
        let file = format!("multi_{key}_sfm.png");
        draw_sfm(fig_dir, &file, scene, &p, title)?;
        files.push(file);
        out.push((*title, files.try_into().expect("three images")));
    }
    Ok(out)
}

/// `x` of the path at height `y` (linear between nodes).
fn path_x_at(scene: &Scene, u: &[f64; FREE_NODES], y: f64) -> f64 {
    let path = Path::from_free_nodes_unchecked(scene, u);
    let j = ((y - crate::scene::START_Y_M) / 0.1).round() as usize;
    path.sample(j).x
}

fn max_node_shift(a: &[f64; FREE_NODES], b: &[f64; FREE_NODES]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Checks every behaviour of docs/model.md §8 for `policy` (default personality, keep-left).
pub fn behaviours(policy: &PlanFn) -> anyhow::Result<Vec<Behaviour>> {
    let p = Preset::Default.personality();
    let plain = Scene::new(FIG_START_X, FIG_GOAL_X, &[]).expect("valid");
    let a_u = policy(&[(plain, p)])?[0];
    let fig = FigureScenes::new(&a_u);
    let dangers: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
    let mut queries = vec![(fig.b, p)];
    queries.extend(dangers.iter().map(|d| (fig.at_danger(*d), p)));
    let out = policy(&queries)?;
    let b_u = out[0];
    let danger_u = &out[1..];
    let mut checks = Vec::new();

    // (a)
    let a_path = Path::from_free_nodes_unchecked(&fig.a, &a_u);
    let a_eval = evaluate(&fig.a, &p, &a_path);
    let left = a_path.samples().iter().filter(|s| s.x < 0.0).count() as f64
        / crate::path::SAMPLE_COUNT as f64;
    let r2 = a_eval.reward.components.direction_change.raw;
    checks.push(Behaviour {
        name: "(a) policy keeps left and turns smoothly",
        passed: left >= 0.9 && r2 >= -1.0,
        detail: format!(
            "{:.1} % of samples at x < 0 (need ≥ 90 %), R2 = {r2} (need ≥ -1)",
            left * 100.0
        ),
    });
    let sfm_a = simulate(&fig.a, p.walking_side, &SfmParams::default());
    let sfm_dev = max_node_shift(&sfm_a.path.free_nodes(), &straight_free_nodes(&fig.a));
    checks.push(Behaviour {
        name: "(a) SFM goes (nearly) straight from S to G",
        passed: sfm_dev < 0.3,
        detail: format!("largest node offset from the straight line {sfm_dev:.3} m (need < 0.3)"),
    });

    // (b)
    let a_clearance = evaluate(&fig.b, &p, &a_path)
        .metrics
        .min_clearance_m
        .expect("obstacle");
    let b_shift = max_node_shift(&a_u, &b_u);
    checks.push(Behaviour {
        name: "(b) an obstacle away from the path changes it by < 0.3 m",
        passed: a_clearance >= 1.5 && b_shift < 0.3,
        detail: format!(
            "(a)'s clearance from the obstacle {a_clearance:.2} m (need ≥ 1.5); largest node shift {b_shift:.3} m"
        ),
    });

    // (c)/(d)
    let clearance: Vec<f64> = dangers
        .iter()
        .zip(danger_u)
        .map(|(d, u)| {
            let s = fig.at_danger(*d);
            evaluate(&s, &p, &Path::from_free_nodes_unchecked(&s, u))
                .metrics
                .min_clearance_m
                .expect("obstacle")
        })
        .collect();
    const MONOTONE_TOLERANCE_M: f64 = 0.05;
    let monotone = clearance
        .windows(2)
        .all(|w| w[1] >= w[0] - MONOTONE_TOLERANCE_M);
    checks.push(Behaviour {
        name: "(c)/(d) clearance rises with danger",
        passed: monotone,
        detail: format!(
            "min clearance at danger 0, 0.1, …, 1: [{}] m (each ≥ the previous − {MONOTONE_TOLERANCE_M})",
            clearance.iter().map(|c| format!("{c:.2}")).collect::<Vec<_>>().join(", ")
        ),
    });
    let zero_shift = max_node_shift(&danger_u[0], &a_u);
    checks.push(Behaviour {
        name: "(c) at danger 0 the path is (a)'s",
        passed: zero_shift < 0.3,
        detail: format!("largest node shift from (a) {zero_shift:.3} m (need < 0.3)"),
    });
    let (c01, c1) = (clearance[1], clearance[10]);
    checks.push(Behaviour {
        name: "(d) at danger 1 the path stays out, ≥ 0.3 m further than at 0.1",
        passed: c1 >= 0.0 && c1 >= c01 + 0.3,
        detail: format!("clearance {c1:.3} m at danger 1, {c01:.3} m at danger 0.1"),
    });
    // (c)/(d) among others: the same sweep with two more obstacles in the
    // scene, off the path; the swept obstacle's own clearance must not fall.
    let others = among_others(&fig);
    let among: Vec<(Scene, Personality)> = dangers
        .iter()
        .map(|d| (with_others(&fig.at_danger(*d), &others), p))
        .collect();
    let among_u = policy(&among)?;
    let own: Vec<f64> = among
        .iter()
        .zip(&among_u)
        .map(|((s, _), u)| {
            evaluate(s, &p, &Path::from_free_nodes_unchecked(s, u))
                .metrics
                .obstacle_clearances_m[0]
        })
        .collect();
    let monotone_among = own.windows(2).all(|w| w[1] >= w[0] - MONOTONE_TOLERANCE_M);
    checks.push(Behaviour {
        name: "(c)/(d) among two other obstacles: clearance rises with danger, out at danger 1",
        passed: monotone_among && own[10] >= 0.0 && own[10] >= own[1] + 0.3,
        detail: format!(
            "the swept obstacle's clearance at danger 0, 0.1, …, 1: [{}] m",
            own.iter()
                .map(|c| format!("{c:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    });
    let sfm_c = simulate(&fig.c, p.walking_side, &SfmParams::default()).path;
    let sfm_d = simulate(&fig.d, p.walking_side, &SfmParams::default()).path;
    checks.push(Behaviour {
        name: "SFM path does not depend on danger",
        passed: sfm_c == sfm_d,
        detail: format!(
            "largest node difference between danger 0.1 and 1: {:.3e} m",
            max_node_shift(&sfm_c.free_nodes(), &sfm_d.free_nodes())
        ),
    });
    Ok(checks)
}

/// A batch planner running a `PolicyGraph` in plain Rust (the trainer's
/// export, before ONNX): encode, forward, decode, mirroring included, and
/// the repairs when `repair` (as the server does for a card that asks).
pub fn graph_planner(
    graph: &crate::policy::graph::PolicyGraph,
    repair: bool,
) -> impl Fn(&[(Scene, Personality)]) -> anyhow::Result<Vec<[f64; FREE_NODES]>> + '_ {
    move |queries| {
        queries
            .iter()
            .map(|(s, p)| {
                let e = crate::policy::observation::encode(s, p)
                    .ok_or_else(|| anyhow::anyhow!("shortest_path weight is 0"))?;
                Ok(crate::policy::runtime::best_candidate(
                    &e,
                    &graph.forward(&e.obs),
                    s,
                    p,
                    repair,
                ))
            })
            .collect()
    }
}

/// A plain-text report of a comparison and the behaviours (for the terminal).
pub fn summary_text(h: &HeldOut, checks: &[Behaviour]) -> String {
    let mut s = format!(
        "{} held-out queries ({} with an avoidable obstacle of danger >= 0.3)\n{:<10} {:>11} {:>11} {:>11} {:>9} {:>10}\n",
        h.queries,
        h.dangerous_scenes,
        "planner",
        "mean R",
        "mean regret",
        "p95 regret",
        "captured",
        "collisions"
    );
    for (name, x) in [
        ("policy", &h.policy),
        ("optimizer", &h.optimizer),
        ("straight", &h.straight),
        ("sfm", &h.sfm),
    ] {
        let x = &x.all;
        s.push_str(&format!(
            "{name:<10} {:>11.4} {:>11.4} {:>11.4} {:>8.1}% {:>9.2}%\n",
            x.mean_reward,
            x.mean_regret,
            x.p95_regret,
            x.captured_share * 100.0,
            x.collision_rate * 100.0
        ));
    }
    s.push_str("policy by obstacle count:\n");
    for (c, (x, (n, d))) in h.policy.by_count.iter().zip(&h.by_count).enumerate() {
        s.push_str(&format!(
            "  {c} obstacles: {n:>4} queries, captured {:>5.1}%, mean regret {:.4}, collisions {:.2}% of {d}\n",
            x.captured_share * 100.0,
            x.mean_regret,
            x.collision_rate * 100.0
        ));
    }
    for c in checks {
        s.push_str(&format!(
            "[{}] {}: {}\n",
            if c.passed { "pass" } else { "FAIL" },
            c.name,
            c.detail
        ));
    }
    s
}

/// One planner's 12-point path in `scene`, drawn alone into `fig_dir/file`
/// and labelled with its reward.
#[allow(clippy::too_many_arguments)]
fn draw_planned(
    fig_dir: &std::path::Path,
    file: &str,
    scene: &Scene,
    p: &Personality,
    who: &str,
    color: plotters::style::RGBColor,
    u: &[f64; FREE_NODES],
    title: &str,
) -> anyhow::Result<()> {
    use crate::plot::{PlotPath, draw_scene};
    let path = Path::from_free_nodes_unchecked(scene, u);
    let r = evaluate(scene, p, &path).reward.total;
    draw_scene(
        &fig_dir.join(file),
        scene,
        &[PlotPath {
            label: format!("{who} (R = {r:.3})"),
            color,
            points: path.nodes().iter().map(|q| (q.x, q.y)).collect(),
            dashed: false,
            markers: true,
        }],
        &format!("{title}: {who}"),
    )?;
    Ok(())
}

/// The SFM's trajectory in `scene`, drawn alone into `fig_dir/file` and
/// labelled with its reward.
fn draw_sfm(
    fig_dir: &std::path::Path,
    file: &str,
    scene: &Scene,
    p: &Personality,
    title: &str,
) -> anyhow::Result<()> {
    use crate::plot::{PlotPath, SFM_COLOR, draw_scene};
    let sfm = simulate(scene, p.walking_side, &SfmParams::default());
    let rs = evaluate(scene, p, &sfm.path).reward.total;
    draw_scene(
        &fig_dir.join(file),
        scene,
        &[PlotPath {
            label: format!("SFM (R = {rs:.3})"),
            color: SFM_COLOR,
            points: sfm.trajectory.iter().map(|(q, _)| (q.x, q.y)).collect(),
            dashed: false,
            markers: false,
        }],
        &format!("{title}: SFM"),
    )?;
    Ok(())
}

/// Draws the Figure 4 panels (a)–(d) into `fig_dir`, two images a panel
/// (policy, SFM); returns `(panel, policy image, SFM image)` file names.
pub fn draw_figure4(
    fig_dir: &std::path::Path,
    policy: &PlanFn,
) -> anyhow::Result<Vec<(&'static str, String, String)>> {
    use crate::plot::POLICY_COLOR;
    std::fs::create_dir_all(fig_dir)?;
    let p = Preset::Default.personality();
    let plain = Scene::new(FIG_START_X, FIG_GOAL_X, &[]).expect("valid");
    let a_u = policy(&[(plain, p)])?[0];
    let fig = FigureScenes::new(&a_u);
    let panels = [
        ("a", "(a) no obstacle", fig.a),
        ("b", "(b) obstacle away from the path", fig.b),
        ("c", "(c) obstacle on the path, danger 0.1", fig.c),
        ("d", "(d) same obstacle, danger 1", fig.d),
    ];
    let scenes: Vec<(Scene, Personality)> = panels.iter().map(|(_, _, s)| (*s, p)).collect();
    let us = policy(&scenes)?;
    let mut out = Vec::new();
    for ((key, title, scene), u) in panels.iter().zip(&us) {
        let policy_file = format!("fig4{key}_policy.png");
        draw_planned(
            fig_dir,
            &policy_file,
            scene,
            &p,
            "policy",
            POLICY_COLOR,
            u,
            title,
        )?;
        let sfm_file = format!("fig4{key}_sfm.png");
        draw_sfm(fig_dir, &sfm_file, scene, &p, title)?;
        out.push((*title, policy_file, sfm_file));
    }
    Ok(out)
}

/// What a report is about: the model, the command that wrote it and the
/// held-out set's seed.
pub struct ReportSource<'a> {
    pub model_label: &'a str,
    pub command: &'a str,
    pub seed: u64,
}

/// The Markdown of `docs/evaluation.md`.
pub fn report_markdown(
    source: &ReportSource,
    h: &HeldOut,
    checks: &[Behaviour],
    figures: &[(&str, String, String)],
    multi: &[(&str, [String; 3])],
    fig_rel_dir: &str,
) -> String {
    let ReportSource {
        model_label,
        command,
        seed,
    } = source;
    let mut s = format!(
        "# Evaluation of the policy {model_label}\n\n\
         Written by `{command}` (docs/model.md §8, paper §7 and Figure 4). Re-run it to reproduce\n\
         every number and image on this page.\n\n\
         ## Held-out set\n\n\
         {} queries drawn with seed `{seed:#x}` (start and goal x uniform in [-5, 5]; the\n\
         obstacle count uniform in 0–{HELD_OUT_MAX_OBSTACLES}, each obstacle with centre x in [-5, 5], y in [-10, 8],\n\
         radius in [0.5, 2], danger in [0, 1], drawn independently, so they may overlap). Half the\n\
         personalities are the presets (keep-right included), half are drawn uniformly from the model\n\
         card's weight ranges, either walking side.\n\n\
         The policy is planned as the server plans it, through ONNX Runtime: the best of its\n\
         candidate paths by exact reward, and of their repairs where its card asks for them\n\
         (docs/model.md §7.1).\n\n\
         The optimiser (dynamic programming on grids, box-search polish and CEM restarts, seeded with\n\
         the policy's path, so regret ≥ 0) is the reference. Regret is `R_best − R`, `R_best` the better\n\
         of the optimiser's and the policy's; the captured share is `Σ(R − R_straight) / Σ(R_best − R_straight)`.\n\
         A collision (docs/model.md §8.3) is a sample strictly inside an obstacle of danger ≥ {COLLISION_DANGER}\n\
         that the best known path stays clear of; the rate is over the {} queries that have such an\n\
         obstacle (where every good path must cross one, crossing the least bad one is right).\n\n\
         | planner | mean reward | mean regret | 95th pct regret | captured share | collision rate |\n\
         |---|---:|---:|---:|---:|---:|\n",
        h.queries, h.dangerous_scenes
    );
    for (name, x) in [
        ("policy", &h.policy),
        ("optimizer", &h.optimizer),
        ("straight line S→G", &h.straight),
        ("SFM", &h.sfm),
    ] {
        let x = &x.all;
        s.push_str(&format!(
            "| {name} | {:.4} | {:.4} | {:.4} | {:.1} % | {:.2} % |\n",
            x.mean_reward,
            x.mean_regret,
            x.p95_regret,
            x.captured_share * 100.0,
            x.collision_rate * 100.0
        ));
    }
    s.push_str(
        "\n### By obstacle count\n\n| obstacles | queries | with an avoidable dangerous obstacle | policy captured share | policy mean regret | policy collisions | SFM captured share | SFM collisions |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (c, ((p, f), (n, d))) in h
        .policy
        .by_count
        .iter()
        .zip(&h.sfm.by_count)
        .zip(&h.by_count)
        .enumerate()
    {
        s.push_str(&format!(
            "| {c} | {n} | {d} | {:.1} % | {:.4} | {:.2} % | {:.1} % | {:.2} % |\n",
            p.captured_share * 100.0,
            p.mean_regret,
            p.collision_rate * 100.0,
            f.captured_share * 100.0,
            f.collision_rate * 100.0
        ));
    }
    s.push_str(
        "\n## Behaviours of docs/model.md §8 (default personality, keep-left)\n\n| behaviour | result | numbers |\n|---|---|---|\n",
    );
    for c in checks {
        s.push_str(&format!(
            "| {} | {} | {} |\n",
            c.name,
            if c.passed { "pass" } else { "**FAIL**" },
            c.detail
        ));
    }
    s.push_str("\n## Figure 4: policy (left) and SFM (right)\n\n| policy | SFM |\n|---|---|\n");
    for (title, pol, sfm) in figures {
        s.push_str(&format!(
            "| ![{title}: policy]({fig_rel_dir}/{pol}) | ![{title}: SFM]({fig_rel_dir}/{sfm}) |\n"
        ));
    }
    if !multi.is_empty() {
        s.push_str(
            "\n## Several obstacles: policy, optimiser and SFM\n\nDefault personality, keep-left.\n\n| policy | optimiser | SFM |\n|---|---|---|\n",
        );
        for (title, [pol, opt, sfm]) in multi {
            s.push_str(&format!(
                "| ![{title}: policy]({fig_rel_dir}/{pol}) | ![{title}: optimiser]({fig_rel_dir}/{opt}) | ![{title}: SFM]({fig_rel_dir}/{sfm}) |\n"
            ));
        }
    }
    s
}

/// Flags of `pedplan eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The model to evaluate (`<folder>/<id>.onnx`; its card beside it).
    #[arg(long, default_value = "models/default.onnx")]
    pub model: std::path::PathBuf,
    /// Held-out queries (at least 1 000 for the report).
    #[arg(long, default_value_t = 1000)]
    pub queries: usize,
    /// Seed of the held-out set: another seed draws another set from the
    /// same distribution (docs/evaluation.md uses the default).
    #[arg(long, default_value_t = HELD_OUT_SEED)]
    pub seed: u64,
    /// The report to write.
    #[arg(long, default_value = "docs/evaluation.md")]
    pub out: std::path::PathBuf,
    /// Folder of the Figure 4 images, relative to the report's folder.
    #[arg(long, default_value = "figures")]
    pub figures: String,
    /// The ONNX Runtime shared library (default: ORT_DYLIB_PATH, the
    /// Makefile's `.ort/` copy, beside the executable, then the system path).
    #[arg(long = "ort-library", env = "ORT_DYLIB_PATH")]
    pub ort_library: Option<std::path::PathBuf>,
}

/// Loads the single model `<folder>/<id>.onnx` (its card beside it) through
/// ONNX Runtime: the runtime, the model's id and its card.
pub fn load_model(
    model: &std::path::Path,
    ort_library: Option<std::path::PathBuf>,
) -> anyhow::Result<(
    crate::policy::runtime::PolicyRuntime,
    String,
    crate::policy::card::ModelCard,
)> {
    use anyhow::Context;

    use crate::policy::runtime::{PolicyRuntime, RuntimeConfig};
    let id = model
        .file_stem()
        .and_then(|s| s.to_str())
        .context("--model must name a <id>.onnx file")?
        .to_string();
    let dir = model
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let mut config = RuntimeConfig::new(dir);
    config.ort_library = ort_library;
    config.default_model = Some(id.clone());
    let runtime = PolicyRuntime::load(&config)?;
    let card = runtime
        .models()
        .into_iter()
        .find(|m| m.id == id)
        .with_context(|| format!("{} was not loaded", model.display()))?
        .card;
    Ok((runtime, id, card))
}

/// `pedplan eval`: runs the model through ONNX Runtime on the held-out set
/// and the docs/model.md §8 scenes, prints the tables and writes the report.
pub fn run_eval(args: &EvalArgs) -> anyhow::Result<()> {
    use anyhow::Context;

    use crate::plan::PolicyPlanner;
    let (runtime, id, card) = load_model(&args.model, args.ort_library.clone())?;
    let planner = |queries: &[(Scene, Personality)]| -> anyhow::Result<Vec<[f64; FREE_NODES]>> {
        Ok(runtime.plan(Some(&id), queries)?.1)
    };
    let queries = held_out_set(args.queries, args.seed, &card.weight_ranges);
    let held_out = compare(&queries, &planner)?;
    let checks = behaviours(&planner)?;
    print!("{}", summary_text(&held_out, &checks));
    let report_dir = args
        .out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let figures = draw_figure4(&report_dir.join(&args.figures), &planner)?;
    let multi = draw_multi_panels(&report_dir.join(&args.figures), &planner)?;
    let seed = if args.seed == HELD_OUT_SEED {
        String::new()
    } else {
        format!(" --seed {}", args.seed)
    };
    let command = format!(
        "pedplan eval --model {} --queries {}{seed} --out {}",
        args.model.display(),
        args.queries,
        args.out.display()
    );
    let md = report_markdown(
        &ReportSource {
            model_label: &format!("`{id}` (sha256 `{}`)", card.onnx_sha256),
            command: &command,
            seed: args.seed,
        },
        &held_out,
        &checks,
        &figures,
        &multi,
        &args.figures,
    );
    std::fs::write(&args.out, md).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
