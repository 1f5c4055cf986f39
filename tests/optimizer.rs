//! The optimiser's contract: deterministic for a seed, and on seeded random
//! problems (with 0–8 obstacles) within max(0.5 % of |best|, 1e-4) of the best
//! of several thorough runs; an obstacle that cannot change the reward
//! (danger 0, or obstacle weight 0) does not change the optimum. The full
//! 200-problem check is `examples/optimizer_check.rs` (see
//! docs/benchmarks.md); this is its fast CI form.

use common::optimizer_cases::{
    moving_obstacle_problems, problems, reference, several_obstacle_problems, tolerance,
};
use pedplan::optimizer::{OptimizerConfig, optimize};
use pedplan::personality::{Personality, Weights};
use pedplan::reward::total_reward;
use pedplan::scene::{Obstacle, Scene};

#[test]
fn the_default_optimiser_comes_within_tolerance_of_the_best_of_thorough_runs() {
    let mut gaps = Vec::new();
    for (i, (scene, p)) in problems(16, 7).iter().enumerate() {
        let fast = optimize(scene, p, &[], &OptimizerConfig::default());
        assert_eq!(fast.total, total_reward(scene, p, &fast.free_nodes));
        assert!(fast.free_nodes.iter().all(|x| x.abs() <= 5.0));
        let best = reference(scene, p, 2);
        let gap = best.total - fast.total;
        assert!(
            gap <= tolerance(best.total),
            "problem {i}: fast {} vs best {} (gap {gap:e}) {scene:?} {p:?}",
            fast.total,
            best.total
        );
        gaps.push(gap);
    }
    assert_eq!(gaps.len(), 16);
}

#[test]
fn the_same_seed_gives_the_same_bits_and_another_seed_an_equally_good_path() {
    for (scene, p) in problems(6, 11) {
        let config = OptimizerConfig::default();
        let a = optimize(&scene, &p, &[], &config);
        let b = optimize(&scene, &p, &[], &config);
        assert_eq!(a.total.to_bits(), b.total.to_bits());
        assert_eq!(
            a.free_nodes.map(f64::to_bits),
            b.free_nodes.map(f64::to_bits)
        );
        assert_eq!(a.evaluations, b.evaluations);
        let other = optimize(&scene, &p, &[], &OptimizerConfig { seed: 99, ..config });
        let best = a.total.max(other.total);
        assert!(best - a.total <= tolerance(best));
        assert!(best - other.total <= tolerance(best));
    }
}

#[test]
fn a_good_seed_is_never_made_worse() {
    for (scene, p) in problems(6, 5) {
        let best = reference(&scene, &p, 1);
        let seeded = optimize(&scene, &p, &[best.free_nodes], &OptimizerConfig::default());
        assert!(
            seeded.total >= best.total,
            "{} < {}",
            seeded.total,
            best.total
        );
    }
}

#[test]
fn with_several_obstacles_the_default_optimiser_comes_within_tolerance() {
    // Two problems for each obstacle count 0–8, against the best of one
    // thorough run and the default run with another seed (computed here, not
    // cached).
    let problems = several_obstacle_problems(18, 23, 8);
    for (i, (scene, p)) in problems.iter().enumerate() {
        let fast = optimize(scene, p, &[], &OptimizerConfig::default());
        assert_eq!(fast.total, total_reward(scene, p, &fast.free_nodes));
        assert!(fast.free_nodes.iter().all(|x| x.abs() <= 5.0));
        let other = optimize(
            scene,
            p,
            &[],
            &OptimizerConfig {
                seed: 77,
                ..OptimizerConfig::default()
            },
        );
        let best = reference(scene, p, 1).total.max(other.total);
        let gap = best - fast.total;
        assert!(
            gap <= tolerance(best),
            "problem {i} ({} obstacles): fast {} vs best {best} (gap {gap:e}) {scene:?} {p:?}",
            scene.obstacles().len(),
            fast.total
        );
    }
    assert!((0..=8).all(|k| problems.iter().any(|(s, _)| s.obstacles().len() == k)));
}

/// An obstacle of danger 0 that sits on the path.
fn harmless_on(free_nodes: &[f64; 10], danger: f64) -> Obstacle {
    Obstacle::new(free_nodes[4], -2.0, 1.2, danger).unwrap()
}

