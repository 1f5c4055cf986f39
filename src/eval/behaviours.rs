//! The behaviours of docs/model.md §8 (paper §7, Figure 4) as pass/fail
//! checks: one named function a behaviour, read off one set of observations.
//!
//! The policy is asked in the same batches every time: (a) alone (the other
//! scenes are built around its path), then (b) with the danger sweep of
//! (c)/(d), then the same sweep among two other obstacles; then §13's (a)
//! alone, and its moving-obstacle scenes (m1)–(m3) keep-left and, for (m4),
//! mirrored keep-right. Each check
//! in `CHECKS` then only reads what was observed, so adding a behaviour is
//! one function and one line of the table.

use super::planners::PlanFn;
use super::scenes::{FigureScenes, MovingScenes, among_others, with_others};
use crate::path::{FREE_NODES, Path, SAMPLE_COUNT, straight_free_nodes};
use crate::personality::{Personality, Preset};
use crate::reward::evaluate;
use crate::scene::Scene;
use crate::sfm::{SfmParams, simulate};

/// One behaviour of docs/model.md §8 and whether it held.
#[derive(Debug, Clone, PartialEq)]
pub struct Behaviour {
    pub name: &'static str,
    pub passed: bool,
    /// The numbers the verdict rests on.
    pub detail: String,
}

/// How far the clearance of the danger sweep may fall from one danger to the
/// next and still count as rising (docs/model.md §8.1).
const MONOTONE_TOLERANCE_M: f64 = 0.05;

/// The checks, in the order of the report.
const CHECKS: [fn(&Observed) -> Behaviour; 8] = [
    a_policy_keeps_left,
    a_sfm_goes_straight,
    b_far_obstacle_leaves_path,
    cd_clearance_rises_with_danger,
    c_danger_zero_is_a,
    d_danger_one_stays_out,
    cd_among_others,
    sfm_ignores_danger,
];

/// The checks of docs/model.md §13, for a policy that reads motion.
const MOVING_CHECKS: [fn(&Observed, &MovingObserved) -> Behaviour; 4] = [
    m1_gone_before_the_walker_gets_there,
    m2_head_on_stays_out_and_rises,
    m3_crossing_stays_out_and_rises,
    m4_mirroring_mirrors_the_path,
];

/// Checks every behaviour of docs/model.md §8 for `policy` (default
/// personality, keep-left), and with `motion` (a model whose card declares
/// `moving_obstacles`) those of §13 too.
pub fn behaviours(policy: &PlanFn, motion: bool) -> anyhow::Result<Vec<Behaviour>> {
    let observed = Observed::plan(policy, motion)?;
    let mut out: Vec<Behaviour> = CHECKS.iter().map(|check| check(&observed)).collect();
    if let Some(m) = &observed.moving {
        out.extend(MOVING_CHECKS.iter().map(|check| check(&observed, m)));
    }
    Ok(out)
}

/// What the checks read: the policy's paths in the Figure 4 scenes and along
/// the danger sweeps, default personality.
struct Observed {
    p: Personality,
    fig: FigureScenes,
    /// The policy's path in (a) and in (b).
    a_u: [f64; FREE_NODES],
    b_u: [f64; FREE_NODES],
    /// The sweep's dangers, 0, 0.1, …, 1, and the policy's path at each.
    dangers: Vec<f64>,
    sweep_u: Vec<[f64; FREE_NODES]>,
    /// The sweep among two other obstacles: scenes and the policy's paths.
    among: Vec<(Scene, Personality)>,
    among_u: Vec<[f64; FREE_NODES]>,
    /// The moving-obstacle scenes of docs/model.md §13, when checked.
    moving: Option<MovingObserved>,
}

/// The policy's paths in the moving-obstacle scenes (m1)–(m4).
struct MovingObserved {
    /// The policy's path in §13's (a).
    a_u: [f64; FREE_NODES],
    /// (m1)'s scene and path.
    gone: Sweep,
    /// The dangers 0.5, 0.6, …, 1 of (m2) and (m3).
    dangers: Vec<f64>,
    head_on: Sweep,
    crossing: Sweep,
    /// (m4): every scene above mirrored, planned keep-right, mirrored back.
    mirrored_back: Vec<[f64; FREE_NODES]>,
}

/// Scenes and the policy's keep-left path in each.
struct Sweep {
    scenes: Vec<Scene>,
    paths: Vec<[f64; FREE_NODES]>,
}

impl Sweep {
    /// Each path's clearance from the scene's one obstacle, in space and time.
    fn clearances(&self, p: &Personality) -> Vec<f64> {
        self.scenes
            .iter()
            .zip(&self.paths)
            .map(|(s, u)| {
                evaluate(s, p, &Path::from_free_nodes_unchecked(s, u))
                    .metrics
                    .obstacle_clearances_m[0]
            })
            .collect()
    }
}

impl MovingObserved {
    /// Asks `policy` for (a) of §13, then every scene built around its path,
    /// keep-left and mirrored keep-right.
    fn plan(policy: &PlanFn, p: Personality) -> anyhow::Result<Self> {
        let a_u = policy(&[(MovingScenes::scene_a(), p)])?[0];
        let scenes = MovingScenes::new(&a_u);
        let dangers: Vec<f64> = (5..=10).map(|i| i as f64 / 10.0).collect();
        let mut all = vec![scenes.gone()];
        all.extend(dangers.iter().map(|d| scenes.head_on(*d)));
        all.extend(dangers.iter().map(|d| scenes.crossing(*d)));
        let left: Vec<(Scene, Personality)> = all.iter().map(|s| (*s, p)).collect();
        let right_p = p.with_side(crate::personality::WalkingSide::Right);
        let right: Vec<(Scene, Personality)> =
            all.iter().map(|s| (s.mirrored(), right_p)).collect();
        let paths = policy(&left)?;
        let mirrored_back = policy(&right)?.into_iter().map(|u| u.map(|x| -x)).collect();
        let n = dangers.len();
        let sweep = |range: std::ops::Range<usize>| Sweep {
            scenes: all[range.clone()].to_vec(),
            paths: paths[range].to_vec(),
        };
        Ok(MovingObserved {
            a_u,
            gone: sweep(0..1),
            head_on: sweep(1..1 + n),
            crossing: sweep(1 + n..1 + 2 * n),
            dangers,
            mirrored_back,
        })
    }

    /// Every keep-left path, in the order of `mirrored_back`.
    fn left_paths(&self) -> impl Iterator<Item = &[f64; FREE_NODES]> {
        self.gone
            .paths
            .iter()
            .chain(&self.head_on.paths)
            .chain(&self.crossing.paths)
    }
}

impl Observed {
    /// Asks `policy` for every path the checks read.
    fn plan(policy: &PlanFn, motion: bool) -> anyhow::Result<Self> {
        let p = Preset::Default.personality();
        let a_u = policy(&[(FigureScenes::scene_a(), p)])?[0];
        let fig = FigureScenes::new(&a_u);
        let dangers: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
        let mut queries = vec![(fig.b, p)];
        queries.extend(dangers.iter().map(|d| (fig.at_danger(*d), p)));
        let out = policy(&queries)?;
        // (c)/(d) among others: the same sweep with two more obstacles in the
        // scene, off the path.
        let others = among_others(&fig);
        let among: Vec<(Scene, Personality)> = dangers
            .iter()
            .map(|d| (with_others(&fig.at_danger(*d), &others), p))
            .collect();
        let among_u = policy(&among)?;
        let moving = if motion {
            Some(MovingObserved::plan(policy, p)?)
        } else {
            None
        };
        Ok(Observed {
            moving,
            p,
            fig,
            a_u,
            b_u: out[0],
            dangers,
            sweep_u: out[1..].to_vec(),
            among,
            among_u,
        })
    }

    /// The policy's path in (a).
    fn a_path(&self) -> Path {
        Path::from_free_nodes_unchecked(&self.fig.a, &self.a_u)
    }