#[test]
fn an_obstacle_that_cannot_change_the_reward_does_not_change_the_optimum() {
    let config = OptimizerConfig::default();
    for (scene, p) in several_obstacle_problems(9, 31, 4) {
        let base = optimize(&scene, &p, &[], &config);
        // Danger 0, added among the others.
        let mut obstacles = scene.obstacles().to_vec();
        let harmless = harmless_on(&base.free_nodes, 0.0);
        obstacles.insert(obstacles.len() / 2, harmless);
        if let Ok(with) = scene.with_obstacles(&obstacles) {
            let got = optimize(&with, &p, &[], &config);
            assert_eq!(got.total.to_bits(), base.total.to_bits(), "{with:?} {p:?}");
            assert_eq!(
                got.free_nodes.map(f64::to_bits),
                base.free_nodes.map(f64::to_bits)
            );
        }
        // Obstacle weight 0: every obstacle (one of danger 1 on the path
        // too) leaves the optimum of the empty scene.
        let blind = Personality::new(
            Weights {
                obstacle: 0.0,
                ..p.weights
            },
            p.bias,
            p.walking_side,
        )
        .unwrap();
        let empty = scene.with_obstacles(&[]).unwrap();
        let free = optimize(&empty, &blind, &[], &config);
        let mut obstacles = scene.obstacles().to_vec();
        obstacles.push(harmless_on(&free.free_nodes, 1.0));
        let with = scene
            .with_obstacles(&obstacles)
            .or_else(|_| scene.with_obstacles(scene.obstacles()))
            .unwrap();
        let got = optimize(&with, &blind, &[], &config);
        assert_eq!(got.total.to_bits(), free.total.to_bits(), "{with:?}");
        assert_eq!(
            got.free_nodes.map(f64::to_bits),
            free.free_nodes.map(f64::to_bits)
        );
    }
}

#[test]
fn with_moving_obstacles_the_optimiser_beats_planning_blind_to_motion_and_mostly_meets_the_tolerance()
 {
    // Problems with 1–4 obstacles, most of them moving and timed to meet the
    // walker, against the best of one thorough run and the default run with
    // another seed; the answer scored exactly, in space and time.
    let problems = moving_obstacle_problems(12, 2026, 4);
    let (mut within, mut better) = (0, 0);
    for (i, (scene, p)) in problems.iter().enumerate() {
        let fast = optimize(scene, p, &[], &OptimizerConfig::default());
        assert_eq!(fast.total, total_reward(scene, p, &fast.free_nodes));
        let other = optimize(
            scene,
            p,
            &[],
            &OptimizerConfig {
                seed: 77,
                ..OptimizerConfig::default()
            },
        );
        let best = reference(scene, p, 1).total.max(other.total);
        let gap = best - fast.total;
        within += usize::from(gap <= tolerance(best));
        // What the optimiser did before it knew of motion: plan against
        // the obstacles where they are at clock 0.
        let frozen: Vec<Obstacle> = scene
            .obstacles()
            .iter()
            .map(|o| Obstacle {
                velocity: pedplan::scene::Velocity::zeros(),
                ..*o
            })
            .collect();
        let blind = Scene::new(scene.start().x, scene.goal().x, &frozen)
            .map(|s| optimize(&s, p, &[], &OptimizerConfig::default()).free_nodes);
        if let Ok(u) = blind {
            let blind_total = total_reward(scene, p, &u);
            assert!(
                fast.total >= blind_total,
                "problem {i}: {} below the motion-blind plan's {blind_total}",
                fast.total
            );
            better += usize::from(fast.total > blind_total + 1e-9);
        }
    }
    // Today all 12 come within docs/model.md §10's tolerance and 10 beat the
    // motion-blind plan; on docs/benchmarks.md's 200 problems, against the
    // best of 8 thorough runs, most but not all do.
    eprintln!("{within} of 12 within tolerance, {better} better than planning blind to motion");
    assert!(within >= 10, "only {within} of 12 within tolerance");
    assert!(
        better >= 6,
        "only {better} of 12 better than planning blind to motion"
    );
}