    /// The policy path's `min_clearance_m` at each danger of the sweep.
    fn sweep_clearances(&self) -> Vec<f64> {
        self.dangers
            .iter()
            .zip(&self.sweep_u)
            .map(|(d, u)| {
                let s = self.fig.at_danger(*d);
                evaluate(&s, &self.p, &Path::from_free_nodes_unchecked(&s, u))
                    .metrics
                    .min_clearance_m
                    .expect("obstacle")
            })
            .collect()
    }
}

/// (a): at least 90 % of the samples at `x < 0` and `R2 ≥ −1`.
fn a_policy_keeps_left(o: &Observed) -> Behaviour {
    let a_path = o.a_path();
    let a_eval = evaluate(&o.fig.a, &o.p, &a_path);
    let left = a_path.samples().iter().filter(|s| s.x < 0.0).count() as f64 / SAMPLE_COUNT as f64;
    let r2 = a_eval.reward.components.direction_change.raw;
    Behaviour {
        name: "(a) policy keeps left and turns smoothly",
        passed: left >= 0.9 && r2 >= -1.0,
        detail: format!(
            "{:.1} % of samples at x < 0 (need ≥ 90 %), R2 = {r2} (need ≥ -1)",
            left * 100.0
        ),
    }
}

/// (a): every SFM node within 0.3 m of the straight line S→G.
fn a_sfm_goes_straight(o: &Observed) -> Behaviour {
    let sfm_a = simulate(&o.fig.a, o.p.walking_side, &SfmParams::default());
    let sfm_dev = max_node_shift(&sfm_a.path.free_nodes(), &straight_free_nodes(&o.fig.a));
    Behaviour {
        name: "(a) SFM goes (nearly) straight from S to G",
        passed: sfm_dev < 0.3,
        detail: format!("largest node offset from the straight line {sfm_dev:.3} m (need < 0.3)"),
    }
}

/// (b): an obstacle at least 1.5 m from (a)'s path moves no node by 0.3 m.
fn b_far_obstacle_leaves_path(o: &Observed) -> Behaviour {
    let a_clearance = evaluate(&o.fig.b, &o.p, &o.a_path())
        .metrics
        .min_clearance_m
        .expect("obstacle");
    let b_shift = max_node_shift(&o.a_u, &o.b_u);
    Behaviour {
        name: "(b) an obstacle away from the path changes it by < 0.3 m",
        passed: a_clearance >= 1.5 && b_shift < 0.3,
        detail: format!(
            "(a)'s clearance from the obstacle {a_clearance:.2} m (need ≥ 1.5); largest node shift {b_shift:.3} m"
        ),
    }
}

/// (c)/(d): the clearance never falls by more than the tolerance as danger rises.
fn cd_clearance_rises_with_danger(o: &Observed) -> Behaviour {
    let clearance = o.sweep_clearances();
    Behaviour {
        name: "(c)/(d) clearance rises with danger",
        passed: rises(&clearance),
        detail: format!(
            "min clearance at danger 0, 0.1, …, 1: [{}] m (none more than {MONOTONE_TOLERANCE_M} below one at a lower danger)",
            metres(&clearance)
        ),
    }
}

/// (c): at danger 0 the path is (a)'s within 0.3 m at every node.
fn c_danger_zero_is_a(o: &Observed) -> Behaviour {
    let zero_shift = max_node_shift(&o.sweep_u[0], &o.a_u);
    Behaviour {
        name: "(c) at danger 0 the path is (a)'s",
        passed: zero_shift < 0.3,
        detail: format!("largest node shift from (a) {zero_shift:.3} m (need < 0.3)"),
    }
}

/// (d): at danger 1 no sample inside, and 0.3 m more clearance than at 0.1.
fn d_danger_one_stays_out(o: &Observed) -> Behaviour {
    let clearance = o.sweep_clearances();
    let (c01, c1) = (clearance[1], clearance[10]);
    Behaviour {
        name: "(d) at danger 1 the path stays out, ≥ 0.3 m further than at 0.1",
        passed: c1 >= 0.0 && c1 >= c01 + 0.3,
        detail: format!("clearance {c1:.3} m at danger 1, {c01:.3} m at danger 0.1"),
    }
}

/// (c)/(d) among two other obstacles: the swept obstacle's own clearance
/// rises with danger as alone, and is out at danger 1.
fn cd_among_others(o: &Observed) -> Behaviour {
    let own: Vec<f64> = o
        .among
        .iter()
        .zip(&o.among_u)
        .map(|((s, _), u)| {
            evaluate(s, &o.p, &Path::from_free_nodes_unchecked(s, u))
                .metrics
                .obstacle_clearances_m[0]
        })
        .collect();
    Behaviour {
        name: "(c)/(d) among two other obstacles: clearance rises with danger, out at danger 1",
        passed: rises(&own) && own[10] >= 0.0 && own[10] >= own[1] + 0.3,
        detail: format!(
            "the swept obstacle's clearance at danger 0, 0.1, …, 1: [{}] m",
            metres(&own)
        ),
    }
}

/// The SFM's path is the same at danger 0.1 and 1.
fn sfm_ignores_danger(o: &Observed) -> Behaviour {
    let sfm_c = simulate(&o.fig.c, o.p.walking_side, &SfmParams::default()).path;
    let sfm_d = simulate(&o.fig.d, o.p.walking_side, &SfmParams::default()).path;
    Behaviour {
        name: "SFM path does not depend on danger",
        passed: sfm_c == sfm_d,
        detail: format!(
            "largest node difference between danger 0.1 and 1: {:.3e} m",
            max_node_shift(&sfm_c.free_nodes(), &sfm_d.free_nodes())
        ),
    }
}

/// (m1): an obstacle on (a)'s path at clock 0 that leaves across the
/// corridor, never within 1.5 m of (a)'s path in space and time, leaves the
/// path within 0.3 m of (a)'s at every node.
fn m1_gone_before_the_walker_gets_there(o: &Observed, m: &MovingObserved) -> Behaviour {
    let scene = m.gone.scenes[0];
    let a_clearance = evaluate(
        &scene,
        &o.p,
        &Path::from_free_nodes_unchecked(&scene, &m.a_u),
    )
    .metrics
    .obstacle_clearances_m[0];
    let shift = max_node_shift(&m.gone.paths[0], &m.a_u);
    Behaviour {
        name: "(m1) an obstacle gone before the walker gets there leaves the path as (a)'s",
        passed: a_clearance >= 1.5 && shift < 0.3,
        detail: format!(
            "(a)'s clearance in space and time {a_clearance:.2} m (need ≥ 1.5); largest node shift {shift:.3} m (need < 0.3)"
        ),
    }
}

/// A sweep of danger 0.5–1 stays out of its obstacle and its clearance rises.
fn stays_out_and_rises(name: &'static str, dangers: &[f64], clearance: &[f64]) -> Behaviour {
    let out = clearance.iter().all(|c| *c >= 0.0);
    Behaviour {
        name,
        passed: out && rises(clearance),
        detail: format!(
            "clearance in space and time at danger {:.1}–{:.1}: [{}] m (need ≥ 0, none more than {MONOTONE_TOLERANCE_M} below one at a lower danger)",
            dangers[0],
            dangers[dangers.len() - 1],
            metres(clearance)
        ),
    }
}

/// (m2): an obstacle coming down the corridor at 1 m/s on (a)'s path.
fn m2_head_on_stays_out_and_rises(o: &Observed, m: &MovingObserved) -> Behaviour {
    stays_out_and_rises(
        "(m2) head-on at 1 m/s: out of it at danger 0.5–1, clearance rises with danger",
        &m.dangers,
        &m.head_on.clearances(&o.p),
    )
}

/// (m3): an obstacle crossing at 1.5 m/s, on (a)'s path as the walker gets there.
fn m3_crossing_stays_out_and_rises(o: &Observed, m: &MovingObserved) -> Behaviour {
    stays_out_and_rises(
        "(m3) crossing at 1.5 m/s: out of it at danger 0.5–1, clearance rises with danger",
        &m.dangers,
        &m.crossing.clearances(&o.p),
    )
}

/// (m4): keep-right in every mirrored scene of (m1)–(m3) is the mirrored path.
fn m4_mirroring_mirrors_the_path(_: &Observed, m: &MovingObserved) -> Behaviour {
    let worst = m
        .left_paths()
        .zip(&m.mirrored_back)
        .map(|(l, r)| max_node_shift(l, r))
        .fold(0.0, f64::max);
    Behaviour {
        name: "(m4) keep-right in the mirrored moving scenes gives the mirrored path",
        passed: worst <= 1e-9,
        detail: format!(
            "largest node difference over {} scenes: {worst:.3e} m (need ≤ 1e-9)",
            m.mirrored_back.len()
        ),
    }
}

/// No clearance more than [`MONOTONE_TOLERANCE_M`] below any clearance at a
/// lower danger (each against the largest before it, so that small steps
/// down cannot add up).
fn rises(clearances: &[f64]) -> bool {
    let mut highest = f64::NEG_INFINITY;
    clearances.iter().all(|&c| {
        highest = highest.max(c);
        c >= highest - MONOTONE_TOLERANCE_M
    })
}

/// `1.23, 0.45, …`: clearances to two decimals.
fn metres(clearances: &[f64]) -> String {
    clearances
        .iter()
        .map(|c| format!("{c:.2}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The largest distance between corresponding free nodes of two paths.
fn max_node_shift(a: &[f64; FREE_NODES], b: &[f64; FREE_NODES]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Plans the straight line S→G whatever the scene.
    fn straight(queries: &[(Scene, Personality)]) -> anyhow::Result<Vec<[f64; FREE_NODES]>> {
        Ok(queries
            .iter()
            .map(|(s, _)| straight_free_nodes(s))
            .collect())
    }

    #[test]
    fn a_planner_blind_to_obstacles_passes_the_plain_checks_and_fails_only_those_at_danger_one() {
        let checks = behaviours(&straight, true).unwrap();
        assert_eq!(behaviours(&straight, false).unwrap(), checks[..8]);
        let verdicts: Vec<(&str, bool)> = checks.iter().map(|c| (c.name, c.passed)).collect();
        assert_eq!(
            verdicts,
            [
                ("(a) policy keeps left and turns smoothly", true),
                ("(a) SFM goes (nearly) straight from S to G", true),
                (
                    "(b) an obstacle away from the path changes it by < 0.3 m",
                    true
                ),
                // The straight line crosses the obstacle's centre at every danger:
                // its clearance is flat (so "rises" holds) but never out.
                ("(c)/(d) clearance rises with danger", true),
                ("(c) at danger 0 the path is (a)'s", true),
                (
                    "(d) at danger 1 the path stays out, ≥ 0.3 m further than at 0.1",
                    false
                ),
                (
                    "(c)/(d) among two other obstacles: clearance rises with danger, out at danger 1",
                    false
                ),
                ("SFM path does not depend on danger", true),
                (
                    "(m1) an obstacle gone before the walker gets there leaves the path as (a)'s",
                    true
                ),
                (
                    "(m2) head-on at 1 m/s: out of it at danger 0.5–1, clearance rises with danger",
                    false
                ),
                (
                    "(m3) crossing at 1.5 m/s: out of it at danger 0.5–1, clearance rises with danger",
                    false
                ),
                (
                    "(m4) keep-right in the mirrored moving scenes gives the mirrored path",
                    true
                ),
            ]
        );
    }

    #[test]
    fn clearance_rises_is_checked_against_every_lower_danger_not_only_the_previous() {
        assert!(rises(&[-1.0, 0.2, 0.2, 0.5, 0.46, 0.7]));
        // Each step down is within 0.05 of the step before, but 0.32 is 0.08
        // below the 0.40 at a lower danger.
        assert!(!rises(&[0.0, 0.40, 0.36, 0.32, 0.9]));
        assert!(!rises(&[0.5, 0.3]));
    }
}
